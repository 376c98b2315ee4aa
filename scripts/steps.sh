# Sourced by scripts/test.sh and scripts/test_browser.sh: `step "heading"` prints the time the
# step before it took, then the heading, so a log shows where a run's minutes go.
step_started=
step() {
  local now
  now=$(date +%s)
  if [ -n "$step_started" ]; then printf '   (%d s)\n' $((now - step_started)); fi
  step_started=$now
  printf '\n== %s\n' "$*"
}
