//! The `[[observe]]` observables: the configurational-temperature sums
//! against finite differences of U, the pressure tensor by part against the
//! virials, observables that leave the trajectory alone and are
//! thread-count independent, the outputs they promise, D from the VACF and
//! from the MSD of the standard fluid, bad input, and the observables of a
//! checkpoint written by an earlier fluctus resumed by this one.

use crate::common;

use crate::common::{case_from, run_on, standard_fluid, temp_dir};
use fluctus::driver::ForceInput;
use fluctus::eos::Eos;
use fluctus::field::{ForceField, Pairwise};
use fluctus::kernel::Lucy;
use fluctus::neighbour::NeighbourList;
use fluctus::pair::dpd::{SoftParams, SoftRepulsion};
use fluctus::pair::{PairTable, StepContext, Vector};
use fluctus::setup::build_engine;
use fluctus::sph::field::SphField;
use fluctus::sph::{DensityMode, Sdpd, ViscousForm};
use fluctus::system::SimBox;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;
use std::sync::Mutex;

/// Random positions in a cubic box L, sorted into the list's cell order.
fn configuration(n: usize, l: f64, nl: &mut NeighbourList<3>, seed: u64) -> Vec<Vector<3>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let x: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| rng.random::<f64>() * l)).collect();
    let perm = nl.sort_permutation(&x);
    perm.iter().map(|&k| x[k as usize]).collect()
}

/// U, Σ|∇U|² and Σ∇²U of `field` at `x` by central differences of U
/// (step h), against the field's own sums.
fn check_curvature<F: ForceField<3>>(
    field: &mut F,
    energy: impl Fn(&mut F, &[Vector<3>], &mut NeighbourList<3>) -> f64,
    x: &[Vector<3>],
    l: f64,
    nl: &mut NeighbourList<3>,
    h: f64,
    what: &str,
) {
    let n = x.len();
    let sim_box = SimBox::new(Vector::<3>::repeat(l));
    let zeros = vec![Vector::<3>::zeros(); n];
    let tags: Vec<u32> = (0..n as u32).collect();
    let species = vec![0u16; n];
    let mass = vec![1.0; n];
    let _ = energy(field, x, nl); // builds the kept list at x
    let inp = ForceInput { sim_box: &sim_box, x, v: &zeros, tag: &tags, species: &species, n_species: 1, body: &[] };
    let (grad2, lap) = field.configurational(&inp, &mass, nl).expect("configurational sums");
    let u0 = energy(field, x, nl);
    let (mut fd_grad2, mut fd_lap) = (0.0, 0.0);
    let mut y = x.to_vec();
    for i in 0..n {
        for a in 0..3 {
            y[i][a] = x[i][a] + h;
            let up = energy(field, &y, nl);
            y[i][a] = x[i][a] - h;
            let dn = energy(field, &y, nl);
            y[i][a] = x[i][a];
            fd_grad2 += ((up - dn) / (2.0 * h)).powi(2);
            fd_lap += (up - 2.0 * u0 + dn) / (h * h);
        }
    }
    eprintln!("{what}: Σ|∇U|² {grad2:.6} (differences {fd_grad2:.6}), Σ∇²U {lap:.6} (differences {fd_lap:.6})");
    assert!((grad2 / fd_grad2 - 1.0).abs() < 1e-5, "{what}: Σ|∇U|² {grad2} against {fd_grad2}");
    assert!((lap / fd_lap - 1.0).abs() < 1e-4, "{what}: Σ∇²U {lap} against {fd_lap}");
}

fn ctx0() -> StepContext {
    let mut c = StepContext::new(1, 0, 1.0);
    c.inv_sqrt_dt = 0.0;
    c
}

/// U of a pairwise field at `y` in a cubic box L (unit masses, one species,
/// at rest, no noise).
fn pair_energy<F: ForceField<3>>(f: &mut F, y: &[Vector<3>], l: f64, nl: &mut NeighbourList<3>) -> f64 {
    let n = y.len();
    let (zeros, tags, species) = (vec![Vector::<3>::zeros(); n], (0..n as u32).collect::<Vec<_>>(), vec![0u16; n]);
    let b = SimBox::new(Vector::<3>::repeat(l));
    let inp = ForceInput { sim_box: &b, x: y, v: &zeros, tag: &tags, species: &species, n_species: 1, body: &[] };
    let mut out = vec![Vector::<3>::zeros(); n];
    f.forces(&ctx0(), &inp, &vec![1.0; n], nl, nl.builds == 0, &mut out).energy
}

