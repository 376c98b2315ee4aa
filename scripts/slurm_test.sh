#!/usr/bin/env bash
# The Slurm executor's tests (tests/slurm.rs) against a real single-node Slurm: installs and
# starts it (scripts/slurm_local.sh), runs the tests with SLURM_CONF pointing at it, and stops
# the daemons by PID at the end, whatever the tests did. Where slurm-wlm and munge cannot be
# installed or started (no root, no package registry), says so and skips.
#
#   bash scripts/slurm_test.sh
set -euo pipefail
cd "$(dirname "$0")/.."

cluster=$(mktemp -d /tmp/mdrl-slurm-XXXXXX)
# The tests' exit status is the script's, whatever the clean-up does.
trap 'status=$?; bash scripts/slurm_local.sh stop "$cluster"; rm -rf "$cluster" 2> /dev/null || true; exit $status' EXIT
set +e
started=$(bash scripts/slurm_local.sh start "$cluster")
code=$?
set -e
if [ "$code" = 3 ]; then
  echo "SKIPPED: the Slurm tests (tests/slurm.rs): Slurm cannot be installed or started here"
  exit 0
elif [ "$code" != 0 ]; then
  exit "$code"
fi
eval "$started"
echo "a single-node Slurm is up: $(sinfo -h -o '%P %D node(s), %c CPUs, %t')"
cargo test --workspace --test slurm -- --ignored
