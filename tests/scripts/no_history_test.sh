#!/usr/bin/env bash
# The product describes the software, not how it was built: no tracked file but CHANGELOG.md
# names a work session or an issue by number (a training session, one run of `ecml train`, is
# fine when it carries no number). Usage: no_history_test.sh REPO_ROOT
set -uo pipefail
root=${1:?usage: $0 REPO_ROOT}
if ! git -C "$root" rev-parse --is-inside-work-tree > /dev/null 2>&1; then
  echo "not a git checkout: nothing to check"
  exit 0
fi
hits=$(git -C "$root" grep -n -i -E '(session|issue)[ -]?#?[0-9]+' -- ':!CHANGELOG.md')
if [ -n "$hits" ]; then
  echo "$hits" | head -20 >&2
  echo "$(echo "$hits" | wc -l) lines of tracked files name a work session or an issue number; history goes in CHANGELOG.md" >&2
  exit 1
fi
echo "no tracked file but CHANGELOG.md names a work session or an issue number"
