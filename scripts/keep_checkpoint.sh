#!/usr/bin/env bash
# Keeps a training run's latest checkpoint in the repository:
# models/checkpoints/NAME.ckpt (weights, Adam and sampler state), models/NAME.ecml (the model with
# its fitted temperature) and the run's log lines after the kept log's last step appended to
# models/checkpoints/NAME.train_log.jsonl (every KEEP_EVERY-th step line and all lines of other types). It stages the
# files and prints the commit command; it never commits.
#
# The repository takes at most one checkpoint a working day, so that its history stays small: the
# script refuses when a commit of today (`date +%F`) already touched models/checkpoints/NAME.ckpt, and when
# the run's model.ecml is not of its latest checkpoint's step (a run cut before its end; finish it
# with `ecml train --resume` first).
#
# Usage: scripts/keep_checkpoint.sh RUN NAME        e.g. scripts/keep_checkpoint.sh out/heldout-run-ecml-ct ecml-ct-heldout
# Environment: ALSO (model files that get the same model.ecml, e.g. "models/ecml-ct.ecml": the
# shipped copy; git stores one blob for both), KEEP_EVERY (default 50), REPO (default: this
# script's repository), TODAY (default `date +%F`).
set -euo pipefail
[ $# -eq 2 ] || { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
RUN=$(realpath "$1")
NAME=$2
REPO=${REPO:-$(cd "$(dirname "$0")/.." && pwd)}
KEEP_EVERY=${KEEP_EVERY:-50}
TODAY=${TODAY:-$(date +%F)}
cd "$REPO"
fail() { echo "error: $*" >&2; exit 1; }

[ -d "$RUN" ] || fail "$RUN: no such run folder"
ckpt=$(ls "$RUN"/ckpt_*.ckpt 2>/dev/null | sort | tail -1) || true
[ -n "$ckpt" ] || fail "$RUN: no ckpt_*.ckpt in it"
[ -f "$RUN/model.ecml" ] || fail "$RUN/model.ecml: missing"
[ -f "$RUN/train_log.jsonl" ] || fail "$RUN/train_log.jsonl: missing"
step=$(basename "$ckpt" .ckpt); step=$((10#${step#ckpt_}))

last_day=$(git log -1 --format=%cd --date=format-local:%F -- "models/checkpoints/$NAME.ckpt" 2>/dev/null || true)
[ "$last_day" != "$TODAY" ] ||
  fail "models/checkpoints/$NAME.ckpt was already committed today ($TODAY); the repository takes at most one checkpoint a working day"

python3 - "$RUN/train_log.jsonl" "models/checkpoints/$NAME.train_log.jsonl" "$step" "$KEEP_EVERY" <<'PY'
import json, os, sys
run_log, kept_log, step, every = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])

def read(path):
    out = []
    for number, line in enumerate(open(path), 1):
        if not line.strip():
            continue
        try:
            out.append((line if line.endswith("\n") else line + "\n", json.loads(line)))
        except json.JSONDecodeError as e:
            sys.exit(f"error: {path}:{number}: not a JSON line ({e.msg})")
    return out

run = read(run_log)
kept = read(kept_log) if os.path.exists(kept_log) else []
kept_step = max((r.get("step", 0) for _, r in kept), default=0)
if step <= kept_step:
    sys.exit(f"error: {kept_log} already reaches step {kept_step}; the run's latest checkpoint is step {step}")
ends = [r for _, r in run if r.get("type") == "end"]
if not ends or ends[-1].get("step") != step:
    got = ends[-1].get("step") if ends else "none"
    sys.exit(f"error: {run_log}: the last end line is of step {got}, the latest checkpoint of step {step}: "
             "model.ecml is not that checkpoint's model (resume the run to its end first)")
# A session's "start" line carries the step it resumed from and belongs with the step after it;
# a line without a step belongs with the next line that has one.
owner, following = [], None
for _, r in reversed(run):
    if "step" in r:
        following = r["step"] + (1 if r.get("type") == "start" else 0)
    owner.append(following)
owner.reverse()
new = [(line, r) for (line, r), s in zip(run, owner)
       if s is not None and kept_step < s <= step and (r.get("type") != "step" or s % every == 0)]
with open(kept_log, "a") as f:
    f.writelines(line for line, _ in new)
steps = [r for _, r in run if r.get("type") == "step" and r["step"] <= step]
hours = steps[-1]["elapsed_s"] / 3600 if steps else float("nan")
print(f"{kept_log}: {len(new)} lines appended (steps {kept_step + 1}..{step}); "
      f"cumulative {hours:.2f} h at step {step}")
PY

cp "$ckpt" "models/checkpoints/$NAME.ckpt"
cp "$RUN/model.ecml" "models/$NAME.ecml"
files=("models/checkpoints/$NAME.ckpt" "models/$NAME.ecml" "models/checkpoints/$NAME.train_log.jsonl")
for also in ${ALSO:-}; do
  cp "$RUN/model.ecml" "$also"
  files+=("$also")
done
git add -- "${files[@]}"
echo "staged: ${files[*]} (checkpoint step $step)"
echo "commit with: git commit -m \"$NAME: checkpoint step $step\""
