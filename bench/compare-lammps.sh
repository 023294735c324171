#!/usr/bin/env bash
# Throughput of fluctus against LAMMPS on the same machine, in the same session:
# the standard DPD fluid (rho = 3, a = 25, gamma = 4.5, kT = 1, r_c = 1) at
# L = 20 (N = 24 000), dt = 0.04, 2 threads each. Runs alternate (fluctus,
# LAMMPS, fluctus, ...) so that machine noise hits both alike; medians are
# reported. Usage: bench/compare-lammps.sh [RUNS] [STEPS] [L] [THREADS] [SKIN]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-5}
steps=${2:-1000}
L=${3:-20}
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
sed "s/^neighbor .*/neighbor ${lmp_skin} bin/" bench/lammps/in.dpd-bench > "$work/in.dpd"
f_rates=()
l_rates=()
for r in $(seq 1 "$runs"); do
  ./target/release/fluctus run cases/dpd-equilibrium.toml --threads "$threads" \
    --set "system.box=[$L,$L,$L]" --set integrator.steps="$steps" --set integrator.equilibration=0 \
    --set output.thermo_every=0 --out "$work/f$r" > /dev/null 2>&1
  f=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['particle_steps_per_second'])" "$work/f$r/summary.json")
  (cd "$work" && lmp -sf omp -pk omp "$threads" -in in.dpd -var L "$L" -var nsteps "$steps" -screen none -log "l$r.log" > /dev/null)
  l=$(grep "Matom-step/s" "$work/l$r.log" | tail -1 | sed -E 's/.* ([0-9.]+) Matom-step\/s.*/\1/')
  l=$(python3 -c "print(float('$l') * 1e6)")
  echo "run $r: fluctus $f, LAMMPS $l particle-steps/s"
  f_rates+=("$f")
  l_rates+=("$l")
done
python3 - "${f_rates[*]}" "${l_rates[*]}" "$L" "$threads" "$lmp_skin" <<'PY'
import statistics, sys
f = [float(x) for x in sys.argv[1].split()]
l = [float(x) for x in sys.argv[2].split()]
mf, ml = statistics.median(f), statistics.median(l)
print(f"L = {sys.argv[3]}, {sys.argv[4]} threads, LAMMPS skin {sys.argv[5]}: "
      f"fluctus median {mf/1e6:.3f} M, LAMMPS median {ml/1e6:.3f} M particle-steps/s, ratio {mf/ml:.2f}")
PY
rm -rf "$work"
