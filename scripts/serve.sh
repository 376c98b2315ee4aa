#!/usr/bin/env bash
# The main job: builds the browser bundle and the server, then runs `mdrl serve` with the
# shipped weights on http://127.0.0.1:8080/ (other arguments go to `mdrl serve`, e.g. --addr).
# --webgpu also builds the page's WebGPU bundle (scripts/build_web.sh): 13 min 31 s more on a
# fresh 2-core machine when issue 13 timed it; without it the page's policy runs on flex.
#
#   bash scripts/serve.sh [--webgpu] [--addr 127.0.0.1:8080] [--data data]
set -euo pipefail
cd "$(dirname "$0")/.."
web_args=()
serve_args=()
for arg in "$@"; do
  if [ "$arg" = --webgpu ]; then web_args+=(--webgpu); else serve_args+=("$arg"); fi
done
bash scripts/setup.sh
bash scripts/build_web.sh ${web_args[@]+"${web_args[@]}"}
exec cargo run --release -- serve ${serve_args[@]+"${serve_args[@]}"}
