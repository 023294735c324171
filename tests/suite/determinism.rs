#![allow(clippy::needless_range_loop)]
//! The two promises: the same trajectory, bit for bit, for any thread count,
//! and after a restart from a checkpoint.

use crate::common::*;
use fluctus::integrate::Integrator;
use fluctus::run::{RunOptions, run};
use fluctus::setup::build_engine;

/// A case with two species of unequal mass: a DPD fluid, lattice-placed
/// particles with WCA + dpd-tstat among themselves (generalised weight s = 1),
/// and a DPD cross interaction, so every evaluator of the core takes part.
fn mixture(steps: u64) -> String {
    format!(
        r#"
[system]
dimension = 3
box = [7.5, 6.0, 6.0]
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

/// Every case runs with the default skin 0 (the list rebuilt in every force
/// sweep) and with a skin of 0.3 (a Verlet list reused between rebuilds).
const SKINS: [&str; 2] = ["neighbour.skin=0", "neighbour.skin=0.3"];

#[test]
fn state_digest_is_the_same_for_1_2_and_3_threads() {
    let dir = temp_dir("threads");
    // The standard fluid at L = 12 has 5184 particles: 10 slabs.
    for text in [mixture(300), standard_fluid(12.0, 0.02, 200, 0, 5)] {
        for skin in SKINS {
            let case = case_from(&dir, &text, &[skin]);
            let (d1, b1) = digest_after(&case, 1);
            let (d2, b2) = digest_after(&case, 2);
            let (d3, b3) = digest_after(&case, 3);
            assert_eq!(d1, d2, "{skin}");
            assert_eq!(d1, d3, "{skin}");
            assert_eq!((b1, b2), (b3, b3));
            if skin.ends_with("0.3") {
                // Roughly every other step reuses the list at Δt = 0.02: fewer
                // builds than ⅔ of the steps (it is reused), more than ¼ (it
                // is rebuilt when particles have moved skin/2).
                let steps = case.case.integrator.steps;
                assert!(3 * b1 < 2 * steps, "the Verlet list was not reused: {b1} builds in {steps} steps");
                assert!(4 * b1 > steps, "the Verlet list was rebuilt too rarely: {b1} builds in {steps} steps");
            }
        }
    }
    // And the digest does see the noise: another seed, another trajectory.
    let a = digest_after(&case_from(&dir, &standard_fluid(8.0, 0.04, 50, 0, 5), &[]), 2);
    let b = digest_after(&case_from(&dir, &standard_fluid(8.0, 0.04, 50, 0, 6), &[]), 2);
    assert_ne!(a.0, b.0);
}

/// Every integrator (`Integrator::ALL`) gives the same trajectory on 1, 2
/// and 3 threads, and continues bit for bit from a checkpoint taken
/// mid-run on another thread count.
#[test]
fn every_integrator_is_deterministic_and_restarts_bit_for_bit() {
    let dir = temp_dir("integrators");
    let mut digests = std::collections::BTreeSet::new();
    for (k, integrator) in fluctus::integrate::Integrator::ALL.into_iter().enumerate() {
        // 3-D with both skins, and 2-D.
        let variants: [&[&str]; 3] = [&[SKINS[0]], &[SKINS[1]], &["system.dimension=2", "system.box=[9.0,7.5]"]];
        for (s, extra) in variants.into_iter().enumerate() {
            let skin = extra.join(" ");
            let keys = integrator.case_keys();
            let mut sets: Vec<&str> = keys.iter().map(String::as_str).collect();
            sets.extend_from_slice(extra);
            let case = case_from(&dir, &mixture(200), &sets);
            let (d1, _) = digest_after(&case, 1);
            assert_eq!(d1, digest_after(&case, 2).0, "{integrator:?} {skin}");
            assert_eq!(d1, digest_after(&case, 3).0, "{integrator:?} {skin}");
            let full = run_on(&case, &dir.join(format!("full-{k}-{s}")), 2, None).expect("full run");
            assert_eq!(full.state_digest, d1, "{integrator:?} {skin}: the run loop and the engine differ");
            let part = dir.join(format!("part-{k}-{s}"));
            sets.push("integrator.steps=90");
            run_on(&case_from(&dir, &mixture(200), &sets), &part, 1, None).expect("first leg");
            let second = run_on(&case, &part, 3, Some(part.join("checkpoint.bin"))).expect("second leg");
            assert_eq!(second.state_digest, d1, "{integrator:?} {skin}: restart");
            digests.insert(d1);
        }
    }
    // The schemes differ (a scheme silently running another would pass the
    // checks above); the skin only changes storage order, never the physics
    // of vv, but it does change the pair order of the sweeps.
    assert!(digests.len() >= Integrator::ALL.len(), "{} distinct digests", digests.len());
}

#[test]
fn restart_continues_bit_for_bit() {
    let dir = temp_dir("restart");
    let cases = [mixture(400), standard_fluid(8.0, 0.02, 400, 100, 9)];
    for (k, text) in cases.iter().enumerate() {
        for skin in SKINS {
            let full_dir = dir.join(format!("full{k}{skin}"));
            let part_dir = dir.join(format!("part{k}{skin}"));
            let case = case_from(&dir, text, &[skin]);
            let full = with_threads(2, || {
                run(
                    &case,
                    RunOptions {
                        out_dir: full_dir.clone(),
                        threads: 2,
                        restart: None,
                        progress: &mut |_| {},
                        stop: None,
                    },
                )
            })
            .expect("full run");
            // First leg: 170 steps, so the checkpoint falls between rebuilds
            // of the Verlet list when there is a skin.
            let first = case_from(&dir, text, &[skin, "integrator.steps=170"]);
            with_threads(1, || {
                run(
                    &first,
                    RunOptions {
                        out_dir: part_dir.clone(),
                        threads: 1,
                        restart: None,
                        progress: &mut |_| {},
                        stop: None,
                    },
                )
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
                        stop: None,
                    },
                )
            })
            .expect("second leg");
            assert_eq!(full.state_digest, second.state_digest, "case {k}, {skin}");
            assert_eq!(second.steps, 400);
            assert_eq!(full.neighbour_builds, second.neighbour_builds);
            if skin.ends_with("0.3") {
                let b = full.neighbour_builds;
                assert!(3 * b < 2 * 400 && 4 * b > 400, "the Verlet list was not reused or not rebuilt: {b} builds");
            }
            // The statistics cover the whole run, not only the second leg.
            let (ft, st) = (full.observables.temperature, second.observables.temperature);
            assert_eq!(ft.samples, st.samples);
            assert_eq!(ft.mean.to_bits(), st.mean.to_bits());
            assert_eq!(full.observables.pressure.mean.to_bits(), second.observables.pressure.mean.to_bits());
        }
    }
}

