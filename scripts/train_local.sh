#!/usr/bin/env bash
# scripts/train_local.sh N [ecml train options...]: trains with N local ranks of one
# data-parallel group (c10d/Gloo over 127.0.0.1); the same as `build/ecml train --nproc N ...`.
# Each rank gets cores/N torch threads unless --threads is given.
set -euo pipefail
if [ $# -lt 1 ] || ! [[ $1 =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: scripts/train_local.sh N [ecml train options...]" >&2
  exit 2
fi
n=$1; shift
root=$(cd "$(dirname "$0")/.." && pwd)
ecml=${ECML:-$root/build/ecml}
[ -x "$ecml" ] || { echo "error: $ecml not built (make build)" >&2; exit 1; }
exec "$ecml" train --nproc "$n" "$@"
