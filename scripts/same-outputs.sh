#!/usr/bin/env bash
# Do two builds of `platform` fly the same? Runs the tour of the modes (assets/experiments/
# all_modes.toml) and the MoI identification (moi.toml) with each binary, exports the sessions
# to CSV and compares them: raw outputs, raw inputs, truth, commands and events byte for byte,
# telemetry with its wall-clock `timing` columns left out. For restructurings that must not
# change behaviour: `scripts/same-outputs.sh OLD_BINARY NEW_BINARY [--diagnosis] [--close]`.
# With --diagnosis it also runs a small gap bench (three withheld effects, one seed, one null
# run: a few minutes) with each and compares every figure of its JSON but the diagnosis times.
# With --close (for a formula reassociated, whose last bits may change) a file that is not
# identical is compared cell by cell instead: text cells must match, numbers may differ by
# 1e-9 relative (1e-12 absolute near zero); it prints the largest difference of each file.
set -euo pipefail
diagnosis=0
close=0
for a in "${@:3}"; do
  case "$a" in
    --diagnosis) diagnosis=1 ;;
    --close) close=1 ;;
    *) echo "$0: unknown option $a" >&2; exit 2 ;;
  esac
done
[ $# -ge 2 ] || { echo "usage: $0 OLD_PLATFORM_BINARY NEW_PLATFORM_BINARY [--diagnosis] [--close]" >&2; exit 2; }
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for side in old new; do
  bin="$1"; [ "$side" = new ] && bin="$2"
  for exp in all_modes moi; do
    "$bin" run --experiment "$root/assets/experiments/$exp.toml" --out "$work/$side/$exp" --quiet > /dev/null
    "$bin" export --csv "$work/$side/$exp/csv" "$work/$side/$exp"/*.mcap > /dev/null
  done
done
status=0
for exp in all_modes moi; do
  for f in "$work/old/$exp/csv"/*.csv; do
    name="$(basename "$f")"
    if [ "$close" = 1 ] && ! cmp -s "$f" "$work/new/$exp/csv/$name"; then
      python3 - "$f" "$work/new/$exp/csv/$name" "$exp/$name" <<'PY' || status=1
import csv, sys
a = list(csv.reader(open(sys.argv[1]))); b = list(csv.reader(open(sys.argv[2])))
name = sys.argv[3]
if a[0] != b[0] or len(a) != len(b):
    print(f"{name}: DIFFERS (columns or row count)"); sys.exit(1)
def num(x):
    try:
        return float(x)
    except ValueError:
        return None
worst, where, text = 0.0, "", 0
for r, (x, y) in enumerate(zip(a[1:], b[1:]), 1):
    for c, (u, v) in enumerate(zip(x, y)):
        if u == v or a[0][c].startswith("timing"):
            continue
        p, q = num(u), num(v)
        if p is None or q is None:
            text += 1
            continue
        d = abs(p - q) / max(abs(p), abs(q), 1e-3)
        if d > worst:
            worst, where = d, f"{a[0][c]} row {r}: {u} vs {v}"
ok = text == 0 and worst <= 1e-9
print(f"{name}: {len(a) - 1} rows, {'close' if ok else 'DIFFERS'}: largest relative difference {worst:.1e} ({where or '-'}), {text} text cells differ")
sys.exit(0 if ok else 1)
PY
    elif [ "$name" = telemetry.csv ]; then
      python3 - "$f" "$work/new/$exp/csv/$name" "$exp/$name" <<'PY' || status=1
import csv, sys
a = list(csv.reader(open(sys.argv[1]))); b = list(csv.reader(open(sys.argv[2])))
if a[0] != b[0]:
    print(f"{sys.argv[3]}: columns differ"); sys.exit(1)
keep = [i for i, c in enumerate(a[0]) if not c.startswith("timing")]
rows = lambda t: [[r[i] for i in keep] for r in t[1:]]
d = sum(x != y for x, y in zip(rows(a), rows(b))) + abs(len(a) - len(b))
print(f"{sys.argv[3]}: {len(a) - 1} rows, {d} differ (timing columns left out)")
sys.exit(1 if d else 0)
PY
    elif cmp -s "$f" "$work/new/$exp/csv/$name"; then
      echo "$exp/$name: identical"
    else
      echo "$exp/$name: DIFFERS"; { diff "$f" "$work/new/$exp/csv/$name" || true; } | head -6; status=1
    fi
  done
done
if [ "$diagnosis" = 1 ]; then
  for side in old new; do
    bin="$1"; [ "$side" = new ] && bin="$2"
    (cd "$root" && "$bin" gap-bench --effects coulomb_friction,aero_drag,time_delay --seeds 1 --nulls 1 \
      --no-pairs --json "$work/$side-gap-bench.json" > /dev/null)
  done
  python3 - "$work/old-gap-bench.json" "$work/new-gap-bench.json" <<'PY' || status=1
import json, sys
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if not k.endswith("diagnose_s")}
    return [strip(v) for v in x] if isinstance(x, list) else x
same = strip(json.load(open(sys.argv[1]))) == strip(json.load(open(sys.argv[2])))
print("gap-bench (3 effects, 1 seed, 1 null):", "identical but the diagnosis times" if same else "DIFFERS")
sys.exit(0 if same else 1)
PY
fi
exit $status
