# Sourced by run.sh, test.sh and build-web.sh: installs what the build and the tests need, each
# into a place this project controls or through the system's package manager, saying what it does.

# The wasm32 target (rustup), wasm-bindgen-cli at the wasm-bindgen version in Cargo.lock (into
# .tools/, cargo install --root, once) and Debian's brotli. It is built in the dev profile (--debug): on
# 2 cores that takes 1.6 min against ~5 for a release build, and the debug binary still processes
# the 8 MB bundle in ~4 s (the output does not depend on how the tool was compiled).
provision_wasm_tools() {
  local want have
  want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"/\1/p')
  if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
    echo "== installing the wasm32-unknown-unknown target (rustup target add)"
    rustup target add wasm32-unknown-unknown
  fi
  export PATH="$PWD/.tools/bin:$PATH"
  have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
  if [ "$have" != "$want" ]; then
    echo "== installing wasm-bindgen-cli $want into .tools/ (found: ${have:-none}; cargo install --debug, about 2 minutes on 2 cores, once)"
    cargo install wasm-bindgen-cli --version "$want" --debug --root "$PWD/.tools"
  fi
  # Brotli for the bundle's pre-compressed copies (8.2 MB of wasm: 2.4 MB gzip, 1.8 MB brotli).
  local missing=()
  command -v brotli >/dev/null 2>&1 || missing+=(brotli)
  apt_install_missing "${missing[@]}"
}

# Debian packages the tests need: Mesa's lavapipe (software Vulkan for the wgpu tests), Chromium
# (the browser test), npm, and Python's venv (the independent-physics test makes a venv for
# Basilisk, scripts/independent-recordings.sh). Installed with apt-get as root or with passwordless sudo; otherwise
# stops at once with the one command to run.
provision_test_packages() {
  local missing=()
  compgen -G "/usr/share/vulkan/icd.d/lvp_icd*.json" >/dev/null || missing+=(mesa-vulkan-drivers)
  command -v chromium >/dev/null 2>&1 || missing+=(chromium)
  command -v npm >/dev/null 2>&1 || missing+=(npm)
  python3 -c "import venv, ensurepip" >/dev/null 2>&1 || missing+=(python3-venv)
  apt_install_missing "${missing[@]}"
}

# Basilisk (PyPI `bsk`, the independent simulator) and numpy in .tools/bsk-venv, at the version
# the independent scenario and the Basilisk rig were written against (assets/reference/ uses it
# too). About 30 s with a warm pip cache; later runs only check it.
BSK_VERSION=2.12.1
provision_bsk() {
  local venv="$PWD/.tools/bsk-venv"
  if ! "$venv/bin/python" -c "import importlib.metadata as m, numpy, Basilisk; assert m.version('bsk') == '$BSK_VERSION'" 2>/dev/null; then
    echo "== installing bsk $BSK_VERSION and numpy into $venv"
    mkdir -p "$PWD/.tools"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "bsk==$BSK_VERSION" numpy
  fi
  export IACS_BSK_PYTHON="$venv/bin/python"
}

# What building the platform needs beyond Rust: a C compiler and make (zstd, and jemalloc, the
# platform's allocator, are built from source by their crates' build scripts).
provision_build_tools() {
  local missing=()
  command -v cc >/dev/null 2>&1 || missing+=(gcc)
  command -v make >/dev/null 2>&1 || missing+=(make)
  # libcomedi for the NI boards' driver behind the `comedi` feature (docs/hardware.md).
  [ -e /usr/include/comedilib.h ] || missing+=(libcomedi-dev)
  apt_install_missing "${missing[@]}"
}

# Installs the Debian packages named (none: nothing to do) with apt-get, as root or with
# passwordless sudo; otherwise stops with the one command to run.
apt_install_missing() {
  local missing=("$@")
  [ ${#missing[@]} -eq 0 ] && return 0
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    if sudo -n true 2>/dev/null; then sudo="sudo"; else
      echo "missing Debian packages: ${missing[*]}. Run: sudo apt-get install -y ${missing[*]}" >&2
      exit 2
    fi
  fi
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "missing packages: ${missing[*]} (no apt-get here: install them with this system's package manager)" >&2
    exit 2
  fi
  echo "== installing Debian packages: ${missing[*]} (apt-get)"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
}
