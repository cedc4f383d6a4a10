#!/usr/bin/env bash
# The wall time of a batch against one unit's: the quick plan at 40× on the simulated fixture,
# once with one unit, once with N (default 5), each through `memscal calibrate --out-dir`.
# Prints both times and their ratio (the goal: at most 1.3).
#
#   benches/units_wall.sh [UNITS=5]
set -euo pipefail
n=${1:-5}
bin=${MEMSCAL:-target/debug/memscal}
[ -x "$bin" ] || { echo "no $bin: cargo build first (or set MEMSCAL)" >&2; exit 1; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
batch() {
  local units=$1 d="$dir/$1"
  mkdir -p "$d"
  "$bin" simulate --pty --plan quick --auto --speed 40 --start-after-s 1.5 --units "$units" \
    --seed 21 --link "$d/imu" >/dev/null 2>&1 &
  local sim=$!
  # One unit's link is the name itself; several are numbered from 1.
  local ports=()
  if [ "$units" = 1 ]; then ports=(--port "$d/imu"); else
    for k in $(seq 1 "$units"); do ports+=(--port "$d/imu$k"); done
  fi
  for _ in $(seq 100); do [ -e "${ports[-1]}" ] && break; sleep 0.1; done
  local t0 t1
  t0=$(date +%s.%N)
  "$bin" calibrate "${ports[@]}" --plan quick --out-dir "$d/out" --no-history --timeout-s 120 \
    >"$d/cal.out" 2>&1 || { echo "calibrate of $units unit(s) failed:" >&2; tail -5 "$d/cal.out" >&2; }
  t1=$(date +%s.%N)
  kill "$sim" 2>/dev/null || true
  wait "$sim" 2>/dev/null || true
  echo "$t1 - $t0" | bc -l
}
one=$(batch 1)
many=$(batch "$n")
printf "one unit %.1f s, %d units %.1f s: %.2f× one unit's wall time\n" "$one" "$n" "$many" "$(echo "$many / $one" | bc -l)"
