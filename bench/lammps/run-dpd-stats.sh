#!/usr/bin/env bash
# LAMMPS reference statistics of the standard DPD fluid (kT, P), recorded per
# seed in bench/lammps/dpd-reference.md. Single rank, one run after another:
#   3-D: in.dpd-stats, L = 10 (N = 3000), dt 0.04 and 0.01, 400 time units each
#   2-D: in.dpd-stats-2d, L = 20 (N = 1200), dt 0.04, 1000 time units
# Usage: bench/lammps/run-dpd-stats.sh OUTDIR
# Then:  python3 bench/lammps/blocking.py OUTDIR/d3_dt0.04_s*.dat   (and the others)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="$1"
mkdir -p "$out"
cd "$out"
seeds=(34387 4928459 76782 91173 55721 8116 62047 19333 27644 70061 13597 88423 40219 65537 31337 99991)
for s in "${seeds[@]}"; do
  for dt in 0.04 0.01; do
    f="d3_dt${dt}_s$s"
    [ -f "$f.done" ] && continue
    start=$(date +%s)
    lmp -in "$here/in.dpd-stats" -var L 10 -var dt "$dt" -var teq 20 -var tprod 400 -var seed "$s" \
        -var out "$f.dat" -log "$f.log" -screen none
    echo "$f: $(( $(date +%s) - start )) s" | tee "$f.done"
  done
  f="d2_dt0.04_s$s"
  if [ ! -f "$f.done" ]; then
    start=$(date +%s)
    lmp -in "$here/in.dpd-stats-2d" -var L 20 -var dt 0.04 -var teq 40 -var tprod 1000 -var seed "$s" \
        -var out "$f.dat" -log "$f.log" -screen none
    echo "$f: $(( $(date +%s) - start )) s" | tee "$f.done"
  fi
done
