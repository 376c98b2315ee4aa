#!/usr/bin/env bash
# The main job: builds the browser bundle and the server, then runs `mdrl serve` with the
# shipped weights on http://127.0.0.1:8080/ (arguments go to `mdrl serve`, e.g. --addr).
#
#   bash scripts/serve.sh [--addr 127.0.0.1:8080] [--data data]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build_web.sh
exec cargo run --release -- serve "$@"
