#!/usr/bin/env bash
# Screenshots of every wizard step, from the release binary (or MEMSCAL_BIN) in a real window under Xvfb, the
# wizard driving itself on the simulated IMU: bash docs/screenshots.sh [OUT_DIR]
# Needs xvfb and imagemagick (.ci/setup installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-docs/screens}
mkdir -p "$out"
# MEMSCAL_BIN=path takes that binary instead of building the release one.
if [ -z "${MEMSCAL_BIN:-}" ]; then
  cargo build --release --quiet
  MEMSCAL_BIN=./target/release/memscal
fi
export LIBGL_ALWAYS_SOFTWARE=1 MEMSCAL_BIN
xvfb-run -a -s "-screen 0 1280x900x24" bash -c '
  out='"$out"'
  "$MEMSCAL_BIN" gui --speed 25 --autopilot > /tmp/memscal-tour.log 2>&1 &
  pid=$!
  shot() { sleep "$2"; import -window root "$out/$1.png"; echo "$out/$1.png"; }
  log=/tmp/memscal-tour.log
  wait_step() { for _ in $(seq 1 600); do grep -q "step: $1" "$log" && return 0; sleep 0.1; done; echo "no step $1" >&2; return 1; }
  wait_step Connect && shot 1-connect 1.0
  wait_step Plan && shot 2-plan 1.0
  wait_step Poses && shot 3-poses 6.0
  wait_step Rates && shot 4-rates 5.0
  wait_step Results && shot 5-results 1.5
  wait_step Export && shot 6-export 1.0
  wait_step Verify && shot 7-verify 1.5
  kill $pid
  # Again with an oscillating table: the Dynamic step while it runs, and its Bode plots.
  log=/tmp/memscal-tour-dynamic.log
  "$MEMSCAL_BIN" gui --speed 25 --autopilot --plan docs/plans/dynamic.toml > "$log" 2>&1 &
  pid=$!
  wait_step Dynamic && shot 4b-dynamic 3.0
  wait_step Results && sleep 1.5
  # The wheel scrolls the page (not the plots) down to the frequency response.
  xdotool mousemove 640 500 click --repeat 25 --delay 20 5
  shot 5b-results-dynamic 0.8
  kill $pid
'
