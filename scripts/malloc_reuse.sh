#!/usr/bin/env bash
# What KeepFreedMemoryForReuse (src/ecml/core/cpu.h) buys: the same short training run with glibc's
# malloc defaults (ECML_MALLOC_DEFAULT=1: every block over 32 MB its own mmap, its pages faulted
# in anew each step) and with ecml's setting (large freed blocks kept for reuse).
# Usage: scripts/malloc_reuse.sh   (after `make build` and DATA_ONLY=1 TRAIN=1 scripts/heldout_protocol.sh)
# Environment: ECML (default build/ecml), DATA (default /tmp/ecml-heldout-data), STEPS (default 6),
# BEV_PX (default 128: the siamese with a 128-px BEV around 64-px tiles; 0 for tile-sized BEVs).
set -euo pipefail
cd "$(dirname "$0")/.."
ECML=${ECML:-build/ecml}
DATA=${DATA:-/tmp/ecml-heldout-data}
STEPS=${STEPS:-6}
BEV_PX=${BEV_PX:-128}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
for mode in default reuse; do
  env_args=()
  [ "$mode" = default ] && env_args=(ECML_MALLOC_DEFAULT=1)
  /usr/bin/time -f "$mode: %e s wall, %S s system, %M KB peak" env "${env_args[@]}" "$ECML" train \
    --config configs/siamese-context.yaml --bev-px "$BEV_PX" --data "$DATA/suburb-train" --out "$tmp/$mode" \
    --model siamese --threads 2 --init-from models/siamese.ecml --steps "$STEPS" --val-every 1000000 \
    --no-progress 2>&1 | grep -E "^trained|wall"
done
