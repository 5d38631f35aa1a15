#!/usr/bin/env bash
# How much of a scan the 64-px BEV (117 m at 1.83 m/px, the paper's tile) keeps: the mean number
# of occupied BEV cells (points above the sensor, the shipped models' input) at larger BEV sides,
# over FRAMES frames spread over each place's drives. A place whose buildings lie mostly beyond
# +-58 m of the vehicle gives the model little to match within the tile.
# Needs the held-out data (DATA_ONLY=1 scripts/heldout_protocol.sh; TRAIN=1 for the training places).
# Environment: ECML (default build/ecml), DATA (default /tmp/ecml-heldout-data), FRAMES (default 40),
# PLACES (default "autzen-test industrial-test suburb-test autzen-train suburb-train town-train
# forest-train"), SIZES (default "64 96 128").
set -euo pipefail
cd "$(dirname "$0")/.."
ECML=${ECML:-build/ecml}
DATA=${DATA:-/tmp/ecml-heldout-data}
FRAMES=${FRAMES:-40}
PLACES=${PLACES:-"autzen-test industrial-test suburb-test autzen-train suburb-train town-train forest-train"}
SIZES=${SIZES:-"64 96 128"}
[ -x "$ECML" ] || { echo "error: $ECML not found; build it first (make build)"; exit 1; }
out=$(mktemp)
trap 'rm -f "$out" "$out.png"' EXIT
printf '%-16s %7s' place frames
for s in $SIZES; do printf ' %12s' "${s}px cells"; done
echo
for place in $PLACES; do
  [ -d "$DATA/$place" ] || { echo "$place: not in $DATA (skipped)"; continue; }
  mapfile -t scans < <(ls "$DATA/$place"/drive_*/velodyne_points/data/*.bin)
  n=${#scans[@]}
  step=$(( n > FRAMES ? n / FRAMES : 1 ))
  printf '%-16s %7d' "$place" $(( (n + step - 1) / step ))
  for s in $SIZES; do
    total=0 count=0
    for ((i = 0; i < n; i += step)); do
      # 0 cells when no point is above the sensor (`ecml bev` refuses such a scan).
      cells=$("$ECML" bev --scan "${scans[$i]}" --heading 0 --size-px "$s" --out "$out.png" 2>&1 |
              sed -n 's/.* \([0-9]*\) occupied cells.*/\1/p')
      total=$((total + ${cells:-0})) count=$((count + 1))
    done
    printf ' %12.1f' "$(python3 -c "print($total / $count)")"
  done
  echo
done
