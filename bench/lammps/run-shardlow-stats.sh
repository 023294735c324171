#!/bin/sh
# Runs behind shardlow-reference.md: single rank, one LAMMPS process at a time.
# usage: run-shardlow-stats.sh OUTDIR   (data files, logs and wall times land in OUTDIR)
set -e
out=${1:-/tmp/shardlow-ref}
deck=$(cd "$(dirname "$0")" && pwd)/in.dpd-shardlow-stats
export PATH="$HOME/.cache/lammps-venv/bin:$PATH" LD_LIBRARY_PATH="$HOME/.cache/lammps-venv/lib"
mkdir -p "$out" && cd "$out"
run() { # dt sigma seed
  tag=dt$1_sigma$2_s$3
  t0=$(date +%s)
  lmp -in "$deck" -log $tag.log -screen none -var dt $1 -var sigma $2 -var seed $3 -var out $tag.dat
  echo "$tag wall=$(( $(date +%s) - t0 ))s" | tee -a walltimes.txt
}
# The standard fluid (gamma = 4.5, sigma = 3), L = 10, 200 time units per seed.
for s in 4928459 76782 34387 91173; do run 0.04 3.0 $s; done
for s in 4928459 76782 34387 91173; do run 0.08 3.0 $s; done
# A second state point: ten times the friction (gamma = 45, sigma = sqrt(90)),
# where velocity-Verlet's explicit friction is far off (gamma dt = 1.8).
for s in 4928459 76782 34387 91173; do run 0.04 9.486832980505138 $s; done
