#!/usr/bin/env bash
# Installs what building and testing need on a fresh Debian machine with rustup, skipping
# anything already there:
#   - the wasm32 target, rustfmt and clippy;
#   - wasm-bindgen-cli at exactly the version of the wasm-bindgen crate in Cargo.lock;
#   - with --browser: node and npm, Debian's chromium and chromedriver, the fonts `mdrl plot`
#     uses, the end-to-end test's npm packages (tests/e2e), and the pinned wasm-opt that
#     shrinks the page's bundle (scripts/web-tools).
#
#   bash scripts/setup.sh [--browser]
set -euo pipefail
cd "$(dirname "$0")/.."

apt_install() {
  if [ -z "${apt_updated:-}" ]; then
    apt-get update -qq
    apt_updated=1
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@"
}

rustup target add wasm32-unknown-unknown
rustup component add rustfmt clippy
# The CLI must match the wasm-bindgen crate exactly. `--locked` fails on these machines (its
# lockfile wants crates newer than the registry has), so it resolves afresh.
bindgen_version=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/"/, "", $3); print $3; exit }' Cargo.lock)
if ! wasm-bindgen --version 2>/dev/null | grep -q " ${bindgen_version}\$" \
  || ! wasm-bindgen-test-runner --version 2>/dev/null | grep -q " ${bindgen_version}\$"; then
  cargo install wasm-bindgen-cli --version "${bindgen_version}"
fi

if [ "${1:-}" = "--browser" ]; then
  command -v node >/dev/null && command -v npm >/dev/null || apt_install nodejs npm
  command -v chromium >/dev/null && command -v chromedriver >/dev/null || apt_install chromium chromium-driver
  # `mdrl plot` lays out its text with a TrueType font found at run time.
  if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] && [ -z "${MDRL_FONT:-}" ]; then
    apt_install fonts-dejavu-core
  fi
  (cd tests/e2e && npm ci --no-audit --no-fund)
  (cd scripts/web-tools && npm ci --no-audit --no-fund)
fi
