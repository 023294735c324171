# Sourced by the comparison scripts: the LAMMPS venv (installed on first use,
# ../shared/lammps.md), a release build, and the median report.
venv="$HOME/.cache/lammps-venv"
if [ ! -x "$venv/bin/lmp" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet lammps==2025.7.22.4.0 mpich
fi
export PATH="$venv/bin:$PATH" LD_LIBRARY_PATH="$venv/lib"
cargo build --release --quiet

# fluctus_rate DIR: particle-steps/s from DIR/summary.json.
fluctus_rate() {
  python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['particle_steps_per_second'])" "$1/summary.json"
}

# lammps_rate LOG: particle-steps/s from the last "…atom-step/s" line of a LAMMPS log.
lammps_rate() {
  local l
  l=$(grep "atom-step/s" "$1" | tail -1 | sed -E 's/.* ([0-9.]+) ([kM])atom-step\/s.*/\1 \2/')
  python3 -c "v, u = '$l'.split(); print(float(v) * (1e6 if u == 'M' else 1e3))"
}

# report LABEL "FLUCTUS RATES" "LAMMPS RATES": medians and their ratio.
report() {
  python3 - "$1" "$2" "$3" <<'PY'
import statistics, sys
f = [float(x) for x in sys.argv[2].split()]
l = [float(x) for x in sys.argv[3].split()]
mf, ml = statistics.median(f), statistics.median(l)
print(f"{sys.argv[1]}: fluctus median {mf/1e6:.3f} M, LAMMPS median {ml/1e6:.3f} M particle-steps/s, ratio {mf/ml:.2f}")
PY
}
