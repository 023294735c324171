#!/usr/bin/env python3
"""Per-seed table and JSON of the standard DPD fluid's kT and P from LAMMPS
(run-dpd-stats.sh output; blocking.py's Flyvbjerg-Petersen errors).

usage: dpd-stats-table.py DIR [--json OUT.json]
  DIR holds d{dim}_dt{dt}_s{seed}.dat (rows "step temp press", every step of
  the production run) with a matching .done for each finished run.
Per (dim, dt): each seed's mean and FP error; the inverse-variance weighted
mean, its error, chi^2/dof of the seeds about it, and the error from the seed
scatter alone. The JSON gives, per group, the mean with the larger of the two
errors (what tests/suite/equilibrium.rs compares against) and every seed.
"""
import glob
import json
import math
import os
import re
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from blocking import fp_curve, fp_plateau, json_arg, mean, read  # noqa: E402


def main(d, json_out):
    groups = defaultdict(dict)
    for path in sorted(glob.glob(os.path.join(d, "d*_dt*_s*.dat"))):
        m = re.search(r"d(\d)_dt([0-9.]+)_s(\d+)\.dat$", path)
        if not os.path.exists(path[:-4] + ".done"):
            continue
        dim, dt, seed = int(m.group(1)), m.group(2), int(m.group(3))
        cols = read(path)
        row = {}
        for name, x in zip(["kT", "P"], cols):
            _, _, se, _ = fp_plateau(fp_curve(x))
            row[name] = (mean(x), se, len(x))
        groups[(dim, dt)][seed] = row
    doc = {"source": "LAMMPS in.dpd-stats / in.dpd-stats-2d (bench/lammps/dpd-reference.md)", "groups": []}
    for (dim, dt), seeds in sorted(groups.items()):
        print(f"\n### {dim}-D, dt = {dt}: {len(seeds)} seeds, {next(iter(seeds.values()))['kT'][2]} samples each\n")
        print("| seed | kT | P |")
        print("|---|---|---|")
        for s, r in seeds.items():
            print(f"| {s} | {r['kT'][0]:.6f}({r['kT'][1]:.6f}) | {r['P'][0]:.5f}({r['P'][1]:.5f}) |")
        entry = {"dim": dim, "dt": float(dt), "seeds": list(seeds)}
        line = []
        for name in ["kT", "P"]:
            pairs = [(r[name][0], r[name][1]) for r in seeds.values()]
            w = [1 / e ** 2 for _, e in pairs]
            mu = sum(wi * v for wi, (v, _) in zip(w, pairs)) / sum(w)
            err = 1 / math.sqrt(sum(w))
            chi2 = sum(((v - mu) / e) ** 2 for v, e in pairs)
            vals = [v for v, _ in pairs]
            n = len(vals)
            scatter = math.sqrt(sum((v - mean(vals)) ** 2 for v in vals) / (n - 1) / n)
            entry[name] = {"value": mu, "stderr": max(err, scatter), "weighted_stderr": err,
                           "scatter_stderr": scatter, "chi2": chi2, "dof": n - 1}
            line.append(f"{name} {mu:.6f} ± {err:.6f} (scatter {scatter:.6f}), chi2/dof {chi2:.2f}/{n - 1}")
        print("\ncombined: " + "; ".join(line))
        doc["groups"].append(entry)
    if json_out:
        with open(json_out, "w") as fh:
            json.dump(doc, fh, indent=1)
            fh.write("\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    out = json_arg(args)
    main(args[0], out)
