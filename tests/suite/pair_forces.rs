//! Pair-force physics against its formulas: kT = 0 analytic forces, exact
//! antisymmetry, and the variance of the random part.

use fluctus::noise::{NoiseKind, Stream};
use fluctus::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
use fluctus::pair::lj::{LennardJones, LjParams};
use fluctus::pair::{PairEvaluator, PairGeom, PairTable, StepContext, Sum, Vector};

fn dpd(a: f64, gamma: f64, kt: f64, rc: f64, s: f64) -> Sum<SoftRepulsion, DpdThermostat> {
    let mut soft = PairTable::new(1, SoftParams::default());
    soft.set(0, 0, SoftParams::new(a, rc));
    let mut t = PairTable::new(1, ThermostatParams::default());
    t.set(0, 0, ThermostatParams::new(gamma, kt, rc, s));
    Sum(SoftRepulsion { table: soft }, DpdThermostat::new(t, PairTable::new(1, NoiseKind::Gaussian)))
}

fn geom(rij: Vector<3>, vij: Vector<3>, ti: u32, tj: u32) -> PairGeom<3> {
    PairGeom { rij, r2: rij.norm_squared(), r: rij.norm(), inv_r: 1.0 / rij.norm(), vij, tag_i: ti, tag_j: tj, kind: 0 }
}

fn ctx(step: u64, dt: f64) -> StepContext {
    StepContext::new(99, step, dt)
}

/// At kT = 0: F = [a w − γ w² (e·v)] e, w = 1 − r/r_c, exactly the formula.
#[test]
fn zero_temperature_dpd_matches_analytic_force() {
    let e = dpd(25.0, 4.5, 0.0, 1.0, 2.0);
    for (r, v) in [
        (Vector::<3>::new(0.3, -0.2, 0.1), Vector::<3>::new(1.0, 0.5, -2.0)),
        (Vector::<3>::new(-0.7, 0.05, 0.4), Vector::<3>::new(-0.3, 0.0, 0.9)),
        (Vector::<3>::new(0.99, 0.0, 0.0), Vector::<3>::new(3.0, 0.0, 0.0)),
    ] {
        let g = geom(r, v, 3, 8);
        let f = e.eval(&g, &ctx(1, 0.04));
        let rn = r.norm();
        let ev = r.dot(&v) / rn;
        let w = 1.0 - rn;
        let want_c = r / rn * (25.0 * w);
        let want_d = r / rn * (-4.5 * w * w * ev);
        approx::assert_relative_eq!(f.conservative, want_c, max_relative = 1e-14);
        approx::assert_relative_eq!(f.dissipative, want_d, max_relative = 1e-14);
        assert_eq!(f.random, Vector::<3>::zeros());
        approx::assert_relative_eq!(f.energy, 0.5 * 25.0 * w * w, max_relative = 1e-14);
    }
    // Beyond the cutoff: nothing.
    let f = e.eval(&geom(Vector::<3>::new(1.0, 0.2, 0.0), Vector::<3>::repeat(1.0), 0, 1), &ctx(1, 0.04));
    assert_eq!(f.total(), Vector::<3>::zeros());
}

/// Generalised weights (dpd/ext): w_D = w^s at kT = 0.
#[test]
fn generalised_weight_exponent() {
    let e = dpd(0.0, 2.0, 0.0, 1.2, 0.5);
    let r = Vector::<3>::new(0.4, 0.3, 0.0);
    let v = Vector::<3>::new(1.0, -1.0, 0.5);
    let f = e.eval(&geom(r, v, 0, 1), &ctx(0, 0.01));
    let w: f64 = 1.0 - 0.5 / 1.2;
    let want = r / 0.5 * (-2.0 * w.powf(0.5) * (r.dot(&v) / 0.5));
    approx::assert_relative_eq!(f.dissipative, want, max_relative = 1e-14);
}

/// f_ij = −f_ji bit for bit, every part, at kT > 0 (same step, swapped pair).
#[test]
fn pair_forces_are_exactly_antisymmetric() {
    let e = Sum(dpd(25.0, 4.5, 1.0, 1.0, 2.0), {
        let mut t = PairTable::new(1, LjParams::default());
        t.set(0, 0, LjParams::new(1.0, 0.8, 2f64.powf(1.0 / 6.0) * 0.8, true));
        LennardJones { table: t }
    });
    let mut n = 0;
    for k in 0..200u32 {
        let x = (k as f64 * 0.618).fract() - 0.5;
        let y = (k as f64 * 0.414).fract() - 0.5;
        let z = (k as f64 * 0.732).fract() - 0.5;
        let r = Vector::<3>::new(x, y, z) * 1.6;
        let v = Vector::<3>::new(z, -x, 2.0 * y);
        let c = ctx(k as u64, 0.04);
        let fij = e.eval(&geom(r, v, k, 1000 + k), &c);
        let fji = e.eval(&geom(-r, -v, 1000 + k, k), &c);
        assert_eq!(fij.conservative, -fji.conservative);
        assert_eq!(fij.dissipative, -fji.dissipative);
        assert_eq!(fij.random, -fji.random);
        if fij.random != Vector::<3>::zeros() {
            n += 1;
        }
    }
    assert!(n > 50, "too few pairs inside the cutoff ({n})");
}

