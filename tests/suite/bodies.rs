//! Rigid bodies: bookkeeping at kT = 0 (momentum and angular momentum of
//! fluid + bodies + held bodies' impulse, site velocities V + Ω × r after
//! every step), no spurious torque inside a body, determinism and restarts,
//! refused set-ups.

use crate::common::*;

use fluctus::body::{BodyDef, BodyReport, BodyState, Motion, NO_BODY, Surface};
use fluctus::field::Pairwise;
use fluctus::geom::Vector;
use fluctus::integrate::Integrator;
use fluctus::noise::NoiseKind;
use fluctus::pair::PairTable;
use fluctus::pair::Sum;
use fluctus::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
use fluctus::sim::{Engine, Params, Simulation};
use fluctus::system::{Particles, SimBox};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};

type V3 = Vector3<f64>;

/// A cluster straddling the corner of a 20³ box: a body of `sites` sites
/// (radius 1.5, mass 1.5 each) about (0.3, 19.8, 0.2) and 40 solvent
/// particles of masses 1 and 2 in the shell out to 3.2, with random
/// velocities; DPD a = 25, γ = 4.5 at kT = 0 (no noise). Nothing reaches
/// its own periodic image within the run, so the angular momentum of the
/// unwrapped cluster is conserved.
fn cluster(sites: usize, motion: Motion, seed: u64) -> Simulation<3, Pairwise<3, Sum<SoftRepulsion, DpdThermostat>>> {
    cluster_with(sites, motion, seed, None, 0.0, Integrator::Vv)
}

/// [`cluster`], with the body's bounce-back radius.
fn cluster_with(
    sites: usize,
    motion: Motion,
    seed: u64,
    bounce: Option<f64>,
    inward: f64,
    integrator: Integrator,
) -> Simulation<3, Pairwise<3, Sum<SoftRepulsion, DpdThermostat>>> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let l = 20.0;
    let sim_box = SimBox::new(Vector::<3>::repeat(l));
    let centre = Vector::<3>::new(0.3, 19.8, 0.2);
    let mut ball = |r0: f64, r1: f64| loop {
        let d = Vector::<3>::from_fn(|_, _| (2.0 * rng.random::<f64>() - 1.0) * r1);
        if (r0..r1).contains(&d.norm()) {
            return centre + d;
        }
    };
    let n_fluid = 40;
    let mut unwrapped: Vec<Vector<3>> = (0..n_fluid).map(|_| ball(1.7, 3.2)).collect();
    unwrapped.extend((0..sites).map(|_| ball(0.0, 1.5)));
    let n = unwrapped.len();
    let mut x = Vec::with_capacity(n);
    let mut img = Vec::with_capacity(n);
    for u in &unwrapped {
        let mut xi = *u;
        let mut im = [0; 3];
        sim_box.wrap(&mut xi, &mut im);
        x.push(xi);
        img.push(im);
    }
    let mass: Vec<f64> = (0..n)
        .map(|i| {
            if i >= n_fluid {
                1.5
            } else if i % 2 == 0 {
                1.0
            } else {
                2.0
            }
        })
        .collect();
    let v: Vec<Vector<3>> = (0..n)
        .map(|i| {
            let toward = if i < n_fluid { (centre - unwrapped[i]).normalize() * inward } else { Vector::<3>::zeros() };
            Vector::<3>::from_fn(|_, _| rng.random::<f64>() - 0.5) + toward
        })
        .collect();
    let p = Particles {
        x,
        v,
        f: vec![Vector::<3>::zeros(); n],
        img,
        tag: (0..n as u32).collect(),
        species: (0..n).map(|i| (i >= n_fluid) as u16).collect(),
        inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
        mass: mass.clone(),
        body: (0..n).map(|i| if i >= n_fluid { 0 } else { NO_BODY }).collect(),
    };
    let (mut def, mut state): (BodyDef, BodyState) =
        BodyDef::from_sites::<3>(motion, n_fluid as u32, &unwrapped[n_fluid..], &mass[n_fluid..]);
    def.surface = bounce.map(Surface::Sphere);
    if motion == Motion::Free {
        state.v = V3::new(0.4, -0.1, 0.2);
        state.pi = V3::new(0.5, -1.0, 2.0);
    }
    let soft = SoftRepulsion { table: PairTable::new(2, SoftParams::new(25.0, 1.0)) };
    let tstat = DpdThermostat::new(
        PairTable::new(2, ThermostatParams::new(4.5, 0.0, 1.0, 2.0)),
        PairTable::new(2, NoiseKind::Gaussian),
    );
    let params = Params {
        box_edges: vec![l; 3],
        dt: 0.005,
        integrator,
        seed: 5,
        n_species: 2,
        skin: 0.0,
        external: Default::default(),
        contact: None,
    };
    Simulation::create(Pairwise::new(Sum(soft, tstat)), &params, p, vec![(def, state)]).expect("a fresh start")
}

/// [`cluster`] with bounce-back at the body's nominal radius 1.5 (or
/// without, `bounce` false), the solvent started at 1.7–3.2 with an inward
/// speed of 6 (more than the soft repulsion of the sites can stop).
fn cluster_bouncing(
    sites: usize,
    motion: Motion,
    seed: u64,
    bounce: bool,
    integrator: Integrator,
) -> Simulation<3, Pairwise<3, Sum<SoftRepulsion, DpdThermostat>>> {
    cluster_with(sites, motion, seed, bounce.then_some(1.5), 6.0, integrator)
}

/// Unwrapped positions and velocities in tag order.
fn unwrapped(e: &dyn Engine) -> (Vec<V3>, Vec<V3>) {
    let f = e.frame();
    let l = e.box_edges();
    let x = (0..f.positions.len() / 3)
        .map(|i| V3::from_fn(|k, _| f.positions[3 * i + k] + f.images[3 * i + k] as f64 * l[k]))
        .collect();
    let v = f.velocities.chunks_exact(3).map(|c| V3::new(c[0], c[1], c[2])).collect();
    (x, v)
}

