#!/usr/bin/env python3
"""Flyvbjerg-Petersen block averaging of LAMMPS fix ave/time output (pure Python).

usage: blocking.py [--curve] [--first N] FILE [FILE ...]
  (several FILEs, e.g. independent seeds: also prints their weighted mean and
  the chi^2 of the per-run means about it, a check of the error bars)
  FILE    rows "step temp press" ('#' lines skipped); the step-0 row (the state
          carried over from equilibration) is dropped.
  --first N   analyse only the first N production samples
  --curve     print the full blocking curve for each column

For each column: mean, FP standard error at the plateau, and, as a cross-check,
Jonsson's automatic blocking estimate (Phys. Rev. E 98, 043304 (2018)), run on
the last 2^d samples and rescaled by sqrt(2^d/N) to all N samples.
Plateau rule (FP): the first level k with s_{k+1} - s_k < err(s_k), i.e. the
next halving changes the estimate by less than its own uncertainty; levels are
used only while at least MIN_BLOCKS blocks remain.
"""
import math
import sys

MIN_BLOCKS = 32


def read(path, first=None):
    cols = None
    for line in open(path):
        if line.startswith("#"):
            continue
        f = line.split()
        if int(f[0]) == 0:
            continue
        vals = [float(v) for v in f[1:]]
        if cols is None:
            cols = [[] for _ in vals]
        for c, v in zip(cols, vals):
            c.append(v)
    if first is not None:
        cols = [c[:first] for c in cols]
    return cols


def mean(x):
    return sum(x) / len(x)


def fp_curve(x):
    """[(level, nblocks, stderr, err_of_stderr)] by repeated pairwise halving."""
    out = []
    k = 0
    while len(x) >= 2:
        n = len(x)
        m = mean(x)
        c0 = sum((v - m) ** 2 for v in x) / n
        se = math.sqrt(c0 / (n - 1))
        out.append((k, n, se, se / math.sqrt(2.0 * (n - 1))))
        if n % 2:
            x = x[:-1]
        x = [0.5 * (x[i] + x[i + 1]) for i in range(0, len(x), 2)]
        k += 1
    return out


def fp_plateau(curve):
    usable = [r for r in curve if r[1] >= MIN_BLOCKS]
    for a, b in zip(usable, usable[1:]):
        if b[2] - a[2] < a[3]:
            return a
    return usable[-1]


def chi2_q99(df):
    # Wilson-Hilferty approximation of the 0.99 quantile of chi^2(df)
    z = 2.3263478740408408
    h = 2.0 / (9.0 * df)
    return df * (1.0 - h + z * math.sqrt(h)) ** 3


def jonsson(x):
    """Automatic blocking on the last 2^d samples; returns (stderr, level)."""
    n0 = len(x)
    d = int(math.log2(n0))
    x = x[len(x) - 2 ** d:]
    mu = mean(x)
    s, g = [], []
    for _ in range(d):
        n = len(x)
        s.append(sum((v - mu) ** 2 for v in x) / n)
        g.append(sum((x[i] - mu) * (x[i + 1] - mu) for i in range(n - 1)) / n)
        x = [0.5 * (x[i] + x[i + 1]) for i in range(0, n, 2)]
    terms = [(g[i] / s[i]) ** 2 * 2 ** (d - i) for i in range(d)]
    M = [sum(terms[k:]) for k in range(d)]
    for k in range(d):
        if M[k] < chi2_q99(k + 1):
            break
    # stderr of the mean of those 2^d samples, rescaled to all n0 samples
    return math.sqrt(s[k] / 2 ** (d - k) * 2 ** d / n0), k


def json_arg(args):
    """Removes `--json OUT` from args (a list) and returns OUT, or None."""
    if "--json" not in args:
        return None
    i = args.index("--json")
    out = args[i + 1]
    del args[i:i + 2]
    return out


def main(argv):
    show = "--curve" in argv
    argv = [a for a in argv if a != "--curve"]
    first = None
    if "--first" in argv:
        i = argv.index("--first")
        first = int(argv[i + 1])
        del argv[i:i + 2]
    names = ["temp", "press"]
    res = {n: [] for n in names}
    for path in argv:
        cols = read(path, first)
        print(f"{path}: {len(cols[0])} samples")
        for name, x in zip(names, cols):
            curve = fp_curve(x)
            lev, nb, se, ee = fp_plateau(curve)
            js, jk = jonsson(x)
            tau = 0.5 * (se / curve[0][2]) ** 2  # integrated autocorr. time, steps
            res[name].append((mean(x), se))
            print(f"  {name:5s} mean {mean(x):.6f}  FP stderr {se:.6f} +- {ee:.6f}"
                  f" (level {lev}, {nb} blocks)  Jonsson {js:.6f} (level {jk})"
                  f"  tau_int {tau:.1f} steps")
            if show:
                print("    level  blocks  stderr      +-")
                for k, n, s_, e_ in curve:
                    if n >= 4:
                        mark = " <" if k == lev else ""
                        print(f"    {k:5d} {n:7d}  {s_:.6f}  {e_:.6f}{mark}")
    if len(argv) > 1:
        print(f"combined over {len(argv)} runs (inverse-variance weights):")
        for name in names:
            w = [1.0 / se ** 2 for _, se in res[name]]
            m = sum(wi * mi for wi, (mi, _) in zip(w, res[name])) / sum(w)
            chi2 = sum(((mi - m) / se) ** 2 for mi, se in res[name])
            print(f"  {name:5s} {m:.6f} +- {math.sqrt(1.0 / sum(w)):.6f}"
                  f"  chi2/dof {chi2:.2f}/{len(w) - 1}"
                  "  (seed-to-seed scatter vs. FP error bars)")


if __name__ == "__main__":
    main(sys.argv[1:])
