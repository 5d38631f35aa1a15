#!/usr/bin/env bash
# The main job on the bundled defaults: localize the bundled scan in the bundled map with the
# shipped models (the default of ecml localize: models/siamese.ecml pooled with
# models/siamese-context96-v2.ecml), and draw the result. Called by `make demo`.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
demo="$root/data/demo"
out="$root/out/demo"
mkdir -p "$out"
ecml="$root/$build/ecml"

scan="$demo/scan.bin"
[ -f "$scan" ] || { echo "demo: bundled scan $scan is missing" >&2; exit 1; }

"$ecml" bev --scan "$scan" --heading "$(cat "$demo/heading_deg.txt")" --out "$out/bev.png" --scale 4
if [ ! -f "$root/models/siamese.ecml" ]; then
  echo "demo: no model yet (models/siamese.ecml is not shipped); rendered the bundled scan's BEV to $out/bev.png"
  exit 0
fi
# The defaults: the shipped dense model pooled with its partner that reads a 96-px BEV, each seen
# twice, as given and with the map and the scan turned half way round (--test-time-turns 1: one
# view; --model models/siamese.ecml: the first alone), scores every pose of the map at once (with --model
# models/ecml-ct.ecml the cascade would refine its proposals with the CCT); precision bf16 where
# the CPU has AMX or AVX512-BF16, else fp32.
"$ecml" localize --map "$demo/map.tif" --scan "$scan" \
  --heading "$(cat "$demo/compass_deg.txt")" --truth "$(cat "$demo/truth_en.txt")" \
  --heatmap "$out/heatmap.png" --overlay "$out/overlay.png" --json | tee "$out/result.json"
echo "demo: result in $out/result.json, pictures in $out/{bev,heatmap,overlay}.png"
