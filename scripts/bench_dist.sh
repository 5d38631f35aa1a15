#!/usr/bin/env bash
# scripts/bench_dist.sh [OUT.json]: data-parallel training throughput on this machine, one rank
# against a group of two (`ecml train --nproc`), the same steps, data and config (ECML-CT on
# 64-px tiles, 4 frames of 121 candidates per step, one thread per rank; and one rank with two
# threads for comparison). On a 2-core machine two ranks only prove
# that the group works: they share the cores that one rank with two threads would use.
# Env: STEPS (default 10), DATA (a simulate output folder; made here when absent), ECML.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
ecml=${ECML:-$root/build/ecml}
out_json=${1:-}
steps=${STEPS:-10}
work=$(mktemp -d /tmp/ecml-bench-dist.XXXXXX)
trap 'rm -rf "$work"' EXIT
data=${DATA:-$work/data}
if [ ! -f "$data/simulation.json" ]; then
  "$ecml" simulate --out "$data" --world procedural:suburb --seed 7 --drives 2 --frames 60 --quiet > /dev/null
fi
cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
run() {  # run NPROC THREADS: prints pairs/s of the group
  local log="$work/train-$1-$2.log"
  "$ecml" train --data "$data" --out "$work/out-$1-$2" --model ecml-ct --steps "$steps" --batch-frames 4 \
    --candidates-dense-radius 4 --candidates-random 40 \
    --val-fraction 0 --checkpoint-every 100000 --no-progress --nproc "$1" --threads "$2" > "$log" 2>&1 ||
    { cat "$log" >&2; exit 1; }
  sed -n 's/.* s, \([0-9.]*\) pairs\/s.*/\1/p' "$log" | tail -1
}
one_1=$(run 1 1)
two_1=$(run 2 1)
one_2=$(run 1 2)
echo "CPU: $cpu, $(nproc) cores; $steps steps of 4 frames (ECML-CT, 64-px tiles, 121 candidates each)"
echo "  1 rank x 1 thread : $one_1 pairs/s"
echo "  2 ranks x 1 thread: $two_1 pairs/s (speed-up $(awk "BEGIN{printf \"%.2f\", $two_1/$one_1}"))"
echo "  1 rank x 2 threads: $one_2 pairs/s"
if [ -n "$out_json" ]; then
  cat > "$out_json" <<JSON
{"cpu": "$cpu", "cores": $(nproc), "steps": $steps, "batch_frames": 4, "model": "ecml-ct",
 "pairs_per_s": {"1_rank_1_thread": $one_1, "2_ranks_1_thread": $two_1, "1_rank_2_threads": $one_2},
 "command": "scripts/bench_dist.sh $out_json"}
JSON
  echo "wrote $out_json"
fi
