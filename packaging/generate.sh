#!/usr/bin/env bash
# Make the man pages and shell completions that the Debian package carries, from the command
# line of a built memscal (packaging/generated/, committed so that a plain `cargo deb` on a clean
# clone has them; .ci/run makes them again before packaging, so the package is never stale).
# Usage: bash packaging/generate.sh [path/to/memscal]   (default: target/release/memscal)
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${1:-target/release/memscal}"
out=packaging/generated
rm -rf "$out.new"
mkdir -p "$out.new/completions"
"$bin" manpage "$out.new/man"
"$bin" completions bash > "$out.new/completions/memscal.bash"
"$bin" completions zsh > "$out.new/completions/_memscal"
"$bin" completions fish > "$out.new/completions/memscal.fish"
rm -rf "$out"
mv "$out.new" "$out"
