#!/usr/bin/env bash
# Runs in.dpd-transport for the reference seeds, one after another, single
# rank (each seed: 1536 particles, 20 + 1000 time units). Usage:
#   bench/lammps/run-dpd-transport.sh OUTDIR [SEED ...]
# Then: python3 bench/lammps/dpd-transport-table.py OUTDIR
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="$1"; shift
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(34387 4928459 76782 91173 55721 8116 62047 19333)
mkdir -p "$out"
cd "$out"
for s in "${seeds[@]}"; do
  [ -f "s$s.done" ] && continue
  start=$(date +%s)
  lmp -in "$here/in.dpd-transport" -var seed "$s" -var out "s$s" -log "s$s.log" -screen none
  echo "seed $s: $(( $(date +%s) - start )) s" | tee "s$s.done"
done
