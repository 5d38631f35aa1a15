#!/usr/bin/env bash
# How much of a scan the 64-px BEV (117 m at 1.83 m/px, the paper's tile) keeps: the mean number
# of occupied BEV cells (points above the sensor, the shipped models' input) at larger BEV sides,
# over FRAMES frames spread over each place's drives. A place whose buildings lie mostly beyond
# +-58 m of the vehicle gives the model little to match within the tile.
# Needs the held-out data (DATA_ONLY=1 scripts/heldout_protocol.sh; TRAIN=1 for the training places).
# Environment: ECML (default build/ecml), DATA (default /tmp/ecml-heldout-data), FRAMES (default 40),
# PLACES (default "autzen-test industrial-test suburb-test autzen-train suburb-train town-train
# forest-train"), SIZES (default "64 96 128"), EVAL_JSON (an `ecml train --evaluate-json` output:
# instead, the 64-px cells of its waypoints' scans, those within 10 px against those beyond).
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
cells_of() {  # cells_of SCAN SIZE: occupied cells (0 when no point is above the sensor)
  local c
  c=$("$ECML" bev --scan "$1" --heading 0 --size-px "$2" --out "$out.png" 2>&1 | sed -n 's/.* \([0-9]*\) occupied cells.*/\1/p')
  echo "${c:-0}"
}
if [ -n "${EVAL_JSON:-}" ]; then
  python3 -c 'import json, sys
for f in json.load(open(sys.argv[1]))["frames"]: print(f["scan"], f["error_px"])' "$EVAL_JSON" |
    while read -r scan error; do echo "$(cells_of "$scan" 64) $error"; done | python3 -c '
import sys
rows = [tuple(map(float, l.split())) for l in sys.stdin]
for name, group in (("within 10 px", [c for c, e in rows if e <= 10]), ("beyond 10 px", [c for c, e in rows if e > 10])):
    if group: print(f"{name}: {len(group)} waypoints, 64-px cells mean {sum(group) / len(group):.1f}, min {min(group):.0f}, max {max(group):.0f}")
for bar in (60, 85, 110):
    low = [e for c, e in rows if c < bar]
    print(f"under {bar} cells: {len(low)} waypoints, {sum(e > 10 for e in low)} beyond 10 px")'
  exit 0
fi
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
      total=$((total + $(cells_of "${scans[$i]}" "$s"))) count=$((count + 1))
    done
    printf ' %12.1f' "$(python3 -c "print($total / $count)")"
  done
  echo
done
