#!/usr/bin/env bash
# scripts/keep_checkpoint.sh on a scratch git repository and a run folder written as `ecml train`
# writes one: the once-a-working-day rule, the log lines it appends, and its refusals.
# Usage: keep_checkpoint_test.sh PATH/TO/keep_checkpoint.sh
set -uo pipefail
script=$(realpath "$1")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export GIT_AUTHOR_NAME=test GIT_AUTHOR_EMAIL=test@example.org GIT_COMMITTER_NAME=test GIT_COMMITTER_EMAIL=test@example.org
failures=0
refused() {  # refused PATTERN: the last run failed and its output matches PATTERN
  [ "$rc" -ne 0 ] && grep -q -- "$1" <<< "$out"
}
check() {  # check DESCRIPTION COMMAND...: the command must succeed
  local what=$1; shift
  if "$@"; then echo "ok: $what"; else echo "FAILED: $what"; failures=$((failures + 1)); fi
}

repo=$work/repo run=$work/run
mkdir -p "$repo/models/checkpoints" "$repo/scripts" "$run"
cp "$script" "$repo/scripts/"
# The kept history: steps 1..4, one session.
printf '%s\n' '{"type":"start","step":0,"config":{}}' '{"type":"step","step":2,"elapsed_s":20}' \
  '{"type":"step","step":4,"elapsed_s":40}' '{"type":"end","step":4}' > "$repo/models/checkpoints/m.train_log.jsonl"
echo ckpt4 > "$repo/models/checkpoints/m.ckpt"; echo model4 > "$repo/models/m.ecml"
git -C "$repo" init -q && git -C "$repo" add -A && git -C "$repo" commit -qm kept
# The run: the kept session again, then two sessions to step 10.
{
  cat "$repo/models/checkpoints/m.train_log.jsonl"
  printf '%s\n' '{"type":"start","step":4,"resumed_from":"run/ckpt_00000004.ckpt"}'
  for s in 5 6 7; do echo "{\"type\":\"step\",\"step\":$s,\"elapsed_s\":$((s * 10))}"; done
  printf '%s\n' '{"type":"val","step":6}' '{"type":"end","step":7}' '{"type":"start","step":7}'
  for s in 8 9 10; do echo "{\"type\":\"step\",\"step\":$s,\"elapsed_s\":$((s * 10))}"; done
  printf '%s\n' '{"type":"temperature","step":10}' '{"type":"end","step":10}'
} > "$run/train_log.jsonl"
echo ckpt9 > "$run/ckpt_00000009.ckpt"; echo ckpt10 > "$run/ckpt_00000010.ckpt"; echo model10 > "$run/model.ecml"
today=$(date +%F)

out=$(cd "$repo" && scripts/keep_checkpoint.sh "$run" m 2>&1); rc=$?
check "refused on the day of the last checkpoint commit, saying why" refused "already committed today ($today)"
check "nothing staged after the refusal" test -z "$(git -C "$repo" status --porcelain)"

out=$(cd "$repo" && TODAY=2999-01-01 KEEP_EVERY=2 ALSO=models/shipped.ecml scripts/keep_checkpoint.sh "$run" m 2>&1); rc=$?
echo "$out"
check "kept on another day" test "$rc" -eq 0
check "the latest checkpoint is kept" grep -qx ckpt10 "$repo/models/checkpoints/m.ckpt"
check "its model is kept" grep -qx model10 "$repo/models/m.ecml"
check "and copied to ALSO" grep -qx model10 "$repo/models/shipped.ecml"
steps=$(python3 -c "import json,sys; print(' '.join(f\"{r['type']}:{r['step']}\" for r in map(json.loads, open(sys.argv[1]))))" "$repo/models/checkpoints/m.train_log.jsonl")
check "the log gets the lines after step 4, every 2nd step line, each session's start" \
  test "$steps" = "start:0 step:2 step:4 end:4 start:4 step:6 val:6 end:7 start:7 step:8 step:10 temperature:10 end:10"
check "the four files are staged" test "$(git -C "$repo" diff --cached --name-only | sort | tr '\n' ' ')" = \
  "models/checkpoints/m.ckpt models/checkpoints/m.train_log.jsonl models/m.ecml models/shipped.ecml "
check "it does not commit" test "$(git -C "$repo" rev-list --count HEAD)" -eq 1
git -C "$repo" commit -qm "m: checkpoint step 10"

out=$(cd "$repo" && TODAY=2999-01-02 scripts/keep_checkpoint.sh "$run" m 2>&1); rc=$?
check "refused when the kept log already reaches the checkpoint" refused "already reaches step 10"

echo ckpt11 > "$run/ckpt_00000011.ckpt"
echo '{"type":"step","step":11,"elapsed_s":110}' >> "$run/train_log.jsonl"
out=$(cd "$repo" && TODAY=2999-01-02 scripts/keep_checkpoint.sh "$run" m 2>&1); rc=$?
check "refused when model.ecml is not of the latest checkpoint" refused "last end line is of step 10, the latest checkpoint of step 11"

echo 'not json' >> "$run/train_log.jsonl"
out=$(cd "$repo" && TODAY=2999-01-02 scripts/keep_checkpoint.sh "$run" m 2>&1); rc=$?
check "a broken log line is named by file and line" refused "train_log.jsonl:[0-9]*: not a JSON line"
check "nothing changed by the refusals" test -z "$(git -C "$repo" status --porcelain)"

[ "$failures" -eq 0 ] && echo "all passed" || { echo "$failures failed"; exit 1; }
