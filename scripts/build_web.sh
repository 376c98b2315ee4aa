#!/usr/bin/env bash
# Builds the browser bundles: mdrl-web for wasm32 (release, SIMD), bound for the page by
# wasm-bindgen, which `mdrl serve` serves under /web/ (both folders are git-ignored):
#   web/pkg/          the page's bundle: simulator, viewer, drawing, the policy on flex (≤ 5 MB);
#   web/pkg-webgpu/   with --webgpu only: the same crate with the `webgpu` feature (burn's wgpu
#                     backend), which the page loads beside it where the browser offers WebGPU.
#
#   bash scripts/build_web.sh [--webgpu]
#
# The WebGPU bundle is built on request: it took 13 min 31 s on a fresh 2-core machine (issue
# 13's measurement; the page's bundle took 8 min 42 s), for a backend that has not beaten flex for
# one state at a time on the machines measured (web/README.md). Without it the page runs on
# flex and says how to build it. The test command builds both.
#
# Needs the wasm32 target and wasm-bindgen-cli at the version in Cargo.lock; scripts/setup.sh
# installs both.
set -euo pipefail
cd "$(dirname "$0")/.."
webgpu=no
for arg in "$@"; do
  case $arg in
    --webgpu) webgpu=yes ;;
    *) echo "build_web.sh: unknown argument $arg (the only flag is --webgpu)" >&2; exit 2 ;;
  esac
done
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
if [ "$webgpu" = yes ]; then
  bundle web/pkg-webgpu --features webgpu
elif [ -d web/pkg-webgpu ]; then
  # One built earlier may not match this build of the page's bundle (the weights format, the
  # API), and the page would load it and fail; without it the page stays on flex.
  rm -rf web/pkg-webgpu
  echo "web/pkg-webgpu: removed (an older build); bash scripts/build_web.sh --webgpu builds it again"
fi
