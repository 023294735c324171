#!/usr/bin/env python3
"""Hydrodynamic radius from the drag on a held sphere in a periodic cell.

    python3 bench/sphere_drag.py --eta ETA [--eta-err E] [--fit RUN] [--rotation RUN[:CASE]] RUN[:CASE] ...

Each RUN is the output directory of a `sphere-drag`-style case: one held
sphere (`motion = "fixed"`) in a cubic box of edge L, the fluid pushed by a
constant acceleration g along x, a one-bin `profile` of the fluid along x
(`profile.csv`: the mean fluid velocity <u> with its error over segments)
and the `body` observable (`held_bodies[0].force_from_impulse`). The box,
g and the radius are read from CASE (default: the case file the summary
names, looked up from the current directory), so a run made with `--set`
overrides of those keys needs a CASE that has them.

At steady state the sphere takes the whole body force, F = N_f m g (the
impulse checks it). The cell-averaged (superficial) velocity is the fluid's
momentum per volume over its bulk mass density, U_s = N_f m <u> / (rho L^3),
rho as the solvent's [[particles]] entry asks (m / spacing^3 on a lattice,
m number_density at random). Stokes drag in a simple cubic array of spheres:

    F = 6 pi eta a U_s K(phi),   phi = 4 pi a^3 / (3 L^3),

with K from Hasimoto (J. Fluid Mech. 5, 317 (1959)) as extended by Sangani
& Acrivos (Int. J. Multiphase Flow 8, 343 (1982)),

    1/K = 1 - 1.7601 c^(1/3) + c - 1.5593 c^2 + 3.9799 c^(8/3) - 3.0734 c^(10/3),

which reproduces Zick & Homsy's (J. Fluid Mech. 115, 13 (1982)) table to
four digits for c <= 0.125 (2.008 at 0.027, 2.810 at 0.064, 4.292 at 0.125).

For every run the script solves F = 6 pi eta a U_s K(4 pi a^3 / 3 L^3) for
a (the hydrodynamic radius a_h) with its error from <u>'s. With --fit RUN
it also takes that run's a_h and predicts <u> (hence K) in the others:
the deviation is the test of the finite-phi drag law.

With --rotation RUN (a `colloid-rotation`-style run: one sphere turned at
an imposed angular velocity Omega in a cubic cell) it gives the rotational
radius from the torque the solvent takes (the angular impulse's, component
along Omega), T = 8 pi eta a_r^3 Omega / (1 - phi), phi = 4 pi a_r^3 / 3 L^3
(the periodic cell's leading correction, the inverse of
D_r(L) = kT (1 - V_p / L^3) / (8 pi eta a_r^3)).
"""

import argparse
import csv
import json
import math
import os
import sys
import tomllib

ZICK_HOMSY = [(0.027, 2.008), (0.064, 2.810), (0.125, 4.292)]


def k_sc(c):
    """Drag coefficient of a simple cubic array at volume fraction c."""
    s = c ** (1.0 / 3.0)
    inv = 1 - 1.7601 * s + c - 1.5593 * c**2 + 3.9799 * c ** (8 / 3) - 3.0734 * c ** (10 / 3)
    return 1.0 / inv


def solve_a(f, eta, us, l):
    """a with 6 pi eta a us K(4 pi a^3 / 3 l^3) = f (bisection; K grows with a)."""
    g = lambda a: 6 * math.pi * eta * a * us * k_sc(4 * math.pi * a**3 / (3 * l**3)) - f
    lo, hi = 1e-6, 0.49 * l
    if g(lo) > 0 or g(hi) < 0:
        return float("nan")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(mid) > 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def read(arg):
    """RUN[:CASE] -> (run, its summary, the case)."""
    run, _, case_path = arg.partition(":")
    with open(os.path.join(run, "summary.json")) as fh:
        s = json.load(fh)
    with open(case_path or s["case"], "rb") as fh:
        return run, s, tomllib.load(fh)


def load(arg):
    run, s, case = read(arg)
    with open(os.path.join(run, "profile.csv")) as fh:
        rows = list(csv.DictReader(fh))
    if len(rows) != 1:
        sys.exit(f"{run}/profile.csv: expected one bin along x, found {len(rows)}")
    u, du = float(rows[0]["velocity_x"]), float(rows[0]["velocity_x_stderr"])
    box = case["system"]["box"]
    if not (box[0] == box[1] == box[2]):
        sys.exit(f"{run}: the drag law here is for a cubic cell, box is {box}")
    l = box[0]
    g = case["acceleration"][0]["g"][0]
    body = s["observables"]["body"]["held_bodies"][0]
    f_imp, df_imp = body["force_from_impulse"][0], body["force_from_impulse_stderr"][0]
    radius = case["body"][0]["radius"]
    n_f = body["first_tag"]  # the fluid first in tag order, the sites after it
    n_sites = s["particles"] - n_f
    # The solvent's bulk density: what its [[particles]] entry asks for (a
    # lattice's 1/spacing^3 or number_density), the first non-body species.
    bodies = {b["species"] for b in case["body"]}
    fluid = next(p for p in case["particles"] if p["species"] not in bodies)
    mass = fluid.get("mass", 1.0)
    if "number_density" in fluid:
        rho = mass * fluid["number_density"]
    else:
        rho = mass / fluid.get("spacing", 1.0) ** 3
    f = n_f * mass * g
    us, dus = n_f * mass * u / (rho * l**3), n_f * mass * du / (rho * l**3)
    integ = case["integrator"]
    dt, steps, t_eq = integ["dt"], s["steps"], integ.get("equilibration", 0)
    # The mean flow starts from rest and relaxes as N_f m du/dt = F - zeta u,
    # in tau = N_f m <u> / F; the production mean of u then falls short of
    # the steady u by ~ tau exp(-t_eq / tau) / T_prod (the impulse shows the
    # same shortfall). Reported so that a too-short equilibration is seen.
    tau = n_f * mass * u / f
    t_eq, t_prod = t_eq * dt, (steps - t_eq) * dt
    shortfall = tau * math.exp(-t_eq / tau) / t_prod if t_prod > 0 else float("nan")
    return dict(run=run, l=l, g=g, n_f=n_f, n_sites=n_sites, f=f, f_imp=f_imp, df_imp=df_imp,
                u=u, du=du, us=us, dus=dus, rho=rho, radius=radius, tau=tau, t_eq=t_eq, shortfall=shortfall)


