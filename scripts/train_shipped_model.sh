#!/usr/bin/env bash
# Trains the development-region recipe of ECML-CNN and ECML-CT (models/baselines/ecml-cnn.ecml, experiments/superseded-models/ecml-ct-dev-recipe.ecml)
# with one command, in three stages. The shipped models/ecml-ct.ecml is the held-out
# protocol's run instead (its step 6,000; the run's latest checkpoint is models/checkpoints/ecml-ct-heldout.ckpt and experiments/superseded-models/ecml-ct-heldout.ecml;
# continue it with RESUME_CKPT=models/checkpoints/ecml-ct-heldout.ckpt
# TRAIN=1 MODEL=ecml-ct scripts/heldout_protocol.sh, the model notes in CHANGELOG.md), which generalizes to places no
# training data touched; this recipe reads all of autzen-west outside its old development region.
#   1. simulate KITTI raw drives with `ecml simulate`: five procedural worlds (two suburbs, town,
#      industrial, forest) and the real autzen-west rasters ($ECML_SHARED/data/autzen-west) with the
#      development test region kept out (routes never enter it);
#   2. train each model of MODELS with `ecml train` (configs/MODEL-cpu-budget.yaml) for
#      TIME_LIMIT_MIN minutes (re-running the script continues each run with --resume);
#   3. evaluate on drives simulated inside the development region under the paper protocol
#      (100 waypoints, 192-px map around each at a random offset, heading noise ±10 deg,
#      two-stage search) and write experiments/training-logs/MODEL.dev-eval.json.
#
# The development test region (EPSG:26910, metres): E 493962..494342, N 4878364..4878744
# (380 x 380 m, the north-west of autzen-west: the buildings, parking lots and trees west of the
# stadium, the main road and the field south of it).
#
# Usage: scripts/train_shipped_model.sh            (from the repository root, after `make build`)
# Environment: ECML (binary, default build/ecml), ECML_SHARED (default ../shared), DATA (simulated
# drives, default /tmp/ecml-shipped-data-v2: large, kept out of the repository), MODELS (default
# "ecml-cnn ecml-ct"; ecml-ct is installed as experiments/superseded-models/ecml-ct-dev-recipe.ecml), RUN_ROOT (training outputs RUN_ROOT/run-MODEL, default models),
# TIME_LIMIT_MIN (default 50; TIME_LIMIT_MIN_ecml_cnn / TIME_LIMIT_MIN_ecml_ct per model), THREADS (default 2), EVAL_WAYPOINTS
# (default 100; EVAL_WAYPOINTS_ecml_cnn / _ecml_ct per model) and EVAL_MAP_PX (default 192): the paper protocol; smaller values give a quicker,
# weaker check (a 192-px map is ~21,000 pose evaluations per waypoint: hours for 100 on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."

ECML=${ECML:-build/ecml}
SHARED=${ECML_SHARED:-../shared}
DATA=${DATA:-/tmp/ecml-shipped-data-v2}
RUN_ROOT=${RUN_ROOT:-models}
MODELS=${MODELS:-"ecml-cnn ecml-ct"}
TIME_LIMIT_MIN=${TIME_LIMIT_MIN:-50}
THREADS=${THREADS:-2}
EVAL_WAYPOINTS=${EVAL_WAYPOINTS:-100}
EVAL_MAP_PX=${EVAL_MAP_PX:-192}
AUTZEN="$SHARED/data/autzen-west"
# Development region and its complement in the autzen-west world (E 493961.8..494591.8, N 4877427.6..4878793.6).
DEV_ROI="493962,4878364,494342,4878744"
OUTSIDE_DEV=(--exclude-roi 494342,4877400,494600,4878800 --exclude-roi 493950,4877400,494342,4878364
             --exclude-roi 493950,4878744,494342,4878800)
LIDAR=(--beams 32 --azimuth-step-deg 0.35 --spacing-m 3 --quiet)

[ -x "$ECML" ] || { echo "error: $ECML not found; build it first (make build)"; exit 1; }
[ -d "$AUTZEN" ] || { echo "error: $AUTZEN not found (set ECML_SHARED)"; exit 1; }
mkdir -p "$DATA" "$RUN_ROOT"

simulate() {  # simulate NAME ARGS...: skipped when DATA/NAME is complete
  local name=$1; shift
  if [ ! -f "$DATA/$name/simulation.json" ]; then
    echo "== simulate $name"
    "$ECML" simulate --out "$DATA/$name" "${LIDAR[@]}" "$@"
  fi
}

# 1. Data.
simulate suburb --world procedural:suburb --seed 11 --drives 2 --frames 90
simulate town --world procedural:town --seed 12 --drives 2 --frames 90
simulate industrial --world procedural:industrial --seed 13 --drives 2 --frames 90
simulate autzen-train --world "raster:$AUTZEN" --seed 14 --drives 30 --frames 50 --exclude-roi "$DEV_ROI" --exclude-margin-m 10
simulate forest --world procedural:forest --seed 16 --drives 2 --frames 90
simulate suburb2 --world procedural:suburb --seed 17 --drives 2 --frames 90
simulate autzen-dev --world "raster:$AUTZEN" --seed 15 --drives 12 --frames 40 "${OUTSIDE_DEV[@]}"
TRAIN_DATA=()
for d in suburb town industrial autzen-train forest suburb2; do TRAIN_DATA+=(--data "$DATA/$d"); done

for model in $MODELS; do
  run="$RUN_ROOT/run-$model"
  mkdir -p "$run"
  # 2. Training (continues when a checkpoint exists).
  RESUME=()
  ls "$run"/ckpt_*.ckpt >/dev/null 2>&1 && RESUME=(--resume)
  limit_var="TIME_LIMIT_MIN_${model//-/_}"
  limit=${!limit_var:-$TIME_LIMIT_MIN}
  echo "== train $model into $run ($limit min)"
  "$ECML" train --config "configs/$model-cpu-budget.yaml" "${TRAIN_DATA[@]}" \
    --out "$run" --model "$model" --threads "$THREADS" --time-limit-min "$limit" "${RESUME[@]}" --no-progress
  # The final model: it carries the fitted posterior temperature (best.ecml is chosen on a few
  # validation frames, too noisy to pick by, and keeps the default temperature).
  MODEL="$run/model.ecml"
  [ -f "$MODEL" ] || MODEL="$run/best.ecml"
  name=$model
  [ "$model" = ecml-ct ] && name=ecml-ct-dev-recipe
  out=models/baselines  # ECML-CT's is an earlier recipe, kept with the superseded models
  [ "$model" = ecml-ct ] && out=experiments/superseded-models
  cp "$MODEL" "$out/$name.ecml"
  cp "$run/train_log.jsonl" "experiments/training-logs/$name.train_log.jsonl"

  # 3. Development-region evaluation, paper protocol.
  echo "== evaluate $out/$name.ecml on the development region"
  waypoints_var="EVAL_WAYPOINTS_${model//-/_}"
  waypoints=${!waypoints_var:-$EVAL_WAYPOINTS}
  "$ECML" train --evaluate-only "$out/$name.ecml" --data "$DATA/autzen-dev" --waypoints "$waypoints" \
    --val-map-px "$EVAL_MAP_PX" --val-heading-noise-deg 10 --val-search two-stage --threads "$THREADS" --bf16 true --no-progress \
    --evaluate-json "experiments/training-logs/$name.dev-eval.json"
done
echo "== done: $MODELS (ecml-cnn in models/baselines, ecml-ct as experiments/superseded-models/ecml-ct-dev-recipe), their logs and .dev-eval.json in experiments/training-logs"
