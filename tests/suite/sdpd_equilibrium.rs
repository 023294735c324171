//! SDPD fluid at rest against LAMMPS `sdpd/taitwater/isothermal` + `fix sph`
//! (Lucy kernel, Tait γ = 7, ρ0 = 1, c0 = 10, η = 1, kT = 1, h = 2.5, unit
//! lattice start, λ = 1 velocity prediction and the half-step continuity
//! update exactly as `fix sph`), and the kinetic temperature at the
//! recommended Δt.
//!
//! The continuity density is not stationary — in LAMMPS as here it rises
//! steadily (≈ 1e-4 per time unit at Δt = 0.01 in 3-D, ∝ Δt^2.3), and P with
//! it — so P is compared under the reference's protocol: 1000 equilibration
//! steps from the lattice, then the first 5000 (3-D) or 10 000 (2-D)
//! production steps ("Q1" in bench/lammps/sdpd-reference.md: 4 seeds,
//! errors from the seed scatter). LAMMPS's `press` includes all pair forces
//! with newton on; the reference also records P_cons (kinetic + pressure-force
//! virial), which is less noisy and is what is compared here.

use crate::common::*;
use fluctus::setup::build_engine;
use fluctus::stats::{MeanEstimate, block_average};

/// Runs `case` and returns kT and P_cons = (Σ m v² + W_C)/(D V) over the
/// post-equilibration steps.
fn sample(case: &fluctus::case::ResolvedCase) -> (MeanEstimate, MeanEstimate) {
    let c = &case.case;
    let d = c.system.dimension as f64;
    let vol: f64 = c.system.box_.iter().product();
    with_threads(LONG_RUN_THREADS, || {
        let mut e = build_engine(case, None).expect("engine");
        let (mut kt, mut pc) = (Vec::new(), Vec::new());
        for step in 1..=c.integrator.steps {
            e.advance().expect("stable");
            if step > c.integrator.equilibration {
                let t = e.thermo();
                kt.push(t.temperature);
                pc.push((2.0 * t.kinetic_energy + t.virial[0]) / (d * vol));
            }
        }
        (block_average(&kt), block_average(&pc))
    })
}

/// |ours − reference| < 3 σ, σ² = σ_run² + σ_ref², no bias allowance (the
/// same equations and scheme as LAMMPS, so the means agree in expectation).
/// σ_ref is the reference's error from its 4 seeds' scatter; σ_run, the
/// error of our one run, is the scatter of one LAMMPS run of the same
/// protocol, 2 σ_ref (√4 × the error of the mean of 4), because the block
/// error of a series that drifts (the continuity density, and P with it)
/// is no error of its mean: 3-D P_cons drifts ≈ 0.56 across the window, and
/// its block error (0.037) was 6 × the seed scatter (0.0062).
fn agree(what: &str, ours: &MeanEstimate, reference: (f64, f64)) {
    let run = 2.0 * reference.1;
    let s = (run * run + reference.1.powi(2)).sqrt();
    let diff = (ours.mean - reference.0).abs();
    eprintln!(
        "{what}: fluctus {:.5} (block error {:.5}; one-run scatter {run:.5}), LAMMPS {} ± {}: {:.2} σ",
        ours.mean,
        ours.stderr,
        reference.0,
        reference.1,
        diff / s
    );
    assert!(diff < 3.0 * s, "{what}: {} vs {} ± {s} (3 σ)", ours.mean, reference.0);
}

fn shipped(name: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases").join(name);
    std::fs::read_to_string(p).expect("case")
}

/// 3-D, L = 16 (N = 4096), Δt = 0.01 (the recommended step of
/// cases/sdpd-equilibrium.toml): kT within 1 % of 1, and kT and P_cons as
/// LAMMPS. (An L = 12 reference of exactly this protocol, 8 LAMMPS seeds, is
/// "Run 4" of bench/lammps/sdpd-reference.md; fluctus's mean over 5 seeds
/// sits 2.4 σ below it in kT and 2.9 σ in P_cons while agreeing with L = 16:
/// open, so the cheaper box is not the CI test.)
#[test]
fn sdpd_3d_matches_lammps_and_holds_its_temperature() {
    let dir = temp_dir("sdpd-3d");
    let case = case_from(&dir, &shipped("sdpd-equilibrium.toml"), &[]);
    assert_eq!((case.case.integrator.equilibration, case.case.integrator.steps), (1000, 6000));
    let (kt, pc) = sample(&case);
    agree("3-D kT", &kt, (0.99457, 0.00055));
    agree("3-D P_cons", &pc, (4.3563, 0.0031));
    assert!((kt.mean - 1.0).abs() < 0.01 && kt.stderr < 0.003, "kT {} ± {}", kt.mean, kt.stderr);
}

/// 2-D, L = 32 (N = 1024), Δt = 0.01, continuity, with the viscous
/// coefficients LAMMPS uses in 2-D: it keeps the 3-D (5η/3)(v_ij + (e·v_ij)e),
/// which in fluctus's 2-D general form is a = 2η − ζ = 5/3, b = 4ζ = 5/3, i.e.
/// η = 25/24, ζ = 5/12 (and then A = B, the symmetric-matrix noise LAMMPS
/// draws). Same equations, same statistics.
#[test]
fn sdpd_2d_matches_lammps() {
    let dir = temp_dir("sdpd-2d-lammps");
    let case = case_from(
        &dir,
        &shipped("sdpd-equilibrium-2d.toml"),
        &[
            "pair.0.density=\"continuity\"",
            "integrator.kind=\"gw-vv\"",
            "integrator.lambda=1.0",
            "pair.0.eta=1.0416666666666667",
            "pair.0.zeta=0.4166666666666667",
            "integrator.dt=0.01",
            "integrator.steps=11000",
            "integrator.equilibration=1000",
        ],
    );
    let (kt, pc) = sample(&case);
    agree("2-D kT", &kt, (1.01620, 0.00097));
    agree("2-D P_cons", &pc, (5.7440, 0.0035));
}

/// The shipped 2-D case (η = 1, ζ = 0: a = 2η, b = 0; summation density,
/// velocity-Verlet λ = ½, Δt = 0.01, its recommended step): kT within 1 %
/// of 1. (With λ = 1 the 2-D fluid runs 1.4 % cold with summation and 3.4 %
/// hot with continuity density at this Δt, measured; README.)
#[test]
fn sdpd_2d_holds_its_temperature() {
    let dir = temp_dir("sdpd-2d");
    let case = case_from(&dir, &shipped("sdpd-equilibrium-2d.toml"), &[]);
    assert_eq!(case.case.integrator.dt, 0.01);
    let (kt, _) = sample(&case);
    eprintln!("2-D kT {:.5} ± {:.5}", kt.mean, kt.stderr);
    assert!((kt.mean - 1.0).abs() < 0.01 && kt.stderr < 0.003, "kT {} ± {}", kt.mean, kt.stderr);
}
