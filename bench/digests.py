#!/usr/bin/env python3
"""The trajectory and results of every shipped case and of every physics
choice, recorded so that a refactor can show it changed nothing.

    bench/digests.py record BIN OUT.json   # run everything with binary BIN
    bench/digests.py compare A.json B.json # exit 1 if anything differs

Each entry runs (shortened with --set) at 1 and 2 threads; some also run in
two legs (a checkpoint, then --restart on the other thread count). Recorded
per run: `state_digest`, the whole summary.json except its timing and
thread fields, and the SHA-256 of every CSV the run wrote (thermo.csv and the
observables' series).
"""
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "cases")

# Summary fields that depend on the machine, the thread count or the path.
VOLATILE = {"wall_seconds", "particle_steps_per_second", "threads", "case", "fluctus_version"}

SDPD = """
[system]
dimension = {dim}
box = [{edges}]
kT = 1.0
seed = 91

[[particles]]
species = "fluid"
mass = 1.0
lattice = "sc"
spacing = 1.0

[[pair]]
between = ["fluid", "fluid"]
model = "{model}"
{extra}

[integrator]
kind = "gw-vv"
lambda = 1.0
dt = 0.01
steps = {steps}
equilibration = 10

[output]
thermo_every = 10
checkpoint_every = 0
"""

MIXTURE = """
[system]
dimension = 3
box = [7.5, 6.0, 6.0]
kT = 1.0
seed = 77

[[particles]]
species = "a"
mass = 1.0
number_density = 2.5

[[particles]]
species = "b"
mass = 2.5
lattice = "sc"
spacing = 1.5

[[pair]]
between = ["a", "a"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["b", "b"]
model = "wca"
epsilon = 1.0
sigma = 0.8

[[pair]]
between = ["b", "b"]
model = "dpd-tstat"
gamma = 3.0
cutoff = 1.1
s = 1.0

[[pair]]
between = ["a", "b"]
model = "dpd"
a = 30.0
gamma = 4.0
cutoff = 1.0
noise = "uniform"

[integrator]
kind = "vv"
dt = 0.02
steps = 400
equilibration = 50

[output]
thermo_every = 10
"""

LJ = """
[system]
dimension = {dim}
box = [{edges}]
kT = 1.2
seed = 5

[[particles]]
species = "lj"
mass = 1.0
lattice = "sc"
spacing = 1.2

[[particles]]
species = "tracer"
mass = 0.5
count = {count}

[[pair]]
between = ["lj", "tracer"]
model = "dpd"
a = 3.0
gamma = 1.0
cutoff = 1.0

[[pair]]
between = ["lj", "lj"]
model = "lj"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
shift = true

[[pair]]
between = ["lj", "lj"]
model = "dpd-tstat"
gamma = 2.0
cutoff = 2.5

[integrator]
kind = "vv"
dt = 0.002
steps = 300
equilibration = 50

[output]
thermo_every = 10

[[observe]]
kind = "configurational-temperature"
every = 10
"""

DPD = """
[system]
dimension = {dim}
box = [{edges}]
kT = {kt}
seed = 12

[[particles]]
species = "fluid"
mass = 1.5
number_density = {rho}

[[pair]]
between = ["fluid", "fluid"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0
{extra}

[integrator]
kind = "{kind}"
{lam}
dt = 0.02
steps = 300
equilibration = 50

[output]
thermo_every = 10
"""