/// (P, L) of the mobile particles plus the bodies' momentum, angular
/// momentum and impulses (the held bodies' share), and Σ |m v| and
/// Σ |m r × v| as the scales of the rounding.
fn totals(e: &dyn Engine) -> (V3, V3, f64, f64) {
    let (x, v) = unwrapped(e);
    let m = e.masses_by_tag();
    let bodies = e.bodies();
    let sites: usize = bodies.iter().map(|b| b.sites).sum();
    let n_mobile = x.len() - sites;
    let (mut p, mut l, mut sp, mut sl) = (V3::zeros(), V3::zeros(), 0.0, 0.0);
    for i in 0..n_mobile {
        let mv = v[i] * m[i];
        p += mv;
        l += x[i].cross(&mv);
        sp += mv.norm();
        sl += x[i].cross(&mv).norm();
    }
    for b in &bodies {
        let a = |x: [f64; 3]| V3::from(x);
        let mv = a(b.velocity) * b.mass;
        if b.motion == Motion::Free {
            p += mv;
            l += a(b.angular_momentum);
            sl += a(b.angular_momentum).norm();
        }
        sp += mv.norm();
        // The momentum and angular momentum (about the origin) held or
        // moving bodies took from the fluid.
        p += a(b.impulse);
        l += a(b.angular_impulse);
    }
    (p, l, sp, sl)
}

/// Every site moves at V + Ω × (r_i − R) (unwrapped), to rounding.
fn check_site_velocities(e: &dyn Engine, step: usize) {
    let (x, v) = unwrapped(e);
    let bodies = e.bodies();
    let sites: usize = bodies.iter().map(|b| b.sites).sum();
    let mut i = x.len() - sites;
    for b in &bodies {
        let (r, vb, w) = (V3::from(b.position), V3::from(b.velocity), V3::from(b.angular_velocity));
        for _ in 0..b.sites {
            let want = vb + w.cross(&(x[i] - r));
            assert!((v[i] - want).norm() <= 1e-12 * (1.0 + want.norm()), "step {step}, site {i}: {} vs {want}", v[i]);
            i += 1;
        }
    }
}

#[test]
fn a_free_body_and_the_fluid_conserve_momentum_and_angular_momentum_at_kt_0() {
    for sites in [2, 7, 50] {
        let mut e = cluster(sites, Motion::Free, 11 + sites as u64);
        let (p0, l0, sp, sl) = totals(&e);
        let before = e.bodies()[0].clone();
        let mut felt: f64 = 0.0;
        for step in 1..=400 {
            e.advance().expect("stable");
            felt = felt.max(V3::from(e.bodies()[0].force).norm());
            check_site_velocities(&e, step);
            let (p, l, _, _) = totals(&e);
            assert!((p - p0).norm() <= 1e-12 * sp, "{sites} sites, step {step}: ΔP = {}", (p - p0).norm());
            // The angular momentum about the origin of the unwrapped frame
            // of a cluster that crosses the box corner.
            assert!((l - l0).norm() <= 1e-12 * sl, "{sites} sites, step {step}: ΔL = {}", (l - l0).norm());
        }
        // The body did move and turn, and felt the fluid.
        let after: BodyReport = e.bodies()[0].clone();
        assert!((V3::from(after.position) - V3::from(before.position)).norm() > 0.05);
        assert!(after.orientation != before.orientation);
        assert!(felt > 1.0, "the largest force on the body was {felt}");
    }
}

#[test]
fn bounce_back_keeps_the_solvent_out_and_the_momentum() {
    // Without bounce-back the solvent gets in.
    let inside = |e: &dyn Engine| {
        let (x, _) = unwrapped(e);
        let r = V3::from(e.bodies()[0].position);
        x[..40].iter().filter(|xi| (*xi - r).norm() < 1.5).count()
    };
    let mut e = cluster_bouncing(40, Motion::Free, 8, false, Integrator::Vv);
    let mut leaked = 0;
    for _ in 0..400 {
        e.advance().expect("stable");
        leaked = leaked.max(inside(&e));
    }
    assert!(leaked >= 3, "the test needs solvent that would get in ({leaked})");
    // gw-vv adds the bounce's velocity change after its kick, by tag (the
    // particles are re-sorted in between).
    for (motion, scheme) in [
        (Motion::Free, Integrator::Vv),
        (Motion::Fixed, Integrator::Vv),
        (Motion::Free, Integrator::GwVv { lambda: 0.65 }),
        (Motion::Fixed, Integrator::GwVv { lambda: 0.65 }),
    ] {
        let mut e = cluster_bouncing(40, motion, 8, true, scheme);
        let (p0, _, sp, _) = totals(&e);
        let mut inside_max = 0usize;
        for step in 1..=400 {
            e.advance().expect("stable");
            check_site_velocities(&e, step);
            let (p, _, _, _) = totals(&e);
            assert!((p - p0).norm() <= 1e-12 * sp, "{motion:?} {scheme:?}, step {step}: ΔP = {}", (p - p0).norm());
            inside_max = inside_max.max(inside(&e));
        }
        assert_eq!(inside_max, 0, "{motion:?} {scheme:?}: a solvent particle inside the body");
    }
}

