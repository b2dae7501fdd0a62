#!/usr/bin/env bash
# Builds the ground station's web bundle into target/web/ (served by `platform serve --web`),
# installing the wasm target and wasm-bindgen-cli first if they are missing (scripts/provision.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/provision.sh
provision_wasm_tools
# One folder for the wasm build whoever starts it (test.sh beside its tests, run.sh, a person), so
# a bundle built once is not built again from scratch.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target/web-build}"
cargo build -p ground --lib --target wasm32-unknown-unknown --profile wasm
# CARGO_TARGET_DIR may point elsewhere (scripts/test.sh builds the bundle beside the tests, in a
# folder of its own so the two cargo runs do not wait on each other's lock); the bundle itself
# always goes to target/web.
mkdir -p target/web
wasm-bindgen --target web --no-typescript --remove-name-section --out-dir target/web --out-name ground \
  "$CARGO_TARGET_DIR/wasm32-unknown-unknown/wasm/ground.wasm"
cp assets/web/index.html target/web/index.html
# Pre-compressed copies: `platform serve --web` sends the brotli one to browsers that accept it
# (every current one, over http://localhost too), else the gzip one (tower-http ServeDir's
# precompressed_br / precompressed_gzip): the 8.2 MB wasm goes over the wire as 1.8 MB.
files=(target/web/ground_bg.wasm target/web/ground.js target/web/index.html)
gzip -9 -k -f "${files[@]}"
for f in "${files[@]}"; do brotli -q 11 -k -f "$f" -o "$f.br"; done
echo "web bundle: $(du -b target/web/ground_bg.wasm | cut -f1) bytes, $(du -b target/web/ground_bg.wasm.gz | cut -f1) gzip, $(du -b target/web/ground_bg.wasm.br | cut -f1) brotli"

