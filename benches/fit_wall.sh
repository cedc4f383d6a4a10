#!/usr/bin/env bash
# Wall time and peak memory of `memscal fit` on the `seed` plan recorded at 1 kHz (5.09 M
# samples, a 625 MB CSV), three runs on the same file.
# Usage: bash benches/fit_wall.sh   (needs GNU time: apt-get install time)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
./target/release/memscal simulate --plan seed --rate-hz 1000 --seed 1 --out "$dir/seed.csv" --truth "$dir/truth.json"
# The recording on disk before the clock starts: the kernel writing it back would be timed too.
sync "$dir/seed.csv"
echo "recording: $(du -m "$dir/seed.csv" | cut -f1) MB"
for run in 1 2 3; do
  /usr/bin/time -o "$dir/time.txt" -f '%e s wall, %U s user, %S s system, %M kB peak RSS' \
    ./target/release/memscal fit "$dir/seed.csv" --plan seed --out "$dir/cal.json" --no-history > "$dir/fit.txt"
  echo "fit run $run: $(cat "$dir/time.txt")"
done
tail -n 1 "$dir/fit.txt"
