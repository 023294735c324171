#!/bin/sh
# Runs behind sdpd-reference.md: single rank, one LAMMPS process at a time.
# usage: run-sdpd-stats.sh OUTDIR   (data files, logs and wall times land in OUTDIR)
set -e
out=${1:-/tmp/sdpd-ref}
deck=$(cd "$(dirname "$0")" && pwd)/in.sdpd-stats
export PATH="$HOME/.cache/lammps-venv/bin:$PATH" LD_LIBRARY_PATH="$HOME/.cache/lammps-venv/lib"
mkdir -p "$out" && cd "$out"
run() { # dim L dt nsteps seed
  tag=d$1_L$2_dt$3_s$5
  t0=$(date +%s)
  lmp -in "$deck" -log $tag.log -screen none \
      -var dim $1 -var L $2 -var dt $3 -var nsteps $4 -var seed $5 -var out $tag.dat
  echo "$tag nsteps=$4 wall=$(( $(date +%s) - t0 ))s" | tee -a walltimes.txt
}
# 3: 2-D, L = 32 (N = 1024), dt = 0.01, 4 seeds x 40000
for s in 4928459 76782 34387 91173; do run 2 32 0.01 40000 $s; done
# 1: 3-D, L = 16 (N = 4096), dt = 0.01, 4 seeds x 20000
for s in 4928459 76782 34387 91173; do run 3 16 0.01 20000 $s; done
# 2: 3-D, L = 16, dt = 0.005, 2 seeds x 10000 (cut from 20000 to stay within ~45 min)
for s in 4928459 76782; do run 3 16 0.005 10000 $s; done
# 4: 3-D, L = 12 (N = 1728), dt = 0.01, 8 seeds x 5000: the 3-D test protocol
# (1000 + 5000 steps) in a smaller box ("Run 4"; not used in CI)
for s in 4928459 76782 34387 91173 5551 6662 7773 8884; do run 3 12 0.01 5000 $s; done
