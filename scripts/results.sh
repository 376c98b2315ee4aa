#!/usr/bin/env bash
# Redraws the report of every sweep in results/ (`mdrl report`) and rebuilds docs/RESULTS.md
# from their summaries, so that no figure in it is typed by hand.
#
#   bash scripts/results.sh
#
# The order in docs/RESULTS.md is that of sweeps/ORDER (one sweep name a line); sweeps not
# named there follow in alphabetical order. A sweep directory whose sweep.json git does not
# track yet (a sweep started on this machine, nothing of it committed) is left out. The runs of
# a tracked sweep are drawn as they are on disk, so commit a running sweep's run files with the
# page rebuilt from them.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p mdrl --quiet
mdrl=target/release/mdrl

committed() {
  [ -f "results/$1/sweep.json" ] && git ls-files --error-unmatch "results/$1/sweep.json" > /dev/null 2>&1
}
names=()
if [ -f sweeps/ORDER ]; then
  while read -r name; do
    [ -n "$name" ] && committed "$name" && names+=("$name")
  done < sweeps/ORDER
fi
for dir in results/*/; do
  name=$(basename "$dir")
  committed "$name" || continue
  [[ " ${names[*]} " == *" $name "* ]] || names+=("$name")
done

out=docs/RESULTS.md
{
  echo "# Results"
  echo
  echo "Every table and figure below is drawn by \`mdrl report\` from the run files in \`results/\`,"
  echo "rebuilt with \`bash scripts/results.sh\`. Each sweep says how it was made (\`mdrl sweep"
  echo "sweeps/NAME.json\`), its protocol, its machines and commits. [EARLY_RUNS.md](EARLY_RUNS.md)"
  echo "is the hand-transcribed log of the single-seed runs before sweeps existed."
  if [ -f sweeps/FINDINGS.md ]; then
    echo
    cat sweeps/FINDINGS.md
  fi
} > "$out"
for name in "${names[@]}"; do
  "$mdrl" report "results/$name" > /dev/null
  {
    echo
    # One heading level down, and figure links relative to docs/.
    sed -e 's/^#/##/' -e "s#](curves-#](../results/$name/report/curves-#g" "results/$name/report/summary.md"
  } >> "$out"
  echo "drew results/$name/report"
done
echo "wrote $out"
