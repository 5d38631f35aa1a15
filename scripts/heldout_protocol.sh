#!/usr/bin/env bash
# The strict held-out protocol: train and test on disjoint places, with a different test sensor,
# and report the paper's numbers on each held-out place.
#   1. data (deterministic, into DATA):
#      - autzen-west split north/south: the test part is the north 420 m (full width), then a
#        GAP_M (>= 200 m) gap, then the training part down to the south edge. Every raster is
#        physically cropped with gdal_translate -projwin into DATA/autzen-{train,test}-world/, so
#        training never reads a pixel of the gap or the test part (not as a tile, a negative or
#        for normalisation statistics): the training folders hold nothing else.
#      - procedural worlds held out by kind and seed: training on suburb, town, forest and desert
#        (seeds 21..25); test on industrial (seed 101) and a suburb (seed 102), seeds no training
#        run of this script or of scripts/train_shipped_model.sh (11..17) uses.
#      - sensors: training scans 32 beams at 0.35 deg, +10.67..-30.67 deg (HDL-32E-like), 1.73 m
#        high (TRAIN_SENSOR=fixed) or a sensor drawn per frame by `ecml simulate --randomize-sensor`
#        (TRAIN_SENSOR=random: 16-128 beams, 1.4-2.4 m, occluded sectors, ...), or both (TRAIN_SENSOR=both:
#        every training place twice, once per sensor, in two folders); test scans always
#        64 beams at 0.17 deg, +2..-24.8 deg (HDL-64E-like), 2.03 m high.
#   2. training (only with TRAIN=1): `ecml train` MODEL on the training folders only, for
#      TIME_LIMIT_MIN minutes into RUN (re-running continues with --resume).
#   3. evaluation on each held-out place under the paper protocol: WAYPOINTS (>= 30) waypoints,
#      192-px maps with the vehicle at a random offset, compass ±10 deg, the model's default
#      search (VAL_SEARCH: two-stage for the CCT and CNN, exhaustive for the dense siamese and rsl); OUT/PLACE.json per place, OUT/table.md and OUT/table.csv (e_x, e_y, e_theta, mean
#      and median error, share within 5 and 10 px, the random baseline of the same maps, the
#      confidence calibration: share of fixes with confidence >= 0.5 within 10 px), and
#      OUT/commands.txt with the exact commands.
#
# Usage: scripts/heldout_protocol.sh            (from anywhere, after `make build`)
#   TRAIN=1 MODEL=ecml-cnn TIME_LIMIT_MIN=30 scripts/heldout_protocol.sh   train, then evaluate
#   MODEL=ecml-cnn WAYPOINTS=3 scripts/heldout_protocol.sh                  quick check, shipped model
# Environment: ECML (binary, default build/ecml), ECML_SHARED (default ../shared), DATA (default
# /tmp/ecml-heldout-data), MODEL (ecml-ct | ecml-cnn | siamese | rsl | classifier; default ecml-ct), CONFIG (default
# configs/MODEL-cpu-budget.yaml when it exists), TRAIN (0/1, default 0), TIME_LIMIT_MIN (default 45),
# RUN (default out/heldout-run-MODEL), MODEL_FILE (evaluated model: RUN/model.ecml after training,
# else models/MODEL.ecml or models/baselines/MODEL.ecml), VAL_SEARCH (two-stage; exhaustive for siamese; cascade with PROPOSAL_MODEL, a
# dense .ecml that proposes for MODEL_FILE, pooled with PROPOSAL_WITH's dense models, space-separated, each at
# PROPOSAL_TURNS views, default 1; the default pair: PROPOSAL_MODEL=models/siamese.ecml
# PROPOSAL_WITH=models/siamese-context96-v2.ecml PROPOSAL_TURNS=2; POOL_WEIGHT: the refined energies pooled with
# the proposals', `--proposal-pool-weight`, default 0; CASCADE_POSE: refined | proposal, `--cascade-pose`, default refined; POOL_WEIGHT 0 and refined are the
# learning curve's settings, ecml's own defaults are 1 and proposal), RESUME_CKPT (TRAIN=1: continue from this checkpoint when RUN has
# none, e.g. models/checkpoints/siamese.ckpt), INIT_FROM (TRAIN=1: else start from this model file's weights with a fresh
# optimiser, e.g. models/siamese.ecml when its checkpoint is of an earlier step), DATA_ONLY (1: only write the data), TRAIN_SENSOR (fixed | random | both, default fixed), WAYPOINTS (default 30), BF16 (bf16 search, default true), THREADS
# (default 2), OUT (default out/heldout-MODEL), PLACES (default "autzen-test industrial-test
# suburb-test"), EXTRA_SEEDS (TRAIN=1: N more procedural training worlds of each training kind, suburb,
# town and forest, seeds 201.., 2 drives of 90 frames each; default 0: more places, never a test seed or kind),
# ENSEMBLE_WITH (model files pooled with MODEL_FILE's energies in the evaluation, space-separated:
# `ecml train --evaluate-only --ensemble-with`; default none), TURNS (1, 2 or 4: each model also
# scores the map and scan turned by quarter turns, `--val-test-time-turns`; default 1), MIRROR (true:
# and mirrored, `--val-test-time-mirror`; default false), TEMPLATE_TURN_DEG (dense models: each heading
# scored from the BEV at the nearest multiple of twice this angle, its lidar template turned,
# `--val-template-turn-deg`; default 0, exact), CURVE (a CSV file: append one row per place
# with RUN's cumulative step and training hours and the search, a point of the learning curve; default none;
# CURVE_STEP: the evaluated model's step when it is not the log's last, e.g. a kept earlier model;
# CURVE_HOURS: its cumulative hours when the log holds no line of that step), TABLE_ONLY (1: no evaluation;
# the table and the curve rows from OUT's per-place JSON files of an earlier run), TRAIN_ARGS (TRAIN=1: more
# `ecml train` flags, space-separated, e.g. "--steps 6000 --lr-schedule cosine --lr-min 0.00005").
# Cost on the 2-core CPU: test data about 2 min, training data about 2 min (TRAIN=1 only);
# ECML-CNN bf16 about 15 s per waypoint; ECML-CT's two-stage search about 50 s per waypoint in bf16
# on one thread of an AMD EPYC Zen 5 (experiments/older-heldout-protocol/ecml-ct-heldout-s15.heldout), about 4 min in fp32 on
# two threads of an AVX2-only EPYC (`ecml bench`: BF16=true runs fp32 with a warning
# where bf16 is not native). 30 waypoints on three places: 75 min to 6 hours; use a smaller
# WAYPOINTS for a quick check, not for a result.
# models/baselines/ecml-cnn.ecml and experiments/superseded-models/ecml-ct-dev-recipe.ecml were trained by scripts/train_shipped_model.sh
# on all of autzen-west outside its development region (which overlaps the test part here, but not
# all of it) and on industrial and suburb worlds of other seeds: their numbers here are not held out
# in the strict sense. Only a model trained with TRAIN=1 gives the strict protocol: the shipped
# models/siamese.ecml and models/ecml-ct.ecml (step 6,000 of the run whose latest
# checkpoint is models/checkpoints/ecml-ct-heldout.ckpt, its model experiments/superseded-models/ecml-ct-heldout.ecml).
set -euo pipefail
cd "$(dirname "$0")/.."