/// DPD soft repulsion: U = Σ ½ a r_c w² (standard density, 80 particles),
/// so both sums follow from U alone.
#[test]
fn dpd_curvature_sums_are_the_derivatives_of_u() {
    let l = 3.0;
    let sim_box = SimBox::new(Vector::<3>::repeat(l));
    let mut nl = NeighbourList::new(1.0, 0.3, sim_box, 80);
    nl.keep_list();
    let x = configuration(80, l, &mut nl, 1);
    let mut table = PairTable::new(1, SoftParams::default());
    table.set(0, 0, SoftParams::new(25.0, 1.0));
    let mut field = Pairwise::new(SoftRepulsion { table });
    let energy =
        |f: &mut Pairwise<3, SoftRepulsion>, y: &[Vector<3>], nl: &mut NeighbourList<3>| pair_energy(f, y, l, nl);
    check_curvature(&mut field, energy, &x, l, &mut nl, 1e-4, "DPD");
}

/// 216 atoms on a simple-cubic lattice of spacing 1 (box 6), each
/// coordinate jittered by up to ±0.05, sorted into the list's cell order:
/// the six neighbours sit at 0.9–1.11, the next shell at 1.27 or beyond.
/// Refused (pick another seed) if a pair lies within 5 finite-difference
/// steps `h` of one of `cutoffs` (the jump of u″ there would enter the
/// differences of U).
fn jittered_lattice(nl: &mut NeighbourList<3>, seed: u64, cutoffs: &[f64], h: f64) -> Vec<Vector<3>> {
    let m = 6usize;
    let sim_box = SimBox::new(Vector::<3>::repeat(m as f64));
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x: Vec<Vector<3>> = Vec::new();
    for i in 0..m * m * m {
        let site = [i % m, (i / m) % m, i / (m * m)];
        x.push(Vector::<3>::from_fn(|k, _| site[k] as f64 + 0.5 + 0.1 * (rng.random::<f64>() - 0.5)));
    }
    let perm = nl.sort_permutation(&x);
    let x: Vec<Vector<3>> = perm.iter().map(|&k| x[k as usize]).collect();
    let mut closest = f64::INFINITY;
    for i in 0..x.len() {
        for j in 0..i {
            let r = sim_box.min_image(x[i] - x[j]).norm();
            for rc in cutoffs {
                closest = closest.min((r - rc).abs());
            }
        }
    }
    assert!(closest > 5.0 * h, "a pair at {closest} from a cutoff: pick another seed");
    x
}

/// WCA (Lennard-Jones cut at 2^(1/6) σ and shifted, so u and u′ are
/// continuous there) on [`jittered_lattice`] with σ = 1: the six neighbours
/// inside r_c = 1.1225, the next shell beyond it.
#[test]
fn wca_curvature_sums_are_the_derivatives_of_u() {
    use fluctus::pair::lj::{LennardJones, LjParams};
    let l = 6.0;
    let rc = 2f64.powf(1.0 / 6.0);
    let h = 1e-4;
    let mut nl = NeighbourList::new(rc, 0.3, SimBox::new(Vector::<3>::repeat(l)), 216);
    nl.keep_list();
    let x = jittered_lattice(&mut nl, 5, &[rc], h);
    let mut table = PairTable::new(1, LjParams::default());
    table.set(0, 0, LjParams::new(1.0, 1.0, rc, true));
    let mut field = Pairwise::new(LennardJones { table });
    let energy =
        |f: &mut Pairwise<3, LennardJones>, y: &[Vector<3>], nl: &mut NeighbourList<3>| pair_energy(f, y, l, nl);
    check_curvature(&mut field, energy, &x, l, &mut nl, h, "WCA");
}

/// Two physics on the same pairs ([`fluctus::pair::Sum`]): WCA plus a DPD
/// soft repulsion (a = 25, r_c = 1.2, so its pairs are the six neighbours
/// too, and none within reach of either cutoff) on [`jittered_lattice`].
/// U is the sum of the two, and so are its gradient and Laplacian: Σ|∇U|²
/// holds the cross terms 2∇U_WCA·∇U_soft, which neither part's test sees.
#[test]
fn summed_physics_curvature_sums_are_the_derivatives_of_u() {
    use fluctus::pair::Sum;
    use fluctus::pair::lj::{LennardJones, LjParams};
    let l = 6.0;
    let (rc_wca, rc_soft) = (2f64.powf(1.0 / 6.0), 1.2);
    let h = 1e-4;
    let mut nl = NeighbourList::new(rc_soft, 0.3, SimBox::new(Vector::<3>::repeat(l)), 216);
    nl.keep_list();
    let x = jittered_lattice(&mut nl, 5, &[rc_wca, rc_soft], h);
    let mut lj = PairTable::new(1, LjParams::default());
    lj.set(0, 0, LjParams::new(1.0, 1.0, rc_wca, true));
    let mut soft = PairTable::new(1, SoftParams::default());
    soft.set(0, 0, SoftParams::new(25.0, rc_soft));
    let mut field = Pairwise::new(Sum(LennardJones { table: lj }, SoftRepulsion { table: soft }));
    type Both = Pairwise<3, Sum<LennardJones, SoftRepulsion>>;
    let energy = |f: &mut Both, y: &[Vector<3>], nl: &mut NeighbourList<3>| pair_energy(f, y, l, nl);
    check_curvature(&mut field, energy, &x, l, &mut nl, h, "WCA + soft");
}

