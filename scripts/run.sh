#!/usr/bin/env bash
# Builds the web ground station (installing the wasm target and wasm-bindgen-cli on first use) and
# starts the platform serving it: open http://127.0.0.1:8080/ (extra arguments go to `platform serve`).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/provision.sh
provision_build_tools
./scripts/build-web.sh
# The dev profile: fast enough for the 200 Hz loop (the tests fly it) and the build test.sh made.
exec cargo run -p platform -- serve --web target/web "$@"
