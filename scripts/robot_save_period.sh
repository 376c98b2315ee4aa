#!/usr/bin/env bash
# The robot's control period around its checkpoint saves (issue 14): `mdrl emulate` as the robot,
# `mdrl robot --learn` driving it with the shipped DQN and a checkpoint every K steps, and the
# gaps between its `step` log lines, split into the steps just after a save and all the others.
# The checkpoint is written off the control loop (a background thread); this measures whether the
# loop still keeps its 0.2 s period while one is written. Run it with nothing else on the
# machine. Prints one JSON line.
#
#   bash scripts/robot_save_period.sh [STEPS] [CHECKPOINT_EVERY]     (default 600 and 100)
set -euo pipefail
cd "$(dirname "$0")/.."

steps=${1:-600}
every=${2:-100}
mdrl=${MDRL:-target/release/mdrl}
[ -x "$mdrl" ] || cargo build --release -p mdrl
work=$(mktemp -d /tmp/mdrl-save-period-XXXXXX)
trap 'kill "$emulator" 2> /dev/null || true; rm -rf "$work"' EXIT

mkfifo "$work/commands"
"$mdrl" emulate --world simple < "$work/commands" > "$work/emulate.log" 2> /dev/null &
emulator=$!
exec 3> "$work/commands"
for _ in $(seq 1 100); do
  grep -q '"ready"' "$work/emulate.log" 2> /dev/null && break
  sleep 0.1
done
ready=$(grep -m1 '"ready"' "$work/emulate.log")
field() { python3 -c "import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])" "$ready" "$1"; }

"$mdrl" robot --kobuki "$(field kobuki)" --ranges "$(field ranges)" --depth "$(field depth)" \
  --depth-size "$(field depth_size)" --weights web/models/dqn-simple.mdrl --learn \
  --checkpoint-every "$every" --steps "$steps" --data "$work/data" > "$work/robot.log" 2> /dev/null
echo quit >&3

checkpoint=$(find "$work/data" -name checkpoint.bin -printf '%s\n' | head -1)
python3 - "$work/robot.log" "$every" "${checkpoint:-0}" <<'PY'
import json, statistics, sys
path, every, checkpoint_bytes = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
steps = [json.loads(l) for l in open(path) if '"event":"step"' in l.replace(' ', '')]
gaps_after, gaps_other = [], []
for a, b in zip(steps, steps[1:]):
    gap_ms = (b["t"] - a["t"]) * 1000
    # The save starts when step a (a multiple of K) is taken; the steps after it overlap it.
    (gaps_after if a["step"] % every in (0, 1, 2) and a["step"] > 0 else gaps_other).append(gap_ms)
def summary(gaps):
    gaps = sorted(gaps)
    return {"n": len(gaps), "median_ms": round(statistics.median(gaps), 1),
            "p99_ms": round(gaps[min(len(gaps) - 1, int(0.99 * len(gaps)))], 1),
            "max_ms": round(gaps[-1], 1)}
print(json.dumps({"steps": len(steps), "checkpoint_every": every,
                  "last_checkpoint_mb": round(checkpoint_bytes / 1e6, 1),
                  "after_a_save": summary(gaps_after), "others": summary(gaps_other)}))
PY
