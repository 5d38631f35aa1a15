#!/usr/bin/env bash
# Calibrates the lost detection of `ecml localize` ("reliable", "reasons"; search/reliability.h)
# on validation drives of the TRAINING places of the held-out protocol (never on its test places):
#   1. simulates validation drives with the test sensor (64 beams, 0.17 deg, 2.03 m) in the
#      training part of autzen-west and in a training-kind procedural world, seeds no training or
#      test run uses (scripts/heldout_protocol.sh must have written DATA first);
#   2. runs `ecml eval` with MODEL_FILE under the paper protocol on them (every fix assessed);
#   3. prints, for a range of confidence and rival-ratio thresholds, the share of wrong fixes
#      (> 10 px) and of good ones that each would flag, so the defaults can be chosen there.
# Then the held-out test places (scripts/eval_heldout.sh) say how well the chosen thresholds hold.
# Usage: scripts/calibrate_reliability.sh
# Environment: ECML (default build/ecml), DATA (default /tmp/ecml-heldout-data), MODEL_FILE (default
# models/siamese.ecml), TURNS (test-time quarter turns, default 4 as ecml localize's default for a
# dense model; 1: one view), OUT (default out/reliability-calibration-tTURNS), WAYPOINTS (default 60
# per place), THREADS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
ECML=${ECML:-build/ecml}
DATA=${DATA:-/tmp/ecml-heldout-data}
MODEL_FILE=${MODEL_FILE:-models/siamese.ecml}
TURNS=${TURNS:-4}
OUT=${OUT:-out/reliability-calibration-t$TURNS}
WAYPOINTS=${WAYPOINTS:-60}
THREADS=${THREADS:-2}
TEST_LIDAR=(--beams 64 --azimuth-step-deg 0.17 --max-elevation-deg 2 --min-elevation-deg -24.8
            --sensor-height-m 2.03 --spacing-m 5 --quiet)
[ -x "$ECML" ] || { echo "error: $ECML not found; build it first (make build)"; exit 1; }
[ -d "$DATA/autzen-train-world" ] || { echo "error: $DATA/autzen-train-world missing: run DATA_ONLY=1 scripts/heldout_protocol.sh"; exit 1; }
mkdir -p "$OUT"
val() {  # val NAME ARGS...: simulate a validation place unless done
  [ -f "$DATA/$1/simulation.json" ] || "$ECML" simulate --out "$DATA/$1" "${@:2}" "${TEST_LIDAR[@]}"
}
val autzen-val --world "raster:$DATA/autzen-train-world" --seed 41 --drives 20 --frames 30
val town-val --world procedural:town --seed 42 --drives 3 --frames 60
for place in autzen-val town-val; do
  "$ECML" eval --data "$DATA/$place" --report "$OUT/$place" --methods siamese --model "siamese=$MODEL_FILE" \
    --waypoints "$WAYPOINTS" --test-time-turns "$TURNS" --threads "$THREADS" --examples 0 --no-progress --resume > /dev/null
done
python3 - "$OUT"/autzen-val/runs/siamese.jsonl "$OUT"/town-val/runs/siamese.jsonl <<'PY'
import json, sys
rows = [json.loads(l) for f in sys.argv[1:] for l in open(f) if l.strip()]
rows = [r for r in rows if not r["skipped"] and "reliability" in r]
wrong = [r for r in rows if r["error_px"] > 10]
good = [r for r in rows if r["error_px"] <= 10]
print(f"{len(rows)} validation fixes: {len(wrong)} wrong (> 10 px), {len(good)} good")
def share(rs, flag):
    return f"{100 * sum(map(flag, rs)) / len(rs):.0f}%" if rs else "-"
print("| min confidence | max rival ratio | wrong flagged | good flagged |")
print("| --- | --- | --- | --- |")
for c in (0.2, 0.3, 0.4, 0.5, 0.6, 0.7):
    for v in (0.3, 0.5, 0.7):
        flag = lambda r: r["confidence"] < c or r["reliability"]["rival_ratio"] >= v
        print(f"| {c} | {v} | {share(wrong, flag)} | {share(good, flag)} |")
flagged = lambda r: not r["reliability"]["reliable"]
print(f"all criteria at the defaults: wrong flagged {share(wrong, flagged)} of {len(wrong)}, "
      f"good flagged {share(good, flagged)} of {len(good)}")
print("the other criteria at the defaults (fixes they flag):",
      {reason: sum(reason in r["reliability"]["reasons"] for r in rows)
       for reason in ("few-points", "low-texture", "heading-at-edge")})
PY
