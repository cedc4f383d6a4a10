#!/usr/bin/env bash
# Wall and CPU time of the two fits a technician waits for on Results, run the way the wizard
# runs them (the capture read back from its recording, then the fit), through `memscal fit`:
#   1. a fixture plan of about ten minutes at 1 kHz (six poses of 30 s, 24 rate steps of 15 s),
#   2. the hand-held (free) session with a magnetometer at 1 kHz (`simulate --plan free --mag`),
#      which adds the magnetometer's fits, each shape without each part of the moves.
# `fit` also detects the segments and writes the file, which the wizard does not: an upper bound.
# Three runs each, the best, and the machine's load beside every figure.
# Usage: bash benches/free_wall.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin memscal
bin=./target/release/memscal
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cat > "$dir/ten.toml" <<'TOML'
name = "ten minutes"
gravity_mps2 = 9.80665
[accelerometer]
poses = ["+x", "-x", "+y", "-y", "+z", "-z"]
hold_s = 30.0
[gyroscope]
mountings = ["+x", "+y", "+z"]
rates_dps = [-300.0, -200.0, -100.0, -50.0, 50.0, 100.0, 200.0, 300.0]
hold_s = 15.0
TOML
"$bin" simulate --plan "$dir/ten.toml" --rate-hz 1000 --seed 1 --out "$dir/ten.csv" --truth "$dir/ten.json" > /dev/null
"$bin" simulate --plan free --mag --rate-hz 1000 --seed 1 --out "$dir/free.csv" --truth "$dir/free.json" > /dev/null
sync "$dir/ten.csv" "$dir/free.csv"
run() {
  local name=$1
  shift
  local lines
  lines=$(($(wc -l < "$1") - 1))
  echo "$name: $lines samples ($(du -m "$1" | cut -f1) MB)"
  for k in 1 2 3; do
    local load
    load=$(cut -d' ' -f1 /proc/loadavg)
    /usr/bin/time -o "$dir/time.txt" -f '%e %U %S %M' "$bin" fit "$@" --out "$dir/cal.json" --no-history > "$dir/fit.txt"
    read -r wall user sys rss < "$dir/time.txt"
    echo "  run $k: $wall s wall, $user s user, $sys s system, $rss kB peak RSS (load $load)"
    echo "$wall" >> "$dir/$name.txt"
  done
  echo "  best of 3: $(sort -n "$dir/$name.txt" | head -1) s wall"
}
run fixture "$dir/ten.csv" --plan "$dir/ten.toml"
run free "$dir/free.csv" --plan free --segments auto
