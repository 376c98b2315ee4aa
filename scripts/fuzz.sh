#!/usr/bin/env bash
# Every fuzz target (fuzz/fuzz_targets/: the Kobuki frame and IR line parsers, the container,
# weights and checkpoint readers) for a bounded time each, with cargo-fuzz on the nightly
# toolchain. Installs cargo-fuzz if missing. A crash stops the script with the target's name;
# libFuzzer leaves the input in fuzz/artifacts/TARGET/ to replay with
# `cargo +nightly fuzz run TARGET fuzz/artifacts/TARGET/crash-...`.
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET]      (default 60)
#
# Not part of scripts/test.sh: it needs nightly, and its first build instruments burn (about
# 15 minutes on 2 cores). The checkpoint target may allocate a replay as large as the largest
# config allows (1,000,000 transitions), untouched and so not resident: its malloc limit is
# raised to that, its RSS limit is libFuzzer's default.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "fuzz.sh: SECONDS_PER_TARGET must be a whole number of seconds, got $seconds" >&2
  exit 2
fi
rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
cargo +nightly fuzz --version > /dev/null 2>&1 || cargo install cargo-fuzz --locked

for target in $(cargo +nightly fuzz list); do
  extra=()
  if [ "$target" = checkpoint ]; then
    extra=(-malloc_limit_mb=6000)
  fi
  echo "== $target, ${seconds} s"
  mkdir -p "fuzz/corpus/$target"
  if ! cargo +nightly fuzz run "$target" "fuzz/corpus/$target" -- \
      -max_total_time="$seconds" -print_final_stats=1 "${extra[@]}"; then
    echo "fuzz.sh: $target found a failing input (fuzz/artifacts/$target/)" >&2
    exit 1
  fi
done
echo "every fuzz target ran ${seconds} s without a failure"
