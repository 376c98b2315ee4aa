#!/usr/bin/env bash
# The learning experiment (not part of CI): train DQN with n = 8 on `simple`, choose the
# checkpoint on a validation run, then compare that policy with a random and a
# constant-forward policy on coverage and collisions, on other seeds of `simple` and in the
# unseen `complex`. Figures go into docs/RESULTS.md.
#
#   bash scripts/experiment.sh [CONFIG]      (default: the paper's dqn-n8 preset, 100,000 steps)
#   bash scripts/experiment.sh --evaluate RUN_DIR    (only the choice and the comparison)
#
# The run keeps every checkpoint's weights (`keep_weights`). The choice: each checkpoint's
# frozen greedy policy drives 2,000 steps in `simple` with seed 7 (validation); the one with
# the highest coverage among those under 10 collisions per 1,000 steps is taken. It is then
# tested with seeds none of the choice saw: 3, 11 and 23, 5,000 steps each, in `simple` and in
# `complex`. A run interrupted (Ctrl-C, a stopped session) continues with
#   target/release/mdrl train --resume runs/experiment/<run>
# and then `bash scripts/experiment.sh --evaluate runs/experiment/<run>`.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p mdrl
mdrl=target/release/mdrl
out=runs/experiment

if [ "${1:-}" = "--evaluate" ]; then
  run=${2:?"--evaluate needs a run directory"}
else
  config=$(mktemp)
  if [ $# -ge 1 ]; then
    cp "$1" "$config"
  else
    echo '{"preset": "dqn-n8", "world": "simple", "steps": 100000, "seed": 1}' > "$config"
  fi
  # Keep every checkpoint's weights for the choice below, whatever the config says.
  python3 - "$config" <<'PY'
import json, sys
path = sys.argv[1]
config = json.load(open(path))
config["keep_weights"] = True
json.dump(config, open(path, "w"))
PY
  "$mdrl" train --config "$config" --out "$out" --quiet
  run=$(ls -td "$out"/simple__dqn__* | head -1)
fi

field() { python3 -c "import json, sys; print(json.loads(sys.argv[1])[sys.argv[2]])" "$1" "$2"; }

echo "== validation: every kept checkpoint, frozen and greedy, simple, 2,000 steps, seed 7"
best="" best_coverage=-1
for weights in "$run"/weights/step-*.mdrl; do
  result=$("$mdrl" eval --weights "$weights" --world simple --steps 2000 --seed 7 --json)
  coverage=$(field "$result" coverage)
  collisions=$(field "$result" collisions_per_1k)
  turning=$(field "$result" turn_fraction)
  printf '%s  coverage %5.1f %%  collisions %6.1f per 1,000  turning %4.1f %%\n' \
    "$(basename "$weights")" "$coverage" "$collisions" "$(python3 -c "print(100 * $turning)")"
  if python3 -c "import sys; sys.exit(0 if $collisions < 10 and $coverage > $best_coverage else 1)"; then
    best=$weights best_coverage=$coverage
  fi
done
if [ -z "$best" ]; then
  echo "no checkpoint stayed under 10 collisions per 1,000 steps in validation" >&2
  exit 1
fi
echo "chosen: $best"

echo
echo "== test: seeds 3, 11 and 23, 5,000 steps (coverage %, collisions per 1,000 steps)"
for world in simple complex; do
  for seed in 3 11 23; do
    learnt=$("$mdrl" eval --weights "$best" --world "$world" --steps 5000 --seed "$seed" --json)
    line="$world seed $seed: learnt $(field "$learnt" coverage) / $(field "$learnt" collisions_per_1k)"
    for policy in random forward; do
      report=$("$mdrl" sim --world "$world" --steps 5000 --policy "$policy" --seed "$seed")
      coverage=$(echo "$report" | sed -n 's/^ *coverage *\([0-9.]*\).*/\1/p')
      collisions=$(echo "$report" | sed -n 's/.*(\([0-9.]*\) per 1,000 steps).*/\1/p')
      line="$line, $policy $coverage / $collisions"
    done
    echo "$line"
  done
done
"$mdrl" plot "$run" --out "$run/plot"
