#!/usr/bin/env bash
# Table I on the strict held-out places: `ecml eval` with every method of the paper's comparison
# on each test place of scripts/heldout_protocol.sh (autzen-west's north part behind a 202 m gap,
# unseen procedural worlds, a 64-beam test sensor the training never used), then one table over
# all places. A benchmark, not a test: about 35 min on a 2-core CPU with the defaults.
#
# Usage: scripts/eval_heldout.sh                       (after `make build`)
# Environment: ECML (default build/ecml), DATA (default /tmp/ecml-heldout-data; written by
# `DATA_ONLY=1 scripts/heldout_protocol.sh` when missing), OUT (default out/eval-heldout), PLACES
# (default "autzen-test industrial-test suburb-test"), METHODS (default all seven), WAYPOINTS
# (default 30), SEARCH (search of the non-dense learned methods: cascade by default, the dense
# shipped siamese proposing; two-stage is the paper's, about 190 s per ECML-CT query here),
# PROPOSAL_MODEL (the dense model proposing for the cascade; default the shipped siamese),
# MODELS (extra "--model NAME=FILE" arguments), SWEEPS (e.g. "map-size,heading-noise", on the
# first place; SWEEP_PLACES=all: on every place), SWEEP_WAYPOINTS (waypoints per sweep setting,
# default ecml eval's 10), BF16 (true/false: bf16 inference of the learned methods), TURNS (test-time quarter turns of the learned methods outside the cascade: 1, 2 or
# 4, default 1; ecml localize's default for a dense model is 4), THREADS (default 2), RESUME (1:
# continue an interrupted run).
# The shipped ECML-CNN (and experiments/superseded-models/ecml-ct-dev-recipe.ecml) were trained on autzen-west outside its old
# development region, which overlaps autzen-test: their autzen-test rows are not held out in the
# strict sense. The shipped ECML-CT and siamese were trained on the protocol's
# training places only.
set -euo pipefail
cd "$(dirname "$0")/.."
ECML=${ECML:-build/ecml}
DATA=${DATA:-/tmp/ecml-heldout-data}
OUT=${OUT:-out/eval-heldout}
PLACES=${PLACES:-"autzen-test industrial-test suburb-test"}
METHODS=${METHODS:-ecml-ct,ecml-cnn,siamese,rsl,canny,classifier,random}
WAYPOINTS=${WAYPOINTS:-30}
SEARCH=${SEARCH:-cascade}
THREADS=${THREADS:-2}
SWEEPS=${SWEEPS:-}
read -r -a MODEL_ARGS <<< "${MODELS:-}"
[ -x "$ECML" ] || { echo "error: $ECML not found; build it first (make build)"; exit 1; }
for place in $PLACES; do
  [ -f "$DATA/$place/simulation.json" ] || DATA="$DATA" DATA_ONLY=1 scripts/heldout_protocol.sh
done
mkdir -p "$OUT"
: > "$OUT/commands.txt"
SECONDS=0
first=1
for place in $PLACES; do
  args=(eval --data "$DATA/$place" --report "$OUT/$place" --methods "$METHODS" --waypoints "$WAYPOINTS"
        --search "$SEARCH" --test-time-turns "${TURNS:-1}" --threads "$THREADS" --no-progress "${MODEL_ARGS[@]}")
  [ "${RESUME:-0}" = 1 ] && args+=(--resume)
  [ -n "${PROPOSAL_MODEL:-}" ] && args+=(--proposal-model "$PROPOSAL_MODEL")
  [ -n "$SWEEPS" ] && { [ "$first" = 1 ] || [ "${SWEEP_PLACES:-first}" = all ]; } && args+=(--sweep "$SWEEPS")
  [ -n "$SWEEPS" ] && [ -n "${SWEEP_WAYPOINTS:-}" ] && args+=(--sweep-waypoints "$SWEEP_WAYPOINTS")
  [ -n "${BF16:-}" ] && args+=(--bf16 "$BF16")
  first=0
  printf '%q ' "$ECML" "${args[@]}" >> "$OUT/commands.txt"; echo >> "$OUT/commands.txt"
  echo "== [$(date +%T), ${SECONDS}s] $place"
  "$ECML" "${args[@]}" > "$OUT/$place.log"
done
python3 - "$OUT" "$SECONDS" $PLACES <<'PY'
import csv, sys
out, seconds, places = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
cols = ["method", "waypoints", "error px (mean / median / std)", "within 5 px", "within 10 px",
        "e_theta deg (mean / median / std)", "random px", "fixes conf >= 0.5", "of them within 10 px"]
lines = ["# Table I on the held-out places (`scripts/eval_heldout.sh`)", "",
         "Each place: `ecml eval` with the paper's protocol (192-px maps, vehicle at a random offset, compass ±10 deg); "
         "errors in pixels of 1.83 m. Methods without a model are listed with the reason. Speed per place: OUT/PLACE/speed.md.", ""]
for place in places:
    rows = list(csv.DictReader(open(f"{out}/{place}/table.csv")))
    lines += [f"## {place}", "", "| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for r in rows:
        if r["waypoints"] == "0":
            lines.append(f"| {r['method']} | 0 | {r['skipped']} |" + " - |" * (len(cols) - 3))
        else:
            lines.append("| " + " | ".join(r[c] for c in cols) + " |")
    lines.append("")
    import glob, os
    for sweep in sorted(glob.glob(f"{out}/{place}/sweeps/*.csv")):
        rows = list(csv.reader(open(sweep)))
        lines += [f"Sweep `{os.path.basename(sweep)[:-4]}` on {place} (`{place}/sweeps/`, figure in `{place}/figures/`):", "",
                  "| " + " | ".join(rows[0]) + " |", "|" + " --- |" * len(rows[0])]
        lines += ["| " + " | ".join(r) + " |" for r in rows[1:]] + [""]
lines += [f"Wall time: {seconds} s.", "", "## Commands", "", "```sh", open(f"{out}/commands.txt").read().rstrip(), "```", ""]
open(f"{out}/table.md", "w").write("\n".join(lines))
print("\n".join(lines))
PY
