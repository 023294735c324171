#!/usr/bin/env bash
# Throughput of fluctus against LAMMPS for isothermal SDPD (cases/sdpd-equilibrium.toml;
# LAMMPS sdpd/taitwater/isothermal + fix sph, bench/lammps/in.sdpd-bench) on the same
# machine, same core count: fluctus with THREADS threads, LAMMPS with `mpirun -np THREADS`
# (SDPD has no OpenMP variant). Runs alternate so that machine noise hits both alike;
# medians are reported. Usage: bench/compare-lammps-sdpd.sh [RUNS] [STEPS] [L] [THREADS] [LAMMPS_SKIN]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-5}
steps=${2:-500}
L=${3:-16}
threads=${4:-2}
lmp_skin=${5:-0.5}
source bench/common.sh
work=$(mktemp -d)
cp bench/lammps/in.sdpd-bench "$work/"
f_rates=()
l_rates=()
for r in $(seq 1 "$runs"); do
  ./target/release/fluctus run cases/sdpd-equilibrium.toml --threads "$threads" \
    --set "system.box=[$L,$L,$L]" --set integrator.steps="$steps" --set integrator.equilibration=0 \
    --set output.thermo_every=0 --out "$work/f$r" > /dev/null 2>&1
  f=$(fluctus_rate "$work/f$r")
  (cd "$work" && mpirun -np "$threads" lmp -in in.sdpd-bench -var L "$L" -var nsteps "$steps" -var skin "$lmp_skin" \
    -screen none -log "l$r.log" > /dev/null)
  l=$(lammps_rate "$work/l$r.log")
  echo "run $r: fluctus $f, LAMMPS $l particle-steps/s"
  f_rates+=("$f")
  l_rates+=("$l")
done
report "SDPD L = $L (N = $((L * L * L))), $threads threads/ranks, LAMMPS skin $lmp_skin" "${f_rates[*]}" "${l_rates[*]}"
rm -rf "$work"
