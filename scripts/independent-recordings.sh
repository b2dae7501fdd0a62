#!/usr/bin/env bash
# Recordings of the rig in RW mode from an independent simulator, Basilisk (PyPI `bsk`), in the
# diagnosis CSV log format, plus OUT_DIR/cases.json (each case's withheld effect and true
# parameters in the diagnosis library's names). See docs/independent-physics.md.
#
#   scripts/independent-recordings.sh OUT_DIR [--quick] [record.py options: --cases a,b --seeds N]
#
# Needs python3 with venv and pip; installs bsk and numpy into .tools/bsk-venv on first use
# (about 30 s with a warm pip cache; later runs skip it).
set -euo pipefail
if [ $# -lt 1 ] || [ "${1#-}" != "$1" ]; then
    echo "usage: $0 OUT_DIR [--quick] [--cases a,b] [--seeds N]" >&2
    exit 2
fi
start=$(date +%s)
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="$root/.tools/bsk-venv"
# The version the scenario was written and checked against (assets/reference/ uses it too).
bsk_version=2.12.1
if ! "$venv/bin/python" -c "import importlib.metadata as m, numpy, Basilisk; assert m.version('bsk') == '$bsk_version'" 2>/dev/null; then
    echo "installing bsk $bsk_version and numpy into $venv"
    mkdir -p "$root/.tools"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "bsk==$bsk_version" numpy
fi
"$venv/bin/python" "$root/scripts/independent/record.py" "$@"
echo "independent recordings: $(( $(date +%s) - start )) s in all"