/// The random force has variance σ² w² / Δt along e (σ² = 2γkT), and the
/// same step and pair give the same number, a new step a new one.
#[test]
fn random_force_variance_follows_fluctuation_dissipation() {
    let (gamma, kt, dt) = (4.5, 1.3, 0.02);
    let e = dpd(0.0, gamma, kt, 1.0, 2.0);
    let r = Vector::<3>::new(0.6, 0.0, 0.0);
    let v = Vector::<3>::zeros();
    let n = 200_000;
    let mut s1 = 0.0;
    let mut s2 = 0.0;
    for step in 0..n {
        let f = e.eval(&geom(r, v, 5, 6), &ctx(step, dt));
        let x = f.random[0];
        s1 += x;
        s2 += x * x;
    }
    let mean = s1 / n as f64;
    let var = s2 / n as f64 - mean * mean;
    let w = 0.4;
    let want = 2.0 * gamma * kt * w * w / dt;
    // Standard error of a Gaussian variance: want·√(2/n) (≈ 0.3 % here); 4σ.
    assert!((var / want - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(), "var {var} want {want}");
    assert!(mean.abs() < 4.0 * (want / n as f64).sqrt());
    let c = ctx(7, dt);
    assert_eq!(e.eval(&geom(r, v, 5, 6), &c), e.eval(&geom(r, v, 5, 6), &c));
    assert_ne!(e.eval(&geom(r, v, 5, 6), &c).random, e.eval(&geom(r, v, 5, 6), &ctx(8, dt)).random);
}

/// With a generalised exponent s the random force scales as w^{s/2}
/// (variance σ² w^s / Δt), matching w_D = w^s (fluctuation–dissipation).
#[test]
fn random_force_variance_with_generalised_weights() {
    let (gamma, kt, dt, s) = (3.0, 0.8, 0.01, 0.5);
    let e = dpd(0.0, gamma, kt, 1.0, s);
    let r = Vector::<3>::new(0.0, 0.7, 0.0);
    let n = 200_000;
    let mut s2 = 0.0;
    for step in 0..n {
        let f = e.eval(&geom(r, Vector::<3>::zeros(), 1, 2), &ctx(step, dt));
        s2 += f.random[1] * f.random[1];
    }
    let var = s2 / n as f64;
    let want = 2.0 * gamma * kt * 0.3f64.powf(s) / dt;
    assert!((var / want - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(), "var {var} want {want}");
}

/// WCA: zero force and energy at 2^{1/6} σ, the LJ force inside.
#[test]
fn wca_is_shifted_lj_cut_at_the_minimum() {
    let sigma = 0.9;
    let rc = 2f64.powf(1.0 / 6.0) * sigma;
    let mut t = PairTable::new(1, LjParams::default());
    t.set(0, 0, LjParams::new(1.5, sigma, rc, true));
    let e = LennardJones { table: t };
    let r = Vector::<3>::new(0.8, 0.1, 0.0);
    let f = PairEvaluator::<3>::eval(&e, &geom(r, Vector::<3>::zeros(), 0, 1), &ctx(0, 0.01));
    let rn = r.norm();
    let sr6 = (sigma / rn).powi(6);
    approx::assert_relative_eq!(
        f.conservative,
        r * (24.0 * 1.5 * (2.0 * sr6 * sr6 - sr6) / (rn * rn)),
        max_relative = 1e-13
    );
    approx::assert_relative_eq!(f.energy, 4.0 * 1.5 * (sr6 * sr6 - sr6) + 1.5, max_relative = 1e-13);
    let at_rc = PairEvaluator::<3>::eval(
        &e,
        &geom(Vector::<3>::new(rc * (1.0 - 1e-12), 0.0, 0.0), Vector::<3>::zeros(), 0, 1),
        &ctx(0, 0.01),
    );
    assert!(at_rc.conservative.norm() < 1e-9 && at_rc.energy.abs() < 1e-9);
}

/// The thermostat as per-pair data ([`PairEvaluator::friction`]) is the
/// force it applies: −γ w_D (e·v) e and σ w_R θ Δt^{−½} e, θ drawn from the
/// evaluator's stream; none beyond the cutoff; `Sum` reports its parts. The
/// cutoff is 1.1 and r = 1.05 is inside it: a range test against 1 instead of
/// r_c (the mutant `r² < r_c / r_c`) drops that pair.
#[test]
fn friction_data_reproduces_the_thermostat_force() {
    use fluctus::pair::PairFriction;
    let ev = dpd(25.0, 4.5, 1.3, 1.1, 1.5);
    let c = ctx(12, 0.02);
    for (k, r) in [0.2, 0.55, 0.93, 1.05, 1.2].into_iter().enumerate() {
        let rij = Vector::<3>::new(r * 0.48, -r * 0.6, r * 0.64);
        let vij = Vector::<3>::new(0.3, -1.1, 0.7);
        let g = geom(rij, vij, 3 + k as u32, 40);
        let mut parts: Vec<PairFriction> = Vec::new();
        PairEvaluator::<3>::friction(&ev, &g, &mut |p| parts.push(p));
        let f = ev.eval(&g, &c);
        if r >= 1.1 {
            assert!(parts.is_empty());
            continue;
        }
        assert_eq!(parts.len(), 1);
        let p = parts[0];
        assert_eq!(p.stream, Stream::DpdPair);
        let e = rij / rij.norm();
        let dissipative = e * (-p.gamma_wd * e.dot(&vij));
        let theta = c.key(p.stream).pair_variate(g.tag_i, g.tag_j, p.noise);
        let random = e * (p.sigma_wr * theta * c.inv_sqrt_dt);
        approx::assert_relative_eq!(f.dissipative, dissipative, max_relative = 1e-14);
        approx::assert_relative_eq!(f.random, random, max_relative = 1e-14);
        // σ² = 2γkT with w_D = w^s, w_R = w^{s/2}: (σ w_R)² = 2 kT γ w_D.
        approx::assert_relative_eq!(p.sigma_wr * p.sigma_wr, 2.0 * 1.3 * p.gamma_wd, max_relative = 1e-14);
    }
}
