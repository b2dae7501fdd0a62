#!/usr/bin/env bash
# Builds the ground station's web bundle into target/web/ (served by `platform serve --web`).
# Needs: rustup target wasm32-unknown-unknown, and wasm-bindgen-cli at the wasm-bindgen version
# in Cargo.lock (`cargo install wasm-bindgen-cli --version X`; trunk does not build here).
set -euo pipefail
cd "$(dirname "$0")/.."
want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"/\1/p')
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
  echo "wasm-bindgen-cli $want is needed (found: ${have:-none}): cargo install wasm-bindgen-cli --version $want" >&2
  exit 2
fi
cargo build -p ground --lib --target wasm32-unknown-unknown --profile wasm
mkdir -p target/web
wasm-bindgen --target web --no-typescript --remove-name-section --out-dir target/web --out-name ground \
  target/wasm32-unknown-unknown/wasm/ground.wasm
cp assets/web/index.html target/web/index.html
gzip -9 -k -f target/web/ground_bg.wasm
echo "web bundle: $(du -b target/web/ground_bg.wasm | cut -f1) bytes, $(du -b target/web/ground_bg.wasm.gz | cut -f1) gzip"
rm target/web/ground_bg.wasm.gz
