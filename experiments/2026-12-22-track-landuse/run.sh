#!/usr/bin/env bash
# Tracked against one-shot on the land-use folds of configs/protocols/landuse-folds.yaml: the first
# drives of each fold's test place (the 64-beam test sensor, 30 frames 5 m apart) tracked by
# `ecml track --one-shot` (the one-shot search of every frame beside the filter's), with the model
# each fold may use: the shipped default on the validation folds (stadium, suburb-seed), the fold's
# geometry-recipe model (trained without the band, experiments/2026-12-22-river-geometry-adapt) on
# the test folds (fields, river).
#
# Run from a frozen copy, from the repository root (the places prepared by `ecml eval --protocol`):
#   cp experiments/2026-12-22-track-landuse/run.sh /tmp/tl.sh && /tmp/tl.sh run [DRIVES]
#   /tmp/tl.sh table      # the table of every fold from the runs' track.jsonl
# FOLDS (default: all four) picks folds, FLAGS adds `ecml track` flags (settings tried on the
# validation folds), ONE_SHOT=0 leaves out the one-shot searches, OUT names the runs' folder.
set -euo pipefail
ECML=${ECML:-build/ecml}
DATA=${DATA:-/tmp/ecml-protocol-data}
OUT=${OUT:-out/track-landuse}
MODELS=${MODELS:-out/river-geometry-adapt}
folds=(stadium:stadium-test: suburb-seed:suburb-test: fields:fields-test:$MODELS/fields-geometry/model.ecml
       river:river-test:$MODELS/river-geometry/model.ecml)
[ -n "${FOLDS:-}" ] && { keep=(); for f in "${folds[@]}"; do [[ ",$FOLDS," == *",${f%%:*},"* ]] && keep+=("$f"); done; folds=("${keep[@]}"); }
case "$1" in
  run)
    drives=${2:-6}
    for f in "${folds[@]}"; do
      IFS=: read -r fold place model <<< "$f"
      for ((d = 0; d < drives; d++)); do
        drive=$(printf "%s/%s/drive_%04d" "$DATA" "$place" "$d")
        out="$OUT/$fold/$(basename "$drive")"
        [ -d "$drive" ] || continue  # a place with fewer drives
        [ -f "$out/summary.json" ] && continue
        one_shot=--one-shot
        [ "${ONE_SHOT:-1}" = 0 ] && one_shot=
        "$ECML" track --drive "$drive" --map "$DATA/$place/map.tif" ${model:+--model "$model"} $one_shot ${FLAGS:-} \
          --threads "${THREADS:-1}" --no-progress --out "$out" > /dev/null
      done
    done ;;
  table)
    python3 - "$OUT" <<'PY'
import json, pathlib, sys
root = pathlib.Path(sys.argv[1])
print("| fold | drives | frames (10+) | one-shot mean / median px | one-shot within 5 px | tracked mean / median px | tracked within 5 px | tracked where one-shot median within 5 px | wrong (> 10 px) not reliable | good not reliable |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for fold in ["stadium", "suburb-seed", "fields", "river"]:
    runs = sorted((root / fold).glob("drive_*/track.jsonl"))
    if not runs: continue
    one, tr, tr_good_drives, wrong, wrong_flag, good, good_flag = [], [], [], 0, 0, 0, 0
    for run in runs:
        frames = [json.loads(l) for l in open(run)]
        mpp = 1.83
        d_one, d_tr = [], []
        for f in frames[10:]:
            if "error_m" not in f: continue
            e = f["error_m"] / mpp
            d_tr.append(e)
            if "one_shot_error_m" in f: d_one.append(f["one_shot_error_m"] / mpp)
            if e > 10: wrong += 1; wrong_flag += not f["reliable"]
            else: good += 1; good_flag += not f["reliable"]
        one += d_one; tr += d_tr
        if d_one and sorted(d_one)[len(d_one) // 2] <= 5: tr_good_drives += d_tr
    med = lambda v: sorted(v)[len(v) // 2] if v else float("nan")
    share = lambda v: sum(x <= 5 for x in v) / len(v) if v else float("nan")
    mean = lambda v: sum(v) / len(v) if v else float("nan")
    print(f"| {fold} | {len(runs)} | {len(tr)} | {mean(one):.2f} / {med(one):.2f} | {100*share(one):.0f}% | "
          f"{mean(tr):.2f} / {med(tr):.2f} | {100*share(tr):.0f}% | "
          f"{100*share(tr_good_drives):.0f}% of {len(tr_good_drives)} | "
          f"{wrong_flag} of {wrong} | {good_flag} of {good} |")
PY
    ;;
  *) echo "usage: $0 run [DRIVES] | table" >&2; exit 2 ;;
esac
