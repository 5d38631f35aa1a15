#!/usr/bin/env bash
# Query time and whole-process peak memory of `ecml localize` against the map's size: the issue's
# "peak memory of a query <= 1 GB at any map size; query time grows no faster than the area".
#   Maps of SIZES px a side at 1.83 m/px are resampled from autzen-west's orthophoto (its content
#   stretched onto a square: the energies need texture, not a true georeference), written to WORK.
#   One scan (SCAN, default: a frame of the held-out suburb-test drive, or the bundled demo scan)
#   is localized on each with the default search (or ECML_ARGS), under /usr/bin/time -v.
#   Prints one line per size: map px, poses scored, search seconds (the JSON's), wall seconds,
#   peak RSS in MB, and the kept posterior mass; the JSON of each run goes to WORK/SIZE.json.
# Usage: scripts/bench_map_sizes.sh                  (after `make build`)
#   SIZES="768 1536" ECML=/tmp/ecml-old scripts/bench_map_sizes.sh
# Environment: ECML (binary, default build/ecml), ECML_SHARED (default ../shared), WORK
# (default /tmp/ecml-map-sizes), SCAN, HEADING (the scan's compass, default 30), ECML_ARGS.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
ecml=${ECML:-$root/build/ecml}
shared=${ECML_SHARED:-$root/../shared}
work=${WORK:-/tmp/ecml-map-sizes}
sizes=${SIZES:-192 384 768 1536 2304}
heading=${HEADING:-30}
ortho=$shared/data/autzen-west/ortho.tif
scan=${SCAN:-/tmp/ecml-heldout-data/suburb-test/drive_0000/velodyne_points/data/0000000010.bin}
[[ -f $scan ]] || scan=$root/data/demo/scan.bin
for f in "$ecml" "$ortho" "$scan"; do
  [[ -e $f ]] || { echo "bench_map_sizes: $f not found" >&2; exit 1; }
done
command -v gdal_translate >/dev/null || { echo "bench_map_sizes: gdal_translate (gdal-bin) not found" >&2; exit 1; }
[[ -x /usr/bin/time ]] || { echo "bench_map_sizes: /usr/bin/time (package time) not found" >&2; exit 1; }
mkdir -p "$work"
printf '%6s %12s %9s %9s %9s %10s\n' map_px poses search_s wall_s peak_mb kept_mass
for n in $sizes; do
  map=$work/map$n.tif
  if [[ ! -f $map ]]; then
    e=$(awk -v n="$n" 'BEGIN { printf "%.2f", 493000 + n * 1.83 }')
    s=$(awk -v n="$n" 'BEGIN { printf "%.2f", 4879405.44 - n * 1.83 }')
    gdal_translate -q -outsize "$n" "$n" -a_ullr 493000 4879405.44 "$e" "$s" -a_srs EPSG:32610 "$ortho" "$map"
  fi
  # shellcheck disable=SC2086
  /usr/bin/time -v "$ecml" localize --map "$map" --scan "$scan" --heading "$heading" --json --no-progress \
    ${ECML_ARGS:-} >"$work/$n.json" 2>"$work/$n.err" || { cat "$work/$n.err" >&2; exit 1; }
  python3 - "$n" "$work/$n.json" "$work/$n.err" <<'EOF'
import json, re, sys
n, js, err = sys.argv[1], json.load(open(sys.argv[2])), open(sys.argv[3]).read()
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", err).group(1)) / 1024
wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", err).group(1).split(":")
wall_s = sum(float(v) * 60 ** i for i, v in enumerate(reversed(wall)))
print(f"{n:>6} {js['pairs_scored']:>12} {js['seconds']:>9.2f} {wall_s:>9.2f} {rss:>9.0f} {js.get('kept_mass', 1.0):>10.6f}")
EOF
done
