#!/usr/bin/env bash
# Wall time and peak memory of `memscal fit` on the `seed` plan recorded at 1 kHz.
# Usage: bash benches/fit_wall.sh   (needs GNU time: apt-get install time)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
./target/release/memscal simulate --plan seed --rate-hz 1000 --seed 1 --out "$dir/seed.csv" --truth "$dir/truth.json"
echo "recording: $(du -m "$dir/seed.csv" | cut -f1) MB"
/usr/bin/time -f 'fit: %e s wall, %M kB peak RSS' \
  ./target/release/memscal fit "$dir/seed.csv" --plan seed --out "$dir/cal.json" --no-history > "$dir/fit.txt"
tail -n 1 "$dir/fit.txt"
