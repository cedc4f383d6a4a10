#!/usr/bin/env bash
# The whole `memscal noise` process (parsing the CSV included) on three hours
# at 200 Hz (2.16 M samples × 6 channels, ~220 MB), against allantools' `oadev` on the same six
# arrays already in memory, at the same cluster times (the ones memscal chose).
# Usage: bash .ci/imucal-venv && bash benches/noise_vs_allantools.sh   (GNU time: apt-get install time)
# PROFILE=debug uses the dev build (opt-level 1, dependencies 2) when a release build is too dear.
set -euo pipefail
cd "$(dirname "$0")/.."
py=target/imucal-venv/bin/python
profile=${PROFILE:-release}
if [ "$profile" = release ]; then
  cargo build --release --quiet --bin memscal --example still_record
else
  cargo build --quiet --bin memscal --example still_record
fi
bin=${CARGO_TARGET_DIR:-target}/$profile
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bin/examples/still_record" "$dir/still.csv" 10800 200 1 2>/dev/null
echo "profile $profile; recording: $(du -m "$dir/still.csv" | cut -f1) MB, $(nproc) cores"
/usr/bin/time -f 'memscal noise: %e s wall, %U s user, %M kB peak RSS' \
  "$bin/memscal" noise "$dir/still.csv" --out "$dir/noise.json" > "$dir/noise.txt"
"$py" - "$dir/still.csv" "$dir/noise.json" <<'PY'
import json, sys, time
import numpy as np
import allantools
data = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)  # not timed: arrays in memory
f = json.load(open(sys.argv[2]))
rate, taus = f["rate_hz"], np.array(f["accelerometer"]["allan"]["tau_s"])
cols = [np.ascontiguousarray(data[:, k]) for k in range(1, 7)]
t0 = time.perf_counter()
for y in cols:
    allantools.oadev(y, rate=rate, data_type="freq", taus=taus)
t = time.perf_counter() - t0
print(f"allantools {allantools.__version__} oadev, 6 arrays in memory, {len(taus)} taus: {t:.2f} s")
PY
