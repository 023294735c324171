//! SPH/SDPD runs: thread-count and restart determinism, SDPD at kT = 0 is
//! SPH bit for bit, momentum conservation, and the Taylor–Green decay rate.

use crate::common::*;
use fluctus::setup::build_engine;

/// Several slabs each (N = 1728 in 3-D, 1024 in 2-D), both density modes,
/// the general and the central form, with and without a skin.
#[test]
fn state_digest_is_the_same_for_1_2_and_3_threads() {
    let dir = temp_dir("sph-threads");
    let cases = [
        sdpd_fluid(3, 12, "", 60),
        sdpd_fluid(3, 12, "density = \"summation\"\nviscous_form = \"central\"", 60),
        sdpd_fluid(2, 32, "", 100),
    ];
    for text in &cases {
        for skin in ["neighbour.skin=0", "neighbour.skin=0.5"] {
            let case = case_from(&dir, text, &[skin]);
            let d1 = digest_after(&case, 1).0;
            assert_eq!(d1, digest_after(&case, 2).0, "{skin}");
            assert_eq!(d1, digest_after(&case, 3).0, "{skin}");
        }
    }
}

/// The run interrupted at step 70 and continued on another thread count
/// ends where the uninterrupted run ends (the density state is in the
/// checkpoint), with the same statistics: 3-D with continuity and summation
/// density, and 2-D (L = 24, N = 576) with continuity density.
#[test]
fn restart_continues_bit_for_bit() {
    let dir = temp_dir("sph-restart");
    for (k, (dim, l, extra)) in [(3, 12, ""), (3, 12, "density = \"summation\""), (2, 24, "")].into_iter().enumerate() {
        let text = sdpd_fluid(dim, l, extra, 150).replace("[output]", "[output]\ncheckpoint_every = 0");
        let full_dir = dir.join(format!("full{k}"));
        let part_dir = dir.join(format!("part{k}"));
        let case = case_from(&dir, &text, &["integrator.equilibration=20"]);
        let full = run_on(&case, &full_dir, 2, None).expect("full run");
        let first = case_from(&dir, &text, &["integrator.equilibration=20", "integrator.steps=70"]);
        run_on(&first, &part_dir, 1, None).expect("first leg");
        let second = run_on(&case, &part_dir, 3, Some(part_dir.join("checkpoint.bin"))).expect("second leg");
        assert_eq!(full.state_digest, second.state_digest, "{extra}");
        assert_eq!(full.neighbour_builds, second.neighbour_builds);
        assert_eq!(full.observables.temperature.mean.to_bits(), second.observables.temperature.mean.to_bits());
        assert_eq!(full.observables.density.map(f64::to_bits), second.observables.density.map(f64::to_bits));
    }
}

/// SDPD at kT = 0 draws nothing: the same trajectory as `sph`, bit for bit
/// (a Taylor–Green flow, so that the viscous force acts).
#[test]
fn sdpd_at_zero_temperature_is_sph() {
    let dir = temp_dir("sph-kt0");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/taylor-green-2d.toml");
    let text = std::fs::read_to_string(path).expect("case");
    let sph = case_from(&dir, &text, &["integrator.steps=40"]);
    let sdpd = case_from(&dir, &text.replace("model = \"sph\"", "model = \"sdpd\""), &["integrator.steps=40"]);
    assert_eq!(sdpd.pairs[0].physics.kind(), "sdpd");
    assert_eq!(digest_after(&sph, 2).0, digest_after(&sdpd, 2).0);
    // …and with kT > 0 the noise does change the trajectory.
    let hot = case_from(
        &dir,
        &text.replace("model = \"sph\"", "model = \"sdpd\""),
        &["integrator.steps=40", "system.kT=1e-6"],
    );
    assert_ne!(digest_after(&sph, 2).0, digest_after(&hot, 2).0);
}

