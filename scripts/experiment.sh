#!/usr/bin/env bash
# The learning experiment (not part of CI): train DQN with n = 8 on `simple`, choose the
# checkpoint on a validation run, then compare that policy with a random and a
# constant-forward policy on coverage and collisions, on other seeds of `simple` and in the
# unseen `complex`. Figures go into docs/EARLY_RUNS.md.
#
#   bash scripts/experiment.sh [CONFIG]      (default: the paper's dqn-n8 preset, 100,000 steps)
#   bash scripts/experiment.sh --evaluate RUN_DIR    (only the choice and the comparison)
#
# The run keeps every checkpoint's weights (`keep_weights`). Every learnt policy is evaluated
# frozen, acting ε-greedily with ε = 0.05 (EVAL_EPSILON), the evaluation protocol of Mnih et
# al. 2015: a purely greedy policy can lock itself into a loop (turning in place) that one
# random action in twenty breaks (docs/DECISIONS.md). The choice (validation): each
# checkpoint's frozen policy drives 5,000 steps in `simple` with seeds 5 and 7; among
# those at or under 10 collisions per 1,000 steps on both, the one whose lower coverage of the
# two is highest is taken. It is then tested with seeds the choice never saw, 3, 11 and 23,
# 5,000 steps each, in `simple` and in the unseen `complex`. A run interrupted (Ctrl-C, a stopped session) continues with
#   target/release/mdrl train --resume runs/experiment/<run>
# and then `bash scripts/experiment.sh --evaluate runs/experiment/<run>`.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p mdrl
mdrl=target/release/mdrl
out=runs/experiment
epsilon=${EVAL_EPSILON:-0.05}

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
one_decimal() { printf '%.1f' "$1"; }

echo "== validation: every kept checkpoint, frozen, epsilon $epsilon, simple, 5,000 steps, seeds 5 and 7"
best="" best_score=-1
for weights in "$run"/weights/step-*.mdrl; do
  line="$(basename "$weights")"
  score=101 worst_collisions=0
  for seed in 5 7; do
    result=$("$mdrl" eval --weights "$weights" --world simple --steps 5000 --seed "$seed" \
      --epsilon "$epsilon" --json)
    coverage=$(field "$result" coverage)
    collisions=$(field "$result" collisions_per_1k)
    turning=$(field "$result" turn_fraction)
    line="$line | seed $seed: $(printf '%5.1f %% covered, %6.1f collisions per 1,000, %4.1f %% turning' \
      "$coverage" "$collisions" "$(python3 -c "print(100 * $turning)")")"
    score=$(python3 -c "print(min($score, $coverage))")
    worst_collisions=$(python3 -c "print(max($worst_collisions, $collisions))")
  done
  echo "$line"
  # The score is the lower coverage of the two seeds, so a policy must explore on both; one
  # that collides more than 10 times per 1,000 steps on either is not eligible.
  if python3 -c "import sys; sys.exit(0 if $worst_collisions <= 10 and $score > $best_score else 1)"; then
    best=$weights best_score=$score
  fi
done
if [ -z "$best" ]; then
  echo "no checkpoint stayed at or under 10 collisions per 1,000 steps in validation" >&2
  exit 1
fi
echo "chosen: $best"

echo
echo "== test: seeds 3, 11 and 23, 5,000 steps (coverage %, collisions per 1,000 steps)"
echo "   learnt at epsilon $epsilon, then the same policy greedy (epsilon 0), random, forward"
for world in simple complex; do
  for seed in 3 11 23; do
    line="$world seed $seed:"
    for learnt_epsilon in "$epsilon" 0; do
      learnt=$("$mdrl" eval --weights "$best" --world "$world" --steps 5000 --seed "$seed" \
        --epsilon "$learnt_epsilon" --json)
      line="$line learnt(ε $learnt_epsilon) $(one_decimal "$(field "$learnt" coverage)") / $(one_decimal "$(field "$learnt" collisions_per_1k)"),"
    done
    for policy in random forward; do
      report=$("$mdrl" sim --world "$world" --steps 5000 --policy "$policy" --seed "$seed")
      coverage=$(echo "$report" | sed -n 's/^ *coverage *\([0-9.]*\).*/\1/p')
      collisions=$(echo "$report" | sed -n 's/.*(\([0-9.]*\) per 1,000 steps).*/\1/p')
      line="$line $policy $coverage / $collisions,"
    done
    echo "${line%,}"
  done
done
"$mdrl" plot "$run" --out "$run/plot"