#[test]
fn held_and_moving_bodies_book_the_momentum_they_take() {
    let moving = Motion::Moving { velocity: [0.3, 0.0, -0.2], angular_velocity: [0.0, 0.7, 0.2] };
    for motion in [Motion::Fixed, moving] {
        let mut e = cluster(30, motion, 3);
        let (p0, l0, sp, sl) = totals(&e);
        let r0 = V3::from(e.bodies()[0].position);
        for step in 1..=400 {
            e.advance().expect("stable");
            check_site_velocities(&e, step);
            let (p, _, _, _) = totals(&e);
            assert!((p - p0).norm() <= 1e-12 * sp, "{motion:?}, step {step}: ΔP = {}", (p - p0).norm());
        }
        let b = e.bodies()[0].clone();
        assert!(V3::from(b.impulse).norm() > 1e-3, "the fluid pushed on the body");
        // Held: stays put; moving: where its velocity took it.
        let want = match motion {
            Motion::Moving { velocity, .. } => r0 + V3::from(velocity) * (400.0 * 0.005),
            _ => r0,
        };
        assert!((V3::from(b.position) - want).norm() < 1e-12, "{motion:?}: {:?}", b.position);
        // The angular impulse is the torque about R; the angular momentum
        // about the origin also needs R × impulse — held at R fixed the
        // total R × J + ∫T balances the fluid's L.
        if motion == Motion::Fixed {
            let (_, l, _, _) = totals(&e);
            let l = l + r0.cross(&V3::from(b.impulse));
            assert!((l - l0).norm() <= 1e-11 * sl, "ΔL = {}", (l - l0).norm());
        }
    }
}

#[test]
fn an_isolated_spinning_body_keeps_its_angular_momentum() {
    // Sites only at kT = 1, under central DPD and the three SDPD viscous
    // forms: the pairs inside the body are excluded, so nothing acts, and
    // the rotor alone must keep L. With the pairs included, the `general`
    // and `morris` forces (not central) would brake the spin.
    let dir = temp_dir("spin");
    let dpd = "model = \"dpd\"\na = 25.0\ngamma = 4.5\ncutoff = 1.0";
    let sdpd = |form: &str| {
        format!(
            "model = \"sdpd\"\nh = 2.0\neta = 1.0\nc0 = 10.0\nrho0 = 3.0\nviscous_form = \"{form}\"\ndensity = \"summation\""
        )
    };
    for (name, pair) in [
        ("dpd", dpd.to_string()),
        ("general", sdpd("general")),
        ("morris", sdpd("morris")),
        ("central", sdpd("central")),
    ] {
        let text = format!(
            r#"
[system]
dimension = 3
box = [10.0, 10.0, 10.0]
kT = 1.0
seed = 3

[[particles]]
species = "colloid"
number_density = 3.0

[[body]]
species = "colloid"
shape = "sphere"
radius = 2.0
centers = [[5.0, 5.0, 5.0]]

[[pair]]
between = ["colloid", "colloid"]
{pair}

[integrator]
kind = "vv"
dt = 0.01
steps = 10000

[output]
thermo_every = 0
"#
        );
        let case = case_from(&dir, &text, &[]);
        let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
        let b0 = e.bodies()[0].clone();
        let l0 = V3::from(b0.angular_momentum) - V3::from(b0.position).cross(&(V3::from(b0.velocity) * b0.mass));
        assert!(l0.norm() > 0.0, "{name}: the body starts with its sites' thermal spin");
        for _ in 0..10000 {
            e.advance().expect("stable");
        }
        let b = e.bodies()[0].clone();
        let l = V3::from(b.angular_momentum) - V3::from(b.position).cross(&(V3::from(b.velocity) * b.mass));
        assert!((l - l0).norm() < 1e-10 * l0.norm(), "{name}: |ΔL|/|L| = {}", (l - l0).norm() / l0.norm());
        assert_eq!(b.force, [0.0; 3], "{name}: no pair inside the body acts");
        assert_eq!(b.torque, [0.0; 3], "{name}: no pair inside the body acts");
        assert_eq!(b.velocity, b0.velocity, "{name}");
        assert!(b.orientation != b0.orientation, "{name}: it turned");
    }
}

/// A colloid of radius 2 (sites on a unit lattice) in an SPH/SDPD fluid
/// of unit density on the lattice, L = 10: `model` "sph" (deterministic,
/// the thermal start only) or "sdpd", with the viscous `form`.
fn sph_colloid_case(steps: u64, motion: &str, model: &str, form: &str) -> String {
    let pair = |a: &str, b: &str| {
        format!(
            "[[pair]]\nbetween = [\"{a}\", \"{b}\"]\nmodel = \"{model}\"\nh = 2.5\neta = 1.0\nc0 = 10.0\nrho0 = 1.0\nviscous_form = \"{form}\"\ndensity = \"summation\"\n"
        )
    };
    format!(
        r#"
[system]
dimension = 3
box = [10.0, 10.0, 10.0]
kT = 1.0
seed = 23

[[particles]]
species = "fluid"
lattice = "sc"
spacing = 1.0

[[particles]]
species = "colloid"
lattice = "sc"
spacing = 1.0

[[body]]
species = "colloid"
shape = "sphere"
radius = 2.0
centers = [[4.3, 5.1, 5.6]]
motion = "{motion}"

{}
{}
{}
[integrator]
kind = "vv"
dt = 0.005
steps = {steps}

[output]
thermo_every = 0
checkpoint_every = 0
"#,
        pair("fluid", "fluid"),
        pair("fluid", "colloid"),
        pair("colloid", "colloid")
    )
}

#[test]
fn a_colloid_in_an_sph_fluid_conserves_momentum_and_its_sites_follow_it() {
    // Deterministic SPH (the thermal start only), a free body of lattice
    // sites: fluid + body momentum is conserved to rounding under every
    // viscous form (the angular momentum of a fluid that fills a periodic
    // box is not: the isolated-body test checks L); the sites move at
    // V + Ω × r; the body feels the fluid.
    let dir = temp_dir("sph-colloid");
    for form in ["general", "morris", "central"] {
        let case = case_from(&dir, &sph_colloid_case(300, "free", "sph", form), &[]);
        let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
        let (p0, _, sp, _) = totals(e.as_ref());
        let mut felt: f64 = 0.0;
        for step in 1..=300 {
            e.advance().expect("stable");
            felt = felt.max(V3::from(e.bodies()[0].force).norm());
            check_site_velocities(e.as_ref(), step);
            let (p, _, _, _) = totals(e.as_ref());
            assert!((p - p0).norm() <= 1e-12 * sp, "{form}, step {step}: ΔP = {}", (p - p0).norm());
        }
        assert!(felt > 1.0, "{form}: the largest force on the body was {felt}");
    }
}

