#!/usr/bin/env bash
# Adaptation on the fields fold of configs/protocols/landuse-folds.yaml (the fold with the most
# open ground): the fold's geometry-recipe model (trained without the fields band,
# experiments/2026-12-22-river-geometry-adapt, 33.93 px zero-shot) fine-tuned on the fold's
# adaptation drives (other drives of the fields band with the training sensor, another seed) for
# 10, 30 and 60 cumulative minutes of one CPU thread, each evaluated on the band and on the real route.
#
# The recipe is configs/siamese-geometry-finetune.yaml (the finetune recipe with the geometry head
# and its loss kept: the starting model has the head).
# Run from a frozen copy, from the repository root:
#   cp experiments/2026-12-22-fields-adapt/run.sh /tmp/fa.sh && /tmp/fa.sh STEP
# STEP: adapt [CUMULATIVE MINUTES..., default 10 30 60] | eval NAME MODEL [more ecml eval flags]
set -euo pipefail
ECML=${ECML:-build/ecml}
P=configs/protocols/landuse-folds.yaml
OUT=${OUT:-out/fields-adapt}
INIT=${INIT:-out/river-geometry-adapt/fields-geometry/model.ecml}
mkdir -p "$OUT"
case "$1" in
  adapt)
    shift
    minutes=("$@")
    [ ${#minutes[@]} -eq 0 ] && minutes=(10 30 60)
    prev=0
    [ -f "$OUT/fields-adapt/prev_minutes" ] && prev=$(cat "$OUT/fields-adapt/prev_minutes")
    for total in "${minutes[@]}"; do
      [ "$total" -le "$prev" ] && continue
      start=(--init-from "$INIT")
      [ "$prev" -gt 0 ] && start=(--resume)
      "$ECML" train --protocol "$P" --fold fields --adapt --config configs/siamese-geometry-finetune.yaml "${start[@]}" \
        --threads 1 --time-limit-min $((total - prev)) --no-progress --out "$OUT/fields-adapt"
      cp "$OUT/fields-adapt/model.ecml" "$OUT/fields-adapt-${total}min.ecml"
      prev=$total
      echo "$prev" > "$OUT/fields-adapt/prev_minutes"
    done ;;
  eval)
    name=$2 model=$3
    shift 3
    "$ECML" eval --protocol "$P" --folds fields,real-route --methods default,random \
      --fold-model "fields:default=$model" --fold-model "real-route:default=$model" \
      --threads 1 --no-progress --report "$OUT/eval-$name" "$@" ;;
  *) echo "usage: $0 adapt [MINUTES...] | eval NAME MODEL [FLAGS]" >&2; exit 2 ;;
esac
