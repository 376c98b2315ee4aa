#!/usr/bin/env bash
# The browser's checks: the wasm tests in node and in headless Chromium, and the two bundles
# the page loads. scripts/test.sh runs this beside the native checks; on its own it needs what
# `bash scripts/setup.sh --browser` installs.
#
#   bash scripts/test_browser.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/steps.sh

step "wasm tests (node): the golden digest must match the native one"
cargo test --target wasm32-unknown-unknown -p mdrl-sim --test golden_digest

step "wasm tests in headless Chromium: golden digest, the shipped policy acts"
# The same profile as the bundle below, so burn is built for wasm once.
CHROMEDRIVER=$(command -v chromedriver) \
  cargo test --target wasm32-unknown-unknown --profile web -p mdrl-web --test browser

step "browser bundles: the page's (flex) and the WebGPU one (burn's wgpu backend)"
# The WebGPU bundle is mdrl-learn built with its `wgpu` feature, so this also checks that the
# optional wgpu backend compiles. The native build of it (`cargo check -p mdrl --features
# wgpu`) takes 7 more minutes and is left out to keep CI under 45 (docs/BENCHMARKS.md, CI).
bash scripts/build_web.sh --webgpu

step "browser checks passed"