/// SPH with summation density and the Tait EOS: U = Σ m u(ρ_i) (60
/// particles, Lucy h = 1.5, about 14 neighbours each).
#[test]
fn sph_pressure_curvature_sums_are_the_derivatives_of_u() {
    let l = 4.0;
    let sim_box = SimBox::new(Vector::<3>::repeat(l));
    let mut nl = NeighbourList::new(1.5, 0.3, sim_box, 60);
    nl.keep_list();
    let x = configuration(60, l, &mut nl, 2);
    let pair = Sdpd::<Lucy, 3>::new(1.5, ViscousForm::General, 1.0, 0.0, 0.0);
    let eos = Eos::tait(3.0, 1.0, 7.0, 0.0);
    let mut field = SphField::new(pair, eos, DensityMode::Summation, 60, 1.0);
    let energy = |f: &mut SphField<Lucy, 3>, y: &[Vector<3>], nl: &mut NeighbourList<3>| -> f64 {
        let n = y.len();
        let (zeros, tags, species) = (vec![Vector::<3>::zeros(); n], (0..n as u32).collect::<Vec<_>>(), vec![0u16; n]);
        let b = SimBox::new(Vector::<3>::repeat(l));
        let inp = ForceInput { sim_box: &b, x: y, v: &zeros, tag: &tags, species: &species, n_species: 1, body: &[] };
        let mut out = vec![Vector::<3>::zeros(); n];
        let mass = vec![1.0; n];
        f.start_state();
        f.forces(&ctx0(), &inp, &mass, nl, nl.builds == 0, &mut out);
        f.accept_state();
        f.field_energy(&mass, &species)
    };
    check_curvature(&mut field, energy, &x, l, &mut nl, 1e-4, "SPH");
}

/// Traces of the pressure tensor by part against the virials the pressure
/// is built from, after 20 steps: W_part = V tr P_part to rounding, and the
/// kinetic trace is Σ m v². DPD's tensor is symmetric to rounding; the
/// `general` SDPD form's is not.
#[test]
fn pressure_tensor_parts_carry_the_virials() {
    let dir = temp_dir("tensor");
    let checks = [(standard_fluid(5.0, 0.01, 20, 0, 3), true), (common::sdpd_fluid(3, 8, "", 20), false)];
    for (text, central) in checks {
        let case = case_from(&dir, &text, &[]);
        let mut e = build_engine(&case, None).unwrap();
        e.observe(true, false);
        for _ in 0..20 {
            e.advance().unwrap();
        }
        let p = e.pressure_tensor().expect("tallied");
        let th = e.thermo();
        let v = e.volume();
        let tr = |t: &[f64; 9]| (t[0] + t[4] + t[8]) * v;
        let mv2 = 2.0 * th.kinetic_energy;
        assert!((tr(&p[0]) / mv2 - 1.0).abs() < 1e-12, "kinetic trace {} vs {mv2}", tr(&p[0]));
        for k in 0..3 {
            let w = th.virial[k];
            assert!(
                (tr(&p[k + 1]) - w).abs() < 1e-9 * w.abs().max(1.0),
                "part {k}: trace {} vs virial {w}",
                tr(&p[k + 1])
            );
        }
        let asym: f64 = (1..4).map(|k| (p[k][1] - p[k][3]).abs() + (p[k][2] - p[k][6]).abs()).sum();
        let scale: f64 = (1..4).map(|k| p[k][1].abs() + p[k][3].abs()).sum();
        if central {
            assert!(asym < 1e-10 * scale.max(1.0), "DPD tensor not symmetric: {asym}");
        } else {
            assert!(asym > 1e-3 * scale, "general-form SDPD tensor symmetric ({asym} of {scale})?");
        }
    }
}

fn with_observers(l: f64, steps: u64, eq: u64, seed: u64) -> String {
    standard_fluid(l, 0.01, steps, eq, seed)
        + r#"
[[observe]]
kind = "viscosity"
window = 0.5
segments = 4

[[observe]]
kind = "vacf"
window = 0.5
every = 2
segments = 4

[[observe]]
kind = "msd"
window = 1.0
every = 5
segments = 4

[[observe]]
kind = "rdf"
every = 50

[[observe]]
kind = "velocity-distribution"
every = 50

[[observe]]
kind = "configurational-temperature"
every = 10
"#
}

