#!/usr/bin/env bash
# API latency under load (issue: p99 ≤ 50 ms): `GET /api/runs` and `GET /api/runs/{id}` hit by
# wrk, a separate load tool, for 20 s each with 4 and with 32 connections (one wrk thread, as
# the machine has only two cores), while one training run (the dqn-n8 preset) is learning on
# the same server. Figures go into docs/BENCHMARKS.md.
#
#   bash scripts/bench_api.sh            (installs wrk with apt-get when it is missing)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v wrk >/dev/null || { apt-get update -qq && apt-get install -y -qq wrk; }
command -v curl >/dev/null || { apt-get update -qq && apt-get install -y -qq curl; }
cargo build --release
data=$(mktemp -d)
port=${MDRL_BENCH_PORT:-18181}
target/release/mdrl serve --addr "127.0.0.1:$port" --data "$data" 2>"$data/server.log" &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null; rm -rf "$data"' EXIT
url="http://127.0.0.1:$port"
until curl -sf "$url/api/health" >/dev/null; do sleep 0.2; done
id=$(curl -sf -X POST "$url/api/runs" -H 'content-type: application/json' \
  -d '{"preset": "dqn-n8", "steps": 100000}' | sed 's/.*"id":"\([^"]*\)".*/\1/')
# Wait until the run trains (past learning_starts, so every step does a gradient update).
until curl -sf "$url/api/runs/$id" | grep -q '"step":1[0-9][0-9][0-9]'; do sleep 1; done
echo "training run $id is learning; cores: $(nproc)"
for connections in 4 32; do
  for path in /api/runs "/api/runs/$id"; do
    echo "== GET $path, $connections connections"
    wrk -t1 -c"$connections" -d20s --latency "$url$path" | sed -n '/Latency Distribution/,/Requests\/sec/p'
  done
done
curl -s "$url/api/runs/$id" | sed 's/^{"id":"[^"]*","status":"[a-z]*","step":\([0-9]*\).*/training step reached: \1/'
