#!/usr/bin/env bash
# Build the Debian package: the release binary, its man pages and completions made from it,
# then `cargo deb` around them. Prints the package's path (target/debian/memscal_…_amd64.deb).
# Needs cargo-deb (`cargo install cargo-deb --locked`; .ci/setup installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked --bin memscal >&2
bash packaging/generate.sh target/release/memscal
if [ -d .git ] || git rev-parse --git-dir >/dev/null 2>&1; then
  if [ -n "$(git status --porcelain -- packaging/generated)" ]; then
    echo "note: packaging/generated/ differed from the command line (committed copies are stale:" \
         "commit the regenerated files); this package carries the fresh ones" >&2
  fi
fi
cargo deb --no-build >&2
ls -t target/debian/memscal_*.deb | head -1
