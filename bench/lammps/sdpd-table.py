#!/usr/bin/env python3
"""Table for sdpd-reference.md from in.sdpd-stats output (uses blocking.py's FP).

usage: sdpd-table.py DIR   (files DIR/d{dim}_L{L}_dt{dt}_s{seed}.dat)
Columns: step temp press rho_mean p_cons. Per file: mean and FP standard error
(plateau rule of blocking.py). Per (dim, L, dt): inverse-variance weighted mean
over seeds, its error, chi^2/dof of the seed means, and the error from the
seed scatter alone (sample std of the seed means / sqrt(n_seeds)). Also the
drift: least-squares slope of rho_mean and p_cons against time (per tau), and
seed-averaged means over WINDOWS equal windows of the production run.
"""
import glob
import math
import os
import re
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blocking import fp_curve, fp_plateau, mean, read  # noqa: E402

NAMES = ["temp", "press", "rho", "p_cons"]
WINDOWS = 4
SAMPLE_EVERY = 10  # steps between rows


def slope(y, dt):
    t = [i * SAMPLE_EVERY * dt for i in range(len(y))]
    mt, my = mean(t), mean(y)
    return (sum((a - mt) * (b - my) for a, b in zip(t, y))
            / sum((a - mt) ** 2 for a in t))


def fp(x):
    _, nb, se, _ = fp_plateau(fp_curve(x))
    return mean(x), se


def main(d):
    groups = defaultdict(list)
    for path in sorted(glob.glob(os.path.join(d, "d*_L*_dt*_s*.dat"))):
        m = re.search(r"d(\d)_L(\d+)_dt([\d.]+)_s(\d+)\.dat$", path)
        groups[(int(m[1]), int(m[2]), m[3])].append((m[4], path))
    for key in sorted(groups):
        dim, L, dt = key
        print(f"## dim {dim}, L {L} (N {L**dim}), dt {dt}")
        per = {n: [] for n in NAMES}
        slopes = {"rho": [], "p_cons": []}
        win = {n: [[] for _ in range(WINDOWS)] for n in NAMES}
        for seed, path in groups[key]:
            cols = read(path)
            ns = len(cols[0])
            line = [f"seed {seed:>8s} {ns:5d} samples"]
            for n, x in zip(NAMES, cols):
                mu, se = fp(x)
                per[n].append((mu, se))
                line.append(f"{n} {mu:.5f}({se:.5f})")
            slopes["rho"].append(slope(cols[2], float(dt)))
            slopes["p_cons"].append(slope(cols[3], float(dt)))
            line.append(f"drho/dt {slopes['rho'][-1]:.3e}/tau"
                        f" dp_cons/dt {slopes['p_cons'][-1]:.3e}/tau")
            w = ns // WINDOWS
            for n, x in zip(NAMES, cols):
                for k in range(WINDOWS):
                    win[n][k].append(mean(x[k * w:(k + 1) * w]))
            r = cols[2]
            h = len(r) // 2
            (a, ea), (b, eb) = fp(r[:h]), fp(r[h:])
            line.append(f"rho 2nd-1st half {b - a:+.5f}({math.hypot(ea, eb):.5f})")
            print("  " + "  ".join(line))
        out = []
        for n in NAMES:
            w = [1 / se ** 2 for _, se in per[n]]
            mu = sum(wi * m for wi, (m, _) in zip(w, per[n])) / sum(w)
            chi2 = sum(((m - mu) / se) ** 2 for m, se in per[n])
            dof = len(w) - 1
            ms = [m for m, _ in per[n]]
            sc = (math.sqrt(sum((m - mean(ms)) ** 2 for m in ms) / dof / len(ms))
                  if dof else float("nan"))
            out.append(f"{n} {mu:.5f} +- {math.sqrt(1 / sum(w)):.5f}"
                       f" chi2/dof {chi2:.2f}/{dof} (seed-scatter err {sc:.5f})")
        print("  combined:\n    " + "\n    ".join(out))
        for n, v in slopes.items():
            m = mean(v)
            e = (math.sqrt(sum((a - m) ** 2 for a in v) / (len(v) - 1) / len(v))
                 if len(v) > 1 else float("nan"))
            print(f"  d{n}/dt {m:.4e} +- {e:.1e} per tau (seed scatter)")
        print(f"  seed-averaged window means ({WINDOWS} windows of production,"
              " error = seed scatter):")
        for n in NAMES:
            cells = []
            for k in range(WINDOWS):
                v = win[n][k]
                m = mean(v)
                e = (math.sqrt(sum((a - m) ** 2 for a in v) / (len(v) - 1) / len(v))
                     if len(v) > 1 else float("nan"))
                cells.append(f"{m:.5f}({e:.5f})")
            print(f"    {n:6s} " + "  ".join(cells))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/sdpd-ref")
