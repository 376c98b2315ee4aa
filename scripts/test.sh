#!/usr/bin/env bash
# Every check, as CI runs it (.ci/run calls this). On a fresh machine it first installs what it
# needs (scripts/setup.sh --browser): the wasm target, wasm-bindgen-cli at the version in
# Cargo.lock, node and npm, Debian's chromium and chromedriver, fonts, the e2e npm packages.
#
#   bash scripts/test.sh
#
# Set CARGO_TARGET_DIR to a folder outside the clone to reuse builds between runs.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step's heading is preceded by the time the one before it took, so a CI log shows where
# the run's minutes go.
started=$(date +%s)
step_started=
step() {
  local now
  now=$(date +%s)
  if [ -n "$step_started" ]; then printf '   (%d s)\n' $((now - step_started)); fi
  step_started=$now
  printf '\n== %s\n' "$*"
}

step "set-up"
bash scripts/setup.sh --browser

step "format"
cargo fmt --all -- --check

step "clippy, warnings denied"
cargo clippy --workspace --all-targets -- -D warnings

step "docs, warnings denied"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

step "native tests"
cargo test --workspace

step "the Slurm executor against a real single-node Slurm (slurm-wlm and munge)"
bash scripts/slurm_test.sh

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

step "end to end in headless Chromium: the page, the viewer, the dashboard, WebGPU"
# The `mdrl` the native tests ran (target/debug/mdrl, built for the integration tests), so this
# builds nothing: `cargo build -p mdrl` resolves features for one package instead of the
# workspace, and would compile burn a second time (5 minutes on a cold machine).
cargo test --workspace --no-run
node tests/e2e/browser.mjs --out "${CARGO_TARGET_DIR:-target}/e2e"

step "all checks passed in $(( $(date +%s) - started )) s"