#[test]
fn sdpd_bodies_are_deterministic_for_any_thread_count_and_restart_bit_for_bit() {
    let dir = temp_dir("sdpd-bodies-restart");
    let text = |steps: u64| sph_colloid_case(steps, "free", "sdpd", "general");
    let case = case_from(&dir, &text(200), &[]);
    let (d1, _) = digest_after(&case, 1);
    assert_eq!(d1, digest_after(&case, 2).0);
    assert_eq!(d1, digest_after(&case, 3).0);
    let part = dir.join("part");
    let first = case_from(&dir, &text(200), &["integrator.steps=90"]);
    run_on(&first, &part, 2, None).expect("first leg");
    let second = run_on(&case, &part, 1, Some(part.join("checkpoint.bin"))).expect("second leg");
    assert_eq!(second.state_digest, d1, "the restart continues bit for bit");
}

/// A colloid of radius 2 in the standard fluid, L = 8.
fn colloid_case(steps: u64, motion: &str) -> String {
    format!(
        r#"
[system]
dimension = 3
box = [8.0, 8.0, 8.0]
kT = 1.0
seed = 17

[[particles]]
species = "fluid"
number_density = 3.0

[[particles]]
species = "colloid"
number_density = 3.0

[[body]]
species = "colloid"
shape = "sphere"
radius = 2.0
count = 1
motion = "{motion}"

[[pair]]
between = ["fluid", "fluid"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["fluid", "colloid"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[integrator]
kind = "vv"
dt = 0.02
steps = {steps}

[output]
thermo_every = 0
checkpoint_every = 0
"#
    )
}

#[test]
fn bodies_are_deterministic_for_any_thread_count_and_restart_bit_for_bit() {
    let dir = temp_dir("bodies-restart");
    // The held sphere in a driven fluid, observed: the restart continues
    // the body and profile observables (drag, flow, kT about the flow) too.
    let driven = "\n[[acceleration]]\nkind = \"constant\"\nspecies = [\"fluid\"]\ng = [0.05, 0.0, 0.0]\n\n[[observe]]\nkind = \"profile\"\naxis = \"z\"\nbins = 4\nevery = 5\nsegments = 4\n\n[[observe]]\nkind = \"body\"\nevery = 5\n";
    for motion in ["free", "fixed"] {
        let text = |m: &str| colloid_case(300, m) + if motion == "fixed" { driven } else { "" };
        let case = case_from(&dir, &text(motion), &[]);
        let (d1, _) = digest_after(&case, 1);
        assert_eq!(d1, digest_after(&case, 2).0, "{motion}");
        assert_eq!(d1, digest_after(&case, 3).0, "{motion}");
        let full = run_on(&case, &dir.join(format!("full-{motion}")), 2, None).expect("full run");
        assert_eq!(full.state_digest, d1);
        let part = dir.join(format!("part-{motion}"));
        let first = case_from(&dir, &text(motion), &["integrator.steps=130"]);
        run_on(&first, &part, 1, None).expect("first leg");
        let second = run_on(&case, &part, 3, Some(part.join("checkpoint.bin"))).expect("second leg");
        assert_eq!(second.state_digest, d1, "{motion}: the restart continues bit for bit");
        if motion == "fixed" {
            // Stopped after step 130 of the same case (as by Ctrl-C), then
            // continued: the observables are the uninterrupted run's.
            let cut = dir.join("cut-fixed");
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
            let flag = stop.clone();
            let e = with_threads(1, || {
                fluctus::run::run(
                    &case,
                    fluctus::run::RunOptions {
                        out_dir: cut.clone(),
                        threads: 1,
                        restart: None,
                        progress: &mut |p| {
                            if p.step == 130 {
                                flag.store(2, std::sync::atomic::Ordering::SeqCst);
                            }
                        },
                        stop: Some(stop.clone()),
                    },
                )
            })
            .expect_err("stopped");
            assert!(e.to_string().contains("130"), "{e}");
            let resumed = run_on(&case, &cut, 2, Some(cut.join("checkpoint.bin"))).expect("continued");
            assert_eq!(resumed.state_digest, d1);
            let (a, b) =
                (serde_json::to_value(&full.observables).unwrap(), serde_json::to_value(&resumed.observables).unwrap());
            assert!(a["profile"]["kT_about_flow"]["value"].as_f64().is_some(), "{}", a["profile"]);
            for k in ["profile", "body"] {
                assert_eq!(a[k], b[k], "{k}: the restart continues the observable");
            }
        }
        // A restart keeps the bodies' motion.
        let other = if motion == "free" { "fixed" } else { "free" };
        let changed = case_from(&dir, &text(other), &[]);
        let e = run_on(&changed, &part, 1, Some(part.join("checkpoint.bin"))).expect_err("motion changed");
        assert!(e.to_string().contains("motion"), "{e}");
    }
}

#[test]
fn the_fluid_is_carved_out_of_the_body_and_the_temperature_counts_no_site() {
    let dir = temp_dir("bodies-carve");
    let case = case_from(&dir, &colloid_case(1, "free"), &[]);
    let e = fluctus::setup::build_engine(&case, None).expect("engine");
    let b = e.bodies()[0].clone();
    let (x, _) = unwrapped(e.as_ref());
    let r = V3::from(b.position);
    let n = x.len() - b.sites;
    // Random sites are centred on the body's centre (mean offset 0).
    let mean = x[n..].iter().map(|xi| (xi - r).map(|c| c - 8.0 * (c / 8.0).round())).sum::<V3>() / b.sites as f64;
    assert!(mean.norm() < 1e-12, "{mean}");
    let l = 8.0;
    let inside = x[..n]
        .iter()
        .filter(|xi| {
            let d = (*xi - r).map(|c| c - l * (c / l).round());
            d.norm() < 2.0
        })
        .count();
    assert_eq!(inside, 0, "solvent inside the body");
    // ≈ ρ(L³ − 4πa³/3) solvent and ≈ ρ 4πa³/3 sites.
    let vb = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
    assert_eq!(b.sites, (3.0 * vb).round() as usize);
    assert!(((n as f64) - 3.0 * (512.0 - vb)).abs() < 4.0 * (3.0 * vb).sqrt(), "{n} solvent particles");
    // The kinetic temperature at the start: the fluid's thermal draw plus
    // the body's share, over 3 N_mobile + 6 − 3 degrees of freedom.
    let t = e.thermo().temperature;
    assert!((t - 1.0).abs() < 0.05, "kT = {t}");
}

#[test]
fn impossible_or_unsupported_bodies_are_refused_by_name() {
    let dir = temp_dir("bodies-refuse");
    let base = colloid_case(10, "free");
    let refuse = |sets: &[&str], key: &str, says: &str| refused(&dir, &base, sets, key, says);
    refuse(&["integrator.kind=\"baoab\""], "integrator.kind", "rigid bodies");
    refuse(&["body.0.radius=4.5"], "body.0.radius", "diameter");
    refuse(&["body.0.radius=-1"], "body.0.radius", "> 0");
    refuse(&["body.0.count=40"], "body", "volume fraction");
    refuse(&["body.0.count=2", "body.0.gap=5.0"], "body", "found room for only 1 of 2");
    refuse(&["particles.1.number_density=1e12"], "particles", "at most 2^31");
    refuse(&["body.0.species=\"glue\""], "body.0.species", "unknown species");
    refuse(&["body.0.centers=[[1,1,1],[2,2,2]]"], "body.0.centers", "count");
    refuse(&["body.0.velocity=[1,0,0]"], "body.0.velocity", "moving");
    refuse(&["body.0.motion=\"moving\"", "body.0.angular_velocity=[1,0]"], "body.0.angular_velocity", "3 finite");
    refuse(&["particles.1.number_density=0.001"], "particles.1.number_density", "no site");
    refuse(&["body.0.shape=\"cube\""], "shape", "sphere");
    // An SDPD colloid: one kernel for the case, one density mode.
    let sdpd = sph_colloid_case(10, "free", "sdpd", "general");
    refused(&dir, &sdpd, &["pair.1.kernel=\"cubic\""], "pair.1.kernel", "share one kernel");
    refused(&dir, &sdpd, &["pair.2.density=\"continuity\""], "pair.2.density", "one density mode");
    refused(
        &dir,
        &sdpd,
        &["pair.2.between=[\"fluid\", \"colloid\"]"],
        "pair",
        "`colloid` has no SPH/SDPD pair with itself",
    );
    // Two given bodies that overlap.
    let p = dir.join("case.toml");
    std::fs::write(&p, base.replace("count = 1", "centers = [[1.0, 1.0, 1.0], [7.5, 1.0, 1.0]]")).unwrap();
    let e = fluctus::case::load(&p, &[]).expect_err("overlap").to_string();
    assert!(e.contains("body.0.centers") && e.contains("overlaps"), "{e}");
}

#[test]
fn a_constant_acceleration_adds_exactly_its_impulse() {
    // Two species of masses 1 and 2, the acceleration on the heavier one
    // only, at kT = 0: the pair forces cancel in the sum, so the momentum
    // is N_b m_b g t to rounding.
    let dir = temp_dir("accel");
    let text = r#"
[system]
dimension = 3
box = [6.0, 6.0, 6.0]
kT = 0.0
seed = 4

[[particles]]
species = "a"
count = 300

[[particles]]
species = "b"
mass = 2.0
count = 200

[[pair]]
between = ["a", "a"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["a", "b"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["b", "b"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[acceleration]]
species = ["b"]
g = [0.01, -0.02, 0.005]

[integrator]
kind = "vv"
dt = 0.01
steps = 300

[output]
thermo_every = 0
"#;
    for scheme in ["vv", "gw-vv", "shardlow", "baoab"] {
        let mut sets = vec![format!("integrator.kind=\"{scheme}\"")];
        if scheme == "gw-vv" {
            sets.push("integrator.lambda=0.65".into());
        }
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        let case = case_from(&dir, text, &sets);
        let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
        let p0 = V3::from_column_slice(&e.momentum());
        for _ in 0..300 {
            e.advance().expect("stable");
        }
        let p = V3::from_column_slice(&e.momentum()) - p0;
        let want = V3::new(0.01, -0.02, 0.005) * (200.0 * 2.0 * 300.0 * 0.01);
        assert!((p - want).norm() < 1e-12 * want.norm() * 300.0, "{scheme}: {p} vs {want}");
        // Without the total momentum fixed, kT counts 3N degrees of freedom.
        let t = e.thermo();
        assert!((t.temperature - 2.0 * t.kinetic_energy / 1500.0).abs() < 1e-12 * t.temperature.max(1e-300));
    }
}

/// Reverse Poiseuille splits the box at half its edge along `across`: at
/// kT = 0 on a lattice wider than the cutoff (no pair force), one step from
/// rest gives every particle u_flow = +g Δt below z = L/2 and −g Δt above,
/// and nothing along the other axes (Backer et al. 2005; a half edge
/// misplaced, e.g. L + ½ for L/2, drives the whole box one way).
#[test]
fn a_reverse_poiseuille_acceleration_splits_the_box_at_half() {
    let dir = temp_dir("accel-rp");
    let text = standard_fluid(6.0, 0.01, 1, 0, 4)
        .replace("kT = 1.0", "kT = 0.0")
        .replace("number_density = 3.0", "lattice = \"sc\"\nspacing = 1.5")
        + "\n[[acceleration]]\nkind = \"reverse-poiseuille\"\ng = 0.01\nflow = \"x\"\nacross = \"z\"\n";
    let case = case_from(&dir, &text, &[]);
    let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
    e.advance().expect("stable");
    let f = e.frame();
    let n = f.positions.len() / 3;
    assert_eq!(n, 64);
    let (mut below, mut above) = (0, 0);
    for i in 0..n {
        let z = f.positions[3 * i + 2];
        let want = if z < 3.0 { 0.01 * 0.01 } else { -0.01 * 0.01 };
        if z < 3.0 {
            below += 1
        } else {
            above += 1
        }
        let v = &f.velocities[3 * i..3 * i + 3];
        assert!((v[0] - want).abs() < 1e-15 && v[1] == 0.0 && v[2] == 0.0, "particle {i} at z = {z}: v = {v:?}");
    }
    assert_eq!((below, above), (32, 32));
}

#[test]
fn bad_accelerations_are_refused_by_name() {
    let dir = temp_dir("accel-refuse");
    let base = standard_fluid(6.0, 0.01, 10, 0, 1)
        + "\n[[acceleration]]\nkind = \"reverse-poiseuille\"\ng = 0.01\nflow = \"x\"\nacross = \"z\"\n";
    let refuse = |sets: &[&str], key: &str, says: &str| refused(&dir, &base, sets, key, says);
    refuse(&["acceleration.0.across=\"x\""], "acceleration.0.across", "differ");
    refuse(&["acceleration.0.g=[1.0, 2.0]"], "acceleration.0.g", "one finite number");
    refuse(&["acceleration.0.kind=\"constant\""], "acceleration.0.g", "3 finite components");
    refuse(&["acceleration.0.species=[\"water\"]"], "acceleration.0.species", "unknown species");
    refuse(&["system.dimension=2", "system.box=[6.0, 6.0]"], "acceleration.0.across", "not an axis");
}

/// Loading the case `base` with `sets` fails with a message naming `key`
/// and saying `says`.
fn refused(dir: &std::path::Path, base: &str, sets: &[&str], key: &str, says: &str) {
    let p = dir.join("case.toml");
    std::fs::write(&p, base).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let e = fluctus::case::load(&p, &sets).expect_err("refused").to_string();
    assert!(e.contains(key) && e.contains(says), "{sets:?}: {e}");
}

/// A channel of the standard fluid beside one frozen wall (a slab of sites
/// at the fluid's density, faces at z = 1 and z = L_z − 1, periodic).
fn wall_case(extra: &str, steps: u64) -> String {
    format!(
        r#"
[system]
dimension = 3
box = [6.0, 6.0, 10.0]
kT = 1.0
seed = 23

[[particles]]
species = "fluid"
number_density = 3.0

[[particles]]
species = "wall"
number_density = 3.0

[[body]]
species = "wall"
shape = "slab"
axis = "z"
thickness = 2.0
centers = [[0.0, 0.0, 0.0]]
{extra}

[[pair]]
between = ["fluid", "fluid"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["fluid", "wall"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[integrator]
kind = "vv"
dt = 0.02
steps = {steps}

[output]
thermo_every = 0
checkpoint_every = 0
"#
    )
}

#[test]
fn a_wall_keeps_the_fluid_out_and_books_the_momentum() {
    let dir = temp_dir("walls");
    let inside = |e: &dyn Engine| {
        let f = e.frame();
        let lz = e.box_edges()[2];
        let sites: usize = e.bodies().iter().map(|b| b.sites).sum();
        let n = f.positions.len() / 3 - sites;
        (0..n)
            .filter(|&i| {
                let z = f.positions[3 * i + 2];
                z < 1.0 || z > lz - 1.0
            })
            .count()
    };
    // Without the bounce-back the fluid gets into the wall.
    let case = case_from(&dir, &wall_case("motion = \"fixed\"\nbounce_back = false", 200), &[]);
    let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
    assert_eq!(inside(e.as_ref()), 0, "the wall is carved out of the fluid");
    let mut leaked = 0;
    for _ in 0..200 {
        e.advance().expect("stable");
        leaked = leaked.max(inside(e.as_ref()));
    }
    assert!(leaked >= 5, "the test needs fluid that would get in ({leaked})");
    for (motion, scheme) in [
        ("motion = \"fixed\"", "vv"),
        ("motion = \"moving\"\nvelocity = [0.5, -0.25, 0.0]", "vv"),
        ("motion = \"fixed\"", "gw-vv"),
        ("motion = \"moving\"\nvelocity = [0.5, -0.25, 0.0]", "gw-vv"),
    ] {
        let mut sets = vec![format!("integrator.kind=\"{scheme}\"")];
        if scheme == "gw-vv" {
            sets.push("integrator.lambda=0.65".into());
        }
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        let case = case_from(&dir, &wall_case(motion, 300), &sets);
        let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
        let (p0, _, sp, _) = totals(e.as_ref());
        let z_wall = e.bodies()[0].position[2];
        for step in 1..=300 {
            e.advance().expect("stable");
            check_site_velocities(e.as_ref(), step);
            let (p, _, _, _) = totals(e.as_ref());
            // Fluid momentum + the wall's impulse: conserved to rounding.
            assert!((p - p0).norm() <= 1e-12 * sp, "{motion} {scheme}, step {step}: ΔP = {}", (p - p0).norm());
            assert_eq!(inside(e.as_ref()), 0, "{motion} {scheme}, step {step}: a fluid particle inside the wall");
        }
        let b = &e.bodies()[0];
        assert_eq!(b.intrusions, 0);
        assert!(V3::from(b.impulse).norm() > 0.0, "the wall took momentum");
        // The wall stays where it is across the box (it moves in its plane only).
        assert_eq!(b.position[2], z_wall, "{motion}");
    }
    // A wall of lattice sites is centred on its nominal centre along its
    // normal, where its bounce surface is (the lattice need not fit it).
    let lattice = wall_case("motion = \"fixed\"", 1)
        .replace("centers = [[0.0, 0.0, 0.0]]", "centers = [[0.0, 0.0, 0.3]]")
        .replace("species = \"wall\"\nnumber_density = 3.0", "species = \"wall\"\nlattice = \"sc\"\nspacing = 0.75");
    assert!(lattice.contains("spacing = 0.75"));
    let e = fluctus::setup::build_engine(&case_from(&dir, &lattice, &[]), None).expect("engine");
    let z = e.bodies()[0].position[2];
    assert!((z - 0.3).abs() < 1e-12, "lattice wall centred at {z}");
    // Walls that cannot be: refused by key.
    let base = wall_case("motion = \"fixed\"", 10);
    let refuse = |sets: &[&str], key: &str, says: &str| refused(&dir, &base, sets, key, says);
    refuse(&["body.0.thickness=10.0"], "body.0.thickness", "below the box edge");
    refuse(&["body.0.thickness=-1"], "body.0.thickness", "> 0");
    refuse(&["body.0.radius=1.0"], "body.0.radius", "no radius");
    refuse(&["body.0.motion=\"free\""], "body.0.motion", "cannot move freely");
    refuse(&["body.0.motion=\"moving\"", "body.0.velocity=[0,0,1]"], "body.0.velocity", "in its plane");
    refuse(&["body.0.motion=\"moving\"", "body.0.angular_velocity=[0,0,1]"], "body.0.angular_velocity", "rotate");
    refuse(&["body.0.centers=[[0,0,0],[0,0,1.5]]"], "body.0.centers", "overlaps");
    std::fs::write(dir.join("case.toml"), base.replace("centers = [[0.0, 0.0, 0.0]]", "count = 2")).unwrap();
    let e = fluctus::case::load(&dir.join("case.toml"), &[]).expect_err("random walls").to_string();
    assert!(e.contains("body.0.count") && e.contains("give centers"), "{e}");
}

#[test]
fn poiseuille_flow_between_walls_sticks_at_the_wall_faces() {
    // Statistical, short: a constant acceleration between the faces of a
    // held wall (channel width 8), the parabola fitted over the whole
    // channel (wall_layer = 0: a fit beyond a cutoff from the walls
    // extrapolates its roots over the cutoff and is 3x noisier here). The
    // fitted flow must vanish within
    // 0.1 r_c (the bias bound the validation asks for) + 3σ of the nominal
    // faces (a slipping wall, e.g. specular reflection, puts the plane
    // ≈ 1 r_c or more into the wall), the density stays within 10 % of the
    // bulk beyond 0.5 r_c from the walls, and the wall takes the whole body
    // force: ⟨F⟩ = N m g − ΔP/T with the fluid's momentum change ΔP of
    // thermal size √(2 N m kT) (4σ).
    let dir = temp_dir("walls-flow");
    let extra = "motion = \"fixed\"\n\n[[acceleration]]\nkind = \"constant\"\nspecies = [\"fluid\"]\ng = [0.01, 0.0, 0.0]\n\n[[observe]]\nkind = \"profile\"\naxis = \"z\"\nbins = 40\nevery = 5\nsegments = 8\nwall_layer = 0.0\n\n[[observe]]\nkind = \"body\"\nevery = 5";
    let mut text = wall_case(extra, 24000);
    text = text.replace("steps = 24000", "steps = 24000\nequilibration = 4000");
    let case = case_from(&dir, &text, &[]);
    let s = run_on(&case, &dir.join("run"), LONG_RUN_THREADS, None).expect("run");
    let o = serde_json::to_value(&s.observables).unwrap();
    let ch = &o["profile"]["channel"];
    let v = |x: &serde_json::Value| x.as_f64().unwrap();
    assert_eq!(v(&ch["width"]), 8.0);
    for side in ["no_slip_lower", "no_slip_upper"] {
        let (d, se) = (v(&ch[side]["value"]), v(&ch[side]["stderr"]));
        assert!(se > 0.0 && se < 0.1, "{side}: {d} ± {se}");
        assert!(d.abs() < 0.1 + 3.0 * se, "{side}: the flow vanishes {d} ± {se} from the wall face");
    }
    assert!(v(&ch["largest_density_deviation"]) < 0.1, "{ch}");
    let b = &o["body"];
    assert_eq!(b["intrusions"], 0);
    // The fluid's tags come first: the wall's first tag is their number.
    let n = v(&b["held_bodies"][0]["first_tag"]);
    // The impulse between the first sample (step 4005) and the last.
    let t = (24000.0 - 4005.0) * 0.02;
    let want = n * 0.01;
    let sigma = (2.0 * n).sqrt() / t;
    let f = v(&b["total_held_force"][0]);
    assert!((f - want).abs() < 4.0 * sigma, "wall force {f} against N m g = {want} (σ {sigma})");
    for k in [1, 2] {
        assert!(v(&b["total_held_force"][k]).abs() < 4.0 * sigma, "{}", b["total_held_force"]);
    }
    // The thermostat holds kT in the flow: the temperature about each
    // slab's streaming velocity is kT within the fluid's own Δt bias at
    // Δt = 0.02 (+1.1 %, README "Colloids") + 4σ, while the run's kT also
    // holds the flow's kinetic energy, m⟨u²⟩/3 ≈ 0.015 here.
    let (kt, kt_se) = (v(&o["profile"]["kT_about_flow"]["value"]), v(&o["profile"]["kT_about_flow"]["stderr"]));
    assert!((kt - 1.0).abs() < 0.011 + 4.0 * kt_se, "kT about the flow {kt} ± {kt_se}");
    let run_kt = v(&o["temperature"]["mean"]);
    assert!(run_kt - kt > 0.005, "the run's kT {run_kt} holds the streaming energy beyond {kt}");
}

/// Two free spheres of radius 1.5 (sites on the unit lattice) at rest with
/// their surfaces `gap` apart, nothing else in the box, kT = 0, with
/// `[body_contact]` ε = 1, σ = 0.2 (range 0.2245).
fn contact_case(gap: f64, steps: u64) -> String {
    format!(
        r#"
[system]
dimension = 3
box = [12.0, 12.0, 12.0]
kT = 0.0
seed = 3

[[particles]]
species = "colloid"
lattice = "sc"
spacing = 1.0

[[body]]
species = "colloid"
shape = "sphere"
radius = 1.5
centers = [[4.0, 6.0, 6.0], [{x}, 6.5, 6.0]]

[body_contact]
epsilon = 1.0
sigma = 0.2

# The sites of different bodies do not interact: the contact acts alone.
[[pair]]
between = ["colloid", "colloid"]
model = "dpd"
a = 0.0
gamma = 0.0
cutoff = 1.0

[integrator]
kind = "vv"
dt = 0.002
steps = {steps}

[output]
thermo_every = 0
checkpoint_every = 0
"#,
        x = 4.0 + (f64::powi(3.0 + gap, 2) - 0.25).sqrt()
    )
}

#[test]
fn body_contact_pushes_two_spheres_apart_keeping_momentum_and_energy() {
    // kT = 0, no solvent: the surface repulsion alone acts. The total
    // momentum stays 0 to rounding, the energy (kinetic of the bodies +
    // contact potential, as thermo reports it) is kept to O(Δt²), no torque
    // (a central force: Ω stays 0), and the spheres leave at equal and
    // opposite velocities along the line of centres with the energy the
    // potential held, U(0.19) = 4[(σ/h)¹² − (σ/h)⁶] + 1 ≈ 2.96.
    let dir = temp_dir("body-contact");
    let case = case_from(&dir, &contact_case(0.19, 400), &[]);
    let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
    let t0 = e.thermo();
    let e0 = t0.kinetic_energy + t0.potential_energy;
    let u0 = 4.0 * ((0.2f64 / 0.19).powi(12) - (0.2f64 / 0.19).powi(6)) + 1.0;
    assert!((t0.potential_energy - u0).abs() < 1e-9 * u0, "U at the start {} against {u0}", t0.potential_energy);
    let mass: f64 = e.bodies().iter().map(|b| b.mass).sum();
    for step in 1..=400 {
        e.advance().expect("stable");
        let t = e.thermo();
        let de = (t.kinetic_energy + t.potential_energy - e0).abs();
        assert!(de < 2e-3 * u0, "step {step}: energy drifted by {de} of {u0}");
        let b = e.bodies();
        let p: V3 = b.iter().map(|b| V3::from(b.velocity) * b.mass).sum();
        let scale = (2.0 * u0 * mass).sqrt();
        assert!(p.norm() < 1e-12 * scale, "step {step}: total momentum {p}");
        for body in &b {
            assert!(V3::from(body.angular_velocity).norm() < 1e-12, "step {step}: Ω = {:?}", body.angular_velocity);
        }
    }
    let b = e.bodies();
    let (ra, rb) = (V3::from(b[0].position), V3::from(b[1].position));
    let gap = (rb - ra).norm() - 3.0;
    assert!(gap > 0.2245, "the spheres are still in contact: gap {gap}");
    let n = (rb - ra) / (rb - ra).norm();
    let (va, vb) = (V3::from(b[0].velocity), V3::from(b[1].velocity));
    assert!(va.dot(&n) < 0.0 && vb.dot(&n) > 0.0, "they move apart: {va}, {vb}");
    assert!((vb - n * vb.dot(&n)).norm() < 1e-9 * vb.norm(), "along the line of centres: {vb}");
    let t = e.thermo();
    assert!(t.potential_energy == 0.0, "out of range, U = {}", t.potential_energy);
    assert!((t.kinetic_energy - u0).abs() < 2e-3 * u0, "kinetic {} against U(0.19) = {u0}", t.kinetic_energy);
}

#[test]
fn bodies_that_touch_under_body_contact_are_refused_and_bad_contacts_named() {
    let dir = temp_dir("body-contact-refuse");
    // A sphere driven at V = 2 into a held one: the repulsion cannot stop
    // an imposed motion, and the step that brings the surfaces into
    // contact is refused by name (they start 0.1 apart: within 3 steps).
    let base = contact_case(0.1, 10);
    let driven = base.replace(
        "centers = [[4.0, 6.0, 6.0], [",
        "centers = [[4.0, 6.0, 6.0]]\nmotion = \"moving\"\nvelocity = [2.0, 0.0, 0.0]\n\n[[body]]\nspecies = \"colloid\"\nshape = \"sphere\"\nradius = 1.5\nmotion = \"fixed\"\ncenters = [[",
    );
    let driven = driven.replace(", 6.5, 6.0]]", ", 6.0, 6.0]]");
    let case = case_from(&dir, &driven, &[]);
    let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
    let refused_at = (1..=200).find_map(|step| e.advance().err().map(|why| (step, why)));
    match refused_at {
        Some((step, fluctus::integrate::Instability::BodyOverlap { a, b, gap })) => {
            assert!(step <= 30 && gap <= 0.0 && a != b, "step {step}, gap {gap}, bodies {a} {b}");
        }
        other => panic!("expected the contact to be refused, got {other:?}"),
    }
    let refuse = |sets: &[&str], key: &str, says: &str| refused(&dir, &base, sets, key, says);
    refuse(&["body_contact.epsilon=-1.0"], "body_contact.epsilon", "positive finite");
    refuse(&["body_contact.sigma=0.0"], "body_contact.sigma", "positive finite");
    refuse(&["body_contact.sigma=6.0"], "body_contact.sigma", "half the shortest box edge");
    refuse(&["body.0.bounce_back=false"], "body.0.bounce_back", "body_contact");
    refuse(&["body_contact.kind=\"hertz\""], "kind", "wca");
    refused(
        &dir,
        &(standard_fluid(6.0, 0.01, 10, 0, 1) + "\n[body_contact]\nepsilon = 1.0\nsigma = 0.3\n"),
        &[],
        "body_contact",
        "no [[body]]",
    );
}
