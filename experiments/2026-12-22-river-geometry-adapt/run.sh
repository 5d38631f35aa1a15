#!/usr/bin/env bash
# The river fold of configs/protocols/landuse-folds.yaml (the worst land-use fold of the siamese
# recipe): the recipe (configs/siamese-cpu-budget.yaml) against the same recipe with the geometry
# loss (configs/siamese-geometry.yaml), both trained without the river band, zero-shot; then the
# plain fold model adapted on the fold's adaptation drives (other drives of the river band with
# the training sensor) for 10, 30 and 60 minutes of one CPU thread, each evaluated on the band
# and on the real route.
#
# Run from a frozen copy, from the repository root:
#   cp experiments/2026-12-22-river-geometry-adapt/run.sh /tmp/rga.sh && /tmp/rga.sh STEP
# STEP: plain | geometry | fields-geometry | eval-fields NAME MODEL [FLAGS] | adapt [CUMULATIVE MINUTES..., default 10 30 60] |
#       eval NAME MODEL [more ecml eval flags, e.g. --map-standardize]
set -euo pipefail
ECML=${ECML:-build/ecml}
P=configs/protocols/landuse-folds.yaml
OUT=${OUT:-out/river-geometry-adapt}
mkdir -p "$OUT"
case "$1" in
  plain | geometry)
    config=configs/siamese-cpu-budget.yaml
    [ "$1" = geometry ] && config=configs/siamese-geometry.yaml
    "$ECML" train --protocol "$P" --fold river --config "$config" --steps 4793 --threads 1 --no-progress \
      --out "$OUT/river-$1" ;;
  fields-geometry)
    # The other land-use test fold with the geometry recipe, cut at an hour of one thread (the
    # fields fold's plain recipe: 35.29 px, experiments/INDEX.md, landuse-recipe-cv).
    "$ECML" train --protocol "$P" --fold fields --config configs/siamese-geometry.yaml --steps 4793 --threads 1 \
      --time-limit-min 60 --no-progress --out "$OUT/fields-geometry" ;;
  eval-fields)
    name=$2 model=$3
    shift 3
    "$ECML" eval --protocol "$P" --folds fields --methods default,random --fold-model "fields:default=$model" \
      --threads 1 --no-progress --report "$OUT/eval-fields-$name" "$@" ;;
  adapt)
    # Cumulative CPU-minutes of fine-tuning: each leg resumes the last and stops at its limit.
    shift
    minutes=("$@")
    [ ${#minutes[@]} -eq 0 ] && minutes=(10 30 60)
    prev=0
    [ -f "$OUT/river-adapt/prev_minutes" ] && prev=$(cat "$OUT/river-adapt/prev_minutes")
    for total in "${minutes[@]}"; do
      [ "$total" -le "$prev" ] && continue
      start=(--init-from "$OUT/river-plain/model.ecml")
      [ "$prev" -gt 0 ] && start=(--resume)
      "$ECML" train --protocol "$P" --fold river --adapt --config configs/siamese-finetune.yaml "${start[@]}" \
        --threads 1 --time-limit-min $((total - prev)) --no-progress --out "$OUT/river-adapt"
      cp "$OUT/river-adapt/model.ecml" "$OUT/river-adapt-${total}min.ecml"
      prev=$total
      echo "$prev" > "$OUT/river-adapt/prev_minutes"
    done ;;
  eval)
    name=$2 model=$3
    shift 3
    # The real route too: no model of this experiment saw it (nor anything of Massachusetts).
    "$ECML" eval --protocol "$P" --folds river,real-route --methods default,random \
      --fold-model "river:default=$model" --fold-model "real-route:default=$model" \
      --threads 1 --no-progress --report "$OUT/eval-$name" "$@" ;;
  *) echo "usage: $0 plain | geometry | adapt | eval NAME MODEL [FLAGS]" >&2; exit 2 ;;
esac
