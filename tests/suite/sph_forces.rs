#![allow(clippy::needless_range_loop)]
//! SPH/SDPD pair forces: antisymmetry, the analytic force at kT = 0, the
//! fluctuation–dissipation theorem of every viscous form, and which forms
//! conserve angular momentum.

use fluctus::kernel::{Kernel, Lucy, Smoothing, WendlandC2};
use fluctus::noise::NoiseKind;
use fluctus::pair::{PairGeom, StepContext, Vector};
use fluctus::sph::{Sdpd, SphPoint, ViscousForm};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn geom<const D: usize>(rij: Vector<D>, vij: Vector<D>, ti: u32, tj: u32) -> PairGeom<D> {
    let r = rij.norm();
    PairGeom { rij, r2: r * r, r, inv_r: 1.0 / r, vij, tag_i: ti, tag_j: tj, kind: 0 }
}

fn ctx(step: u64, dt: f64) -> StepContext {
    StepContext::new(31, step, dt)
}

fn point(rng: &mut Xoshiro256PlusPlus) -> SphPoint {
    let rho = 0.9 + 0.2 * rng.random::<f64>();
    SphPoint::new(rho, rng.random::<f64>() - 0.3, 0.5 + rng.random::<f64>())
}

/// The forms (with ζ where the form has one) every test runs over.
fn forms() -> [(ViscousForm, f64); 4] {
    [(ViscousForm::General, 0.0), (ViscousForm::General, 0.6), (ViscousForm::Morris, 0.0), (ViscousForm::Central, 0.0)]
}

fn antisymmetry<K: Kernel, const D: usize>() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    for (form, zeta) in forms() {
        let s = Sdpd::<K, D>::new(2.0, form, 1.3, zeta, 0.8);
        for k in 0..300 {
            let rij = Vector::<D>::from_fn(|_, _| rng.random::<f64>() * 2.2 - 1.1);
            if rij.norm() >= 2.0 {
                continue;
            }
            let vij = Vector::<D>::from_fn(|_, _| rng.random::<f64>() - 0.5);
            let (pi, pj) = (point(&mut rng), point(&mut rng));
            let c = ctx(k, 0.01);
            let a = s.eval(&geom(rij, vij, 5, 9), &pi, &pj, &c);
            let b = s.eval(&geom(-rij, -vij, 9, 5), &pj, &pi, &c);
            assert_eq!(a.force.conservative, -b.force.conservative, "{form:?}");
            assert_eq!(a.force.dissipative, -b.force.dissipative, "{form:?}");
            assert_eq!(a.force.random, -b.force.random, "{form:?}");
            assert!(a.force.random.norm() > 0.0);
            assert_eq!((a.drho_i, a.drho_j), (b.drho_j, b.drho_i));
        }
    }
}

#[test]
fn every_part_is_antisymmetric_bit_for_bit() {
    antisymmetry::<Lucy, 2>();
    antisymmetry::<Lucy, 3>();
    antisymmetry::<WendlandC2, 3>();
}

/// At kT = 0: f_C = m_i m_j (P_i + P_j)(−dW/dr) e with dW/dr by central
/// difference of W; f_D from the seed's eq. 41 written out by hand (3-D);
/// the continuity rates m_j v_ij·∇_i W.
#[test]
fn forces_at_zero_temperature_are_the_equations() {
    let h = 2.5;
    let (eta, zeta) = (1.3, 0.4);
    let s = Sdpd::<Lucy, 3>::new(h, ViscousForm::General, eta, zeta, 0.0);
    let w = Smoothing::<Lucy, 3>::new(h);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    for _ in 0..200 {
        let rij = Vector::<3>::from_fn(|_, _| rng.random::<f64>() * 2.8 - 1.4);
        let r = rij.norm();
        if !(0.05..2.45).contains(&r) {
            continue;
        }
        let vij = Vector::<3>::from_fn(|_, _| rng.random::<f64>() - 0.5);
        let (pi, pj) = (point(&mut rng), point(&mut rng));
        let out = s.eval(&geom(rij, vij, 1, 2), &pi, &pj, &ctx(0, 0.01));
        let d = 1e-6;
        let dwdr = (w.w(r + d) - w.w(r - d)) / (2.0 * d);
        let e = rij / r;
        let fc = e * (pi.mass * pj.mass * (pi.p_rho2 + pj.p_rho2) * (-dwdr));
        approx::assert_relative_eq!(out.force.conservative, fc, max_relative = 1e-7, epsilon = 1e-10);
        let fp = pi.mass * pj.mass * (-dwdr / r) * pi.inv_rho * pj.inv_rho;
        let fd = -(vij * (5.0 * eta / 3.0 - zeta) + e * (5.0 * (zeta + eta / 3.0) * e.dot(&vij))) * fp;
        approx::assert_relative_eq!(out.force.dissipative, fd, max_relative = 1e-7, epsilon = 1e-10);
        let grad_i = e * dwdr;
        approx::assert_relative_eq!(out.drho_i, pj.mass * vij.dot(&grad_i), max_relative = 1e-7, epsilon = 1e-10);
        approx::assert_relative_eq!(out.drho_j, pi.mass * vij.dot(&grad_i), max_relative = 1e-7, epsilon = 1e-10);
        assert_eq!(out.force.random, Vector::<3>::zeros());
    }
}