/// The virial of each force part and the force on every particle equal a
/// brute-force sum over all pairs with the same evaluator and noise.
#[test]
fn forces_and_virials_match_a_brute_force_sum() {
    use fluctus::noise::NoiseKind;
    use fluctus::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
    use fluctus::pair::{PairTable, StepContext, Sum};
    let dir = temp_dir("brute");
    let case = case_from(&dir, &standard_fluid(5.0, 0.04, 0, 0, 3), &[]);
    let e = build_engine(&case, None).expect("engine");
    let (f, ck, th) = (e.frame(), e.checkpoint(), e.thermo());
    let mut soft = PairTable::new(1, SoftParams::default());
    soft.set(0, 0, SoftParams::new(25.0, 1.0));
    let mut t = PairTable::new(1, ThermostatParams::default());
    t.set(0, 0, ThermostatParams::new(4.5, 1.0, 1.0, 2.0));
    let ev = Sum(SoftRepulsion { table: soft }, DpdThermostat::new(t, PairTable::new(1, NoiseKind::Gaussian)));
    let ctx = StepContext::new(3, 0, 0.04);
    let (force, w) = brute_force(&f, 5.0, &ev, &ctx);
    assert_matches_brute_force(&th, &ck, &force, &w);
}

/// 216 atoms of one species on a simple-cubic lattice of `spacing` in a cubic
/// box `l` (6 × spacing), kT = 1, the `[[pair]]` body `pair` between them,
/// after 10 vv steps of `dt` (off the lattice, where the forces no longer
/// cancel by symmetry): the frame, checkpoint and thermo there.
fn sc_lattice_after_ten_steps(
    name: &str,
    l: f64,
    spacing: f64,
    seed: u64,
    pair: &str,
    dt: f64,
) -> (fluctus::sim::Frame, fluctus::checkpoint::Checkpoint, fluctus::sim::Thermo) {
    let dir = temp_dir(name);
    let text = format!(
        "[system]\ndimension = 3\nbox = [{l:?}, {l:?}, {l:?}]\nkT = 1.0\nseed = {seed}\n\n\
         [[particles]]\nspecies = \"a\"\nmass = 1.0\nlattice = \"sc\"\nspacing = {spacing:?}\n\n\
         [[pair]]\nbetween = [\"a\", \"a\"]\n{pair}\n\n\
         [integrator]\nkind = \"vv\"\ndt = {dt:?}\nsteps = 10\n\n[output]\nthermo_every = 0\n"
    );
    let case = case_from(&dir, &text, &[]);
    let mut e = build_engine(&case, None).expect("engine");
    assert_eq!(e.particles(), 216);
    for _ in 0..10 {
        e.advance().expect("stable");
    }
    (e.frame(), e.checkpoint(), e.thermo())
}

