//! `dpd-ext` / `dpd-ext-tstat` (LAMMPS dpd/ext, Junghans et al. 2008)
//! against their formulas, built from a case as a user writes it: kT = 0
//! forces, exact antisymmetry, the random force's covariance against 2kT
//! times the friction tensor, and `dpd` recovered bit for bit at γ⊥ = 0.

use crate::common;

use fluctus::pair::{PairEvaluator, PairForce, PairGeom, StepContext, Vector};
use fluctus::setup::forces::{Parts, build_parts};

const CASE: &str = r#"
[system]
dimension = 3
box = [6.0, 6.0, 6.0]
kT = KT
seed = 5

[[particles]]
species = "a"
mass = 1.0
number_density = 1.5

[[particles]]
species = "b"
mass = 2.0
number_density = 1.5

[[pair]]
between = ["a", "a"]
model = "dpd-ext"
a = 25.0
gamma_parallel = 4.5
gamma_perpendicular = 3.0
s_parallel = 0.5
s_perpendicular = 0.75
cutoff = 1.2

[[pair]]
between = ["a", "b"]
model = "dpd-ext"
a = 25.1
gamma_parallel = 4.51
gamma_perpendicular = 4.54
s_parallel = 0.51
s_perpendicular = 0.54
cutoff = 1.21

[[pair]]
between = ["b", "b"]
model = "dpd-ext"
a = 25.2
gamma_parallel = 4.52
gamma_perpendicular = 4.55
s_parallel = 0.52
s_perpendicular = 0.55
cutoff = 1.22
noise = "uniform"

[integrator]
kind = "vv"
dt = 0.01
steps = 40

[output]
thermo_every = 0
"#;

/// (a, γ∥, γ⊥, s∥, s⊥, r_c) of species pair `kind` (0 = aa, 1 = ab, 3 = bb), as in `CASE`.
fn params(kind: usize) -> (f64, f64, f64, f64, f64, f64) {
    match kind {
        0 => (25.0, 4.5, 3.0, 0.5, 0.75, 1.2),
        1 | 2 => (25.1, 4.51, 4.54, 0.51, 0.54, 1.21),
        _ => (25.2, 4.52, 4.55, 0.52, 0.55, 1.22),
    }
}

fn evaluator(kt: f64) -> impl PairEvaluator<3> {
    let dir = common::temp_dir(&format!("dpd-ext-{kt}"));
    let case = common::case_from(&dir, &CASE.replace("KT", &kt.to_string()), &[]);
    let Parts { soft, tstat, transverse, lj } = build_parts(&case);
    assert!(lj.is_none());
    fluctus::pair::Sum(fluctus::pair::Sum(soft.unwrap(), tstat.unwrap()), transverse.expect("a transverse part"))
}

fn geom(rij: Vector<3>, vij: Vector<3>, ti: u32, tj: u32, kind: usize) -> PairGeom<3> {
    PairGeom { rij, r2: rij.norm_squared(), r: rij.norm(), inv_r: 1.0 / rij.norm(), vij, tag_i: ti, tag_j: tj, kind }
}

/// At kT = 0: F = a w e − γ∥ w^{2s∥} (e·v) e − γ⊥ w^{2s⊥} (I − e eᵀ) v,
/// w = 1 − r/r_c (the LAMMPS doc's formula), each species pair with its own
/// parameters; nothing beyond r_c.
#[test]
fn zero_temperature_forces_are_the_formula() {
    let e = evaluator(0.0);
    let c = StepContext::new(1, 3, 0.01);
    for kind in [0, 1, 2, 3] {
        let (a, gp, gt, sp, st, rc) = params(kind);
        for (r, v) in [
            (Vector::<3>::new(0.3, -0.2, 0.1), Vector::<3>::new(1.0, 0.5, -2.0)),
            (Vector::<3>::new(-0.7, 0.05, 0.4), Vector::<3>::new(-0.3, 0.0, 0.9)),
            (Vector::<3>::new(1.19, 0.0, 0.05), Vector::<3>::new(3.0, 1.0, 0.0)),
        ] {
            let f: PairForce<3> = e.eval(&geom(r, v, 3, 8, kind), &c);
            let rn = r.norm();
            let u = r / rn;
            let w = 1.0 - rn / rc;
            let want_c = u * (a * w);
            let want_d = u * (-gp * w.powf(2.0 * sp) * u.dot(&v)) - (v - u * u.dot(&v)) * (gt * w.powf(2.0 * st));
            approx::assert_relative_eq!(f.conservative, want_c, max_relative = 1e-13);
            approx::assert_relative_eq!(f.dissipative, want_d, max_relative = 1e-12);
            assert_eq!(f.random, Vector::<3>::zeros());
            approx::assert_relative_eq!(f.energy, 0.5 * a * rc * w * w, max_relative = 1e-13);
        }
        let far = Vector::<3>::new(rc * 1.0001, 0.0, 0.0);
        assert_eq!(e.eval(&geom(far, Vector::<3>::repeat(1.0), 0, 1, kind), &c).total(), Vector::<3>::zeros());
    }
}

