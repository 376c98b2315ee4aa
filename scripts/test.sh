#!/usr/bin/env bash
# Every check, as CI runs it (.ci/run calls this). On a fresh machine it first installs what it
# needs: the wasm target, wasm-bindgen's test runner at the version in Cargo.lock, and node.
#
#   bash scripts/test.sh
#
# Set CARGO_TARGET_DIR to a folder outside the clone to reuse builds between runs.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }
started=$(date +%s)

step "set-up"
rustup target add wasm32-unknown-unknown
rustup component add rustfmt clippy
# The runner must match the wasm-bindgen crate exactly. `--locked` fails on these machines
# (its lockfile wants crates newer than the registry has), so it resolves afresh.
bindgen_version=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/"/, "", $3); print $3; exit }' Cargo.lock)
if ! wasm-bindgen-test-runner --version 2>/dev/null | grep -q " ${bindgen_version}\$"; then
  cargo install wasm-bindgen-cli --version "${bindgen_version}"
fi
if ! command -v node >/dev/null; then
  apt-get update && apt-get install -y nodejs
fi
# `mdrl plot` lays out its text with a TrueType font found at run time.
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] && [ -z "${MDRL_FONT:-}" ]; then
  apt-get update && apt-get install -y fonts-dejavu-core
fi

step "format"
cargo fmt --all -- --check

step "clippy, warnings denied"
cargo clippy --workspace --all-targets -- -D warnings

step "docs, warnings denied"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

step "native tests"
cargo test --workspace

step "wasm build of the shared core"
cargo build --target wasm32-unknown-unknown -p mdrl-core -p mdrl-sim
# mdrl-learn (burn) is type-checked for wasm rather than built: the same errors surface, and a
# full wasm build of burn with optimised dependencies would add about seven minutes.
cargo check --target wasm32-unknown-unknown -p mdrl-learn

step "wasm tests (node): the golden digest must match the native one"
cargo test --target wasm32-unknown-unknown -p mdrl-sim --test golden_digest

step "all checks passed in $(( $(date +%s) - started )) s"
