#!/usr/bin/env bash
# Builds the web ground station and starts the platform serving it: open http://127.0.0.1:8080/
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build-web.sh
exec cargo run --release -p platform -- serve --web target/web "$@"
