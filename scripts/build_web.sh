#!/usr/bin/env bash
# Builds the browser bundle: mdrl-web for wasm32 (release, SIMD), bound for the page by
# wasm-bindgen into web/pkg/ (git-ignored), which `mdrl serve` serves at /web/pkg/.
#
#   bash scripts/build_web.sh
#
# Needs the wasm32 target and wasm-bindgen-cli at the version in Cargo.lock; scripts/setup.sh
# installs both.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -p mdrl-web --target wasm32-unknown-unknown --profile web
target_dir=${CARGO_TARGET_DIR:-target}
wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section --out-dir web/pkg \
  "$target_dir/wasm32-unknown-unknown/web/mdrl_web.wasm"
# wasm-opt (binaryen) shrinks the module further where a recent one is installed; Debian 12's
# is too old to read what rustc emits, so a failure only keeps the module as it is.
if command -v wasm-opt >/dev/null \
  && wasm-opt -O3 --all-features web/pkg/mdrl_web_bg.wasm -o web/pkg/mdrl_web_bg.opt.wasm 2>/dev/null; then
  mv web/pkg/mdrl_web_bg.opt.wasm web/pkg/mdrl_web_bg.wasm
fi
ls -l web/pkg/mdrl_web_bg.wasm | awk '{ printf "web/pkg/mdrl_web_bg.wasm: %.2f MB\n", $5 / 1e6 }'
