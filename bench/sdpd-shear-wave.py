#!/usr/bin/env python3
"""The seed scatter behind tests/suite/sph.rs::sdpd_shear_wave_decays_at_the_input_viscosity.

The test's protocol with other seeds: the resolved SDPD fluid (sdpd-water, h = 5,
eta = 1, summation density, kT = 0.03, vv at dt = 0.01) in an 11 x 11 x 16 box
from a data file with Maxwell-Boltzmann velocities plus u_x = +-U sin(k z),
U = 0.1, k = 2 pi / 16; the two runs share velocities and noise seed; half
their difference is the wave, whose ln is fitted on t = 0 ... 3. Prints
seed, rate, rate / (continuum rate of the input eta, 0.142936).

    .venv/bin/python bench/sdpd-shear-wave.py 1 2 3 4 5   (about 1 min per seed)
Measured (2026-12-17): ratios 1.0209 1.0277 1.0141 1.0268 1.0069.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLUCTUS = os.environ.get("FLUCTUS", os.path.join(ROOT, "target/release/fluctus"))
LX, LZ, U, KT = 11, 16, 0.1, 0.03
K = 2 * np.pi / LZ
N = LX * LX * LZ
CONTINUUM = 0.142936  # shear_wave_rate(1, 5, k, 1, 1) of the test


def amplitudes(seed, sign, work):
    name = os.path.join(work, f"{'p' if sign > 0 else 'm'}{seed}")
    rng = np.random.default_rng(seed)
    v = rng.normal(0.0, np.sqrt(KT), (N, 3))
    v -= v.mean(0)
    i = np.arange(N)
    x = np.stack([(i % LX) + 0.5, ((i // LX) % LX) + 0.5, (i // (LX * LX)) + 0.5], 1)
    v[:, 0] += sign * U * np.sin(K * x[:, 2])
    with open(name + ".data", "w") as f:
        f.write(f"shear wave\n\n{N} atoms\n1 atom types\n\n0 {LX} xlo xhi\n0 {LX} ylo yhi\n0 {LZ} zlo zhi\n\n")
        f.write("Masses\n\n1 1.0\n\nAtoms # atomic\n\n")
        for j in range(N):
            f.write(f"{j + 1} 1 {x[j, 0]} {x[j, 1]} {x[j, 2]}\n")
        f.write("\nVelocities\n\n")
        for j in range(N):
            f.write(f"{j + 1} {float(v[j, 0])!r} {float(v[j, 1])!r} {float(v[j, 2])!r}\n")
    with open(name + ".toml", "w") as f:
        f.write(
            f'[system]\ndimension = 3\nkT = {KT}\nseed = {seed + 100}\n\n'
            f'[[particles]]\nspecies = "fluid"\nfrom = "{os.path.basename(name)}.data"\n\n'
            '[[pair]]\nbetween = ["fluid", "fluid"]\nmodel = "sdpd-water"\nh = 5.0\ndensity = "summation"\n\n'
            '[integrator]\nkind = "vv"\ndt = 0.01\nsteps = 300\n\n'
            '[output]\nthermo_every = 0\ndump_every = 20\ncheckpoint_every = 0\n'
        )
    subprocess.run([FLUCTUS, "run", name + ".toml", "--out", name], check=True, capture_output=True)
    lines = open(os.path.join(name, "trajectory.lammpstrj")).read().split("\n")
    out, p = [], 0
    while p < len(lines) and lines[p]:
        m = int(lines[p + 3])
        rows = np.array([[float(t) for t in line.split()] for line in lines[p + 9 : p + 9 + m]])
        s = np.sin(K * rows[:, 4])
        out.append((rows[:, 5] * s).sum() / (s * s).sum())
        p += 9 + m
    return np.array(out)


def main():
    with tempfile.TemporaryDirectory() as work:
        os.symlink(os.path.join(ROOT, "models"), os.path.join(work, "models"))
        for seed in map(int, sys.argv[1:]):
            w = 0.5 * (amplitudes(seed, 1, work) - amplitudes(seed, -1, work))
            t = 0.2 * np.arange(len(w))
            rate = -np.polyfit(t, np.log(w), 1)[0]
            print(seed, f"{rate:.6f}", f"{rate / CONTINUUM:.4f}")


if __name__ == "__main__":
    main()
