#!/usr/bin/env bash
# Seconds per `ecml localize` query for each way of pooling views and models, on one 192-px map
# (351 m) of the held-out autzen-test place at 21 headings (compass ±10°), default precision:
# the median of 6 queries of the same scan (`--batch`), model resident, load excluded.
# Needs the held-out test data (DATA_ONLY=1 scripts/heldout_protocol.sh). Environment: ECML
# (default build/ecml), DATA (default /tmp/ecml-heldout-data), THREADS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
ECML=${ECML:-build/ecml}
DATA=${DATA:-/tmp/ecml-heldout-data}
THREADS=${THREADS:-2}
place="$DATA/autzen-test"
[ -f "$place/map.tif" ] || { echo "error: $place/map.tif not found (run DATA_ONLY=1 scripts/heldout_protocol.sh)"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# 192 px at 1.83 m/px of the 0.5 m/px test map: a 703 x 703 source window.
gdal_translate -q -srcwin 200 60 703 703 "$place/map.tif" "$work/map192.tif"
scan=$(ls "$place"/drive_0001/velodyne_points/data/*.bin | head -1)
{ echo "map,scan,heading_deg"; for _ in 1 2 3 4 5 6; do echo "$work/map192.tif,$scan,30"; done; } > "$work/frames.csv"
echo "cpu: $(lscpu | sed -n 's/^Model name: *//p'), threads $THREADS"
while IFS='|' read -r name args; do
  # shellcheck disable=SC2086
  "$ECML" localize --batch "$work/frames.csv" --threads "$THREADS" --no-progress $args |
    python3 -c "
import json, statistics, sys
lines = [json.loads(l) for l in sys.stdin]
print(f'{sys.argv[1]:<44} {lines[0][\"precision\"]}  median {statistics.median(l[\"seconds\"] for l in lines):.2f} s per query')" "$name"
done <<'CONFIGS'
the default (shipped + 96-px v2, two views each)|
shipped + 96-px v2, four turns each|--test-time-turns 4
shipped model alone, one view|--model models/siamese.ecml --test-time-turns 1
shipped model alone, four turns|--model models/siamese.ecml
shipped, four turns + mirror|--model models/siamese.ecml --test-time-mirror
ensemble of four, one view|--model models/siamese.ecml --ensemble-with models/siamese-ensemble --test-time-turns 1
ensemble of four, four turns|--model models/siamese.ecml --ensemble-with models/siamese-ensemble
shipped + the first 96-px model, four turns|--model models/siamese.ecml --ensemble-with experiments/superseded-models/siamese-context96.ecml
the 96-px v2 model alone, four turns|--model models/siamese-context96-v2.ecml
CONFIGS
