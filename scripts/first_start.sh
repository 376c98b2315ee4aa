#!/usr/bin/env bash
# Times a new user's first start (issue 13): the README's main command, `bash scripts/serve.sh`,
# in a fresh clone of this checkout's HEAD with nothing of earlier builds: an empty cargo home
# (so every crate is downloaded and wasm-bindgen-cli is built), an empty target dir, and a PATH
# without the wasm-bindgen already installed here; the rest of the environment (certificates,
# proxies) is kept. The Rust toolchain (rustup's) stays, as on a machine that has Rust, and so
# does the wasm32 target if rustup already has it. It prints the seconds from the command to
# the first page (`GET /` answering 200) and to the end of each phase, then stops the server
# and removes everything it made. Run it with nothing else on the machine.
#
#   bash scripts/first_start.sh [PORT]      (default 18080)
set -euo pipefail
cd "$(dirname "$0")/.."
port=${1:-18080}
work=$(mktemp -d /tmp/mdrl-first-start-XXXXXX)
server=""
cleanup() {
  if [ -n "$server" ]; then kill -- -"$server" 2> /dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

git clone --quiet . "$work/mdrl"
commit=$(git -C "$work/mdrl" rev-parse --short HEAD)
mkdir -p "$work/cargo-home" "$work/bin"
# rustup's proxies, without anything else `cargo install` put beside them.
for tool in cargo rustc rustup rustdoc rustfmt cargo-fmt cargo-clippy clippy-driver; do
  [ -e "$HOME/.cargo/bin/$tool" ] && ln -s "$HOME/.cargo/bin/$tool" "$work/bin/$tool"
done
clean_path="$work/cargo-home/bin:$work/bin:/usr/local/bin:/usr/bin:/bin"

started=$(date +%s)
# Each line of output with the seconds since the start; the server in a session of its own, so
# that the clean-up can stop it and the cargo under it at once.
(
  cd "$work/mdrl"
  setsid env -u CARGO_TARGET_DIR PATH="$clean_path" CARGO_HOME="$work/cargo-home" TERM=dumb \
    bash -c 'echo $$ > ../serve.pid; exec bash scripts/serve.sh "$@"' serve \
    --addr "127.0.0.1:$port" --data "$work/data" 2>&1 \
    | while IFS= read -r line; do printf '%5d %s\n' "$(( $(date +%s) - started ))" "$line"; done
) > "$work/serve.log" &
until [ -s "$work/serve.pid" ]; do sleep 0.2; done
server=$(cat "$work/serve.pid")

until curl -sf -o /dev/null "http://127.0.0.1:$port/"; do
  if ! kill -0 "$server" 2> /dev/null; then
    echo "serve.sh ended before the first page; its log:" >&2
    tail -30 "$work/serve.log" >&2
    exit 1
  fi
  sleep 1
done
first_page=$(( $(date +%s) - started ))

# The second at which each phase's end was printed: each phase begins where the one before ended.
at() { grep -m1 -- "$1" "$work/serve.log" | awk '{ print $1 " s" }'; }
echo "commit $commit; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
echo "  wasm-bindgen-cli installed: $(at 'Installed package' || true)"
echo "  the page's bundle bound: $(at 'web/pkg/mdrl_web_bg.wasm' || true)"
echo "  the server listens: $(at 'listening' || true)"
echo "first page after $first_page s"
