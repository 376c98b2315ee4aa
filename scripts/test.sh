#!/usr/bin/env bash
# Every check, as CI runs it (.ci/run calls this). On a fresh machine it first installs what it
# needs (scripts/setup.sh --browser): the wasm target, wasm-bindgen-cli at the version in
# Cargo.lock, node and npm, Debian's chromium and chromedriver, fonts, the e2e npm packages.
#
#   bash scripts/test.sh
#
# Set CARGO_TARGET_DIR to a folder outside the clone to reuse builds between runs.
#
# Two lanes keep a 2-core machine busy. The native checks (format, clippy, docs, the native
# tests, Slurm) run in the foreground; the set-up, then the browser's checks
# (scripts/test_browser.sh: wasm tests, the bundles), run beside them at a lower priority, in a
# target dir of their own (cargo locks a target dir while it builds). Alone, the installs wait
# on the network, running tests leave about a third of the cores idle, and burn-flex, built in
# one codegen unit for the bundles, holds one core for minutes (docs/BENCHMARKS.md, CI). The end-to-end test, which
# needs both lanes, runs last.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/steps.sh

target_dir=${CARGO_TARGET_DIR:-target}
logs=$(mktemp -d "${TMPDIR:-/tmp}/mdrl-test-XXXXXX")
started=$(date +%s)

# `beside NAME COMMAND...` starts COMMAND in the background, in a process group of its own and
# with its output in a log; `join NAME` waits for it, prints its log and fails where it failed.
# Whatever ends the run, nothing started beside it outlives it.
declare -A pids=()
trap 'for pid in "${pids[@]}"; do kill -- "-$pid" 2> /dev/null || true; done; rm -rf "$logs"' EXIT
beside() {
  local name=$1
  shift
  set -m
  "$@" > "$logs/$name.log" 2>&1 &
  pids[$name]=$!
  set +m
}
join() {
  local name=$1 status=0
  wait "${pids[$name]}" || status=$?
  unset "pids[$name]"
  printf -- '---- %s, run beside the steps above:\n' "$name"
  sed 's/^/   | /' "$logs/$name.log"
  printf -- '---- %s: exit status %d\n' "$name" "$status"
  return "$status"
}

step "set-up: rustfmt, clippy and the wasm target; the rest in the background"
rustup component add rustfmt clippy
rustup target add wasm32-unknown-unknown
beside set-up bash scripts/setup.sh --browser

step "format"
cargo fmt --all -- --check

step "clippy, warnings denied"
cargo clippy --workspace --all-targets -- -D warnings

step "docs, warnings denied"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

step "set-up (wasm-bindgen-cli, chromium, fonts, npm packages): waiting for it"
join set-up

step "the browser's checks, started in the background (scripts/test_browser.sh)"
beside browser env CARGO_TARGET_DIR="$target_dir/browser" nice -n 10 bash scripts/test_browser.sh

step "native tests"
cargo test --workspace

step "the Slurm executor against a real single-node Slurm (slurm-wlm and munge)"
bash scripts/slurm_test.sh

step "the browser's checks: waiting for them"
join browser

step "end to end in headless Chromium: the page, the viewer, the dashboard, WebGPU"
# The `mdrl` the native tests ran (target/debug/mdrl, built for the integration tests), so this
# builds nothing: `cargo build -p mdrl` resolves features for one package instead of the
# workspace, and would compile burn a second time (5 minutes on a cold machine).
cargo test --workspace --no-run
node tests/e2e/browser.mjs --out "$target_dir/e2e"

step "all checks passed in $(( $(date +%s) - started )) s"
