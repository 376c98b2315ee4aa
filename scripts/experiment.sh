#!/usr/bin/env bash
# The learning experiment (not part of CI): train DQN with n = 8 on `simple`, then compare the
# learnt policy with a random and a constant-forward policy on coverage and collisions in
# `simple` and in the unseen `complex`. Figures go into docs/RESULTS.md.
#
#   bash scripts/experiment.sh [CONFIG]      (default: the paper's dqn-n8 preset, 100,000 steps)
#
# A run interrupted (Ctrl-C, a stopped session) continues with
#   cargo run --release -- train --resume runs/experiment/<run>
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
mdrl=target/release/mdrl
out=runs/experiment
if [ $# -ge 1 ]; then
  "$mdrl" train --config "$1" --out "$out" --quiet
else
  "$mdrl" train --preset dqn-n8 --world simple --steps 100000 --seed 1 --out "$out" --quiet
fi
run=$(ls -td "$out"/simple__dqn__n8__* | head -1)
for world in simple complex; do
  echo "== $world: learnt policy (frozen, greedy), 5,000 steps, seed 7"
  "$mdrl" eval --weights "$run/weights.mdrl" --world "$world" --steps 5000 --seed 7
  for policy in random forward; do
    echo "== $world: $policy policy, 5,000 steps, seed 7"
    "$mdrl" sim --world "$world" --steps 5000 --policy "$policy" --seed 7
  done
done
"$mdrl" plot "$run" --out "$run/plot"
