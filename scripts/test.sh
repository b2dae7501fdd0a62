#!/usr/bin/env bash
# The project's tests: the workspace's unit, integration and end-to-end tests (wgpu on the
# software Vulkan adapter), then the real-browser test of the web ground station. Installs what
# they need first (scripts/provision.sh): Debian's mesa-vulkan-drivers, chromium and npm (apt-get,
# as root or with sudo; otherwise it stops with the command to run), the wasm32 target and
# wasm-bindgen-cli (into .tools/).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/provision.sh
provision_test_packages
provision_wasm_tools
cargo test --workspace
# `cargo test` has built both binaries (target/debug/platform, target/debug/ground).
./scripts/build-web.sh
(cd tests/browser && npm install --no-audit --no-fund --silent && node e2e.mjs)
# Headless ground station against a served platform: a PNG and the frame time.
mkdir -p target/headless
./target/debug/platform serve --bind 127.0.0.1:18181 --sessions target/headless/sessions --duration 30 > target/headless/platform.log 2>&1 &
sleep 2
./target/debug/ground --headless --connect ws://127.0.0.1:18181/ws --screenshot target/headless/ground.png --size 1280x720 --wait 3
test -s target/headless/ground.png
wait
