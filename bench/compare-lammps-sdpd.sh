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
venv="$HOME/.cache/lammps-venv"
if [ ! -x "$venv/bin/lmp" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet lammps==2025.7.22.4.0 mpich
fi
export PATH="$venv/bin:$PATH" LD_LIBRARY_PATH="$venv/lib"
cargo build --release --quiet
work=$(mktemp -d)
cp bench/lammps/in.sdpd-bench "$work/"
f_rates=()
l_rates=()
for r in $(seq 1 "$runs"); do
  ./target/release/fluctus run cases/sdpd-equilibrium.toml --threads "$threads" \
    --set "system.box=[$L,$L,$L]" --set integrator.steps="$steps" --set integrator.equilibration=0 \
    --set output.thermo_every=0 --out "$work/f$r" > /dev/null 2>&1
  f=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['particle_steps_per_second'])" "$work/f$r/summary.json")
  (cd "$work" && mpirun -np "$threads" lmp -in in.sdpd-bench -var L "$L" -var nsteps "$steps" -var skin "$lmp_skin" \
    -screen none -log "l$r.log" > /dev/null)
  l=$(grep "atom-step/s" "$work/l$r.log" | tail -1 | sed -E 's/.* ([0-9.]+) ([kM])atom-step\/s.*/\1 \2/')
  l=$(python3 -c "v, u = '$l'.split(); print(float(v) * (1e6 if u == 'M' else 1e3))")
  echo "run $r: fluctus $f, LAMMPS $l particle-steps/s"
  f_rates+=("$f")
  l_rates+=("$l")
done
python3 - "${f_rates[*]}" "${l_rates[*]}" "$L" "$threads" "$lmp_skin" <<'PY'
import statistics, sys
f = [float(x) for x in sys.argv[1].split()]
l = [float(x) for x in sys.argv[2].split()]
mf, ml = statistics.median(f), statistics.median(l)
print(f"SDPD L = {sys.argv[3]} (N = {int(sys.argv[3])**3}), {sys.argv[4]} threads/ranks, LAMMPS skin {sys.argv[5]}: "
      f"fluctus median {mf/1e6:.3f} M, LAMMPS median {ml/1e6:.3f} M particle-steps/s, ratio {mf/ml:.2f}")
PY
rm -rf "$work"
