#!/usr/bin/env bash
# The project's tests: the workspace's unit, integration and end-to-end tests (wgpu on the
# software Vulkan adapter), then the real-browser test of the web ground station. Installs what
# they need first (scripts/provision.sh): a C compiler and make, Debian's mesa-vulkan-drivers, chromium and npm (apt-get,
# as root or with sudo; otherwise it stops with the command to run), the wasm32 target and
# wasm-bindgen-cli (into .tools/).
set -euo pipefail
cd "$(dirname "$0")/.."
# Each phase's start is stamped, so a CI log says where the time went.
phase() { echo "== [$(date +%T)] $*"; }
phase "provisioning (apt packages, wasm tools)"
. scripts/provision.sh
provision_build_tools
provision_test_packages
provision_wasm_tools
# Basilisk for the independent-physics tests and the Basilisk-as-rig test (platform/tests/basilisk_rig.rs).
provision_bsk
# The slow tests are `#[ignore = "slow"]` so that a plain `cargo test` stays quick; CI runs them
# too, in the same one pass (so its time does not grow). Benchmarks are not tests (`platform bench`).
# No module imports one that imports it back (README, "Layout").
for src in shared/src platform/src ground/src; do python3 scripts/import-cycles.py "$src"; done
# The rig boundary: the flight software and the executive never import the simulator.
python3 scripts/boundary-check.py platform/src
# The endurance tests (a two-minute soak of a real `platform serve`, a link benchmark) run in real
# time and mostly wait: their binary runs beside the rest of the tests instead of after them
# (cargo holds its build lock while it tests, so the binary is run directly).
phase "test build"
cargo test --workspace --no-run
# The workspace's feature set, as above: a `-p platform` build resolves some dependencies' features
# differently and would put another `target/debug/platform` in place under the running tests.
endurance_bin="$(cargo test --workspace --no-run --message-format=json 2>/dev/null \
  | python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("target", {}).get("name") == "endurance" and m.get("executable"):
        print(m["executable"])')"
test -x "$endurance_bin" || { echo "test.sh: the endurance test binary was not found" >&2; exit 1; }
mkdir -p target
"$endurance_bin" --include-ignored > target/endurance.log 2>&1 &
endurance_pid=$!
# The web bundle's release build ends in a long single-threaded link (LTO, one codegen unit):
# it too runs beside the tests, in its own target folder (cargo's lock), log in target/build-web.log.
CARGO_TARGET_DIR=target/web-build ./scripts/build-web.sh > target/build-web.log 2>&1 &
web_pid=$!
phase "tests (the endurance tests and the web bundle beside them)"
cargo test --workspace -- --include-ignored --skip a_two_minute_soak --skip the_link_benchmark_measures
# The NI boards' driver linked against libcomedi (the `comedi` feature; no boards here: the
# channel-map layer runs on its fake device, and libcomedi itself is called on a missing device).
phase "the comedi feature"
cargo test -p platform --lib --features comedi hardware::
endurance_rc=0
wait "$endurance_pid" || endurance_rc=$?
phase "endurance tests (run beside the others)"
cat target/endurance.log
test "$endurance_rc" -eq 0 || { echo "test.sh: the endurance tests failed (exit $endurance_rc)" >&2; exit 1; }
# The fuzz corpus is replayed by `cargo test` on stable (shared: the_fuzz_corpus_replays_clean).
# Where the nightly toolchain and cargo-fuzz are installed, the fuzzer also runs for 30 s, from
# the corpus into a scratch folder (the repository's corpus is not changed).
if cargo +nightly --version > /dev/null 2>&1 && cargo fuzz --version > /dev/null 2>&1; then
  scratch="$(mktemp -d)"
  (cd fuzz && cargo +nightly fuzz run decode_client "$scratch" corpus/decode_client seeds/decode_client -- \
    -dict=decode_client.dict -max_total_time=30 2>&1 | tail -3)
  # The rig protocol's decoder (docs/rig-protocol.md), the same way.
  (cd fuzz && cargo +nightly fuzz run decode_rig "$scratch" corpus/decode_rig seeds/decode_rig -- \
    -max_total_time=30 2>&1 | tail -3)
  rm -rf "$scratch"
else
  echo "fuzz: no nightly toolchain or cargo-fuzz here; the corpus replay in cargo test covers it"
fi
# `cargo test` has built both binaries (target/debug/platform, target/debug/ground).
web_rc=0
wait "$web_pid" || web_rc=$?
phase "web bundle (built beside the tests)"
cat target/build-web.log
test "$web_rc" -eq 0 || { echo "test.sh: the web bundle build failed (exit $web_rc)" >&2; exit 1; }
phase "browser journey"
(cd tests/browser && npm install --no-audit --no-fund --silent && node e2e.mjs)
# Model vs rig in the browser: a gap made on purpose, Diagnose, Apply (screenshots in target/browser-model/).
phase "Model vs rig browser journey"
(cd tests/browser && node model.mjs)
# The page under a CPU throttled ÷20 against a client that keeps up: behind only when it says so.
phase "the live view under a throttled CPU (the display says when it is behind)"
(cd tests/browser && node throttle.mjs)
# A session opened by URL the way Foxglove does: the official TypeScript MCAP reader over Range requests.
phase "session by URL with the official TypeScript MCAP reader"
(cd tests/browser && node foxglove.mjs)
# Headless ground station against a served platform: a PNG and the frame time.
phase "headless ground station"
mkdir -p target/headless
./target/debug/platform serve --bind 127.0.0.1:18181 --sessions target/headless/sessions --duration 30 --no-demo-session > target/headless/platform.log 2>&1 &
sleep 2
./target/debug/ground --headless --connect ws://127.0.0.1:18181/ws --screenshot target/headless/ground.png --size 1280x720 --wait 3
test -s target/headless/ground.png
wait
phase "README commands, as written, in a fresh clone (scripts/readme-check.py)"
python3 scripts/readme-check.py

phase "tests done"