/// Total momentum stays zero to round-off (every part is antisymmetric by
/// construction), for each viscous form with noise.
#[test]
fn momentum_is_conserved() {
    let dir = temp_dir("sph-momentum");
    for form in ["general", "morris", "central"] {
        let case = case_from(&dir, &sdpd_fluid(3, 8, &format!("viscous_form = \"{form}\""), 200), &[]);
        let mut e = build_engine(&case, None).expect("engine");
        let p0 = e.momentum();
        for _ in 0..200 {
            e.advance().expect("stable");
        }
        let p1 = e.momentum();
        let frame = e.frame();
        let scale: f64 = frame.velocities.iter().map(|v| v.abs()).sum();
        for k in 0..3 {
            let rel = (p1[k] - p0[k]).abs() / scale;
            println!("{form}: |dP_{k}| / sum m|v| = {rel:.2e}");
            assert!(rel < 1e-12, "{form}: momentum drift {rel:e}");
        }
    }
}

/// Every viscous form holds the temperature in a full run: 3-D SDPD water
/// (L = 8, N = 512, h = 2.5), summation density, velocity-Verlet
/// (λ = ½, the scheme with the smallest temperature error, README),
/// Δt = 0.01, 500 + 12 000 steps (the temperature is correlated over a few
/// hundred steps; 4000 did not reach a blocking plateau): the kinetic
/// temperature is 1 within 3σ + 0.5 %, the bias bound being the time-step
/// error of these forms (measured here: general 0.9989(16), morris
/// 1.0020(21), central 1.0017(14); at λ = 1 they run 1.1–1.9 % cold at
/// this Δt, README). A noise amplitude off by 1 % (kT by 2 %) fails.
#[test]
fn every_viscous_form_holds_its_temperature() {
    let dir = temp_dir("sph-forms-kt");
    for form in ["general", "morris", "central"] {
        let text = sdpd_fluid(3, 8, &format!("viscous_form = \"{form}\"\ndensity = \"summation\""), 12_500)
            .replace("kind = \"gw-vv\"\nlambda = 1.0", "kind = \"vv\"")
            .replace("dt = 0.01", "dt = 0.01\nequilibration = 500");
        let case = case_from(&dir, &text, &[]);
        let s = run_on(&case, &dir.join(form), 2, None).expect("run");
        let t = s.observables.temperature;
        eprintln!("{form}: kT {:.4} ± {:.4}", t.mean, t.stderr);
        assert!(t.converged, "{form}: {t:?}");
        assert!((t.mean - 1.0).abs() < 3.0 * t.stderr + 0.005, "{form}: kT {} ± {}", t.mean, t.stderr);
    }
}

/// Taylor–Green vortex (cases/taylor-green-2d.toml): the kinetic-energy
/// decay rate against 4νk². Deterministic (kT = 0), so the bounds are the
/// measured discretisation errors plus the floor the method cannot go
/// below, not a statistical band: 32² measured −1.01 %, bound 1.5 %; 64²
/// measured −0.05 %, bound 0.3 % (the O(Mach²) compressibility and fit
/// error, +0.14 % at 128², plus as much again). The rate is ∝ ν, so a
/// viscous force off by 0.35 % fails at 64².
#[test]
fn taylor_green_decay_rate() {
    let dir = temp_dir("sph-tg");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/taylor-green-2d.toml");
    let text = std::fs::read_to_string(path).expect("case");
    let fine = [
        "particles.0.spacing=0.015625",
        "particles.0.mass=0.000244140625",
        "pair.0.h=0.046875",
        "integrator.dt=0.0005",
        "integrator.steps=200",
    ];
    let mut errs = Vec::new();
    for (k, sets) in [&[][..], &fine[..]].iter().enumerate() {
        let case = case_from(&dir, &text, sets);
        let s = run_on(&case, &dir.join(format!("r{k}")), 2, None).expect("run");
        let d = s.observables.kinetic_energy_decay_rate.expect("decay rate reported");
        let err = (d.value / d.analytic - 1.0).abs();
        println!(
            "{} particles: rate {:.4}, analytic {:.4}, error {:.3} %",
            s.particles,
            d.value,
            d.analytic,
            100.0 * err
        );
        errs.push(err);
    }
    assert!(errs[0] < 0.015, "32²: {:.3} %", 100.0 * errs[0]);
    assert!(errs[1] < 0.003, "64²: {:.3} %", 100.0 * errs[1]);
}
