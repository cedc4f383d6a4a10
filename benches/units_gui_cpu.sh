#!/usr/bin/env bash
# The wizard with several simulated units at 1 kHz each, in a real window under Xvfb with
# software OpenGL (llvmpipe, as on a lab PC without a GPU), on the poses page (the unit cards,
# the tiles, the selected unit's live plots): the whole process's CPU (all its threads, % of
# one core, from /proc/PID/stat) and its resident memory, sampled every STEP seconds, to show
# whether they grow with the session's length.
#
#   benches/units_gui_cpu.sh [SECONDS=1800] [UNITS=8] [RATE_HZ=1000] [STEP=60]
#
# The default is the 30-minute run. The units lie still on the fixture (+z up) at real time:
# the first pose's hold is captured by each unit, then the units go on streaming, tracking and
# recording what they read for the rest of the run. Needs Xvfb, xdotool (and ImageMagick's
# import for SHOTS). MEMSCAL names the binary (default target/debug/memscal: the dev profile is
# optimised); DISPLAY_NUM the Xvfb display (default 92); SHOTS=dir keeps a screenshot of the
# start and the end (to check what was measured).
#
# The window is driven by xdotool at the positions of the buttons in a 1280×800 screen (the
# window opens 1280×740 at the top left): Connect, Back, "Add a unit" (UNITS − 1 times),
# "Continue to the plan", "Start the poses". If the wizard's layout moves, so must they.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-1800}
n=${2:-8}
rate=${3:-1000}
step=${4:-60}
bin=${MEMSCAL:-target/debug/memscal}
[ -x "$bin" ] || { echo "no $bin: cargo build first (or set MEMSCAL)" >&2; exit 1; }
disp=${DISPLAY_NUM:-92}
home=$(mktemp -d)
xvfb="" gui=""
cleanup() {
  [ -n "$gui" ] && kill "$gui" 2>/dev/null
  [ -n "$xvfb" ] && kill "$xvfb" 2>/dev/null
  wait 2>/dev/null
  rm -rf "$home"
}
trap cleanup EXIT
# A fresh home: the default settings but the simulated unit's rate, whatever this user saved.
mkdir -p "$home/.local/share/memscal"
printf '{"app":"(use_sim:true,sim_rate_hz:%s,export_dir:\\"%s\\")"}\n' "$rate" "$home/out" \
  >"$home/.local/share/memscal/app.ron"
export HOME=$home XDG_DATA_HOME=$home/.local/share XDG_CONFIG_HOME=$home/.config
export LIBGL_ALWAYS_SOFTWARE=1 DISPLAY=:$disp
Xvfb ":$disp" -screen 0 1280x800x24 >/dev/null 2>&1 &
xvfb=$!
sleep 2
"$bin" gui >"$home/gui.out" 2>&1 &
gui=$!
sleep 6
click() { xdotool mousemove "$1" "$2" click 1; sleep "${3:-1.5}"; }
shot() { [ -n "${SHOTS:-}" ] && mkdir -p "$SHOTS" && import -window root "$SHOTS/$1.png"; return 0; }
# The first click of a new window is often lost: a click on empty space first.
click 1200 600
click 40 248 3 # Connect
click 29 701 2 # Back (to 1 Connect)
click 45 257 2 # Add a unit (then a line of the units above it)
for _ in $(seq 3 "$n"); do click 45 275 1.5; done
click 75 298 2 # Continue to the plan
click 59 497 4 # Start the poses (below the line on the plans offered to several units)
shot start
hz=$(getconf CLK_TCK)
ticks() { awk '{print $14 + $15}' "/proc/$gui/stat"; }
rss() { awk '/VmRSS/ {printf "%.1f", $2 / 1024}' "/proc/$gui/status"; }
t0=$(date +%s.%N)
c0=$(ticks)
echo "elapsed_s cpu_%_of_one_core_since_last rss_mb   (the wizard, $n units at $rate Hz, $secs s)"
last_t=$t0 last_c=$c0
end=$(echo "$t0 + $secs" | bc)
while [ "$(echo "$(date +%s.%N) < $end" | bc)" = 1 ]; do
  sleep "$step"
  kill -0 "$gui" 2>/dev/null || { echo "the wizard ended early: $(tail -3 "$home/gui.out")"; exit 1; }
  now=$(date +%s.%N) c=$(ticks)
  printf "%9.0f %6.1f %7s\n" "$(echo "$now - $t0" | bc)" \
    "$(echo "($c - $last_c) * 100 / $hz / ($now - $last_t)" | bc -l)" "$(rss)"
  last_t=$now last_c=$c
done
now=$(date +%s.%N) c=$(ticks)
shot end
echo "over $(echo "$now - $t0" | bc | xargs printf %.0f) s: $(echo "($c - $c0) * 100 / $hz / ($now - $t0)" | bc -l | xargs printf %.1f) % of one core for the wizard and its $n units; RSS $(rss) MB at the end"