/// The fluctuation–dissipation theorem pair by pair, ⟨f_R f_Rᵀ⟩ Δt = 2 kT Γ,
/// with Γ the friction the dissipative force actually applies
/// (f_D = −Γ v_ij, its columns probed with unit relative velocities — not
/// the code's own coefficients), for every form, 2-D and 3-D, Gaussian and
/// uniform increments alternating over the forms: each of the D² entries
/// within 4 standard errors (n = 200 000 steps of one pair). The standard
/// error is the one the expected covariance C = 2kTΓ implies, not the
/// sample's own (which a heavy-tailed noise would widen with its mean):
/// for f = Aξ, Var(f_x f_y) = C_xx C_yy + C_xy² + κ₄ Σ_k A_xk² A_yk², with
/// ξ's excess kurtosis κ₄ zero for Gaussian and −6/5 for uniform
/// increments, so √((C_xx C_yy + C_xy²)/n) is exact for the first and an
/// upper bound for the second. (The coefficients themselves are pinned to
/// the closed forms of Español & Revenga 2003 in `src/sph`'s unit tests.)
fn fdt<const D: usize>() {
    let (kt, eta, dt, n) = (0.7, 1.1, 0.01, 200_000u64);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
    let rij = Vector::<D>::from_fn(|_, _| rng.random::<f64>() - 0.5);
    let vij = Vector::<D>::zeros();
    let (pi, pj) = (point(&mut rng), point(&mut rng));
    for ((form, zeta), noise) in forms().into_iter().zip([NoiseKind::Gaussian, NoiseKind::Uniform].into_iter().cycle())
    {
        let s = Sdpd::<Lucy, D>::new(2.0, form, eta, zeta, kt).with_noise(noise);
        let mut gamma = [[0.0; D]; D];
        for y in 0..D {
            let unit = Vector::<D>::from_fn(|k, _| (k == y) as u8 as f64);
            let fd = s.eval(&geom(rij, unit, 11, 4), &pi, &pj, &ctx(0, dt)).force.dissipative;
            for x in 0..D {
                gamma[x][y] = -fd[x];
            }
        }
        assert!(gamma[0][0] > 0.0, "{form:?}: no friction");
        let mut sum = [[0.0; D]; D];
        for step in 0..n {
            let f = s.eval(&geom(rij, vij, 11, 4), &pi, &pj, &ctx(step, dt)).force.random * dt.sqrt();
            for x in 0..D {
                for y in 0..D {
                    sum[x][y] += f[x] * f[y];
                }
            }
        }
        let c = |x: usize, y: usize| 2.0 * kt * gamma[x][y];
        for x in 0..D {
            for y in 0..D {
                let mean = sum[x][y] / n as f64;
                let se = ((c(x, x) * c(y, y) + c(x, y) * c(y, x)) / n as f64).sqrt();
                let want = c(x, y);
                assert!(
                    (mean - want).abs() < 4.0 * se,
                    "{D}-D {form:?} zeta {zeta} {noise:?}: <f{x} f{y}> dt = {mean:.5} ± {se:.5}, want {want:.5}"
                );
            }
        }
    }
}

#[test]
fn random_force_satisfies_fluctuation_dissipation() {
    fdt::<2>();
    fdt::<3>();
}

/// Net torque Σ_pairs r_ij × f_ij of a cluster (no periodic images): zero
/// to round-off for the central form, clearly not for the others (their
/// viscous v_ij term and matrix noise are not along e). The pressure force is
/// central in every form.
#[test]
fn angular_momentum_is_conserved_by_the_central_form_only() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
    let n = 40;
    let x: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| 3.0 * rng.random::<f64>())).collect();
    let v: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| rng.random::<f64>() - 0.5)).collect();
    let pts: Vec<SphPoint> = (0..n).map(|_| point(&mut rng)).collect();
    for (form, zeta) in forms() {
        for kt in [0.0, 1.0] {
            let s = Sdpd::<Lucy, 3>::new(2.0, form, 1.0, zeta, kt);
            let (mut torque, mut scale) = (Vector::<3>::zeros(), 0.0);
            let mut conservative_torque = Vector::<3>::zeros();
            for i in 0..n {
                for j in i + 1..n {
                    let rij = x[i] - x[j];
                    if rij.norm() >= 2.0 {
                        continue;
                    }
                    let g = geom(rij, v[i] - v[j], i as u32, j as u32);
                    let f = s.eval(&g, &pts[i], &pts[j], &ctx(3, 0.01)).force;
                    torque += rij.cross(&f.total());
                    conservative_torque += rij.cross(&f.conservative);
                    scale += rij.norm() * f.total().norm();
                }
            }
            assert!(conservative_torque.norm() < 1e-13 * scale);
            let rel = torque.norm() / scale;
            if form.is_central() {
                assert!(rel < 1e-13, "{form:?} kT {kt}: relative torque {rel:e}");
            } else {
                assert!(rel > 1e-3, "{form:?} kT {kt}: relative torque {rel:e} should not vanish");
            }
        }
    }
}
