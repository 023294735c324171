#!/usr/bin/env python3
"""Issue 17's study: Green-Kubo and transverse-current viscosity over independent seeds.

Runs (or reads) one case over seeds and tabulates, for every estimator, the mean, the
seed scatter (sd), the median quoted error and chi^2 of the seeds' values about their
weighted mean with each seed's own quoted error (dof = seeds - 1):
  * the summary's Green-Kubo value (its plateau rule),
  * the running integral read at fixed t (stress_acf.csv: viscosity, viscosity_stderr),
  * the transverse-current eta (k -> 0) and eta(k) per mode, if the case observes it,
  * the VACF diffusion coefficient (summary), if it observes vacf.

    .venv/bin/python bench/gk-seeds.py CASE OUTROOT SEEDS... [--set PATH=VALUE ...] [--read]

--read only reads OUTROOT/s<seed>/ (no runs). FLUCTUS names the binary
(default target/release/fluctus); FLUCTUS_MODELS is passed through.
"""
import json
import os
import subprocess
import sys

import numpy as np
from scipy import stats as st

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLUCTUS = os.environ.get("FLUCTUS", os.path.join(ROOT, "target/release/fluctus"))


def read_csv(path):
    with open(path) as f:
        names = f.readline().strip().split(",")
        rows = [[float(x) if x else np.nan for x in line.strip().split(",")] for line in f if line.strip()]
    a = np.array(rows)
    return {n: a[:, k] for k, n in enumerate(names)}


def chi2_line(name, vals, errs):
    vals, errs = np.asarray(vals, float), np.asarray(errs, float)
    ok = np.isfinite(vals) & np.isfinite(errs) & (errs > 0)
    vals, errs = vals[ok], errs[ok]
    n = len(vals)
    if n < 2:
        return f"| {name} | – | – | – | – | – |"
    w = 1 / errs**2
    wm = (w * vals).sum() / w.sum()
    chi2 = (((vals - wm) / errs) ** 2).sum()
    lo, hi = st.chi2.ppf(0.025, n - 1), st.chi2.ppf(0.975, n - 1)
    flag = "" if lo <= chi2 <= hi else " **out**"
    return (f"| {name} | {vals.mean():.4f} ± {vals.std(ddof=1) / np.sqrt(n):.4f} | {vals.std(ddof=1):.4f} | "
            f"{np.median(errs):.4f} | {chi2:.1f}/{n - 1} [{lo:.1f}, {hi:.1f}]{flag} |")


def main():
    args = sys.argv[1:]
    read_only = "--read" in args
    args = [a for a in args if a != "--read"]
    sets = []
    while "--set" in args:
        k = args.index("--set")
        sets += ["--set", args[k + 1]]
        del args[k:k + 2]
    case, root, seeds = args[0], args[1], [int(s) for s in args[2:]]
    for s in seeds:
        out = os.path.join(root, f"s{s}")
        if not read_only:
            cmd = [FLUCTUS, "run", case, "--out", out, "--set", f"system.seed={s}"] + sets
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    summ = {s: json.load(open(os.path.join(root, f"s{s}", "summary.json"))) for s in seeds}
    print(f"# {case}, seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}), {' '.join(sets)}")
    print("| estimator | mean ± se | sd over seeds | median quoted error | chi2/dof [95 % band] |")
    print("|---|---|---|---|---|")
    obs = {s: summ[s].get("observables", {}) for s in seeds}
    if all("viscosity" in obs[s] for s in seeds):
        v = [obs[s]["viscosity"] for s in seeds]
        print(chi2_line("GK plateau rule", [x["value"] for x in v], [x["stderr"] for x in v]))
        ts = [x["plateau_time"] for x in v]
        print(f"| (t* from {min(ts)} to {max(ts)}) | | | | |")
        acf = {s: read_csv(os.path.join(root, f"s{s}", "stress_acf.csv")) for s in seeds}
        t = acf[seeds[0]]["time"]
        for tr in [0.24, 0.48, 0.96, 1.44, 1.92, 2.56, 3.84, 5.12, 7.68]:
            j = int(np.argmin(abs(t - tr)))
            if abs(t[j] - tr) > 0.02 * tr:
                continue
            print(chi2_line(f"GK I(t = {t[j]:.2f})", [acf[s]["viscosity"][j] for s in seeds],
                            [acf[s]["viscosity_stderr"][j] for s in seeds]))
    if all("transverse_current" in obs[s] for s in seeds):
        tc = [obs[s]["transverse_current"] for s in seeds]
        print(chi2_line(f"TC eta ({tc[0]['extrapolation']})", [x["viscosity"]["value"] for x in tc],
                        [x["viscosity"]["stderr"] for x in tc]))
        for q in range(len(tc[0]["modes"])):
            if all(len(x["modes"]) > q for x in tc):
                m = [x["modes"][q] for x in tc]
                print(chi2_line(f"TC eta(k = {m[0]['k']:.3f})", [x["viscosity"] for x in m],
                                [x["viscosity_stderr"] for x in m]))
    for s0 in seeds[:1]:
        for k, d in enumerate(obs[s0].get("diffusion", [])):
            vals = [obs[s]["diffusion"][k] for s in seeds]
            print(chi2_line(f"D {d['method']} ({d['species']})", [x["value"] for x in vals],
                            [x["stderr"] for x in vals]))
    kt = [obs[s]["temperature"]["mean"] for s in seeds if "temperature" in obs[s]]
    if kt:
        print(f"\nkT over seeds: {np.mean(kt):.5f} (sd {np.std(kt, ddof=1):.5f})")


if __name__ == "__main__":
    main()