/// The engine's virial of each part, the force on every particle (by tag)
/// and the pressure P = (Σ m v² + Σ_parts W) / (3V) equal a brute-force
/// sum's, for 1e-10 relative.
fn assert_matches_brute_force(
    th: &fluctus::sim::Thermo,
    ck: &fluctus::checkpoint::Checkpoint,
    force: &[fluctus::pair::Vector<3>],
    w: &[f64; 3],
) {
    use fluctus::pair::Vector;
    for k in 0..3 {
        let scale = w[k].abs().max(1.0);
        assert!((th.virial[k] - w[k]).abs() < 1e-10 * scale, "virial part {k}: {} vs {}", th.virial[k], w[k]);
    }
    let mv2: f64 = ck.v.chunks_exact(3).zip(&ck.mass).map(|(v, m)| m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])).sum();
    let volume: f64 = ck.box_edges.iter().product();
    let p = (mv2 + w.iter().sum::<f64>()) / (3.0 * volume);
    let scale = (mv2 + w.iter().map(|x| x.abs()).sum::<f64>()) / (3.0 * volume);
    assert!((th.pressure - p).abs() < 1e-10 * scale, "pressure {} vs (Σmv² + ΣW)/3V = {p}", th.pressure);
    for (s, &tag) in ck.tag.iter().enumerate() {
        let got = Vector::<3>::from_column_slice(&ck.f[3 * s..3 * s + 3]);
        assert!((got - force[tag as usize]).norm() < 1e-10 * (1.0 + force[tag as usize].norm()), "force on {tag}");
    }
}

/// Forces on every particle (in tag order) and the virial of each part,
/// Σ_{i<j} r_ij · F_ij^part, by a sum over all pairs of a cubic box L with
/// the minimum image, the frame's positions and velocities, tags = indices.
fn brute_force<E: fluctus::pair::PairEvaluator<3>>(
    f: &fluctus::sim::Frame,
    l: f64,
    ev: &E,
    ctx: &fluctus::pair::StepContext,
) -> (Vec<fluctus::pair::Vector<3>>, [f64; 3]) {
    brute_force_species(f, l, ev, ctx, &vec![0; f.positions.len() / 3], 1, 1.0)
}

