#!/usr/bin/env bash
# Throughput of fluctus against LAMMPS on the same machine, in the same session:
# the standard DPD fluid (rho = 3, a = 25, gamma = 4.5, kT = 1, r_c = 1) at
# L = 20 (N = 24 000), dt = 0.04, 2 threads each. Runs alternate (fluctus,
# LAMMPS, fluctus, ...) so that machine noise hits both alike; medians are
# reported. Usage: bench/compare-lammps.sh [RUNS] [STEPS] [L] [THREADS] [SKIN]
# With KIND=shardlow: fluctus's integrator.kind = "shardlow" against LAMMPS
# `fix shardlow` (bench/lammps/in.dpd-shardlow-bench; THREADS MPI ranks, as
# dpd/fdt and fix shardlow have no OpenMP variant).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-5}
steps=${2:-1000}
L=${3:-20}
threads=${4:-2}
lmp_skin=${5:-0.5}
source bench/common.sh
work=$(mktemp -d)
kind=${KIND:-vv}
deck=bench/lammps/in.dpd-bench
lmp_cmd=(lmp -sf omp -pk omp "$threads")
if [ "$kind" = shardlow ]; then
  deck=bench/lammps/in.dpd-shardlow-bench
  lmp_cmd=(mpirun -np "$threads" lmp)
fi
sed "s/^neighbor .*/neighbor ${lmp_skin} bin/" "$deck" > "$work/in.dpd"
f_rates=()
l_rates=()
for r in $(seq 1 "$runs"); do
  ./target/release/fluctus run cases/dpd-equilibrium.toml --threads "$threads" --set "integrator.kind=\"$kind\"" \
    --set "system.box=[$L,$L,$L]" --set integrator.steps="$steps" --set integrator.equilibration=0 \
    --set output.thermo_every=0 --out "$work/f$r" > /dev/null 2>&1
  f=$(fluctus_rate "$work/f$r")
  (cd "$work" && "${lmp_cmd[@]}" -in in.dpd -var L "$L" -var nsteps "$steps" -screen none -log "l$r.log" > /dev/null)
  l=$(lammps_rate "$work/l$r.log")
  echo "run $r: fluctus $f, LAMMPS $l particle-steps/s"
  f_rates+=("$f")
  l_rates+=("$l")
done
report "$kind, L = $L, $threads threads, LAMMPS skin $lmp_skin" "${f_rates[*]}" "${l_rates[*]}"
rm -rf "$work"
