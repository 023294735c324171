//! Equilibrium statistics of the standard DPD fluid against an independent
//! code, and the velocity distribution against Maxwell–Boltzmann.
//!
//! Reference: LAMMPS 2025.7.22 (PyPI build), `pair_style dpd 1.0 1.0 SEED`,
//! `fix nve` (λ = ½), L = 10, N = 3000, ρ = 3, a = 25, γ = 4.5, kT = 1,
//! neighbour skin 0.5; four seeds, 2000 time units (Δt = 0.04) and 1000 time
//! units (Δt = 0.01) each, every step sampled, Flyvbjerg–Petersen errors; the
//! seed means agree with χ²/dof ≈ 1. Deck: `bench/lammps/in.dpd-stats`.
//! LAMMPS's `press` includes the virial of all three force parts, as ours.

mod common;
use common::*;
use fluctus::run::{RunOptions, run};
use fluctus::setup::build_engine;
use statrs::distribution::Normal;
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSOneSampleAlternativeMethod, ks_onesample};

struct Reference {
    dt: f64,
    kt: (f64, f64),
    p: (f64, f64),
    /// The figure of a shorter LAMMPS run (docs/physics.md, "Reference figures").
    kt_physics_md: (f64, f64),
}

const LAMMPS: [Reference; 2] = [
    Reference { dt: 0.04, kt: (1.02808, 0.00018), p: (23.8417, 0.0006), kt_physics_md: (1.0250, 0.0013) },
    Reference { dt: 0.01, kt: (1.00432, 0.00025), p: (23.6899, 0.0008), kt_physics_md: (1.0040, 0.0012) },
];

/// kT and P agree with LAMMPS at the same Δt within 3 combined standard
/// errors. The runs are long enough for the blocking curves to plateau (the
/// kinetic temperature is correlated over ≈ 100 steps at Δt = 0.04 and ≈ 500
/// at Δt = 0.01; 16 blocks past that are needed). (No bias allowance: the two codes integrate the same equations
/// with the same scheme, so their means must agree exactly in expectation.)
fn compare(r: &Reference, steps: u64, equilibration: u64) {
    let dir = temp_dir(&format!("lammps-{}", r.dt));
    let case = case_from(&dir, &standard_fluid(10.0, r.dt, steps, equilibration, 2024), &[]);
    let s = with_threads(2, || {
        run(
            &case,
            RunOptions { out_dir: dir.join("out"), threads: 2, restart: None, progress: &mut |_| {}, stop: None },
        )
    })
    .expect("run");
    let t = s.observables.temperature;
    let p = s.observables.pressure;
    eprintln!(
        "Δt = {}: kT {:.5} ± {:.5} (LAMMPS {} ± {}), P {:.4} ± {:.4} (LAMMPS {} ± {}), {} samples",
        r.dt, t.mean, t.stderr, r.kt.0, r.kt.1, p.mean, p.stderr, r.p.0, r.p.1, t.samples
    );
    assert!(t.converged && p.converged, "blocking did not reach a plateau");
    let st = (t.stderr.powi(2) + r.kt.1.powi(2)).sqrt();
    let sp = (p.stderr.powi(2) + r.p.1.powi(2)).sqrt();
    assert!((t.mean - r.kt.0).abs() < 3.0 * st, "kT {} vs {}: {:.1} σ", t.mean, r.kt.0, (t.mean - r.kt.0) / st);
    let (m, e) = r.kt_physics_md;
    let sm = (t.stderr.powi(2) + e * e).sqrt();
    assert!((t.mean - m).abs() < 3.0 * sm, "kT {} vs physics.md {m}: {:.1} σ", t.mean, (t.mean - m) / sm);
    assert!((p.mean - r.p.0).abs() < 3.0 * sp, "P {} vs {}: {:.1} σ", p.mean, r.p.0, (p.mean - r.p.0) / sp);
    // The error bars must be small enough for the comparison to mean something.
    assert!(t.stderr < 0.002 && p.stderr < 0.01, "error bars too wide: {} {}", t.stderr, p.stderr);
}

#[test]
fn standard_fluid_matches_lammps_at_dt_0_04() {
    compare(&LAMMPS[0], 40_000, 500);
}

#[test]
fn standard_fluid_matches_lammps_at_dt_0_01() {
    compare(&LAMMPS[1], 64_000, 2000);
}

/// Velocity components of both species of an unequal-mass DPD mixture,
/// scaled by √(m/kT), against the standard normal: Kolmogorov–Smirnov with
/// statrs, α = 0.001. Frames 2 time units apart (the velocity autocorrelation
/// of the standard fluid decays in ≈ 0.3). At Δt = 0.01 the kinetic
/// temperature is ≈ 0.4 % high (LAMMPS 1.0043), a KS distance of ≈ 0.001,
/// well below the test's resolution (≈ 0.004 for 2 × 10⁵ samples).
#[test]
fn velocities_are_maxwell_boltzmann() {
    let dir = temp_dir("maxwell");
    let text = r#"
[system]
dimension = 3
box = [9.0, 9.0, 9.0]
kT = 1.0
seed = 31

[[particles]]
species = "light"
mass = 1.0
number_density = 2.0

[[particles]]
species = "heavy"
mass = 3.0
number_density = 1.0

[[pair]]
between = ["light", "light"]
model = "groot-warren"
[[pair]]
between = ["heavy", "heavy"]
model = "groot-warren"
[[pair]]
between = ["light", "heavy"]
model = "groot-warren"

[integrator]
kind = "vv"
dt = 0.01
steps = 0
"#;
    let case = case_from(&dir, text, &[]);
    let masses: [f64; 2] = [1.0, 3.0];
    let mut samples: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    with_threads(2, || {
        let mut e = build_engine(&case, None).expect("engine");
        let species = e.species_by_tag();
        for _ in 0..500 {
            e.advance().expect("stable");
        }
        for _ in 0..40 {
            for _ in 0..200 {
                e.advance().expect("stable");
            }
            let f = e.frame();
            for (i, &s) in species.iter().enumerate() {
                let scale = masses[s as usize].sqrt();
                for k in 0..3 {
                    samples[s as usize].push(f.velocities[3 * i + k] * scale);
                }
            }
        }
    });
    for (s, data) in samples.into_iter().enumerate() {
        let n = data.len();
        let (d, p) =
            ks_onesample(data, &Normal::standard(), KSOneSampleAlternativeMethod::TwoSidedAsymptotic, NaNPolicy::Error)
                .expect("ks");
        eprintln!("species {s}: n = {n}, KS D = {d:.5}, p = {p:.4}");
        assert!(p > 0.001, "species {s}: velocities not Maxwell–Boltzmann (D = {d}, p = {p})");
    }
}