/// [`brute_force`] for several species and a cutoff `rc` (no pair at or
/// beyond it is evaluated): the pair kind of (i, j) is s_i × n_species +
/// s_j, `species` in tag order.
fn brute_force_species<E: fluctus::pair::PairEvaluator<3>>(
    f: &fluctus::sim::Frame,
    l: f64,
    ev: &E,
    ctx: &fluctus::pair::StepContext,
    species: &[i32],
    n_species: usize,
    rc: f64,
) -> (Vec<fluctus::pair::Vector<3>>, [f64; 3]) {
    use fluctus::pair::{PairGeom, Vector};
    let vel = |i: usize| Vector::<3>::from_column_slice(&f.velocities[3 * i..3 * i + 3]);
    let mut w = [0.0; 3];
    let mut force = vec![Vector::<3>::zeros(); f.positions.len() / 3];
    for_each_pair_within(f, l, rc, |i, j, d, r2| {
        let g = PairGeom {
            rij: d,
            r2,
            r: r2.sqrt(),
            inv_r: 1.0 / r2.sqrt(),
            vij: vel(i) - vel(j),
            tag_i: i as u32,
            tag_j: j as u32,
            kind: species[i] as usize * n_species + species[j] as usize,
        };
        let pf = ev.eval(&g, ctx);
        w[0] += d.dot(&pf.conservative);
        w[1] += d.dot(&pf.dissipative);
        w[2] += d.dot(&pf.random);
        force[i] += pf.total();
        force[j] -= pf.total();
    });
    (force, w)
}

/// Calls `visit(i, j, r_ij, r²)` for every pair i < j (tags = frame
/// indices) closer than `rc` in the minimum image of a cubic box `l`.
fn for_each_pair_within(
    f: &fluctus::sim::Frame,
    l: f64,
    rc: f64,
    mut visit: impl FnMut(usize, usize, fluctus::pair::Vector<3>, f64),
) {
    use fluctus::pair::Vector;
    let n = f.positions.len() / 3;
    let pos = |i: usize| Vector::<3>::from_column_slice(&f.positions[3 * i..3 * i + 3]);
    for i in 0..n {
        for j in i + 1..n {
            let mut d = pos(i) - pos(j);
            for k in 0..3 {
                d[k] -= l * (d[k] / l).round();
            }
            let r2 = d.norm_squared();
            if r2 < rc * rc {
                visit(i, j, d, r2);
            }
        }
    }
}

/// Two species with their own soft repulsion (a_AA 25, a_AB 40, a_BB 15;
/// γ = 4.5, kT = 1): the force on every particle and the virial of each
/// part equal the brute-force sum with the pair parameters looked up by
/// (s_i, s_j), for 1e-10 — the driver's species-pair index, which a
/// one-species test cannot see.
#[test]
fn two_species_forces_match_a_brute_force_sum() {
    use fluctus::noise::NoiseKind;
    use fluctus::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
    use fluctus::pair::{PairTable, StepContext, Sum};
    let dir = temp_dir("brute-species");
    let pair = |a: &str, b: &str, aa: f64| {
        format!("[[pair]]\nbetween = [\"{a}\", \"{b}\"]\nmodel = \"dpd\"\na = {aa:?}\ngamma = 4.5\ncutoff = 1.0\n\n")
    };
    let text = format!(
        "[system]\ndimension = 3\nbox = [5.0, 5.0, 5.0]\nkT = 1.0\nseed = 5\n\n\
         [[particles]]\nspecies = \"A\"\nmass = 1.0\ncount = 200\n\n\
         [[particles]]\nspecies = \"B\"\nmass = 1.0\ncount = 175\n\n{}{}{}\
         [integrator]\nkind = \"vv\"\ndt = 0.04\nsteps = 0\n\n[output]\nthermo_every = 0\n",
        pair("A", "A", 25.0),
        pair("A", "B", 40.0),
        pair("B", "B", 15.0)
    );
    let case = case_from(&dir, &text, &[]);
    let e = build_engine(&case, None).expect("engine");
    let (f, ck, th) = (e.frame(), e.checkpoint(), e.thermo());
    let species = e.species_by_tag();
    assert!(species.contains(&0) && species.contains(&1));
    let mut soft = PairTable::new(2, SoftParams::default());
    soft.set(0, 0, SoftParams::new(25.0, 1.0));
    soft.set(0, 1, SoftParams::new(40.0, 1.0));
    soft.set(1, 1, SoftParams::new(15.0, 1.0));
    let t = PairTable::new(2, ThermostatParams::new(4.5, 1.0, 1.0, 2.0));
    let ev = Sum(SoftRepulsion { table: soft }, DpdThermostat::new(t, PairTable::new(2, NoiseKind::Gaussian)));
    let ctx = StepContext::new(5, 0, 0.04);
    let (force, w) = brute_force_species(&f, 5.0, &ev, &ctx, &species, 2, 1.0);
    assert_matches_brute_force(&th, &ck, &force, &w);
}

