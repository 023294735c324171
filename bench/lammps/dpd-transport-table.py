#!/usr/bin/env python3
"""Transport reference of the standard DPD fluid from in.dpd-transport output.

usage: dpd-transport-table.py DIR [--json OUT.json]
  DIR holds s{seed}.gk (fix ave/correlate, "ave one" blocks), s{seed}.dif
  (<v(t).v(0)> and the MSD from origins every 8 time units, every 2 steps)
  and s{seed}.thermo
  (step temp press every 10 steps) for each seed.

The estimators are fluctus's, applied to LAMMPS's numbers:
* Green-Kubo: C(t) = the mean autocorrelation of the five traceless
  pressure-tensor components; eta(t) = V/kT * trapezoid integral of C from 0
  to t, kT = the seed's mean thermo temp; per block (segment) of the run.
  A seed's eta(t) = mean over its blocks, error sd/sqrt(K).
* D from the VACF: D(t) = (1/3) * trapezoid integral of <v(0).v(t)> over the
  2-step grid; per origin block; mean over blocks, error sd/sqrt(K).
* D from the MSD: least-squares slope of MSD(t) on [fit_from, window] / 6, per
  origin block (the MSD of one origin), mean and error over blocks.
Across seeds: the inverse-variance weighted mean, its error, chi^2/dof of the
seed values about it, and the error from the seed scatter alone.
"""
import glob
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blocking import fp_curve, fp_plateau, json_arg, mean  # noqa: E402

L = 8.0
DT = 0.01
ETA_TIMES = [0.24, 0.48, 0.96, 1.92, 2.56]  # on the multiple-tau grid (lags of 1 step)
VACF_TIMES = [0.48, 0.96, 1.92, 3.84, 7.68]  # on the grid of lags of 2 steps
MSD_FITS = [(1.0, 2.0), (1.0, 4.0), (2.0, 4.0), (4.0, 7.9)]


def read_gk(path):
    """Blocks of (lags, C(lag) mean over the five components); the block at
    step 0 (one sample) is dropped."""
    blocks = []
    cur = None
    for line in open(path):
        if line.startswith("#"):
            continue
        f = line.split()
        if len(f) == 2:
            cur = {"step": int(f[0]), "rows": []}
            blocks.append(cur)
        else:
            cur["rows"].append((int(f[1]), int(f[2]), [float(v) for v in f[3:]]))
    out = []
    for b in blocks:
        if b["rows"][0][1] < 2:
            continue
        if any(r[1] == 0 for r in b["rows"]):
            continue
        out.append([sum(r[2]) / len(r[2]) for r in b["rows"]])
    return out


def read_dif(path):
    """Origin blocks of (vacf, msd) rows every 2 steps, t = 0 first: a block
    starts where the MSD is zero (fix store/state took a new origin); an
    incomplete last block is dropped."""
    blocks = []
    for line in open(path):
        if line.startswith("#"):
            continue
        f = line.split()
        vacf, msd = float(f[1]), float(f[2])
        if msd < 1e-20:
            blocks.append([])
        blocks[-1].append((vacf, msd))
    n = max(len(b) for b in blocks)
    return [b for b in blocks if len(b) == n]


def read_thermo(path):
    t, p = [], []
    for line in open(path):
        if line.startswith("#"):
            continue
        f = line.split()
        if int(f[0]) == 0:
            continue
        t.append(float(f[1]))
        p.append(float(f[2]))
    return t, p


