#!/usr/bin/env bash
# Wall time and peak memory of `memscal fit` on the `seed` plan recorded at 1 kHz, beside
# polars' `read_csv` of the same file into arrays (the fastest general reader at only reading),
# interleaved, three rounds; the best of each and their ratio. Peak memory against the samples
# in float64 (t_s and six channels, 56 bytes each) plus 64 MiB.
# Usage: bash .ci/imucal-venv && bash benches/fit_wall.sh   (GNU time: apt-get install time)
set -euo pipefail
cd "$(dirname "$0")/.."
py=target/imucal-venv/bin/python
"$py" -c "import polars" 2>/dev/null || { echo "polars missing: run bash .ci/imucal-venv" >&2; exit 1; }
cargo build --release --quiet --bin memscal
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
./target/release/memscal simulate --plan seed --rate-hz 1000 --seed 1 --out "$dir/seed.csv" --truth "$dir/truth.json" > /dev/null
# The recording on disk before the clock starts: the kernel writing it back would be timed too.
sync "$dir/seed.csv"
lines=$(($(wc -l < "$dir/seed.csv") - 1))
echo "recording: $(du -m "$dir/seed.csv" | cut -f1) MB, $lines samples, $(nproc) cores"
for run in 1 2 3; do
  /usr/bin/time -o "$dir/time.txt" -f '%e %U %S %M' \
    ./target/release/memscal fit "$dir/seed.csv" --plan seed --out "$dir/cal.json" --no-history > "$dir/fit.txt"
  read -r wall user sys rss < "$dir/time.txt"
  # The machine's load beside each figure: on a shared machine a busy minute doubles the wall.
  echo "fit run $run: $wall s wall, $user s user, $sys s system, $rss kB peak RSS (load $(cut -d' ' -f1 /proc/loadavg))"
  echo "$wall $rss" >> "$dir/fit_runs.txt"
  "$py" - "$dir/seed.csv" >> "$dir/polars_runs.txt" <<'PY'
import sys, time
import polars as pl
t = time.perf_counter()
df = pl.read_csv(sys.argv[1])
arrays = [df[c].to_numpy() for c in df.columns]
print(f"{time.perf_counter() - t:.3f}")
PY
  echo "polars read_csv run $run: $(tail -n 1 "$dir/polars_runs.txt") s (load $(cut -d' ' -f1 /proc/loadavg))"
done
tail -n 1 "$dir/fit.txt"
"$py" - "$dir/fit_runs.txt" "$dir/polars_runs.txt" "$lines" <<'PY'
import sys
fit = [tuple(map(float, l.split())) for l in open(sys.argv[1])]
pol = [float(l) for l in open(sys.argv[2])]
n = int(sys.argv[3])
best_fit, best_pol = min(w for w, _ in fit), min(pol)
peak_mib = max(r for _, r in fit) / 1024
floor_mib = n * 7 * 8 / 2**20 + 64
print(f"best of 3: memscal fit {best_fit:.2f} s, polars read_csv {best_pol:.2f} s: ratio {best_fit / best_pol:.2f} (the goal: at most 0.5)")
print(f"peak RSS {peak_mib:.0f} MiB; the samples in float64 + 64 MiB: {floor_mib:.0f} MiB ({'within' if peak_mib <= floor_mib else 'over'})")
# What sets the floor: a sample in memory is 56 bytes (time and six channels in f64); the
# temperature and the magnetometer's field are columns beside them only when the file has them.
print(f"the samples alone as the fit holds them (56 bytes each): {n * 56 / 2**20:.0f} MiB")
PY