/// `model = "wca"` read from a case is Lennard-Jones cut at its minimum
/// r_c = 2^{1/6} σ and shifted by ε (Weeks, Chandler & Andersen 1971),
/// written out here, not through the library's evaluator:
/// u = 4ε[(σ/r)¹² − (σ/r)⁶] + ε and F = 24ε[2(σ/r)¹² − (σ/r)⁶] r_ij/r² for
/// r < r_c, nothing beyond. ε = 1.5, σ = 0.9 (r_c = 1.0102), 216 atoms of a
/// simple-cubic lattice of spacing 0.95 after 10 vv steps from kT = 1: the
/// nearest shell is inside r_c, the next (1.34) inside 2σ, so a cutoff at
/// the wrong place adds its pairs. Forces, virials, pressure and energy for
/// 1e-10.
#[test]
fn wca_from_a_case_is_lennard_jones_cut_at_its_minimum() {
    use fluctus::pair::Vector;
    let (l, eps, sigma) = (5.7, 1.5, 0.9);
    let pair = format!("model = \"wca\"\nepsilon = {eps:?}\nsigma = {sigma:?}");
    let (f, ck, th) = sc_lattice_after_ten_steps("brute-wca", l, 0.95, 4, &pair, 0.002);
    let rc = 2f64.powf(1.0 / 6.0) * sigma;
    let (mut force, mut w, mut u) = (vec![Vector::<3>::zeros(); 216], 0.0, 0.0);
    let mut inside = 0;
    for_each_pair_within(&f, l, rc, |i, j, d, r2| {
        inside += 1;
        let s6 = (sigma * sigma / r2).powi(3);
        u += 4.0 * eps * (s6 * s6 - s6) + eps;
        let fij = d * (24.0 * eps * (2.0 * s6 * s6 - s6) / r2);
        force[i] += fij;
        force[j] -= fij;
        w += d.dot(&fij);
    });
    assert!(inside > 300, "the nearest shell should be inside r_c ({inside} pairs)");
    assert_matches_brute_force(&th, &ck, &force, &[w, 0.0, 0.0]);
    assert!((th.potential_energy - u).abs() < 1e-10 * u.abs().max(1.0), "U {} vs {u}", th.potential_energy);
}

