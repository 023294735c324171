#!/usr/bin/env python3
"""A free colloid's diffusion in periodic cells of several sizes against
the finite-size laws.

    python3 bench/colloid_diffusion.py --kT KT --eta ETA [--eta-err E] \\
        --a-h A [--a-h-err E] --a-r A [--a-r-err E] L=COMBINED ...

Each COMBINED is the output folder of `fluctus combine --out` over
independent runs (seeds) of one free sphere in a cubic cell of edge L (a
case like cases/sdpd-colloid-diffusion.toml, with a `body` observable that
has a `window`): its combined.json holds `body_diffusion` and
`body_rotational_diffusion` with their errors over runs, and names the run
folders, whose summaries give the body temperatures.

The translational law (Dünweg & Kremer, J. Chem. Phys. 99, 6983 (1993);
Yeh & Hummer, J. Phys. Chem. B 108, 15873 (2004); the O(a/L) and O(a^3/L^3)
terms of Hasimoto, J. Fluid Mech. 5, 317 (1959)), in the frame where the
total momentum is zero:

    D(L) = kT / (6 pi eta a_h) [1 - 2.837297 a_h / L + (4 pi / 3) (a_h / L)^3].

The rotational law (the periodic cell's leading correction):

    D_r(L) = kT / (8 pi eta a_r^3) (1 - V_p / L^3),   V_p = 4 pi a_r^3 / 3.

a_h and a_r come from elsewhere (the drag on a held sphere and the torque
on a turned one, bench/sphere_drag.py), eta from Green–Kubo or reverse
Poiseuille of the same fluid. The prediction's error propagates the errors
of eta, a_h and a_r as if independent (an upper bound: a_h from the drag
is fitted with the same eta, so eta a_h is better known than either).
"""

import argparse
import json
import math
import os
import sys


def d_trans(kt, eta, a, l):
    return kt / (6 * math.pi * eta * a) * (1 - 2.837297 * a / l + 4 * math.pi / 3 * (a / l) ** 3)


def d_rot(kt, eta, a, l):
    return kt / (8 * math.pi * eta * a**3) * (1 - 4 * math.pi * a**3 / (3 * l**3))


def spread(f, x, dx):
    """Error of f from the errors dx of its arguments x (finite differences)."""
    var = 0.0
    for i, d in enumerate(dx):
        if d > 0:
            hi = list(x)
            hi[i] += d
            var += (f(*hi) - f(*x)) ** 2
    return math.sqrt(var)


def load(arg):
    l_text, _, folder = arg.partition("=")
    try:
        l = float(l_text)
    except ValueError:
        sys.exit(f"{arg}: expected L=COMBINED_FOLDER, e.g. 12=runs/d12")
    path = os.path.join(folder, "combined.json")
    with open(path) as fh:
        c = json.load(fh)
    est = {e["quantity"]: e for e in c["estimates"]}
    for q in ("body_diffusion", "body_rotational_diffusion", "body_diffusion_msd"):
        if q not in est:
            sys.exit(f"{path}: no {q} estimate (were the runs made with a body window?)")
    kts = {"translational_temperature": [], "rotational_temperature": []}
    for run in c["runs"]:
        with open(os.path.join(run, "summary.json")) as fh:
            body = json.load(fh)["observables"]["body"]
        for k, v in kts.items():
            v.append(body[k]["mean"])
    return dict(l=l, folder=folder, d=est["body_diffusion"], msd=est["body_diffusion_msd"],
                dr=est["body_rotational_diffusion"], kts=kts)


def mean_err(xs):
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return m, float("nan")
    var = sum((x - m) ** 2 for x in xs) / (len(xs) - 1)
    return m, math.sqrt(var / len(xs))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kT", type=float, required=True)
    ap.add_argument("--eta", type=float, required=True)
    ap.add_argument("--eta-err", type=float, default=0.0)
    ap.add_argument("--a-h", type=float, required=True)
    ap.add_argument("--a-h-err", type=float, default=0.0)
    ap.add_argument("--a-r", type=float, required=True)
    ap.add_argument("--a-r-err", type=float, default=0.0)
    ap.add_argument("cells", nargs="+", metavar="L=COMBINED")
    a = ap.parse_args()
    print(f"kT {a.kT}  eta {a.eta} +- {a.eta_err}  a_h {a.a_h} +- {a.a_h_err}  a_r {a.a_r} +- {a.a_r_err}")
    print("L  L/a_h  runs  D(L) law  |  D (MSD)  dev  |  D (VACF, t*)  dev  |  D_r law  D_r  dev  |  body kT trans, rot")
    for cell in map(load, a.cells):
        l, d, dm, dr = cell["l"], cell["d"], cell["msd"], cell["dr"]
        pd = d_trans(a.kT, a.eta, a.a_h, l)
        pd_err = spread(lambda e, r: d_trans(a.kT, e, r, l), [a.eta, a.a_h], [a.eta_err, a.a_h_err])
        pr = d_rot(a.kT, a.eta, a.a_r, l)
        pr_err = spread(lambda e, r: d_rot(a.kT, e, r, l), [a.eta, a.a_r], [a.eta_err, a.a_r_err])
        def dev(e, law, law_err):
            x = e["value"] / law - 1
            err = math.hypot(e["stderr"] / law, e["value"] * law_err / law**2)
            return f"{e['value']:.4e} +- {e['stderr']:.2e}  {100 * x:+.1f} +- {100 * err:.1f} %"
        kt_t = mean_err(cell["kts"]["translational_temperature"])
        kt_r = mean_err(cell["kts"]["rotational_temperature"])
        print(
            f"{l:g}  {l / a.a_h:.2f}  {len(d['run_values'])}  {pd:.4e} +- {pd_err:.1e}  |  "
            f"{dev(dm, pd, pd_err)} [{dm['fit_from']:g}, {dm['plateau_time']:g}]  |  "
            f"{dev(d, pd, pd_err)} t* {d['plateau_time']:g}  |  "
            f"{pr:.4e} +- {pr_err:.1e}  {dev(dr, pr, pr_err)}  |  "
            f"{kt_t[0]:.4f} +- {kt_t[1]:.4f}, {kt_r[0]:.4f} +- {kt_r[1]:.4f}"
        )


if __name__ == "__main__":
    main()
