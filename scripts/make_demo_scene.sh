#!/usr/bin/env bash
# Rebuilds the bundled demo scene data/demo/ (it is committed; this documents how it was made):
# one frame simulated in a procedural suburb whose seed no training run uses, and a 128 x 128 px
# (234 m) map at 1.83 m/px with the vehicle off-centre (the paper's protocol uses 192 px; the demo
# map is smaller so that a CPU search takes about a minute).
# Usage: scripts/make_demo_scene.sh [ECML_BINARY]   (needs gdal-bin and bc)
set -euo pipefail
cd "$(dirname "$0")/.."
ECML=${1:-build/ecml}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$ECML" simulate --world procedural:suburb --seed 99 --drives 3 --frames 120 --out "$tmp/sim" --quiet
# The frame farthest from the world's edges (the 1 km world spans E 480000.., N 4879000..).
best=-1
for f in "$tmp"/sim/drive_*/oxts/data/*.txt; do
  read -r lat lon _ <"$f"
  read -r e n _ <<<"$(echo "$lon $lat" | gdaltransform -s_srs EPSG:4326 -t_srs EPSG:32610)"
  margin=$(echo "m=$e-480000; if (481000-$e<m) m=481000-$e; if ($n-4879000<m) m=$n-4879000; if (4880000-$n<m) m=4880000-$n; m" | bc -l)
  if (( $(echo "$margin > $best" | bc -l) )); then best=$margin; pick=$f; east=$e; north=$n; fi
done
drive=$(dirname "$(dirname "$(dirname "$pick")")"); frame=$(basename "$pick" .txt)
read -r lat lon _ _ _ yaw _ <"$pick"
# Map window: 234 m square, the vehicle 25 m east and 15 m south of its centre.
half=117.12
cx=$(echo "$east - 25" | bc -l); cy=$(echo "$north + 15" | bc -l)
mkdir -p data/demo
gdal_translate -q -of GTiff -co COMPRESS=DEFLATE -r average -tr 1.83 1.83 \
  -projwin "$(echo "$cx - $half" | bc -l)" "$(echo "$cy + $half" | bc -l)" \
  "$(echo "$cx + $half" | bc -l)" "$(echo "$cy - $half" | bc -l)" "$tmp/sim/map.tif" data/demo/map.tif
cp "$drive/velodyne_points/data/$frame.bin" data/demo/scan.bin
cp "$pick" data/demo/oxts.txt
heading=$(echo "$yaw * 180 / 3.141592653589793" | bc -l)
printf '%.2f\n' "$heading" > data/demo/heading_deg.txt
# A noisy compass: 4 degrees off the true heading (the search looks within +-10 degrees).
printf '%.2f\n' "$(echo "$heading + 4" | bc -l)" > data/demo/compass_deg.txt
printf '%.3f,%.3f\n' "$east" "$north" > data/demo/truth_en.txt
echo "demo scene: truth E,N $(cat data/demo/truth_en.txt), heading $(cat data/demo/heading_deg.txt) deg"