def entries():
    """(name, case text or shipped path, --set list, restart split or None)."""
    e = []
    short = ["integrator.steps=300", "integrator.equilibration=50"]
    e.append(("case dpd-equilibrium", "dpd-equilibrium.toml", short, 170))
    e.append(("case dpd-viscosity", "dpd-viscosity.toml", [
        "integrator.steps=600", "integrator.equilibration=100",
        "observe.0.window=0.1", "observe.1.window=0.1", "observe.2.window=0.1",
        "observe.2.every=5", "observe.2.fit_from=0.05", "observe.3.every=50", "observe.4.every=50",
        "output.checkpoint_every=0"], 350))
    e.append(("case sdpd-equilibrium-2d", "sdpd-equilibrium-2d.toml",
              ["integrator.steps=200", "integrator.equilibration=50"], 120))
    e.append(("case sdpd-equilibrium", "sdpd-equilibrium.toml",
              ["integrator.steps=100", "integrator.equilibration=20"], 60))
    e.append(("case sdpd-viscosity", "sdpd-viscosity.toml", [
        "integrator.steps=200", "integrator.equilibration=40",
        "observe.0.window=0.1", "observe.0.segments=2", "observe.1.window=0.1",
        "observe.1.segments=2"], 110))
    e.append(("case taylor-green-2d", "taylor-green-2d.toml", [], 60))
    for skin in ["0", "0.3"]:
        e.append((f"mixture skin {skin}", MIXTURE, [f"neighbour.skin={skin}"], 170))
    for dim, edges, count in [(3, "8.4, 8.4, 8.4", 30), (2, "14.4, 14.4", 20)]:
        e.append((f"lj+tstat {dim}d", LJ.format(dim=dim, edges=edges, count=count), [], 170))
    e.append(("dpd 3d gw-vv uniform s=1", DPD.format(dim=3, edges="6.0, 6.0, 7.0", kt=1.0, rho=3.0,
              extra='noise = "uniform"\ns = 1.0', kind="gw-vv", lam="lambda = 0.65"), [], 170))
    e.append(("dpd 2d vv", DPD.format(dim=2, edges="12.0, 10.0", kt=1.0, rho=4.0, extra="",
              kind="vv", lam=""), ["neighbour.skin=0.2"], 170))
    e.append(("dpd 3d kT=0", DPD.format(dim=3, edges="6.0, 6.0, 6.0", kt=0.0, rho=3.0, extra="",
              kind="vv", lam=""), [], None))
    sdpd3 = dict(dim=3, edges="10.0, 10.0, 10.0", steps=80)
    sdpd2 = dict(dim=2, edges="20.0, 20.0", steps=120)
    for kernel in ["cubic", "lucy", "quintic", "wendland-c2", "wendland-c4", "cubic-spline", "gaussian"]:
        e.append((f"sdpd 3d kernel {kernel}", SDPD.format(model="sdpd-water",
                  extra=f'kernel = "{kernel}"\ndensity = "summation"', **sdpd3), [], None))
    variants = [
        ("continuity", ""),
        ("summation central", 'density = "summation"\nviscous_form = "central"'),
        ("morris ideal", 'viscous_form = "morris"\neos = "ideal"\nc0 = 5.0'),
        ("general zeta uniform", 'zeta = 0.5\nnoise = "uniform"\nbackground_pressure = 2.0'),
    ]
    for name, extra in variants:
        e.append((f"sdpd 3d {name}", SDPD.format(model="sdpd-water", extra=extra, **sdpd3), [], 40))
        e.append((f"sdpd 2d {name}", SDPD.format(model="sdpd-water", extra=extra, **sdpd2), [], 60))
    e.append(("sph 3d", SDPD.format(model="sph", extra='kernel = "lucy"\nh = 2.5\neta = 1.0\nc0 = 10.0',
              **sdpd3), ["neighbour.skin=0.4"], 40))
    # The cases of tests/suite/determinism.rs and tests/suite/sph.rs, as they are there.
    test_mixture = MIXTURE.replace('noise = "uniform"\n', "").replace("equilibration = 50", "equilibration = 0")
    for skin in ["0", "0.3"]:
        e.append((f"test mixture skin {skin}", test_mixture, [f"neighbour.skin={skin}", "integrator.steps=300"], None))
        e.append((f"test standard fluid L=12 skin {skin}", DPD.format(dim=3, edges="12.0, 12.0, 12.0", kt=1.0,
                  rho=3.0, extra="", kind="vv", lam="").replace("mass = 1.5", "mass = 1.0").replace("seed = 12", "seed = 5"),
                  [f"neighbour.skin={skin}", "integrator.steps=200", "integrator.equilibration=0"], None))
    test_sdpd = SDPD.replace("equilibration = 10\n", "")
    for dim, l, extra, steps in [(3, 12, "", 60), (3, 12, 'density = "summation"\nviscous_form = "central"', 60),
                                 (2, 32, "", 100)]:
        for skin in ["0", "0.5"]:
            e.append((f"test sdpd {dim}d L={l} {extra.split(chr(10))[0]} skin {skin}",
                      test_sdpd.format(dim=dim, edges=", ".join([f"{l}.0"] * dim), model="sdpd-water", extra=extra,
                                       steps=steps), [f"neighbour.skin={skin}"], None))
    return e


def sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def run(binary, case, sets, out, threads, restart=None):
    cmd = [binary, "run", case, "--out", out, "--threads", str(threads)]
    for s in sets:
        cmd += ["--set", s]
    if restart:
        cmd += ["--restart", restart]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stderr}")
    s = json.load(open(os.path.join(out, "summary.json")))
    files = {}
    for root, _, names in os.walk(out):
        for n in sorted(names):
            if n.endswith(".csv") and "previous-" not in root:
                files[os.path.relpath(os.path.join(root, n), out)] = sha(os.path.join(root, n))
    keep = {k: v for k, v in s.items() if k not in VOLATILE}
    return {"state_digest": s["state_digest"], "summary": keep, "files": files}


def record(binary, dest):
    work = tempfile.mkdtemp(prefix="fluctus-digests-")
    result = {}
    try:
        for name, text, sets, split in entries():
            if text.endswith(".toml") and "\n" not in text:
                case = os.path.join(CASES, text)
            else:
                case = os.path.join(work, name.replace(" ", "_").replace("=", "") + ".toml")
                with open(case, "w") as f:
                    f.write(text)
            base = os.path.join(work, name.replace(" ", "_"))
            r = {f"threads {t}": run(binary, case, sets, f"{base}-t{t}", t) for t in (1, 2)}
            if split:
                leg = f"{base}-legs"
                run(binary, case, sets + [f"integrator.steps={split}", "output.checkpoint_every=0"], leg, 1)
                r["restart"] = run(binary, case, sets, leg, 2, restart=os.path.join(leg, "checkpoint.bin"))
            result[name] = r
            print(f"{name}: {r['threads 1']['state_digest'][:16]}", file=sys.stderr)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    with open(dest, "w") as f:
        json.dump(result, f, indent=1, sort_keys=True)


def compare(a_path, b_path):
    a, b = json.load(open(a_path)), json.load(open(b_path))
    bad = 0
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            print(f"{name}: only in {'the first' if name in a else 'the second'}")
            bad += 1
            continue
        for run_name in sorted(set(a[name]) | set(b[name])):
            ra, rb = a[name].get(run_name), b[name].get(run_name)
            if ra != rb:
                bad += 1
                what = "state_digest" if (ra or {}).get("state_digest") != (rb or {}).get("state_digest") else "summary or files"
                print(f"{name} / {run_name}: {what} differs")
    runs = sum(len(v) for v in a.values())
    print(f"{len(a)} entries, {runs} runs: {'all identical' if bad == 0 else f'{bad} differ'}")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "record":
        record(os.path.abspath(sys.argv[2]), sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
