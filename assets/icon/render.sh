#!/usr/bin/env bash
# Render memscal.svg to the PNG sizes the desktop's icon theme uses (ImageMagick).
# Run from anywhere: bash assets/icon/render.sh
set -euo pipefail
cd "$(dirname "$0")"
for s in 16 24 32 48 64 128 256 512; do
  convert -background none -density 384 memscal.svg -resize "${s}x${s}" -depth 8 -strip -define png:exclude-chunks=date,time "memscal-${s}.png"
done
