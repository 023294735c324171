//! The two promises: the same trajectory, bit for bit, for any thread count,
//! and after a restart from a checkpoint.

mod common;
use common::*;
use fluctus::run::{RunOptions, run};
use fluctus::sim::build_engine;

/// A case with two species of unequal mass: a DPD fluid, lattice-placed
/// particles with WCA + dpd-tstat among themselves (generalised weight s = 1),
/// and a DPD cross interaction, so every evaluator of the core takes part.
fn mixture(steps: u64) -> String {
    format!(
        r#"
[system]
dimension = 3
box = [7.0, 6.5, 6.0]
kT = 1.0
seed = 77

[[particles]]
species = "a"
mass = 1.0
number_density = 2.5

[[particles]]
species = "b"
mass = 2.5
lattice = "sc"
spacing = 1.5

[[pair]]
between = ["a", "a"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["b", "b"]
model = "wca"
epsilon = 1.0
sigma = 0.8

[[pair]]
between = ["b", "b"]
model = "dpd-tstat"
gamma = 3.0
cutoff = 1.1
s = 1.0

[[pair]]
between = ["a", "b"]
model = "dpd"
a = 30.0
gamma = 4.0
cutoff = 1.0

[integrator]
kind = "vv"
dt = 0.02
steps = {steps}

[output]
thermo_every = 0
"#
    )
}

fn digest_after(case: &fluctus::case::ResolvedCase, threads: usize) -> String {
    with_threads(threads, || {
        let mut e = build_engine(case, None).expect("engine");
        for _ in 0..case.case.integrator.steps {
            e.advance().expect("stable");
        }
        e.state_digest()
    })
}

#[test]
fn state_digest_is_the_same_for_1_2_and_3_threads() {
    let dir = temp_dir("threads");
    for text in [mixture(300), standard_fluid(8.0, 0.04, 300, 0, 5)] {
        let case = case_from(&dir, &text, &[]);
        let d1 = digest_after(&case, 1);
        let d2 = digest_after(&case, 2);
        let d3 = digest_after(&case, 3);
        assert_eq!(d1, d2);
        assert_eq!(d1, d3);
    }
    // And the digest does see the noise: another seed, another trajectory.
    let a = digest_after(&case_from(&dir, &standard_fluid(8.0, 0.04, 50, 0, 5), &[]), 2);
    let b = digest_after(&case_from(&dir, &standard_fluid(8.0, 0.04, 50, 0, 6), &[]), 2);
    assert_ne!(a, b);
}

#[test]
fn restart_continues_bit_for_bit() {
    let dir = temp_dir("restart");
    for (k, text) in [mixture(400), standard_fluid(8.0, 0.04, 400, 100, 9)].into_iter().enumerate() {
        let full_dir = dir.join(format!("full{k}"));
        let part_dir = dir.join(format!("part{k}"));
        let case = case_from(&dir, &text, &[]);
        let full = with_threads(2, || {
            run(&case, RunOptions { out_dir: full_dir.clone(), threads: 2, restart: None, progress: &mut |_| {} })
        })
        .expect("full run");
        // First leg: 170 steps (not a multiple of anything the list uses).
        let first = case_from(&dir, &text, &["integrator.steps=170"]);
        with_threads(1, || {
            run(&first, RunOptions { out_dir: part_dir.clone(), threads: 1, restart: None, progress: &mut |_| {} })
        })
        .expect("first leg");
        // Second leg, other thread count, from the checkpoint.
        let second = with_threads(3, || {
            run(
                &case,
                RunOptions {
                    out_dir: part_dir.clone(),
                    threads: 3,
                    restart: Some(part_dir.join("checkpoint.bin")),
                    progress: &mut |_| {},
                },
            )
        })
        .expect("second leg");
        assert_eq!(full.state_digest, second.state_digest, "case {k}");
        assert_eq!(second.steps, 400);
        // The statistics cover the whole run, not only the second leg.
        assert_eq!(full.observables.temperature.samples, second.observables.temperature.samples);
        assert_eq!(full.observables.temperature.mean.to_bits(), second.observables.temperature.mean.to_bits());
        assert_eq!(full.observables.pressure.mean.to_bits(), second.observables.pressure.mean.to_bits());
    }
}

#[test]
fn momentum_is_conserved_with_unequal_masses() {
    let dir = temp_dir("momentum");
    let case = case_from(&dir, &mixture(500), &[]);
    with_threads(2, || {
        let mut e = build_engine(&case, None).expect("engine");
        let p0 = e.momentum();
        let scale: f64 = {
            // Σ m |v|: the momentum scale that round-off is relative to.
            let f = e.frame();
            let n = e.particles();
            let masses: Vec<f64> = e.species_by_tag().iter().map(|&s| if s == 0 { 1.0 } else { 2.5 }).collect();
            (0..n).map(|i| masses[i] * (0..3).map(|k| f.velocities[3 * i + k].powi(2)).sum::<f64>().sqrt()).sum()
        };
        for _ in 0..500 {
            e.advance().expect("stable");
        }
        let p1 = e.momentum();
        for k in 0..3 {
            let rel = (p1[k] - p0[k]).abs() / scale;
            assert!(rel < 1e-12, "component {k}: |ΔP|/Σm|v| = {rel:e}");
        }
    });
}
