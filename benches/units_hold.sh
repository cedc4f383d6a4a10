#!/usr/bin/env bash
# Headless memory on a long unbroken hold: N simulated units at RATE_HZ each lie still (the
# simulator waits for commands, so every unit holds its first pose for the whole run) at
# SPEED times real time, streamed through `memscal calibrate` (headless) for SECONDS of wall
# time: calibrate's resident memory sampled every 10 s, to show that it stays flat with the
# hold's length (each unit's samples go to its recording, the tracker looks at a bounded
# window of a hold it has captured). The plan asks for more than one pose, so the capture goes
# on until --timeout-s and ends timed out (exit 8, as meant). With UNITS=1 the unit goes
# through the single-port path (`--port P --out FILE`, no --record: its temporary recording
# beside FILE, kept as the run times out, exit 3).
#
#   benches/units_hold.sh [SECONDS=300] [UNITS=8] [RATE_HZ=1000] [SPEED=4]
#
# The units' time covered is SECONDS × SPEED (300 × 4: twenty minutes; 900 × 4: an hour).
set -euo pipefail
secs=${1:-300}
n=${2:-8}
rate=${3:-1000}
speed=${4:-4}
bin=${MEMSCAL:-target/debug/memscal}
[ -x "$bin" ] || { echo "no $bin: cargo build first (or set MEMSCAL)" >&2; exit 1; }
dir=$(mktemp -d)
sim=""
cleanup() { [ -n "$sim" ] && kill "$sim" 2>/dev/null; wait 2>/dev/null; rm -rf "$dir"; }
trap cleanup EXIT
"$bin" simulate --pty --plan quick --units "$n" --rate-hz "$rate" --speed "$speed" --seed 100 \
  --link "$dir/imu" >"$dir/sim.out" 2>"$dir/sim.err" &
sim=$!
# One unit's link is PREFIX itself, several units' PREFIX1 … PREFIXN.
last="$dir/imu$n"; [ "$n" -eq 1 ] && last="$dir/imu"
for _ in $(seq 100); do [ -e "$last" ] && break; sleep 0.1; done
ports=()
if [ "$n" -eq 1 ]; then ports=(--port "$dir/imu"); else
  for k in $(seq 1 "$n"); do ports+=(--port "$dir/imu$k"); done
fi
if [ "$n" -eq 1 ]; then
  mkdir -p "$dir/out"
  where=(--out "$dir/out/cal.json")
else
  where=(--out-dir "$dir/out" --straggler-s 5)
fi
/usr/bin/time -f "%e %U %S %M" -o "$dir/time" "$bin" calibrate "${ports[@]}" --plan quick \
  "${where[@]}" --no-history --timeout-s "$secs" >"$dir/cal.out" 2>&1 &
timer=$!
sleep 1
cal=$(pgrep -P "$timer" || true)
echo "elapsed_s rss_mb   (calibrate, $n units at $rate Hz still at ${speed}x, $secs s)"
while kill -0 "$timer" 2>/dev/null; do
  if [ -n "$cal" ] && [ -r "/proc/$cal/status" ]; then
    rss=$(awk '/VmRSS/ {print $2}' "/proc/$cal/status" 2>/dev/null || echo 0)
    up=$(ps -o etimes= -p "$cal" 2>/dev/null || echo 0)
    [ -n "$rss" ] && printf "%9s %6.1f\n" "$up" "$(echo "$rss / 1024" | bc -l)"
  fi
  sleep 10
done
wait "$timer" || true
read -r e u s m < <(tail -n 1 "$dir/time")
samples=$(tail -n +2 -q "$dir"/out/*.csv | wc -l)
held=$(echo "$samples / $n / $rate" | bc -l | xargs printf %.0f)
echo "wall ${e} s; peak RSS $(echo "$m / 1024" | bc -l | xargs printf %.1f) MB; $samples samples recorded (${held} s of hold per unit)"
grep -c "pose +z captured" "$dir/cal.out" | xargs printf "captures of the hold (a unit may capture it again, both kept): %s, $n units\n"