/// [`with_observers`] and the transverse current (in a window of 1, k = 2π/5
/// does not decay to Ĉ = 0.2: null with a warning; the larger k do).
fn with_all_observers(l: f64, steps: u64, eq: u64, seed: u64) -> String {
    with_observers(l, steps, eq, seed)
        + r#"
[[observe]]
kind = "transverse-current"
window = 1.0
every = 2
segments = 4
modes = 3
"#
}

/// Observables leave the trajectory bit for bit as it is without them, give
/// the same numbers on 1 and 2 threads, and write every promised output.
#[test]
fn observables_are_free_of_side_effects_and_write_their_outputs() {
    let dir = temp_dir("observe");
    let plain = case_from(&dir, &standard_fluid(5.0, 0.01, 900, 100, 5), &[]);
    let with = case_from(&dir, &with_all_observers(5.0, 900, 100, 5), &["output.trajectory_every=300"]);
    let a = run_on(&plain, &dir.join("plain"), 2, None).unwrap();
    let b1 = run_on(&with, &dir.join("one"), 1, None).unwrap();
    let b2 = run_on(&with, &dir.join("two"), 2, None).unwrap();
    assert_eq!(a.state_digest, b1.state_digest, "observers changed the trajectory");
    assert_eq!(b1.state_digest, b2.state_digest);
    let j = |s: &fluctus::io::summary::Summary| serde_json::to_value(&s.observables).unwrap();
    assert_eq!(j(&b1), j(&b2), "observables differ between 1 and 2 threads");
    let o = &b2.observables;
    let v = o.viscosity.as_ref().expect("viscosity");
    // (Its value against LAMMPS's is checked in `absolute_transport.rs`; here the
    // bookkeeping.)
    assert!(v.value > 0.0 && v.stderr > 0.0 && v.plateau_time > 0.0, "{v:?}");
    let parts: f64 = v.parts.values().map(|p| p.value).sum();
    assert!((parts - v.value).abs() < 1e-9 * v.value.abs(), "parts sum to {parts}, total {}", v.value);
    let k = v.segment_values.len();
    assert_eq!(k, v.segments);
    let mean = v.segment_values.iter().sum::<f64>() / k as f64;
    let var = v.segment_values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k as f64 - 1.0);
    assert!((mean - v.value).abs() < 1e-12 * v.value.abs(), "segment mean {mean}, value {}", v.value);
    assert!(((var / k as f64).sqrt() - v.stderr).abs() < 1e-9 * v.stderr, "segment sd/sqrt(K) is not stderr");
    let methods: Vec<&str> = o.diffusion.iter().map(|d| d.method.as_str()).collect();
    assert_eq!(methods, ["vacf", "msd"]);
    assert!(o.temperature_configurational.is_some() && o.velocity_distribution.is_some());
    assert_eq!(o.temperature_components.as_ref().map(|c| c.len()), Some(3));
    for f in [
        "stress_acf.csv",
        "stress_acf.png",
        "vacf.csv",
        "vacf.png",
        "msd.csv",
        "msd.png",
        "rdf.csv",
        "rdf.png",
        "velocity_distribution.csv",
        "configurational_temperature.csv",
        "transverse_current.csv",
        "transverse_current.png",
    ] {
        assert!(dir.join("two").join(f).is_file(), "{f} missing");
        assert!(b2.files.iter().any(|x| x == f), "{f} not listed in the summary");
    }
    let png = std::fs::read(dir.join("two/vacf.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let h5 = rust_hdf5::H5File::open(dir.join("two/trajectory.h5")).unwrap();
    let g = h5.dataset("observables/rdf/g").unwrap().read_raw::<f64>().unwrap();
    let csv = std::fs::read_to_string(dir.join("two/rdf.csv")).unwrap();
    assert_eq!(csv.lines().count() - 1, g.len());
    // With no observable, no tally: the engine reports no tensor.
    let mut e = build_engine(&plain, None).unwrap();
    e.advance().unwrap();
    assert!(e.pressure_tensor().is_none());
}

/// Standard fluid (L = 6, N = 648, Δt = 0.01, 8 segments of 20 time units):
/// D from the VACF integral and from the MSD slope agree within 3 combined
/// standard errors plus 1 %. D(t) = ∫₀^t VACF still rises at these times
/// (the hydrodynamic tail), so both are read at about the same time: the
/// MSD slope on 1.25 … 5 averages D(t) around t ≈ 3, and the VACF window 6
/// lets its plateau rule (t* ≤ window/2) reach t ≈ 3; the 1 % bounds what
/// the different weighting of D(t) leaves (D itself is checked against
/// LAMMPS in `absolute_transport.rs`). The configurational temperature is kT within
/// 3σ + 0.5 %: the bias bound is the README's claim for Δt = 0.01, where
/// the long run measures +0.35 ± 0.05 % (the time-step error of the
/// sampled configurations).
#[test]
fn diffusion_from_vacf_and_msd_agree() {
    let dir = temp_dir("diffusion");
    let text = standard_fluid(6.0, 0.01, 16_500, 500, 9)
        + r#"
[[observe]]
kind = "vacf"
window = 6.0
every = 2

[[observe]]
kind = "msd"
window = 5.0
every = 10

[[observe]]
kind = "configurational-temperature"
every = 20
"#;
    let case = case_from(&dir, &text, &[]);
    let s = run_on(&case, &dir.join("out"), common::LONG_RUN_THREADS, None).unwrap();
    let d = &s.observables.diffusion;
    let (v, m) = (&d[0], &d[1]);
    let sigma = (v.stderr.powi(2) + m.stderr.powi(2)).sqrt();
    eprintln!("D_vacf {:.4} ± {:.4} (t* {}), D_msd {:.4} ± {:.4}", v.value, v.stderr, v.time, m.value, m.stderr);
    assert!((v.value - m.value).abs() < 3.0 * sigma + 0.01 * m.value, "{v:?} vs {m:?}");
    let c = s.observables.temperature_configurational.as_ref().unwrap();
    eprintln!("kT_conf {:.4} ± {:.4}", c.mean, c.stderr);
    assert!((c.mean - 1.0).abs() < 3.0 * c.stderr + 0.005, "{c:?}");
}

/// Bad `[[observe]]` input names the file, the key and what is allowed.
#[test]
fn bad_observe_input_is_named() {
    let dir = temp_dir("observe-bad");
    let base = standard_fluid(5.0, 0.01, 1000, 100, 1);
    // (entry, the key named, the words that say what is allowed)
    let cases: [(&str, &str, &[&str]); 9] = [
        ("[[observe]]\nkind = \"viscosity\"\n", "`observe.0`", &["missing field `window`"]),
        (
            "[[observe]]\nkind = \"viscosity\"\nwindow = 100.0\n",
            "`observe.0.window`",
            &["more than half a segment", "at most 0.56"],
        ),
        (
            "[[observe]]\nkind = \"stress\"\n",
            "`observe.0.kind`",
            &["unknown observable `stress`", "allowed are viscosity, vacf, msd, rdf"],
        ),
        (
            "[[observe]]\nkind = \"rdf\"\nr_max = 9.0\n",
            "`observe.0.r_max`",
            &["at most half the shortest box edge, 2.5"],
        ),
        ("[[observe]]\nkind = \"vacf\"\nwindow = 0.5\nevery = 0\n", "`observe.0.every`", &["must be ≥ 1"]),
        (
            "[[observe]]\nkind = \"transverse-current\"\nwindow = 0.5\nsegments = 1\n",
            "`observe.0.segments`",
            &["must be ≥ 2", "jackknife"],
        ),
        (
            "[[observe]]\nkind = \"transverse-current\"\nwindow = 0.5\nmodes = 0\n",
            "`observe.0.modes`",
            &["must be 1 … 16"],
        ),
        ("[[observe]]\nkind = \"rdf\"\n\n[[observe]]\nkind = \"rdf\"\n", "`observe.1.kind`", &["requested twice"]),
        (
            "[[observe]]\nkind = \"msd\"\nwindow = 1.0\nwhat = 1\n",
            "`observe.0`",
            &["unknown field `what`", "expected one of `window`, `every`, `segments`, `fit_from`"],
        ),
    ];
    for (extra, key, words) in cases {
        let p = dir.join("bad.toml");
        std::fs::write(&p, format!("{base}\n{extra}")).unwrap();
        let e = fluctus::case::load(&p, &[]).expect_err(extra).to_string();
        assert!(e.contains("bad.toml") && e.contains(key), "{extra}: {e}");
        for w in words {
            assert!(e.contains(w), "{extra}: `{w}` missing from: {e}");
        }
    }
    let p = dir.join("sph.toml");
    std::fs::write(&p, common::sdpd_fluid(3, 8, "", 100) + "\n[[observe]]\nkind = \"configurational-temperature\"\n")
        .unwrap();
    let e = fluctus::case::load(&p, &[]).expect_err("continuity").to_string();
    assert!(e.contains("density") && e.contains("summation"), "{e}");
}

/// `fluctus check` lists each requested observable as the run will sample
/// it: the segments and lags in steps, the tally it switches on, which
/// stress components Green–Kubo correlates, and the memory of its buffers.
#[test]
fn check_plans_each_observable() {
    let dir = temp_dir("observe-plan");
    let case = case_from(&dir, &with_observers(5.0, 900, 100, 5), &[]);
    let plan = fluctus::observe::plan(&case);
    let kinds = ["viscosity", "vacf", "msd", "rdf", "velocity-distribution", "configurational-temperature"];
    assert_eq!(plan.len(), kinds.len());
    for (line, kind) in plan.iter().zip(kinds) {
        assert!(line.starts_with(&format!("{kind}: ")), "{line}");
    }
    // 800 production steps in 4 segments; window 0.5 / dt 0.01 = 50 lags.
    assert!(plan[0].contains("4 segment(s) of 200 steps") && plan[0].contains("= 50 lags"), "{}", plan[0]);
    assert!(plan[0].contains("pressure tensor by part") && plan[0].contains("5 symmetric traceless"));
    // VACF every 2 steps: 25 lags; N = 375 particles → 1125 channels.
    assert!(plan[1].contains("= 25 lags") && plan[1].contains("1125 velocity channels"), "{}", plan[1]);
    // MSD: 200 / 5 = 40 frames of 375 × 3 positions.
    assert!(plan[2].contains("375 × 3 × 40 numbers"), "{}", plan[2]);
    assert!(plan[4].contains("16 frames"), "{}", plan[4]);
    let p = dir.join("sdpd.toml");
    std::fs::write(
        &p,
        common::sdpd_fluid(3, 8, "density = \"summation\"", 400)
            + "\n[[observe]]\nkind = \"viscosity\"\nwindow = 0.5\nsegments = 2\n",
    )
    .unwrap();
    let sdpd = fluctus::case::load(&p, &[]).unwrap();
    let plan = fluctus::observe::plan(&sdpd);
    assert!(plan[0].contains("6 off-diagonal components, unsymmetrised"), "{}", plan[0]);
    assert!(fluctus::observe::plan(&case_from(&dir, &standard_fluid(5.0, 0.01, 900, 100, 5), &[])).is_empty());
}

/// A run restarted from a mid-run checkpoint (mid-segment, on a sample step
/// of every observable) reports the same observables and writes the same
/// series, bit for bit, as the uninterrupted run: the checkpoint carries
/// their state. A checkpoint laid out for other steps restarts them empty.
#[test]
fn observables_continue_across_a_restart() {
    let dir = temp_dir("observe-restart");
    let case = case_from(&dir, &with_all_observers(5.0, 900, 100, 5), &["output.checkpoint_every=350"]);
    let (full, mid) = run_keeping_checkpoint(&case, &dir, 350);
    let ck = fluctus::checkpoint::Checkpoint::read(&mid).unwrap();
    assert_eq!(ck.step, 350);
    assert!(!ck.observers.is_empty(), "no observables state in the checkpoint");
    let second = run_on(&case, &dir.join("second"), 1, Some(mid.clone())).unwrap();
    assert_eq!(full.state_digest, second.state_digest);
    let j = |s: &fluctus::io::summary::Summary| serde_json::to_value(&s.observables).unwrap();
    assert_eq!(j(&full), j(&second), "observables differ after the restart");
    assert!(second.observables.viscosity.is_some());
    assert!(second.observables.extra.contains_key("transverse_current"));
    assert_eq!(full.warnings, second.warnings);
    assert_same_series(&dir, "full", "second", "after the restart");
    let tc = |d: &str| std::fs::read(dir.join(d).join("transverse_current.csv")).unwrap();
    assert!(tc("full") == tc("second"), "transverse_current.csv differs after the restart");
    // Other steps, other segments: the saved state is refused, the
    // observables restart empty and still finish (on the samples after it).
    let longer = case_from(
        &dir,
        &with_all_observers(5.0, 900, 100, 5),
        &["output.checkpoint_every=350", "integrator.steps=1300"],
    );
    let mut obs = fluctus::observe::Observers::new(&longer, build_engine(&longer, None).unwrap().as_mut());
    let e = obs.restore(&ck.observers).expect_err("a state laid out for 900 steps");
    assert!(e.contains("steps"), "{e}");
    assert!(obs.restore(&ck.observers[..ck.observers.len() / 2]).is_err());
    // ... and the run does so: it says so once, and finishes every
    // observable on the samples after step 350 (its 4 segments laid anew
    // over the 950 steps left).
    capture_log();
    let s = run_on(&longer, &dir.join("longer"), 1, Some(mid.clone())).expect("a restart with other steps");
    let said: Vec<String> =
        logged_about(&dir.join("case.toml")).into_iter().filter(|m| m.contains("restart empty at step 350")).collect();
    assert_eq!(said.len(), 1, "{said:?}");
    let v = s.observables.viscosity.as_ref().expect("viscosity after an empty restart");
    assert_eq!(v.segments, 4);
    assert!(v.value > 0.0 && v.stderr > 0.0, "{v:?}");
    assert_eq!(s.observables.diffusion.len(), 2);
    assert!(s.observables.diffusion.iter().all(|d| d.segments == 4 && d.value > 0.0), "{:?}", s.observables.diffusion);
    assert!(s.observables.temperature_configurational.is_some() && s.observables.velocity_distribution.is_some());
    // A restart with other physics (γ 4.5 → 5) is allowed and warned about,
    // naming the checkpoint; the same physics is not.
    let other = case_from(&dir, &with_all_observers(5.0, 900, 100, 5).replace("gamma = 4.5", "gamma = 5.0"), &[]);
    run_on(&other, &dir.join("other"), 1, Some(mid.clone())).expect("a restart with other physics");
    let differs = |m: &String| m.contains("physics differs from the checkpoint's");
    assert_eq!(logged_about(&mid).iter().filter(|m| differs(m)).count(), 1, "{:?}", logged_about(&mid));
}

/// The messages logged in this test binary (info and above), for the tests
/// that check what a run warns.
struct Captured(Mutex<Vec<String>>);

impl log::Log for Captured {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Info
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            self.0.lock().unwrap().push(r.args().to_string());
        }
    }
    fn flush(&self) {}
}

