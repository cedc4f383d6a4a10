#!/usr/bin/env bash
# A batch of simulated units at 1 kHz each streamed through `memscal calibrate` (headless) for
# a given time: calibrate's CPU (all its threads, % of one core) and its resident memory,
# sampled every 10 s to show that it does not grow with the session's length.
#
#   benches/units_cpu.sh [SECONDS=1800] [UNITS=8] [RATE_HZ=1000]
#
# The default is the 30-minute run; a shorter one (300) shows the trend at a tenth of the cost.
#
# The fixture runs the quick plan's script again and again (`simulate --pty --units N --auto
# --repeat`); calibrate waits for the quick plan with one more rate, 500 °/s, that the script
# never runs: every pose and step the script holds is captured (again each round), the plan is
# never complete, so the capture goes on for the whole time and ends timed out (exit 8, as
# meant): what is measured is the capture itself. MEMSCAL names the binary (default target/debug, the
# dev profile is optimised).
set -euo pipefail
secs=${1:-1800}
n=${2:-8}
rate=${3:-1000}
bin=${MEMSCAL:-target/debug/memscal}
[ -x "$bin" ] || { echo "no $bin: cargo build first (or set MEMSCAL)" >&2; exit 1; }
dir=$(mktemp -d)
sim=""
cleanup() { [ -n "$sim" ] && kill "$sim" 2>/dev/null; wait 2>/dev/null; rm -rf "$dir"; }
trap cleanup EXIT
"$bin" simulate --pty --plan quick --auto --repeat --units "$n" --rate-hz "$rate" --seed 100 \
  --link "$dir/imu" >"$dir/sim.out" 2>"$dir/sim.err" &
sim=$!
for _ in $(seq 100); do [ -e "$dir/imu$n" ] && break; sleep 0.1; done
ports=()
for k in $(seq 1 "$n"); do ports+=(--port "$dir/imu$k"); done
cat >"$dir/plan.toml" <<'EOF'
name = "quick and a rate never run"
gravity_mps2 = 9.80665
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 20.0
[gyroscope]
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -200.0, -100.0, -50.0, 50.0, 100.0, 200.0, 300.0, 500.0]
hold_s = 10.0
EOF
/usr/bin/time -f "%e %U %S %M" -o "$dir/time" "$bin" calibrate "${ports[@]}" --plan "$dir/plan.toml" \
  --out-dir "$dir/out" --no-history --timeout-s "$secs" --straggler-s 5 >"$dir/cal.out" 2>&1 &
timer=$!
sleep 1
cal=$(pgrep -P "$timer" || true)
echo "elapsed_s rss_mb   (calibrate, $n units at $rate Hz, $secs s)"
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
echo "wall ${e} s, user ${u} s, system ${s} s: CPU $(echo "($u + $s) * 100 / $e" | bc -l | xargs printf %.1f) % of one core; peak RSS $(echo "$m / 1024" | bc -l | xargs printf %.1f) MB; $samples samples recorded"
grep -c "given up: timed out" "$dir/cal.out" | xargs printf "units timed out as planned: %s of $n\n"
# Any unit that ended otherwise, in calibrate's own words (the run's folder goes with the script).
grep -i "given up\|unit .*:" "$dir/cal.out" | grep -v "timed out" | head -20 || true