ECML=${ECML:-build/ecml}
SHARED=${ECML_SHARED:-../shared}
DATA=${DATA:-/tmp/ecml-heldout-data}
MODEL=${MODEL:-ecml-ct}
CONFIG=${CONFIG:-configs/$MODEL-cpu-budget.yaml}
TRAIN=${TRAIN:-0}
TIME_LIMIT_MIN=${TIME_LIMIT_MIN:-45}
RUN=${RUN:-out/heldout-run-$MODEL}
WAYPOINTS=${WAYPOINTS:-30}
TRAIN_SENSOR=${TRAIN_SENSOR:-fixed}
# The default search of each model: a dense model scores every pose at once (exhaustive).
[ "$MODEL" = siamese ] || [ "$MODEL" = rsl ] && VAL_SEARCH=${VAL_SEARCH:-exhaustive}
VAL_SEARCH=${VAL_SEARCH:-two-stage}
PROPOSAL_MODEL=${PROPOSAL_MODEL:-}
PROPOSAL_ARGS=()
if [ "$VAL_SEARCH" = cascade ]; then
  [ -f "$PROPOSAL_MODEL" ] || { echo "error: VAL_SEARCH=cascade needs PROPOSAL_MODEL (a dense .ecml), got '$PROPOSAL_MODEL'"; exit 1; }
  PROPOSAL_ARGS=(--proposal-model "$PROPOSAL_MODEL" --proposal-test-time-turns "${PROPOSAL_TURNS:-1}"
                 --proposal-pool-weight "${POOL_WEIGHT:-0}" --cascade-pose "${CASCADE_POSE:-refined}")
  for f in ${PROPOSAL_WITH:-}; do
    [ -f "$f" ] || { echo "error: PROPOSAL_WITH: $f not found"; exit 1; }
    PROPOSAL_ARGS+=(--proposal-ensemble-with "$f")
  done