static LOGGED: Captured = Captured(Mutex::new(Vec::new()));

/// Captures what is logged from now on.
fn capture_log() {
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        log::set_logger(&LOGGED).expect("no other logger in this test binary");
        log::set_max_level(log::LevelFilter::Info);
    });
}

/// The captured messages that name `what` (a folder's path).
fn logged_about(what: &Path) -> Vec<String> {
    let what = what.display().to_string();
    LOGGED.0.lock().unwrap().iter().filter(|m| m.contains(&what)).cloned().collect()
}

/// Checkpoint compatibility: `tests/data/observers-e3b274d.ckpt` was written
/// by fluctus e3b274d (the last version before the observables had a file
/// each) at step 1100 of `with_observers(4.0, 2000, 100, 7)`, mid-segment and
/// past equilibration, with all six observables. This fluctus reads its
/// observables state and writes it back byte for byte, resumes the
/// observables from it (no "restart empty" warning), and ends with the
/// summary and series of its own uninterrupted run.
#[test]
fn observables_resume_from_a_checkpoint_of_the_earlier_layout() {
    let dir = temp_dir("observe-old-checkpoint");
    let case = case_from(&dir, &with_observers(4.0, 2000, 100, 7), &[]);
    let saved = dir.join("old.bin");
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/observers-e3b274d.ckpt"), &saved).unwrap();
    std::fs::create_dir_all(dir.join("old")).unwrap();
    let ck = fluctus::checkpoint::Checkpoint::read(&saved).unwrap();
    assert_eq!(ck.step, 1100);
    assert!(!ck.observers.is_empty(), "no observables state in the earlier checkpoint");
    // The state reads, and writes back the same bytes.
    let mut obs = fluctus::observe::Observers::new(&case, build_engine(&case, None).unwrap().as_mut());
    obs.restore(&ck.observers).expect("the earlier observables state");
    assert!(obs.save() == ck.observers, "the restored state does not save as the bytes it was read from");
    capture_log();
    let resumed = run_on(&case, &dir.join("old"), 1, Some(saved)).unwrap();
    let full = run_on(&case, &dir.join("full"), 1, None).unwrap();
    let log = logged_about(&dir);
    assert!(log.iter().any(|m| m.contains(&format!("restarting from step {}", ck.step))), "not logged: {log:?}");
    assert!(!log.iter().any(|m| m.contains("restart empty") || m.contains("differs")), "{log:?}");
    assert_eq!(resumed.restarted_from_step, Some(ck.step));
    let j = |s: &fluctus::io::summary::Summary| {
        let mut v = serde_json::to_value(s).unwrap();
        for k in ["wall_seconds", "particle_steps_per_second", "restarted_from_step"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    assert_eq!(j(&full), j(&resumed), "the resumed run's summary differs from the uninterrupted run's");
    assert!(resumed.observables.viscosity.is_some() && resumed.observables.diffusion.len() == 2);
    assert_same_series(&dir, "full", "old", "after the restart from the earlier checkpoint");
}

/// The six observables' series files of runs `a` and `b` (folders in `dir`)
/// are equal byte for byte.
fn assert_same_series(dir: &Path, a: &str, b: &str, when: &str) {
    for f in [
        "stress_acf.csv",
        "vacf.csv",
        "msd.csv",
        "rdf.csv",
        "velocity_distribution.csv",
        "configurational_temperature.csv",
    ] {
        let read = |d: &str| std::fs::read(dir.join(d).join(f)).unwrap();
        assert!(read(a) == read(b), "{f} differs {when}");
    }
}

/// 2-D (the standard parameters at areal density 3, L = 14, N = 588,
/// Δt = 0.01, 20 000 production steps in 8 segments), every observable:
/// * restarted from a mid-segment checkpoint on another thread count, the
///   same observables and series bit for bit;
/// * Green–Kubo over the 2-D traceless components (xy, (xx − yy)/2), the
///   "symmetric-traceless" set, with a positive η;
/// * D from the VACF (∫ over D = 2 components / 2) and from the MSD slope
///   / (2D) agree within 3σ + 2 % (the different weighting of a D(t) that
///   still rises, as log t in 2-D: measured 1.3 ± 0.7 % apart at L = 20);
///   a factor of the dimension wrong would put them 33–50 % apart;
/// * the configurational temperature, whose Laplacian has the (D − 1) u′/r
///   term, equals the kinetic temperature of the same run within
///   3σ + 0.5 % (both read the temperature the thermostat reaches; at this
///   Δt their time-step errors differ by < 0.1 % in 3-D, 1.0043 against
///   1.0035, and 0.09 % in 2-D at L = 20); a (D − 1) of 2 makes them ≫ 1 %
///   apart.
#[test]
fn two_dimensional_observables_restart_and_agree() {
    let dir = temp_dir("observe-2d");
    let text = standard_fluid(14.0, 0.01, 22_000, 2000, 13)
        .replace("dimension = 3", "dimension = 2")
        .replace("box = [14, 14, 14]", "box = [14.0, 14.0]")
        + r#"
[[observe]]
kind = "viscosity"
window = 2.0
segments = 8

[[observe]]
kind = "vacf"
window = 4.0
every = 2
segments = 8

[[observe]]
kind = "msd"
window = 4.0
every = 10
fit_from = 1.0
segments = 8

[[observe]]
kind = "rdf"
every = 500

[[observe]]
kind = "velocity-distribution"
every = 500

[[observe]]
kind = "configurational-temperature"
every = 10
"#;
    let case = case_from(&dir, &text, &["output.checkpoint_every=11000"]);
    assert_eq!(case.case.system.dimension, 2);
    let (full, mid) = run_keeping_checkpoint(&case, &dir, 11_000);
    assert_eq!(fluctus::checkpoint::Checkpoint::read(&mid).unwrap().step, 11_000);
    let second = run_on(&case, &dir.join("second"), 1, Some(mid.clone())).unwrap();
    assert_eq!(full.state_digest, second.state_digest);
    let j = |s: &fluctus::io::summary::Summary| serde_json::to_value(&s.observables).unwrap();
    assert_eq!(j(&full), j(&second), "2-D observables differ after the restart");
    assert_same_series(&dir, "full", "second", "after the 2-D restart");
    let o = &full.observables;
    let v = o.viscosity.as_ref().unwrap();
    assert_eq!(v.components, "symmetric-traceless");
    assert!(v.value > 0.0 && v.stderr < 0.1 * v.value, "{v:?}");
    let (d_v, d_m) = (&o.diffusion[0], &o.diffusion[1]);
    assert_eq!((d_v.method.as_str(), d_m.method.as_str()), ("vacf", "msd"));
    let s = (d_v.stderr.powi(2) + d_m.stderr.powi(2)).sqrt();
    eprintln!(
        "2-D: D_vacf {:.4} ± {:.4} (t* {}), D_msd {:.4} ± {:.4}",
        d_v.value, d_v.stderr, d_v.time, d_m.value, d_m.stderr
    );
    assert!((d_v.value - d_m.value).abs() < 3.0 * s + 0.02 * d_m.value, "{d_v:?} vs {d_m:?}");
    let c = o.temperature_configurational.as_ref().unwrap();
    let t = o.temperature;
    let s = (c.stderr.powi(2) + t.stderr.powi(2)).sqrt();
    eprintln!("2-D: kT_conf {:.4} ± {:.4}, kT {:.4} ± {:.4}", c.mean, c.stderr, t.mean, t.stderr);
    assert!((c.mean - t.mean).abs() < 3.0 * s + 0.005, "T_conf {c:?} against T {t:?}");
    assert_eq!(o.temperature_components.as_ref().map(|c| c.len()), Some(2));
}

/// Runs `case` into `dir/full` on 2 threads, copying the checkpoint written
/// at step `at` to `dir/mid.bin`: (the summary, that copy's path).
fn run_keeping_checkpoint(
    case: &fluctus::case::ResolvedCase,
    dir: &Path,
    at: u64,
) -> (fluctus::io::summary::Summary, std::path::PathBuf) {
    let mid = dir.join("mid.bin");
    let full = fluctus::run::run(
        case,
        fluctus::run::RunOptions {
            out_dir: dir.join("full"),
            threads: 2,
            restart: None,
            progress: &mut |p| {
                if p.step == at {
                    std::fs::copy(dir.join("full/checkpoint.bin"), &mid).unwrap();
                }
            },
            stop: None,
        },
    )
    .unwrap();
    (full, mid)
}