def multitau_grid(n, p=16, m=2):
    """fluctus's multiple-tau lag grid (src/correlator.rs): level 0 lags
    0 .. p-1, level k >= 1 lags j m^k for j = p/m .. p-1, while < n; each
    with its block length b = m^k."""
    out = [(j, 1) for j in range(min(p, n))]
    k = 1
    while True:
        b = m ** k
        lags = [(j * b, b) for j in range(p // m, p) if j * b < n]
        if not lags:
            return out
        out += lags
        k += 1


def multitau_view(c):
    """What a multiple-tau correlator reports for a process whose exact
    correlation is c (on the sample grid): at a level-k lag L the
    correlation of two block means of b samples, sum_d (b-|d|)/b^2 c(L+d).
    Returns (lags, values)."""
    lags, vals = [], []
    for lag, b in multitau_grid(len(c)):
        if lag + b - 1 >= len(c):
            break
        v = sum((b - abs(d)) * c[lag + d] for d in range(-(b - 1), b)) / (b * b)
        lags.append(lag)
        vals.append(v)
    return lags, vals


def trapz_on(lags, step, c):
    """Running trapezoid integral on an uneven lag grid (in samples)."""
    out, s = [0.0], 0.0
    for k in range(1, len(c)):
        s += 0.5 * (lags[k] - lags[k - 1]) * step * (c[k] + c[k - 1])
        out.append(s)
    return out


def multitau_bias(c_mean, step, times):
    """(multiple-tau integral - exact integral) at each time, from the mean
    correlation: the smoothing bias of fluctus's estimator."""
    exact = trapz_running(step, c_mean)
    lags, v = multitau_view(c_mean)
    mt = trapz_on(lags, step, v)
    out = {}
    for t in times:
        j = round(t / step)
        if j not in lags:
            continue
        out[t] = mt[lags.index(j)] - exact[j]
    return out


def trapz_running(dt, c):
    out, s = [0.0], 0.0
    for k in range(1, len(c)):
        s += 0.5 * dt * (c[k] + c[k - 1])
        out.append(s)
    return out


def ls_slope(ts, ys):
    mt, my = mean(ts), mean(ys)
    return sum((a - mt) * (b - my) for a, b in zip(ts, ys)) / sum((a - mt) ** 2 for a in ts)


def seg(values):
    k = len(values)
    m = mean(values)
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (k - 1))
    return m, sd / math.sqrt(k), k


def fp(x):
    _, _, se, _ = fp_plateau(fp_curve(x))
    return mean(x), se


def combine(pairs):
    w = [1.0 / (e * e) for _, e in pairs]
    m = sum(wi * v for wi, (v, _) in zip(w, pairs)) / sum(w)
    e = 1.0 / math.sqrt(sum(w))
    chi2 = sum(((v - m) / s) ** 2 for v, s in pairs)
    vals = [v for v, _ in pairs]
    n = len(vals)
    scatter = math.sqrt(sum((v - mean(vals)) ** 2 for v in vals) / (n - 1) / n) if n > 1 else float("nan")
    return {"value": m, "stderr": e, "chi2": chi2, "dof": n - 1, "scatter_stderr": scatter}


def main(d, json_out):
    seeds = sorted(int(re.search(r"s(\d+)\.gk$", p).group(1)) for p in glob.glob(os.path.join(d, "s*.gk")))
    per_seed = {}
    biases = {}
    for s in seeds:
        base = os.path.join(d, f"s{s}")
        if not os.path.exists(base + ".done"):
            print(f"# seed {s}: not finished, skipped", file=sys.stderr)
            continue
        temp, press = read_thermo(base + ".thermo")
        kt, kt_se = fp(temp)
        p, p_se = fp(press)
        vol = L ** 3
        rows = {}
        rows["kT"] = (kt, kt_se, None)
        rows["P"] = (p, p_se, None)
        gk = read_gk(base + ".gk")
        etas = [[vol / kt * x for x in trapz_running(DT, c)] for c in gk]
        for t in ETA_TIMES:
            j = round(t / DT)
            rows[f"eta({t:g})"] = seg([e[j] for e in etas])
        dif = read_dif(base + ".dif")
        dts = 2 * DT
        dv = [[x / 3.0 for x in trapz_running(dts, [r[0] for r in b])] for b in dif]
        for t in VACF_TIMES:
            j = round(t / dts)
            rows[f"D_vacf({t:g})"] = seg([x[j] for x in dv])
        for lo, hi in MSD_FITS:
            for every, tag in [(1, ""), (5, "/0.1")]:
                vals = []
                for b in dif:
                    ks = [k for k in range(0, len(b), every) if lo - 1e-9 <= k * dts <= hi + 1e-9]
                    vals.append(ls_slope([k * dts for k in ks], [b[k][1] for k in ks]) / 6.0)
                rows[f"D_msd({lo:g}..{hi:g}){tag}"] = seg(vals)
        per_seed[s] = rows
        gk_mean = [mean(col) for col in zip(*gk)]
        vacf_mean = [mean(col) for col in zip(*[[r[0] for r in b] for b in dif])]
        bias = {}
        for t, b in multitau_bias([vol / kt * x for x in gk_mean], DT, ETA_TIMES).items():
            bias[f"eta({t:g})"] = b
        for t, b in multitau_bias([x / 3.0 for x in vacf_mean], dts, VACF_TIMES).items():
            bias[f"D_vacf({t:g})"] = b
        biases[s] = bias
    if not per_seed:
        sys.exit("no finished seed")
    keys = list(next(iter(per_seed.values())).keys())
    print(f"# {len(per_seed)} seeds: {' '.join(str(s) for s in per_seed)}; L = {L:g}, N = {3 * int(L) ** 3}, dt = {DT}")
    print("| quantity | " + " | ".join(f"s{s}" for s in per_seed) + " | combined | chi2/dof | scatter error |")
    print("|---|" + "---|" * (len(per_seed) + 3))
    combined = {}
    for k in keys:
        pairs = [(per_seed[s][k][0], per_seed[s][k][1]) for s in per_seed]
        c = combine(pairs)
        combined[k] = c
        cells = " | ".join(f"{v:.5f}({e:.5f})" for v, e in pairs)
        print(f"| {k} | {cells} | {c['value']:.5f} ± {c['stderr']:.5f} | {c['chi2']:.2f}/{c['dof']} | {c['scatter_stderr']:.5f} |")
    mt = {k: mean([biases[s][k] for s in biases]) for k in next(iter(biases.values()))}
    print("# multiple-tau smoothing bias of fluctus's estimator (p = 16, m = 2), from the seeds' mean correlations:")
    for k, b in mt.items():
        print(f"#   {k}: {b:+.6f} ({100 * b / combined[k]['value']:+.3f} %)")
    blocks = {s: per_seed[s]["eta(0.96)"][2] for s in per_seed}
    origins = {s: per_seed[s]["D_vacf(0.96)"][2] for s in per_seed}
    print(f"# Green-Kubo blocks per seed: {blocks}; VACF/MSD origins per seed: {origins}")
    if json_out:
        doc = {
            "source": "LAMMPS in.dpd-transport (bench/lammps/dpd-transport-reference.md)",
            "L": L,
            "dt": DT,
            "seeds": list(per_seed),
            "per_seed": {str(s): {k: {"value": v[0], "stderr": v[1]} for k, v in per_seed[s].items()} for s in per_seed},
            "combined": combined,
            "multitau_bias": mt,
        }
        with open(json_out, "w") as fh:
            json.dump(doc, fh, indent=1)
            fh.write("\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    out = json_arg(args)
    main(args[0], out)