fi
ENSEMBLE_ARGS=(--val-test-time-turns "${TURNS:-1}" --val-test-time-mirror "${MIRROR:-false}"
               --val-template-turn-deg "${TEMPLATE_TURN_DEG:-0}")
for f in ${ENSEMBLE_WITH:-}; do
  [ -f "$f" ] || { echo "error: ENSEMBLE_WITH: $f not found"; exit 1; }
  ENSEMBLE_ARGS+=(--ensemble-with "$f")
done
BF16=${BF16:-true}
THREADS=${THREADS:-2}
OUT=${OUT:-out/heldout-$MODEL}
PLACES=${PLACES:-"autzen-test industrial-test suburb-test"}
AUTZEN="$SHARED/data/autzen-west"
RASTERS=(dsm.tif dtm.tif intensity.tif density.tif ortho.tif)
TEST_HEIGHT_M=420  # the test part: the north 420 m of autzen-west
GAP_M=202          # between the test part and the training part (>= 200 m)
TRAIN_LIDAR=(--beams 32 --azimuth-step-deg 0.35 --max-elevation-deg 10.67 --min-elevation-deg -30.67
             --sensor-height-m 1.73 --spacing-m 3 --quiet)
RANDOM_LIDAR=(--randomize-sensor --spacing-m 3 --quiet)
ALSO_RANDOM=0
case "$TRAIN_SENSOR" in
  fixed) SUFFIX="" ;;
  random) SUFFIX="-rsensor"; TRAIN_LIDAR=("${RANDOM_LIDAR[@]}") ;;
  both) SUFFIX=""; ALSO_RANDOM=1 ;;
  *) echo "error: TRAIN_SENSOR=$TRAIN_SENSOR: use fixed, random or both"; exit 1 ;;
esac
TEST_LIDAR=(--beams 64 --azimuth-step-deg 0.17 --max-elevation-deg 2 --min-elevation-deg -24.8
            --sensor-height-m 2.03 --spacing-m 5 --quiet)

[ -x "$ECML" ] || { echo "error: $ECML not found; build it first (make build)"; exit 1; }
[ -d "$AUTZEN" ] || { echo "error: $AUTZEN not found (set ECML_SHARED)"; exit 1; }
[ "$GAP_M" -ge 200 ] || { echo "error: GAP_M=$GAP_M: the protocol needs a gap of at least 200 m"; exit 1; }
mkdir -p "$DATA" "$OUT"
: > "$OUT/commands.txt"
SECONDS=0

log() { echo "== [$(date +%T), ${SECONDS}s] $*"; }
record() {  # record CMD...: appends the command to OUT/commands.txt
  printf '%q ' "$@" >> "$OUT/commands.txt"
  echo >> "$OUT/commands.txt"
}
run() { record "$@"; "$@"; }