def rotation(arg, eta, eta_err):
    run, s, case = read(arg)
    l = case["system"]["box"][0]
    om = case["body"][0]["angular_velocity"]
    w = math.sqrt(sum(x * x for x in om))
    b = s["observables"]["body"]["held_bodies"][0]
    t = -sum(x * o for x, o in zip(b["torque_from_impulse"], om)) / w  # the solvent's drag opposes Omega
    dt = math.sqrt(sum((e * o) ** 2 for e, o in zip(b["torque_from_impulse_stderr"], om))) / w

    def a_of(torque, eta):
        a = (torque / (8 * math.pi * eta * w)) ** (1 / 3)
        for _ in range(100):
            phi = 4 * math.pi * a**3 / (3 * l**3)
            a = (torque * (1 - phi) / (8 * math.pi * eta * w)) ** (1 / 3)
        return a

    a = a_of(t, eta)
    da = math.hypot(a_of(t + dt, eta) - a, a_of(t, eta + eta_err) - a if eta_err else 0.0)
    print(f"rotation {run}: L {l:g}  Omega {w:g}  torque {t:.4f} +- {dt:.4f}  a_r {a:.4f} +- {da:.4f}  "
          f"Re_r = Omega a^2 rho / eta {w * a * a / eta:.3f} (rho = 1)")
    return a, da


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--eta", type=float, required=True, help="the fluid's shear viscosity")
    ap.add_argument("--eta-err", type=float, default=0.0, help="its standard error")
    ap.add_argument("--fit", help="the run whose a_h predicts the others")
    ap.add_argument("--rotation", help="a run of a sphere turned at imposed Omega: its a_r")
    a = ap.parse_args()
    for c, k in ZICK_HOMSY:
        assert abs(k_sc(c) - k) < 2e-3 * k, (c, k_sc(c), k)
    rs = [load(r) for r in a.runs]
    print(f"eta = {a.eta} +- {a.eta_err}")
    print("run  L  g  N_f  F=N_f m g  F(impulse)  <u>  U_s  a_h  phi_h  K(phi_h)  Re=rho U_s 2a_h/eta")
    for r in rs:
        ah = solve_a(r["f"], a.eta, r["us"], r["l"])
        # error: from U_s and from eta (a K(a) is fixed by F / (6 pi eta U_s))
        ah_u = solve_a(r["f"], a.eta, r["us"] + r["dus"], r["l"])
        ah_e = solve_a(r["f"], a.eta + a.eta_err, r["us"], r["l"]) if a.eta_err else ah
        r["ah"], r["dah"] = ah, math.hypot(ah - ah_u, ah - ah_e)
        phi = 4 * math.pi * ah**3 / (3 * r["l"] ** 3)
        r["phi"] = phi
        print(f"{r['run']}  {r['l']:g}  {r['g']:g}  {r['n_f']}  {r['f']:.4f}  {r['f_imp']:.4f} +- {r['df_imp']:.4f}  "
              f"{r['u']:.5f} +- {r['du']:.5f}  {r['us']:.5f}  {ah:.4f} +- {r['dah']:.4f}  {phi:.4f}  {k_sc(phi):.4f}  "
              f"{r['rho'] * r['us'] * 2 * ah / a.eta:.3f}")
        if r["shortfall"] > 0.2 * r["du"] / r["u"]:
            print(f"  {r['run']}: the mean flow relaxes in tau = {r['tau']:.1f}; after {r['t_eq']:g} time units of "
                  f"equilibration <u> still falls short by ~{100 * r['shortfall']:.2f} % (its error "
                  f"{100 * r['du'] / r['u']:.2f} %): equilibrate for >= {5 * r['tau']:.0f}")
    if a.rotation:
        ar, dar = rotation(a.rotation, a.eta, a.eta_err)
        for r in rs:
            print(f"  a_r / a_h({r['run']}) - 1 = {100 * (ar / r['ah'] - 1):+.2f} % +- "
                  f"{100 * math.hypot(dar / r['ah'], ar * r['dah'] / r['ah'] ** 2):.2f} %")
    if a.fit:
        ref = next((r for r in rs if os.path.normpath(r["run"]) == os.path.normpath(a.fit.partition(":")[0])), None)
        if ref is None:
            sys.exit(f"--fit {a.fit}: not among the runs")
        ah = ref["ah"]
        print(f"a_h = {ah:.4f} +- {ref['dah']:.4f} from {ref['run']}; predicted against measured:")
        for r in rs:
            if r is ref:
                continue
            phi = 4 * math.pi * ah**3 / (3 * r["l"] ** 3)
            k_pred = k_sc(phi)
            k_meas = r["f"] / (6 * math.pi * a.eta * ah * r["us"])
            dk = k_meas * r["dus"] / r["us"]
            print(f"  {r['run']}: phi_h {phi:.4f}  K predicted {k_pred:.4f}  measured {k_meas:.4f} +- {dk:.4f}  "
                  f"deviation {100 * (k_meas / k_pred - 1):+.2f} % +- {100 * dk / k_pred:.2f} %")


if __name__ == "__main__":
    main()
