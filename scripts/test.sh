#!/usr/bin/env bash
# The project's tests: the workspace's unit, integration and end-to-end tests (wgpu on the
# software Vulkan adapter), then the real-browser test of the web ground station.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace
./scripts/build-web.sh
cargo build -p platform
(cd tests/browser && npm install --no-audit --no-fund --silent && node e2e.mjs)
