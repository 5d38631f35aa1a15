#!/usr/bin/env bash
# Every relative link of the README ([text](path)) and every repository path it names in
# backticks (models/…, docs/…, configs/…, experiments/…, scripts/…, data/…) resolves.
# Usage: readme_links_test.sh REPO_ROOT
set -euo pipefail
root=${1:?usage: $0 REPO_ROOT}
readme="$root/README.md"
missing=0
check() {
  local path=${1%%#*}
  [ -z "$path" ] && return 0
  if [ ! -e "$root/$path" ]; then
    echo "README.md names $path, which does not exist" >&2
    missing=$((missing + 1))
  fi
}
while IFS= read -r link; do
  case "$link" in http://* | https://* | mailto:*) continue ;; esac
  check "$link"
done < <(grep -oE '\]\([^)]+\)' "$readme" | sed -E 's/^\]\((.*)\)$/\1/')
while IFS= read -r path; do
  check "$path"
done < <(grep -oE '`(models|docs|configs|experiments|scripts|data)/[A-Za-z0-9_./-]+`' "$readme" | tr -d '`' | sed -E 's/[.,]$//' | sort -u)
if [ "$missing" -gt 0 ]; then
  echo "$missing paths of README.md do not resolve" >&2
  exit 1
fi
echo "every path README.md names resolves"
