#!/usr/bin/env bash
# What a memscal Debian package must hold, checked: the binary, a desktop entry that
# desktop-file-validate accepts and whose Exec and Icon the package provides, the icons, the udev
# rule keeping ModemManager off, the man pages, completions, README and copyright; Depends
# computed; and the packaged binary running a headless simulate and fit.
# Usage: bash packaging/check-deb.sh target/debian/memscal_….deb
set -euo pipefail
deb="$1"
fail() { echo "check-deb: $deb: $*" >&2; exit 1; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
dpkg-deb -c "$deb" > "$tmp/list"
for f in ./usr/bin/memscal ./usr/share/applications/memscal.desktop \
         ./usr/share/icons/hicolor/scalable/apps/memscal.svg \
         ./usr/share/icons/hicolor/48x48/apps/memscal.png \
         ./usr/share/icons/hicolor/256x256/apps/memscal.png \
         ./usr/lib/udev/rules.d/60-memscal-serial.rules \
         ./usr/share/man/man1/memscal.1.gz ./usr/share/man/man1/memscal-calibrate.1.gz \
         ./usr/share/bash-completion/completions/memscal \
         ./usr/share/zsh/vendor-completions/_memscal \
         ./usr/share/fish/vendor_completions.d/memscal.fish \
         ./usr/share/doc/memscal/README.md ./usr/share/doc/memscal/copyright; do
  grep -q " $f\$" "$tmp/list" || fail "does not hold $f"
done
dpkg-deb -x "$deb" "$tmp/root"
root="$tmp/root"
desktop-file-validate "$root/usr/share/applications/memscal.desktop" || fail "desktop entry refused"
exec_bin="$(sed -n 's/^Exec=\([^ ]*\).*/\1/p' "$root/usr/share/applications/memscal.desktop")"
[ -x "$root/usr/bin/$exec_bin" ] || fail "Exec=$exec_bin is not in /usr/bin"
icon="$(sed -n 's/^Icon=//p' "$root/usr/share/applications/memscal.desktop")"
[ -f "$root/usr/share/icons/hicolor/scalable/apps/$icon.svg" ] || fail "Icon=$icon not provided"
rule="$root/usr/lib/udev/rules.d/60-memscal-serial.rules"
grep -q 'ENV{ID_MM_DEVICE_IGNORE}="1"' "$rule" || fail "udev rule without ID_MM_DEVICE_IGNORE"
grep -q 'GROUP="dialout", MODE="0660"' "$rule" || fail "udev rule without dialout 0660"
grep -q 'ATTR{latency_timer}="1"' "$rule" || fail "udev rule without the FTDI latency"
zcat "$root/usr/share/man/man1/memscal.1.gz" | grep -q '^.TH memscal 1' || fail "man page"
depends="$(dpkg-deb -f "$deb" Depends)"
case "$depends" in *libc6*) ;; *) fail "Depends not computed: $depends" ;; esac
# The packaged binary, headless: a simulated unit's recording fitted.
bin="$root/usr/bin/memscal"
"$bin" --version
"$bin" simulate --plan quick --seed 3 --out "$tmp/rec.csv" --truth "$tmp/truth.json"
"$bin" fit "$tmp/rec.csv" --plan quick --out "$tmp/cal.json" --no-history > "$tmp/fit.txt"
grep -q '"accelerometer"' "$tmp/cal.json" || fail "the packaged fit wrote no calibration"
echo "check-deb: $deb: $(grep -c . "$tmp/list") entries, Depends: $depends; simulate and fit ran"