/// Lennard-Jones cut at 2.5σ (ε = σ = 1, the other brute-force tests'
/// cutoffs are 1): 216 atoms from a simple-cubic lattice of spacing 1.1
/// (box 6.6), after 10 steps of vv at Δt = 0.005 from kT = 1 (off the
/// lattice, where the forces no longer cancel by symmetry): the force on
/// every particle and the conservative virial equal the brute-force sum
/// over all pairs within 2.5, for 1e-10 — the list must reach the LJ
/// cutoff, five lattice shells.
#[test]
fn lennard_jones_forces_match_a_brute_force_sum() {
    use fluctus::pair::lj::{LennardJones, LjParams};
    use fluctus::pair::{PairTable, StepContext};
    let (l, rc) = (6.6, 2.5);
    let pair = format!("model = \"lj\"\nepsilon = 1.0\nsigma = 1.0\ncutoff = {rc:?}");
    let (f, ck, th) = sc_lattice_after_ten_steps("brute-lj", l, 1.1, 9, &pair, 0.005);
    let mut table = PairTable::new(1, LjParams::default());
    table.set(0, 0, LjParams::new(1.0, 1.0, rc, false));
    let ctx = StepContext::new(9, 10, 0.005);
    let (force, w) = brute_force_species(&f, l, &LennardJones { table }, &ctx, &vec![0; 216], 1, rc);
    assert!(force.iter().map(|f| f.norm()).fold(0.0, f64::max) > 1.0, "the forces should not cancel");
    assert_matches_brute_force(&th, &ck, &force, &w);
}

/// After steps that reused the Verlet list (skin 0.3, Δt = 0.02: the
/// builds counter did not move), the force on every particle equals a
/// brute-force sum of the soft repulsion over all pairs at the positions of
/// that step (γ = 0: the force depends on the positions alone), for 1e-10;
/// so does the conservative virial. Checked at the first five reuse steps
/// of a 60-step run.
#[test]
fn forces_after_a_verlet_list_reuse_match_a_brute_force_sum() {
    use fluctus::pair::dpd::{SoftParams, SoftRepulsion};
    use fluctus::pair::{PairTable, StepContext, Vector};
    let dir = temp_dir("brute-reuse");
    let text = standard_fluid(5.0, 0.02, 0, 0, 3).replace("gamma = 4.5", "gamma = 0.0");
    let case = case_from(&dir, &text, &["neighbour.skin=0.3"]);
    let mut e = build_engine(&case, None).expect("engine");
    let mut soft = PairTable::new(1, SoftParams::default());
    soft.set(0, 0, SoftParams::new(25.0, 1.0));
    let ev = SoftRepulsion { table: soft };
    let ctx = StepContext::new(3, 0, 0.02);
    let l = 5.0;
    let mut checked = 0;
    for _ in 0..60 {
        let before = e.neighbour_builds();
        e.advance().expect("stable");
        if e.neighbour_builds() != before || checked == 5 {
            continue;
        }
        checked += 1;
        let (f, ck, th) = (e.frame(), e.checkpoint(), e.thermo());
        let (force, w) = brute_force(&f, l, &ev, &ctx);
        let w = w[0];
        let step = e.step();
        assert!((th.virial[0] - w).abs() < 1e-10 * w.abs().max(1.0), "step {step}: W_C {} vs {w}", th.virial[0]);
        for (s, &tag) in ck.tag.iter().enumerate() {
            let got = Vector::<3>::from_column_slice(&ck.f[3 * s..3 * s + 3]);
            let want = force[tag as usize];
            assert!((got - want).norm() < 1e-10 * (1.0 + want.norm()), "step {step}: force on {tag}: {got} vs {want}");
        }
    }
    assert_eq!(checked, 5, "fewer than five steps reused the list");
}

/// Every integrator conserves the total momentum with unequal masses: the
/// pair forces and the pair maps of the splitting schemes change v_i and v_j
/// by ±Δp/m (to round-off, relative to Σ m|v|).
#[test]
fn momentum_is_conserved_with_unequal_masses() {
    let dir = temp_dir("momentum");
    for integrator in Integrator::ALL {
        let keys = integrator.case_keys();
        let sets: Vec<&str> = keys.iter().map(String::as_str).collect();
        let case = case_from(&dir, &mixture(500), &sets);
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
                eprintln!("{}: momentum component {k}: |ΔP|/Σm|v| = {rel:.2e}", integrator.name());
                assert!(rel < 1e-12, "{}: component {k}: |ΔP|/Σm|v| = {rel:e}", integrator.name());
            }
        });
    }
}

