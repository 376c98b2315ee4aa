#!/usr/bin/env bash
# Builds the two browser bundles: mdrl-web for wasm32 (release, SIMD), bound for the page by
# wasm-bindgen, which `mdrl serve` serves under /web/ (both folders are git-ignored):
#   web/pkg/          the page's bundle: simulator, viewer, drawing, the policy on flex (≤ 5 MB);
#   web/pkg-webgpu/   the same crate with the `webgpu` feature (burn's wgpu backend), which the
#                     page loads beside it only where the browser offers WebGPU.
#
#   bash scripts/build_web.sh
#
# Needs the wasm32 target and wasm-bindgen-cli at the version in Cargo.lock; scripts/setup.sh
# installs both.
set -euo pipefail
cd "$(dirname "$0")/.."
target_dir=${CARGO_TARGET_DIR:-target}

bundle() {
  local out=$1
  shift
  cargo build -p mdrl-web --target wasm32-unknown-unknown --profile web "$@"
  wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section \
    --out-dir "$out" "$target_dir/wasm32-unknown-unknown/web/mdrl_web.wasm"
  # wasm-opt (binaryen) shrinks the module further where a recent one is installed; Debian 12's
  # is too old to read what rustc emits, so a failure only keeps the module as it is.
  if command -v wasm-opt >/dev/null \
    && wasm-opt -O3 --all-features "$out/mdrl_web_bg.wasm" -o "$out/mdrl_web_bg.opt.wasm" 2>/dev/null; then
    mv "$out/mdrl_web_bg.opt.wasm" "$out/mdrl_web_bg.wasm"
  fi
  ls -l "$out/mdrl_web_bg.wasm" | awk -v f="$out/mdrl_web_bg.wasm" '{ printf "%s: %.2f MB\n", f, $5 / 1e6 }'
}

bundle web/pkg
bundle web/pkg-webgpu --features webgpu
