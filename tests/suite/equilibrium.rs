//! Equilibrium statistics of the standard DPD fluid against an independent
//! code, and the velocity distribution against Maxwell–Boltzmann.
//!
//! Reference: LAMMPS 2025.7.22 (PyPI build), `pair_style dpd 1.0 1.0 SEED`,
//! `fix nve` (λ = ½), ρ = 3, a = 25, γ = 4.5, kT = 1, neighbour skin 0.5;
//! 3-D L = 10 (N = 3000), 400 time units per seed at Δt = 0.04 and 0.01;
//! 2-D L = 20 (N = 1200), 1000 time units per seed at Δt = 0.04; 16 seeds
//! each, every step sampled, Flyvbjerg–Petersen errors. Decks
//! `bench/lammps/in.dpd-stats`, `in.dpd-stats-2d`; runner
//! `run-dpd-stats.sh`; per-seed tables `dpd-reference.md`.
//! LAMMPS's `press` includes the virial of all three force parts, as ours.

use crate::common::*;
use fluctus::setup::build_engine;
use statrs::distribution::Normal;
use statrs::stats_tests::NaNPolicy;
use statrs::stats_tests::ks_test::{KSOneSampleAlternativeMethod, ks_onesample};

struct Reference {
    dim: usize,
    dt: f64,
    kt: (f64, f64),
    p: (f64, f64),
}

/// LAMMPS's kT and P for (dimension, Δt), from
/// `tests/data/lammps-dpd-equilibrium.json` (written by
/// `bench/lammps/dpd-stats-table.py`; per-seed tables in
/// `bench/lammps/dpd-reference.md`): the weighted mean over the seeds and
/// the larger of its error and the seed scatter's.
fn lammps(dim: usize, dt: f64) -> Reference {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lammps-dpd-equilibrium.json");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let g = doc["groups"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["dim"] == dim && (g["dt"].as_f64().unwrap() - dt).abs() < 1e-12)
        .unwrap_or_else(|| panic!("{}: no {dim}-D, Δt = {dt} entry", path.display()));
    let q = |k: &str| (g[k]["value"].as_f64().unwrap(), g[k]["stderr"].as_f64().unwrap());
    Reference { dim, dt, kt: q("kT"), p: q("P") }
}

/// kT and P agree with LAMMPS at the same Δt within 3 combined standard
/// errors. The runs are long enough for the blocking curves to plateau (the
/// kinetic temperature is correlated over ≈ 100 steps at Δt = 0.04 and ≈ 500
/// at Δt = 0.01; 16 blocks past that are needed). (No bias allowance: the two codes integrate the same equations
/// with the same scheme, so their means must agree exactly in expectation.)
fn compare(r: &Reference, steps: u64, equilibration: u64) {
    let dir = temp_dir(&format!("lammps-{}d-{}", r.dim, r.dt));
    let text = match r.dim {
        3 => standard_fluid(10.0, r.dt, steps, equilibration, 2024),
        _ => standard_fluid(20.0, r.dt, steps, equilibration, 2024)
            .replace("dimension = 3", "dimension = 2")
            .replace("box = [20, 20, 20]", "box = [20.0, 20.0]"),
    };
    let case = case_from(&dir, &text, &[]);
    assert_eq!(case.case.system.dimension, r.dim);
    let s = run_on(&case, &dir.join("out"), LONG_RUN_THREADS, None).expect("run");
    let t = s.observables.temperature;
    let p = s.observables.pressure;
    eprintln!(
        "{}-D, Δt = {}: kT {:.5} ± {:.5} (LAMMPS {} ± {}), P {:.4} ± {:.4} (LAMMPS {} ± {}), {} samples",
        r.dim, r.dt, t.mean, t.stderr, r.kt.0, r.kt.1, p.mean, p.stderr, r.p.0, r.p.1, t.samples
    );
    assert!(t.converged && p.converged, "blocking did not reach a plateau");
    let st = (t.stderr.powi(2) + r.kt.1.powi(2)).sqrt();
    let sp = (p.stderr.powi(2) + r.p.1.powi(2)).sqrt();
    assert!((t.mean - r.kt.0).abs() < 3.0 * st, "kT {} vs {}: {:.1} σ", t.mean, r.kt.0, (t.mean - r.kt.0) / st);
    assert!((p.mean - r.p.0).abs() < 3.0 * sp, "P {} vs {}: {:.1} σ", p.mean, r.p.0, (p.mean - r.p.0) / sp);
    // The error bars must be small enough for the comparison to mean something.
    assert!(t.stderr < 0.002 && p.stderr < 0.01, "error bars too wide: {} {}", t.stderr, p.stderr);
}