/// Without a thermostat (γ = 0: no friction, no noise) every scheme is
/// velocity-Verlet with the conservative force: the splitting schemes' pair
/// sweeps do nothing, and baoab's two half drifts make the one drift up to
/// rounding. Over 20 steps (0.4 time units, before chaos amplifies
/// round-off) every velocity agrees with vv's to 1e-9 of the largest.
#[test]
fn without_a_thermostat_every_scheme_is_velocity_verlet() {
    let dir = temp_dir("gamma0");
    let base = standard_fluid(6.0, 0.02, 20, 0, 4);
    let frames: Vec<(String, Vec<f64>)> = Integrator::ALL
        .iter()
        .map(|i| {
            let keys = i.case_keys();
            let mut sets: Vec<&str> = keys.iter().map(String::as_str).collect();
            sets.push("pair.0.gamma=0");
            let case = case_from(&dir, &base, &sets);
            let mut e = build_engine(&case, None).expect("engine");
            for _ in 0..20 {
                e.advance().expect("stable");
            }
            (i.name().to_string(), e.frame().velocities)
        })
        .collect();
    let scale = frames[0].1.iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(scale > 0.1, "nothing moved");
    for (name, v) in &frames[1..] {
        let d = v.iter().zip(&frames[0].1).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        // gw-vv with λ = 0.65 predicts the velocity for a dissipative force
        // that is zero here: it too is vv.
        assert!(d < 1e-9 * scale, "{name}: max |Δv| = {d:e} against vv");
    }
}

/// Groot–Warren velocity-Verlet with λ = ½ is velocity-Verlet with the
/// dissipative force at the half step, up to rounding (noise-free here, kT = 0,
/// so the comparison is not scrambled by chaos over 20 steps); λ = 0.65 is not.
#[test]
fn gw_vv_with_half_lambda_is_vv() {
    let dir = temp_dir("gwvv");
    let base = standard_fluid(6.0, 0.02, 20, 0, 4);
    let frames: Vec<Vec<f64>> = [
        vec!["system.kT=0", "integrator.kind=vv"],
        vec!["system.kT=0", "integrator.kind=gw-vv", "integrator.lambda=0.5"],
        vec!["system.kT=0", "integrator.kind=gw-vv", "integrator.lambda=0.65"],
    ]
    .iter()
    .map(|sets| {
        let case = case_from(&dir, &base, sets);
        let mut e = build_engine(&case, None).expect("engine");
        for _ in 0..20 {
            e.advance().expect("stable");
        }
        let f = e.frame();
        f.velocities
    })
    .collect();
    let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = frames[0].iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(scale > 0.1, "nothing moved");
    assert!(diff(&frames[0], &frames[1]) < 1e-9 * scale, "λ = ½: {}", diff(&frames[0], &frames[1]));
    assert!(diff(&frames[0], &frames[2]) > 1e-6 * scale, "λ = 0.65 should differ");
}

