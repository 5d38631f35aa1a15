#!/usr/bin/env bash
# Fuzzes every reader of hostile input with libFuzzer (fuzz/: clang, ASan + UBSan) for SECONDS each
# (default 45), from seed corpora generated here: the io tests write the point-cloud seeds
# (ECML_FUZZ_SEED_DIR), `ecml simulate` writes a KITTI drive and a GeoTIFF map, configs/ holds the
# YAML seeds. Fails on any crash, leak, timeout or out-of-memory; the reproducer is left in
# OUT/<target>/ (crash-*, leak-*, timeout-*, oom-*): make it a regression test.
# Usage: scripts/fuzz.sh [SECONDS]      (from the repository root, after `make build`)
# Environment: FUZZ_BUILD (default build-fuzz), OUT (default out/fuzz), TARGETS (default: all),
# RSS_LIMIT_MB (default 2048: a reader allocating more is an out-of-memory finding).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-45}
FUZZ_BUILD=${FUZZ_BUILD:-build-fuzz}
OUT=${OUT:-out/fuzz}
RSS_LIMIT_MB=${RSS_LIMIT_MB:-2048}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)    # absolute: the fuzzers run inside their own folders
case "$FUZZ_BUILD" in /*) ;; *) FUZZ_BUILD="$PWD/$FUZZ_BUILD" ;; esac
TARGETS=${TARGETS:-"kitti_bin pcd npy las oxts kitti_drive manifest checked_file train_config map"}
command -v clang++ >/dev/null || { echo "error: clang++ not found (apt install clang libclang-rt-14-dev)"; exit 1; }
[ -x build/ecml ] && [ -x build/tests/ecml_io_tests ] || { echo "error: build/ecml and its tests first (make build)"; exit 1; }

cmake -S fuzz -B "$FUZZ_BUILD" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build "$FUZZ_BUILD" -j "$(nproc)" > /dev/null

# Seed corpora.
SEEDS="$OUT/seeds"
rm -rf "$SEEDS"; mkdir -p "$SEEDS"
ECML_FUZZ_SEED_DIR="$SEEDS" ECML_FUZZ_TRIALS=40 build/tests/ecml_io_tests --gtest_filter="Fuzz.*" > "$OUT/seeds.log" || { cat "$OUT/seeds.log"; exit 1; }
SIM="$OUT/sim"
[ -f "$SIM/simulation.json" ] || build/ecml simulate --out "$SIM" --world procedural:suburb --seed 5 --drives 1 \
  --frames 2 --quiet > /dev/null
drive=$(ls -d "$SIM"/drive_* | head -1)
mkdir -p "$SEEDS/oxts" "$SEEDS/kitti_drive" "$SEEDS/manifest" "$SEEDS/map" "$SEEDS/train_config" "$SEEDS/checked_file"
cp "$drive/oxts/data/0000000000.txt" "$SEEDS/oxts/"
{ head -1 "$drive/velodyne_points/timestamps.txt"; printf '\0'; cat "$drive/oxts/data/0000000000.txt"; } \
  > "$SEEDS/kitti_drive/frame"
gdal_translate -q -outsize 24 24 "$SIM/map.tif" "$SEEDS/map/small.tif"
cp configs/*.yaml "$SEEDS/train_config/"
printf 'map,scan,heading_deg\nmap.tif,drive/0000000000.bin,12.5\n"m 2.tif", b.pcd ,\n' > "$SEEDS/manifest/frames.csv"
python3 - "$SEEDS/checked_file/model" <<'PY'
import struct, sys, zlib
payload = b'{"arch": "siamese"}'
open(sys.argv[1], "wb").write(b"ECMLMODEL1" + struct.pack("<Q", len(payload)) + payload +
                              struct.pack("<I", zlib.crc32(payload)))
PY

failed=()
for t in $TARGETS; do
  dir="$OUT/$t"
  mkdir -p "$dir/corpus"
  echo "== fuzz_$t for ${SECONDS_EACH}s"
  if ! (cd "$dir" && "$FUZZ_BUILD/fuzz_$t" -max_total_time="$SECONDS_EACH" -rss_limit_mb="$RSS_LIMIT_MB" \
          -timeout=10 -max_len=65536 -print_final_stats=1 corpus "$SEEDS/$t" > log.txt 2>&1); then
    failed+=("$t")
    echo "   FINDING: see $dir/log.txt and $dir/crash-* / leak-* / timeout-* / oom-*"
    tail -20 "$dir/log.txt"
  else
    grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$dir/log.txt" | tr '\n' ' '; echo
  fi
done
[ ${#failed[@]} -eq 0 ] || { echo "fuzzing found problems in: ${failed[*]}"; exit 1; }
echo "no finding in ${SECONDS_EACH}s per target"
