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

# wasm-opt (binaryen) shrinks a module further: the page's bundle from 5.05 to 4.65 MB
# (docs/BENCHMARKS.md). The one pinned in scripts/web-tools (installed by `scripts/setup.sh
# --browser`; binaryen's own build, run by node) is used for the page's bundle, else one on the
# PATH; Debian 12's is too old to read what rustc emits, so a failure only keeps the module as
# it is. The WebGPU bundle, six times larger, takes only one on the PATH: the pinned one would
# add many minutes to every build for a bundle with no size target. The features are the ones
# rustc's wasm32 output uses; with `--all-features` instead the optimised page never takes a
# step (the end-to-end test's first check fails).
pinned_wasm_opt=scripts/web-tools/node_modules/.bin/wasm-opt
wasm_features=(--enable-simd --enable-bulk-memory --enable-nontrapping-float-to-int
  --enable-sign-ext --enable-mutable-globals)

bundle() {
  local out=$1 wasm_opt=$2
  shift 2
  cargo build -p mdrl-web --target wasm32-unknown-unknown --profile web "$@"
  wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section \
    --out-dir "$out" "$target_dir/wasm32-unknown-unknown/web/mdrl_web.wasm"
  if [ -n "$wasm_opt" ] \
    && "$wasm_opt" -O3 "${wasm_features[@]}" "$out/mdrl_web_bg.wasm" -o "$out/mdrl_web_bg.opt.wasm" 2>/dev/null; then
    mv "$out/mdrl_web_bg.opt.wasm" "$out/mdrl_web_bg.wasm"
  else
    rm -f "$out/mdrl_web_bg.opt.wasm"
  fi
  ls -l "$out/mdrl_web_bg.wasm" | awk -v f="$out/mdrl_web_bg.wasm" '{ printf "%s: %.2f MB\n", f, $5 / 1e6 }'
}

path_wasm_opt=$(command -v wasm-opt || true)
if [ -x "$pinned_wasm_opt" ]; then
  bundle web/pkg "$pinned_wasm_opt"
else
  bundle web/pkg "$path_wasm_opt"
fi
if [ "$webgpu" = yes ]; then
  bundle web/pkg-webgpu "$path_wasm_opt" --features webgpu
elif [ -d web/pkg-webgpu ]; then
  # One built earlier may not match this build of the page's bundle (the weights format, the
  # API), and the page would load it and fail; without it the page stays on flex.
  rm -rf web/pkg-webgpu
  echo "web/pkg-webgpu: removed (an older build); bash scripts/build_web.sh --webgpu builds it again"
fi