/// 500 + 10 000 steps (L = 10, 400 time units; the kinetic temperature is
/// correlated over ≈ 100 steps here). At 20 000 production steps λ = 0.55 in
/// `vv` gave kT 1.01946(53), P 23.8070(19), −14.5 σ and −17 σ from LAMMPS
/// (README "The parity tests fail on broken physics"); this run's errors are
/// kT ± 0.00088, P ± 0.0032 (measured), which still puts that breakage
/// −9.5 σ and −10.7 σ out.
#[test]
fn standard_fluid_matches_lammps_at_dt_0_04() {
    compare(&lammps(3, 0.04), 10_500, 500);
}

/// 2000 + 22 000 steps. The tighter Δt = 0.01 parity of kT and P is the
/// transport test's (L = 8, 1000 time units, kT ± 0.0007, P ± 0.0024), which
/// runs in CI; this run checks the same state in LAMMPS's L = 10 box at about
/// 1.5 × its errors (measured: kT 1.00399(103), P 23.6889(36); 64 000 steps
/// gave 1.00429(57), 23.6892(20)): a 2 % noise amplitude error moves kT by
/// 4 %. A validation run (`cargo test --release -- --ignored`): it adds no
/// check the transport test does not make more tightly, and costs ≈ 85 s.
#[test]
#[ignore = "validation (cargo test --release -- --ignored): the transport test checks this state in CI"]
fn standard_fluid_matches_lammps_at_dt_0_01() {
    compare(&lammps(3, 0.01), 24_000, 2000);
}

/// 2-D: the same parameters at areal density 3, L = 20, 1000 time units.
#[test]
fn standard_fluid_matches_lammps_in_2d() {
    compare(&lammps(2, 0.04), 26_000, 1000);
}

/// Velocity components of both species of an unequal-mass DPD mixture
/// (m = 1 and 3), at Δt = 0.01 and 0.04, 40 frames 2 time units apart (the
/// velocity autocorrelation of the standard fluid decays in ≈ 0.3, so the
/// frames are independent):
/// * equipartition: the two species' kinetic temperatures T_s = m⟨v²⟩
///   agree within 3 combined standard errors (from the 40 frames' scatter:
///   ≈ 0.35 % and 0.5 %), so a mass handled wrongly by 2 % fails;
/// * the shape: each species' components scaled by √(m/T_s) against the
///   standard normal, Kolmogorov–Smirnov (statrs), α = 0.001 (the level is
///   the temperature tests' business: at Δt = 0.04 T is ≈ 2.8 % high, which
///   a KS test against kT alone could not tell from a wrong shape).
#[test]
fn velocities_are_maxwell_boltzmann() {
    for (dt, every) in [(0.01, 200), (0.04, 50)] {
        maxwell_boltzmann_at(dt, every);
    }
}

fn maxwell_boltzmann_at(dt: f64, every: usize) {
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
dt = DT
steps = 0
"#
    .replace("DT", &dt.to_string());
    let case = case_from(&dir, &text, &[]);
    let masses: [f64; 2] = [1.0, 3.0];
    let frames = 40;
    // Per species: the scaled components √m v, and each frame's T_s.
    let mut samples: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut temps: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    with_threads(LONG_RUN_THREADS, || {
        let mut e = build_engine(&case, None).expect("engine");
        let species = e.species_by_tag();
        for _ in 0..5 * every {
            e.advance().expect("stable");
        }
        for _ in 0..frames {
            for _ in 0..every {
                e.advance().expect("stable");
            }
            let f = e.frame();
            let mut sum = [(0.0, 0usize); 2];
            for (i, &s) in species.iter().enumerate() {
                let scale = masses[s as usize].sqrt();
                for k in 0..3 {
                    let u = f.velocities[3 * i + k] * scale;
                    samples[s as usize].push(u);
                    sum[s as usize].0 += u * u;
                    sum[s as usize].1 += 1;
                }
            }
            for s in 0..2 {
                temps[s].push(sum[s].0 / sum[s].1 as f64);
            }
        }
    });
    let stat = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt())
    };
    let (tl, el) = stat(&temps[0]);
    let (th, eh) = stat(&temps[1]);
    let sigma = (el * el + eh * eh).sqrt();
    eprintln!("Δt = {dt}: T_light {tl:.5} ± {el:.5}, T_heavy {th:.5} ± {eh:.5}, {:.2} σ", (tl - th) / sigma);
    assert!((tl - th).abs() < 3.0 * sigma, "Δt = {dt}: no equipartition: {tl} ± {el} vs {th} ± {eh}");
    for (s, data) in samples.into_iter().enumerate() {
        let n = data.len();
        let t = [tl, th][s];
        let scaled: Vec<f64> = data.iter().map(|u| u / t.sqrt()).collect();
        let (d, p) = ks_onesample(
            scaled,
            &Normal::standard(),
            KSOneSampleAlternativeMethod::TwoSidedAsymptotic,
            NaNPolicy::Error,
        )
        .expect("ks");
        eprintln!("Δt = {dt}, species {s}: n = {n}, KS D = {d:.5}, p = {p:.4}");
        assert!(p > 0.001, "Δt = {dt}, species {s}: velocities not Gaussian (D = {d}, p = {p})");
    }
}