# 1a. autzen-west split: test part, gap, training part (CRS metres, pixel-aligned crops).
read -r WEST NORTH EAST SOUTH < <(gdalinfo -json "$AUTZEN/dsm.tif" | python3 -c '
import json, sys
info = json.load(sys.stdin)
gt, (w, h) = info["geoTransform"], info["size"]
print(gt[0], gt[3], gt[0] + w * gt[1], gt[3] + h * gt[5])')
TEST_SOUTH=$(python3 -c "print($NORTH - $TEST_HEIGHT_M)")
TRAIN_NORTH=$(python3 -c "print($NORTH - $TEST_HEIGHT_M - $GAP_M)")

crop_world() {  # crop_world NAME NORTH SOUTH: every raster of autzen-west cut to N SOUTH..NORTH
  local dir="$DATA/$1" f
  local done=0
  [ -f "$dir/.complete" ] && done=1 && echo "   $dir: already cropped"
  [ "$done" = 1 ] || { log "crop autzen-west N $3..$2 into $dir"; rm -rf "$dir"; mkdir -p "$dir"; }
  for f in "${RASTERS[@]}"; do
    local cmd=(gdal_translate -q -projwin "$WEST" "$2" "$EAST" "$3" -co COMPRESS=DEFLATE -co TILED=YES
               "$AUTZEN/$f" "$dir/$f")
    if [ "$done" = 1 ]; then record "${cmd[@]}"; else run "${cmd[@]}"; fi
  done
  touch "$dir/.complete"
}
crop_world autzen-test-world "$NORTH" "$TEST_SOUTH"
crop_world autzen-train-world "$TRAIN_NORTH" "$SOUTH"
# The crops as written: the gap between the training part's north edge and the test part's south edge.
python3 - "$DATA/autzen-train-world" "$DATA/autzen-test-world" "${RASTERS[@]}" <<'EOF'
import json, subprocess, sys
train_dir, test_dir, names = sys.argv[1], sys.argv[2], sys.argv[3:]
def edges(path):
    info = json.loads(subprocess.check_output(["gdalinfo", "-json", path]))
    gt, (w, h) = info["geoTransform"], info["size"]
    return gt[3], gt[3] + h * gt[5], w, h
for name in names:
    train_n, train_s, tw, th = edges(f"{train_dir}/{name}")
    test_n, test_s, ew, eh = edges(f"{test_dir}/{name}")
    gap = test_s - train_n
    print(f"   {name}: test N {test_s:.1f}..{test_n:.1f} ({ew} x {eh} px), "
          f"train N {train_s:.1f}..{train_n:.1f} ({tw} x {th} px), gap {gap:.1f} m")
    if gap < 200:
        sys.exit(f"error: {name}: the gap is {gap:.1f} m, the protocol needs at least 200 m")
EOF

simulate() {  # simulate NAME ARGS...: skipped when DATA/NAME is complete
  local name=$1; shift
  if [ -f "$DATA/$name/simulation.json" ]; then
    echo "   $DATA/$name: already simulated"
    record "$ECML" simulate --out "$DATA/$name" "$@"
  else
    log "simulate $name"
    run "$ECML" simulate --out "$DATA/$name" "$@"
  fi
}

# 1b. Test places: test sensor, unseen places and seeds.
simulate autzen-test --world "raster:$DATA/autzen-test-world" --seed 31 --drives 40 --frames 30 "${TEST_LIDAR[@]}"
simulate industrial-test --world procedural:industrial --seed 101 --drives 4 --frames 60 "${TEST_LIDAR[@]}"
simulate suburb-test --world procedural:suburb --seed 102 --drives 4 --frames 60 "${TEST_LIDAR[@]}"

# DATA_ONLY=1: stop here (scripts/eval_heldout.sh evaluates every method on these places).
if [ "${DATA_ONLY:-0}" = 1 ]; then log "data ready in $DATA"; exit 0; fi

# 2. Training on the training places only (TRAIN=1).
if [ "$TRAIN" = 1 ]; then
  TRAIN_PLACES=()
  train_place() {  # train_place NAME ARGS...: simulated with the training sensor (and a random one)
    local name=$1; shift
    simulate "$name$SUFFIX" "$@" "${TRAIN_LIDAR[@]}"
    TRAIN_PLACES+=("$name$SUFFIX")
    if [ "$ALSO_RANDOM" = 1 ]; then  # the same place and routes, scanned by a sensor drawn per frame
      simulate "$name-rsensor" "$@" "${RANDOM_LIDAR[@]}"
      TRAIN_PLACES+=("$name-rsensor")
    fi
  }
  train_place autzen-train --world "raster:$DATA/autzen-train-world" --seed 21 --drives 30 --frames 50
  train_place suburb-train --world procedural:suburb --seed 22 --drives 2 --frames 90
  train_place town-train --world procedural:town --seed 23 --drives 2 --frames 90
  train_place forest-train --world procedural:forest --seed 24 --drives 2 --frames 90
  train_place desert-train --world procedural:desert --seed 25 --drives 2 --frames 90
  for ((i = 1; i <= ${EXTRA_SEEDS:-0}; i++)); do
    offset=0
    for kind in suburb town forest; do
      offset=$((offset + 1))
      seed=$((200 + 3 * (i - 1) + offset))
      train_place "$kind-train-$seed" --world "procedural:$kind" --seed "$seed" --drives 2 --frames 90
    done
  done
  TRAIN_DATA=()
  for d in "${TRAIN_PLACES[@]}"; do TRAIN_DATA+=(--data "$DATA/$d"); done
  CONFIG_ARGS=()
  [ -f "$CONFIG" ] && CONFIG_ARGS=(--config "$CONFIG")
  RESUME=()
  mkdir -p "$RUN"
  # Training accumulates across sessions: a fresh RUN starts from the kept checkpoint when asked
  # (RESUME_CKPT=models/checkpoints/MODEL.ckpt), the data being regenerated deterministically above.
  if [ -n "${RESUME_CKPT:-}" ] && ! ls "$RUN"/ckpt_*.ckpt >/dev/null 2>&1; then
    [ -f "$RESUME_CKPT" ] || { echo "error: RESUME_CKPT=$RESUME_CKPT not found"; exit 1; }
    cp "$RESUME_CKPT" "$RUN/ckpt_00000000.ckpt"
  fi
  ls "$RUN"/ckpt_*.ckpt >/dev/null 2>&1 && RESUME=(--resume)
  # ... or from a kept model file (INIT_FROM=models/MODEL.ecml: its weights, a fresh optimiser).
  if [ -n "${INIT_FROM:-}" ] && [ ${#RESUME[@]} = 0 ]; then
    [ -f "$INIT_FROM" ] || { echo "error: INIT_FROM=$INIT_FROM not found"; exit 1; }
    RESUME=(--init-from "$INIT_FROM")
  fi
  log "train $MODEL into $RUN for $TIME_LIMIT_MIN min (${CONFIG_ARGS[*]:-default config} ${RESUME[*]:-})"
  run "$ECML" train "${CONFIG_ARGS[@]}" "${TRAIN_DATA[@]}" --out "$RUN" --model "$MODEL" --threads "$THREADS" \
    --time-limit-min "$TIME_LIMIT_MIN" "${RESUME[@]}" ${TRAIN_ARGS:-} --no-progress
  # model.ecml carries the fitted posterior temperature; best.ecml when the run did not finish.
  DEFAULT_MODEL_FILE="$RUN/model.ecml"
  [ -f "$DEFAULT_MODEL_FILE" ] || DEFAULT_MODEL_FILE="$RUN/best.ecml"
else
  DEFAULT_MODEL_FILE="models/$MODEL.ecml"  # a baseline's is in models/baselines/
  [ -f "$DEFAULT_MODEL_FILE" ] || DEFAULT_MODEL_FILE="models/baselines/$MODEL.ecml"
fi
MODEL_FILE=${MODEL_FILE:-$DEFAULT_MODEL_FILE}
[ -f "$MODEL_FILE" ] || { echo "error: model file $MODEL_FILE not found"; exit 1; }

# 3. The paper protocol on each held-out place.
for place in $PLACES; do
  if [ "${TABLE_ONLY:-0}" = 1 ]; then
    [ -f "$OUT/$place.json" ] || { echo "error: TABLE_ONLY=1: $OUT/$place.json not found"; exit 1; }
    continue
  fi
  log "evaluate $MODEL_FILE on $place ($WAYPOINTS waypoints)"
  run "$ECML" train --evaluate-only "$MODEL_FILE" --data "$DATA/$place" --waypoints "$WAYPOINTS" \
    --val-map-px 192 --val-heading-noise-deg 10 --val-search "$VAL_SEARCH" "${PROPOSAL_ARGS[@]}" "${ENSEMBLE_ARGS[@]}" --bf16 "$BF16" --threads "$THREADS" --no-progress \
    --evaluate-json "$OUT/$place.json"
done

log "table: $OUT/table.md, $OUT/table.csv"
python3 - "$OUT" "$MODEL_FILE" "$WAYPOINTS" $PLACES <<'EOF'
import csv, json, sys
out, model_file, asked, places = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
columns = ["place", "waypoints", "mean e_x px", "mean e_y px", "mean px", "mean m", "median px",
           "within 5 px", "within 10 px", "e_theta mean deg", "e_theta median deg", "random px",
           "mean confidence", "fixes conf >= 0.5", "of them within 10 px", "s / query"]
pct = lambda v: "-" if v is None else f"{100 * v:.0f}%"
rows, notes = [], []
for place in places:
    r = json.load(open(f"{out}/{place}.json"))
    rows.append([place, r["waypoints"], f'{r["mean_error_x_px"]:.2f}', f'{r["mean_error_y_px"]:.2f}',
                 f'{r["mean_error_px"]:.2f}', f'{r["mean_error_m"]:.1f}', f'{r["median_error_px"]:.2f}',
                 pct(r["within_5_px"]), pct(r["within_10_px"]), f'{r["mean_error_deg"]:.2f}',
                 f'{r["median_error_deg"]:.2f}', f'{r["mean_random_error_px"]:.2f}', f'{r["mean_confidence"]:.3f}',
                 r["confident_count"], pct(r["confident_within_10_px"]), f'{r["median_seconds_per_query"]:.1f}'])
    if r["waypoints"] < asked:
        notes.append(f"{place}: only {r['waypoints']} of {asked} waypoints have a whole 192-px map around them.")
    if r["waypoints"] < 30:
        notes.append(f"{place}: {r['waypoints']} waypoints, fewer than the protocol's 30: a quick check, not a result.")
with open(f"{out}/table.csv", "w", newline="") as f:
    csv.writer(f).writerows([columns] + rows)
r0 = json.load(open(f"{out}/{places[0]}.json"))
with open(f"{out}/table.md", "w") as f:
    f.write(f"# Held-out protocol: {model_file}\n\n")
    f.write(f"{r0['map_px']}-px maps (1.83 m/px) with the vehicle at a random offset, compass ±{r0['heading_noise_deg']:.0f} deg, "
            f"{r0['search']} search, bf16 {str(r0['bf16']).lower()}, posterior temperature {r0['temperature']:.4g}. "
            "Errors in map pixels (1.83 m); e_x east, e_y south (absolute); random: the mean error of a uniformly "
            "random position on the same maps; calibration: the fixes with confidence >= 0.5 and the share of them "
            "within 10 px; s / query: median wall time of one search.\n\n")
    f.write("| " + " | ".join(columns) + " |\n|" + " --- |" * len(columns) + "\n")
    for row in rows:
        f.write("| " + " | ".join(str(v) for v in row) + " |\n")
    for n in notes:
        f.write(f"\n{n}\n")
    f.write("\n## Commands\n\n```sh\n" + open(f"{out}/commands.txt").read() + "```\n")
print(open(f"{out}/table.md").read())
EOF

# A learning curve (CURVE=FILE, with TRAIN=1): one row per place appended to FILE, with the
# run's cumulative step and training hours (its log's last step line, across every resume).
if [ -n "${CURVE:-}" ]; then
  [ -f "$RUN/train_log.jsonl" ] || { echo "error: CURVE needs a training log, $RUN/train_log.jsonl not found"; exit 1; }
  python3 - "$CURVE" "$RUN/train_log.jsonl" "$OUT/table.csv" "$MODEL_FILE" "$VAL_SEARCH${PROPOSAL_MODEL:+ (proposals: $PROPOSAL_MODEL${PROPOSAL_WITH:+ + $PROPOSAL_WITH}, views each: ${PROPOSAL_TURNS:-1})}" "${CURVE_STEP:-}" "${CURVE_HOURS:-}" <<'EOF'
import csv, json, os, sys
curve, log_path, table, model_file, search, want, hours = sys.argv[1:8]
last = None
for line in open(log_path):
    line = line.strip()
    if line and '"type":"step"' in line.replace(" ", ""):
        step = json.loads(line)
        if not want or step["step"] == int(want):
            last = step
if hours:  # the hours given (a step whose line the log no longer holds)
    if not want:
        sys.exit("error: CURVE_HOURS needs CURVE_STEP")
    last = {"step": int(want), "elapsed_s": float(hours) * 3600}
if last is None:
    sys.exit(f"error: no step line{' of step ' + want if want else ''} in {log_path} (CURVE_HOURS gives the hours)")
rows = list(csv.DictReader(open(table)))
new = not os.path.exists(curve)
with open(curve, "a", newline="") as f:
    w = csv.writer(f)
    if new:
        w.writerow(["step", "train_hours", "model", "place", "waypoints", "mean px", "median px", "within 5 px",
                    "within 10 px", "e_theta mean deg", "random px", "fixes conf >= 0.5", "of them within 10 px",
                    "search"])
    for r in rows:
        w.writerow([last["step"], f'{last["elapsed_s"] / 3600:.2f}', model_file, r["place"], r["waypoints"],
                    r["mean px"], r["median px"], r["within 5 px"], r["within 10 px"], r["e_theta mean deg"],
                    r["random px"], r["fixes conf >= 0.5"], r["of them within 10 px"], search])
print(f"learning curve: {len(rows)} rows at step {last['step']} appended to {curve}")
EOF
fi
log "done"
