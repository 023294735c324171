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
/// Δt = 0.01, 500 + 7 500 steps (the temperature is correlated over a few
/// hundred steps; 4000 did not reach a blocking plateau): the kinetic
/// temperature is 1 within 3σ + 0.5 %, the bias bound being the time-step
/// error of these forms (measured over 12 000 steps: general 0.9989(16),
/// morris 1.0020(21), central 1.0017(14); over these 7 500: general
/// 0.9977(20), morris 1.0011(24), central 1.0023(18);
/// at λ = 1 they run 1.1–1.9 % cold at this Δt, README). The band is then
/// ≈ 1.1–1.3 %, so a noise amplitude off by 1 % (kT by 2 %) fails.
#[test]
fn every_viscous_form_holds_its_temperature() {
    let dir = temp_dir("sph-forms-kt");
    for form in ["general", "morris", "central"] {
        let text = sdpd_fluid(3, 8, &format!("viscous_form = \"{form}\"\ndensity = \"summation\""), 8_000)
            .replace("kind = \"gw-vv\"\nlambda = 1.0", "kind = \"vv\"")
            .replace("dt = 0.01", "dt = 0.01\nequilibration = 500");
        let case = case_from(&dir, &text, &[]);
        let s = run_on(&case, &dir.join(form), LONG_RUN_THREADS, None).expect("run");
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
        let s = run_on(&case, &dir.join(format!("r{k}")), LONG_RUN_THREADS, None).expect("run");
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

/// Summation density sweeps the pairs twice per step (density, then
/// forces), the second time from the list the first stored — kept even
/// without a skin. The 32² Taylor–Green flow with summation density decays
/// at the same rate with `neighbour.skin = 0` as with the default skin
/// (0.2 h): only the pair order differs, so the rates agree to round-off
/// (bound 1e-9 relative; the runs are laminar, 100 steps), and the rate is
/// the viscous one (within 5 % of 4νk²: the flow decays, forces act).
#[test]
fn summation_density_without_a_skin_is_the_same_flow() {
    let dir = temp_dir("sph-tg-skin0");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/taylor-green-2d.toml");
    let text = std::fs::read_to_string(path).expect("case");
    let rate = |skin: Option<&str>| {
        let mut sets = vec!["pair.0.density=\"summation\""];
        sets.extend(skin);
        let case = case_from(&dir, &text, &sets);
        assert_eq!(case.case.neighbour.skin.is_some(), skin.is_some());
        let s = run_on(&case, &dir.join(format!("r{}", skin.is_some())), 1, None).expect("run");
        s.observables.kinetic_energy_decay_rate.expect("decay rate reported")
    };
    let (with, without) = (rate(None), rate(Some("neighbour.skin=0")));
    eprintln!(
        "summation: rate {} with the default skin, {} without (analytic {})",
        with.value, without.value, with.analytic
    );
    assert!((without.value / with.value - 1.0).abs() < 1e-9, "{} against {}", without.value, with.value);
    assert!((with.value / with.analytic - 1.0).abs() < 0.05, "{} against {}", with.value, with.analytic);
}

/// The continuum decay rate of a transverse shear wave u_x = U sin(kz)
/// under the `general` SDPD viscous force with ζ = 0 and number density n,
/// mass m (sph/mod.rs: f_D = −F′[a v_ij + b (e·v_ij) e], F′ = F/(d_i d_j),
/// a = b = 5η/3 in 3-D): the sum over neighbours becomes n ∫ d³r, so
/// Γ(k) = [a I₁(k) + b I₂(k)]/(m n) with I₁ = ∫ F(r)(1 − cos kz) d³r and
/// I₂ = ∫ F(r)(x/r)²(1 − cos kz) d³r. With the Lucy kernel's
/// F = 315 (1 − r/h)²/(4π h⁵) (Lucy 1977; W = 105 (1 + 3r/h)(1 − r/h)³/(16π h³))
/// the angles integrate in closed form: I₁ = 4π ∫ F r² (1 − sin a/a) dr,
/// I₂ = π ∫ F r² [4/3 − 4(sin a − a cos a)/a³] dr with a = kr (Simpson
/// here). As k → 0, Γ → ηk²/(mn) = νk² (the Navier–Stokes rate).
fn shear_wave_rate(eta: f64, h: f64, k: f64, m: f64, n: f64) -> f64 {
    let f = |r: f64| 315.0 * (1.0 - r / h).powi(2) / (4.0 * std::f64::consts::PI * h.powi(5));
    let (mut i1, mut i2) = (0.0, 0.0);
    let steps = 4000;
    for s in 0..=steps {
        let r = h * s as f64 / steps as f64;
        let w = if s == 0 || s == steps {
            1.0
        } else if s % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let a = k * r;
        let (g1, g2) = if a < 1e-3 {
            (a * a / 6.0, 4.0 / 3.0 - 4.0 * (1.0 / 3.0 - a * a / 30.0))
        } else {
            (1.0 - a.sin() / a, 4.0 / 3.0 - 4.0 * (a.sin() - a * a.cos()) / a.powi(3))
        };
        i1 += w * f(r) * r * r * 4.0 * std::f64::consts::PI * g1;
        i2 += w * f(r) * r * r * std::f64::consts::PI * g2;
    }
    let dr = h / steps as f64 / 3.0;
    5.0 * eta / 3.0 * (i1 + i2) * dr / (m * n)
}

/// Projection of v_x on sin(kz) of one dump frame: Σ v_x sin kz / Σ sin² kz.
fn sine_amplitude(rows: &[Vec<String>], k: f64) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for r in rows {
        let z: f64 = r[4].parse().unwrap();
        let vx: f64 = r[5].parse().unwrap();
        let s = (k * z).sin();
        num += vx * s;
        den += s * s;
    }
    num / den
}

/// The transverse-current observable on the deterministic shear wave of
/// [`sdpd_shear_wave_decays_at_the_input_viscosity`].
const TC_OBSERVE: &str =
    "\n[[observe]]\nkind = \"transverse-current\"\nwindow = 0.7\nevery = 5\nsegments = 2\nmodes = 1\n";

/// SDPD viscosity against its input at a resolved state (h = 5 on a unit
/// lattice, ≈ 520 neighbours; η = 1, kT = 0.03, `general`, summation,
/// `vv` at Δt = 0.01 — `cases/sdpd-viscosity.toml`'s fluid): a transverse
/// shear wave u_x = ±U sin(kz) (U = 0.1, k = 2π/16; an exact solution of
/// Navier–Stokes, so no advection) laid on Maxwell–Boltzmann velocities
/// (a data file) decays as exp(−Γt). The two runs share their thermal
/// velocities and, through the counter-based noise, every random force, so
/// (A₊ − A₋)/2 is the wave without the thermal mode's own fluctuation
/// (≈ 5 % of U in one run). Γ is fitted to ln of it on t = 0 … 3 and
/// compared with the continuum rate of the input η at this k
/// ([`shear_wave_rate`]: 0.927 νk² here, kh = 1.96).
///
/// Bounds: at kT = 0 (one deterministic run, so no σ) the particles' sum
/// against the continuum integral: measured +0.13 %, bound 0.5 % (a
/// viscous force off by 0.65 % either way fails). At kT = 0.03 the fluid also carries
/// momentum by its particles' own motion and by the disorder of the
/// pressure force: the kinetic and pressure parts of the Green–Kubo η,
/// ≈ 0.019 + 0.011 here (README "SDPD viscosity"), both ≥ 0. Over six
/// independent runs (this seed and five others, same protocol) Γ/Γ_η − 1
/// = +2.39, +2.09, +2.77, +1.41, +2.68, +0.69 %: mean +2.00 ± 0.33 %,
/// σ = 0.81 % per run. So one run must lie in [−0.5 % − 3σ, +3 % + 3σ] =
/// [−2.9 %, +5.4 %]: the noise on adds no spurious viscosity beyond the
/// model's own parts, and the resolved fluid's η is its input.
#[test]
fn sdpd_shear_wave_decays_at_the_input_viscosity() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let dir = temp_dir("sdpd-shear-wave");
    let (lx, lz, u) = (11usize, 16usize, 0.1);
    let k = 2.0 * std::f64::consts::PI / lz as f64;
    let n = lx * lx * lz;
    let data = |kt: f64, sign: f64| -> String {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(2024);
        let normal = Normal::new(0.0, kt.sqrt()).unwrap();
        let mut v: Vec<[f64; 3]> = (0..n).map(|_| [0; 3].map(|_| normal.sample(&mut rng))).collect();
        for d in 0..3 {
            let mean = v.iter().map(|x| x[d]).sum::<f64>() / n as f64;
            v.iter_mut().for_each(|x| x[d] -= mean);
        }
        let mut s =
            format!("shear wave\n\n{n} atoms\n1 atom types\n\n0 {lx} xlo xhi\n0 {lx} ylo yhi\n0 {lz} zlo zhi\n\n");
        s += "Masses\n\n1 1.0\n\nAtoms # atomic\n\n";
        let site = |i: usize| [(i % lx) as f64 + 0.5, ((i / lx) % lx) as f64 + 0.5, (i / (lx * lx)) as f64 + 0.5];
        for i in 0..n {
            let x = site(i);
            s += &format!("{} 1 {} {} {}\n", i + 1, x[0], x[1], x[2]);
        }
        s += "\nVelocities\n\n";
        for (i, vi) in v.iter().enumerate() {
            let wave = sign * u * (k * site(i)[2]).sin();
            s += &format!("{} {:?} {:?} {:?}\n", i + 1, vi[0] + wave, vi[1], vi[2]);
        }
        s
    };
    let run = |kt: f64, sign: f64, name: &str| -> Vec<f64> {
        std::fs::write(dir.join(format!("{name}.data")), data(kt, sign)).unwrap();
        let text = format!(
            r#"
[system]
dimension = 3
kT = {kt:?}
seed = 77

[[particles]]
species = "fluid"
from = "{name}.data"

[[pair]]
between = ["fluid", "fluid"]
model = "sdpd-water"
h = 5.0
density = "summation"

[integrator]
kind = "vv"
dt = 0.01
steps = 300

[output]
thermo_every = 0
dump_every = 20
checkpoint_every = 0
{observe}"#,
            // The cold run also through the transverse-current observable.
            observe = if kt == 0.0 { TC_OBSERVE } else { "" }
        );
        let case = case_from(&dir, &text, &[]);
        run_on(&case, &dir.join(name), LONG_RUN_THREADS, None).expect("run");
        frames(&dir.join(name).join("trajectory.lammpstrj")).iter().map(|(_, rows)| sine_amplitude(rows, k)).collect()
    };
    let fit = |a: &[f64]| -> f64 {
        let t: Vec<f64> = (0..a.len()).map(|j| 0.2 * j as f64).collect();
        let y: Vec<f64> = a.iter().map(|x| x.ln()).collect();
        let (tm, ym) = (t.iter().sum::<f64>() / t.len() as f64, y.iter().sum::<f64>() / y.len() as f64);
        let sxy: f64 = t.iter().zip(&y).map(|(t, y)| (t - tm) * (y - ym)).sum();
        let sxx: f64 = t.iter().map(|t| (t - tm).powi(2)).sum();
        -sxy / sxx
    };
    let predicted = shear_wave_rate(1.0, 5.0, k, 1.0, 1.0);
    println!("continuum rate {predicted:.6} (nu k^2 = {:.6})", k * k);
    let cold = fit(&run(0.0, 1.0, "cold"));
    // The observable's Ĉ(t) at k = 2π/16 (its first mode): the wave decays,
    // so the origins of lag t (0 … T − t, T = 1.5 per segment) carry more
    // amplitude than those of lag 0 (0 … T): Ĉ = e^{−Γt} M(T − t)/M(T),
    // M(s) = (1 − e^{−2Γs})/(2Γs), with Γ the rate just fitted to the dump.
    // All lags ≤ 0.7 are level 0 of the correlator (exact products):
    // measured within 6e-7, bound 1e-5; a wrong k, component or
    // normalisation is off by ≥ 1e-2.
    let (_, tc) = csv(&dir.join("cold").join("transverse_current.csv"));
    let m = |s: f64| (1.0 - (-2.0 * cold * s).exp()) / (2.0 * cold * s);
    for (t, c) in tc["time"].iter().zip(&tc["acf_1"]).skip(1) {
        let want = (-cold * t).exp() * m(1.5 - t) / m(1.5);
        assert!((c / want - 1.0).abs() < 1e-5, "transverse current at t = {t}: {c} against {want}");
    }
    let plus = run(0.03, 1.0, "plus");
    let minus = run(0.03, -1.0, "minus");
    let wave: Vec<f64> = plus.iter().zip(&minus).map(|(p, m)| 0.5 * (p - m)).collect();
    let thermal: Vec<f64> = plus.iter().zip(&minus).map(|(p, m)| 0.5 * (p + m)).collect();
    let warm = fit(&wave);
    println!("kT = 0: rate {cold:.6}, ratio {:.5}", cold / predicted);
    println!("kT = 0.03: rate {warm:.6}, ratio {:.5}; thermal mode {thermal:.4?}", warm / predicted);
    assert!((cold / predicted - 1.0).abs() < 0.005, "kT = 0: {:.5}", cold / predicted);
    let sigma = 0.0081;
    assert!(
        (-0.005 - 3.0 * sigma..0.03 + 3.0 * sigma).contains(&(warm / predicted - 1.0)),
        "kT = 0.03: {:.5}",
        warm / predicted
    );
}