/// `baoab`'s O step finds its pairs at the half-step positions x½, where the
/// list built at the start of the step is stale: two particles (masses 1
/// and 2, momentum zero) 1.39 apart, beyond r_c + skin = 1.3, approach at
/// 60, so that at x½ = x + ½Δt v they are 0.79 apart. With the thermostat
/// alone (no conservative force) and kT = 0, the step is exact on paper:
/// B and the closing B kick by zero, and O is the isolated pair's exact
/// Ornstein–Uhlenbeck flow over Δt ([`fluctus::integrate::pairs`]): u′ =
/// u e^{−kΔt}, k = γ w_D(r½)/μ, u = e·v_ij at x½, Δp = μ(u′ − u) along e.
/// Checked in a box of 2.9 (two cells per side: the list is rebuilt at x½
/// before the sweep) and of 6 (the sweep finds the pair from the cell grid).
/// A sweep over the stale list misses the pair and leaves the velocities
/// as they were.
#[test]
fn baoab_finds_the_pairs_at_the_half_step_positions() {
    use fluctus::field::Pairwise;
    use fluctus::geom::Vector;
    use fluctus::integrate::pairs::sweep_grid;
    use fluctus::neighbour::NeighbourList;
    use fluctus::noise::NoiseKind;
    use fluctus::pair::dpd::{DpdThermostat, ThermostatParams};
    use fluctus::pair::{FrictionOnly, PairTable};
    use fluctus::sim::{Engine, Params, Simulation};
    use fluctus::system::{Particles, SimBox};
    let (gamma, rc, skin, dt) = (4.5, 1.0, 0.3, 0.02);
    let mass = [1.0, 2.0];
    let x0 = Vector::<3>::new(0.3, 0.4, 0.5);
    let d = Vector::<3>::new(1.35, 0.3, 0.1);
    assert!(d.norm() > rc + skin, "the pair must start outside the list");
    let e0 = d.normalize();
    // Toward each other: Δx½ = 0.4 and 0.2, within the half-step limits.
    let v0 = [e0 * 40.0, -e0 * 20.0];
    for l in [2.9, 6.0] {
        let sim_box = SimBox::new(Vector::<3>::repeat(l));
        let grid = sweep_grid(&NeighbourList::new(rc, skin, sim_box, 2)).is_some();
        assert_eq!(grid, l > 3.0 * (rc + skin), "box {l}: the branch this box is meant to take");
        let p = Particles {
            x: vec![x0, x0 + d],
            v: v0.to_vec(),
            f: vec![Vector::<3>::zeros(); 2],
            img: vec![[0; 3]; 2],
            tag: vec![0, 1],
            species: vec![0, 0],
            mass: mass.to_vec(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            body: Vec::new(),
        };
        let params = Params {
            box_edges: vec![l; 3],
            dt,
            integrator: Integrator::Baoab,
            seed: 3,
            n_species: 1,
            skin,
            external: Default::default(),
            contact: None,
        };
        let tstat = DpdThermostat::new(
            PairTable::new(1, ThermostatParams::new(gamma, 0.0, rc, 2.0)),
            PairTable::new(1, NoiseKind::Gaussian),
        );
        let mut s = Simulation::create(Pairwise::new(FrictionOnly(tstat)), &params, p, vec![]).expect("a fresh start");
        s.advance().expect("stable");
        // On paper: the pair at x½, its OU factor, the kicks.
        let r_half = d + (v0[1] - v0[0]) * (0.5 * dt);
        let (r, e) = (r_half.norm(), r_half.normalize());
        assert!(r < rc, "the pair must be inside r_c at x½");
        let mu = mass[0] * mass[1] / (mass[0] + mass[1]);
        let k = gamma * (1.0 - r / rc).powi(2) / mu;
        // i = tag 1, j = tag 0: e points from 0 to 1, u = e·(v1 − v0).
        let u = e.dot(&(v0[1] - v0[0]));
        let dp = mu * u * (-k * dt).exp_m1();
        let want = [v0[0] - e * (dp / mass[0]), v0[1] + e * (dp / mass[1])];
        let got = s.frame().velocities;
        let scale = 40.0;
        for (t, w) in want.iter().enumerate() {
            for a in 0..3 {
                let g = got[3 * t + a];
                assert!(
                    (g - w[a]).abs() < 1e-12 * scale,
                    "box {l}: tag {t} v[{a}] = {g}, the exact OU map gives {} (the pair's kick is {:e})",
                    w[a],
                    dp / mass[t]
                );
            }
        }
    }
}