/// f_ij = −f_ji bit for bit, every part, at kT > 0, for the transverse
/// noise too (ξ_ij = −ξ_ji).
#[test]
fn pair_forces_are_exactly_antisymmetric() {
    let e = evaluator(1.0);
    let mut n = 0;
    for k in 0..400u32 {
        let x = (k as f64 * 0.618).fract() - 0.5;
        let y = (k as f64 * 0.414).fract() - 0.5;
        let z = (k as f64 * 0.732).fract() - 0.5;
        let r = Vector::<3>::new(x, y, z) * 2.0;
        let v = Vector::<3>::new(z, -x, 2.0 * y);
        let c = StepContext::new(17, k as u64, 0.01);
        let kind = (k % 4) as usize;
        let (ti, tj) = if k % 2 == 0 { (k, 1000 + k) } else { (1000 + k, k) };
        let fij = e.eval(&geom(r, v, ti, tj, kind), &c);
        let fji = e.eval(&geom(-r, -v, tj, ti, kind), &c);
        assert_eq!(fij.conservative, -fji.conservative);
        assert_eq!(fij.dissipative, -fji.dissipative);
        assert_eq!(fij.random, -fji.random);
        if fij.random != Vector::<3>::zeros() {
            n += 1;
            // The transverse noise is not along e: the random force is not central.
            let u = r / r.norm();
            assert!((fij.random - u * u.dot(&fij.random)).norm() > 0.0);
        }
    }
    assert!(n > 100, "too few pairs inside the cutoff ({n})");
}

/// ⟨F^R F^Rᵀ⟩ Δt = 2 kT (γ∥ w∥² e eᵀ + γ⊥ w⊥² (I − e eᵀ)), w_α = w^{s_α},
/// over 200 000 steps of one pair at an oblique r; every element within 4
/// standard errors (the error of a sample covariance of Gaussians,
/// √((C_aa C_bb + C_ab²)/n)); mean zero within 4 σ. The aa pair draws
/// Gaussian increments, the bb pair uniform ones (`noise = "uniform"`,
/// √3(2u − 1)): their fourth moment is below the Gaussian's, so the
/// Gaussian standard error bounds theirs; a shifted uniform of the right
/// variance fails the mean.
#[test]
fn random_force_covariance_is_twice_kt_times_the_friction_tensor() {
    let kt = 1.3;
    let dt = 0.02;
    let e = evaluator(kt);
    for kind in [0, 3] {
        let (_, gp, gt, sp, st, rc) = params(kind);
        let r = Vector::<3>::new(0.42, -0.31, 0.55);
        let n = 200_000;
        let mut m1 = [0.0; 3];
        let mut m2 = [[0.0; 3]; 3];
        for step in 0..n {
            let f = e.eval(&geom(r, Vector::<3>::zeros(), 5, 6, kind), &StepContext::new(3, step, dt)).random;
            for a in 0..3 {
                m1[a] += f[a];
                for b in 0..3 {
                    m2[a][b] += f[a] * f[b];
                }
            }
        }
        let u = r / r.norm();
        let w = 1.0 - r.norm() / rc;
        let (wp, wt) = (w.powf(sp), w.powf(st));
        let want = |a: usize, b: usize| {
            let ee = u[a] * u[b];
            let p = if a == b { 1.0 } else { 0.0 } - ee;
            2.0 * kt / dt * (gp * wp * wp * ee + gt * wt * wt * p)
        };
        let nf = n as f64;
        for a in 0..3 {
            assert!(m1[a].abs() / nf < 4.0 * (want(a, a) / nf).sqrt(), "mean {a}");
            for b in 0..3 {
                let c = m2[a][b] / nf - m1[a] * m1[b] / (nf * nf);
                let se = ((want(a, a) * want(b, b) + want(a, b).powi(2)) / nf).sqrt();
                assert!((c - want(a, b)).abs() < 4.0 * se, "kind {kind} C[{a}][{b}] = {c}, want {} ± {se}", want(a, b));
            }
        }
    }
}

/// `dpd-ext` with γ⊥ = 0 and s∥ = 1 is `dpd` (its α is dpd's θ, the same
/// stream): the same trajectory to the last bit.
#[test]
fn dpd_ext_without_transverse_friction_is_dpd() {
    let dir = common::temp_dir("dpd-ext-is-dpd");
    let dpd = common::standard_fluid(5.0, 0.02, 30, 0, 4);
    let ext = dpd.replace(
        "model = \"dpd\"\na = 25.0\ngamma = 4.5",
        "model = \"dpd-ext\"\na = 25.0\ngamma_parallel = 4.5\ngamma_perpendicular = 0.0",
    );
    assert_ne!(ext, dpd);
    let a = common::digest_after(&common::case_from(&dir, &dpd, &[]), 1);
    let b = common::digest_after(&common::case_from(&dir, &ext, &[]), 1);
    assert_eq!(a, b);
    // With transverse friction, another trajectory, the same at 1 and 2 threads.
    let t = common::case_from(&dir, &ext, &["pair.0.gamma_perpendicular=3.0"]);
    let c1 = common::digest_after(&t, 1);
    assert_ne!(c1, a);
    assert_eq!(c1, common::digest_after(&t, 2));
}

/// A splitting scheme cannot carry the transverse friction: refused by name;
/// a negative friction or exponent is refused naming its key.
#[test]
fn refusals_name_the_key() {
    let dir = common::temp_dir("dpd-ext-refusals");
    let p = dir.join("case.toml");
    std::fs::write(&p, CASE.replace("KT", "1.0")).unwrap();
    for (set, key) in [
        ("integrator.kind=\"shardlow\"", "integrator.kind"),
        ("pair.1.gamma_perpendicular=-1", "pair.1.gamma_perpendicular"),
        ("pair.2.s_perpendicular=0", "pair.2.s_perpendicular"),
        ("pair.0.s_parallel=-0.5", "pair.0.s_parallel"),
    ] {
        let e = fluctus::case::load(&p, &[set.to_string()]).err().unwrap_or_else(|| panic!("{set} accepted"));
        assert!(e.to_string().contains(key), "{set}: {e}");
    }
}
