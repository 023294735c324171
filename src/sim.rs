//! The simulation state of one case: particles, neighbour list, integrator,
//! the force field (a concrete [`ForceField`] type: a pair evaluator, or SPH
//! with its density state), and the samples of the
//! summary's observables.
//!
//! # Integrators (README, "Case files")
//! * `vv` — velocity-Verlet with the dissipative force at the half-step
//!   velocity (LAMMPS `fix nve` + `pair dpd`):
//!   v½ = v + ½Δt f/m;  x' = x + Δt v½;  f' = F(x', v½);  v' = v½ + ½Δt f'/m.
//! * `gw-vv` — Groot & Warren's modified velocity-Verlet (J. Chem. Phys. 107,
//!   4423 (1997), eq. 16): x' = x + Δt v + ½Δt² f/m;  ṽ = v + λΔt f/m;
//!   f' = F(x', ṽ);  v' = v + ½Δt (f + f')/m. λ = ½ is `vv` up to rounding.
//!
//! Each step writes into scratch buffers and swaps them in only when the step
//! is good, so that an unstable step leaves the last good state intact for the
//! checkpoint. (If the failing step had re-sorted the particles and rebuilt the
//! list, the storage order and the list's reference positions are the failing
//! step's: physics-neutral, since the list is checked against the positions
//! before every use.) The random force of the evaluation that ends step s is keyed by
//! step s (the initial evaluation by step 0).

use crate::case::{IntegratorKind, PairPhysics, ResolvedCase, SphSpec};
use crate::checkpoint::Checkpoint;
use crate::driver::{ForceInput, ForceTally, Tensor, add_outer};
use crate::error::{Error, Result};
use crate::field::{ForceField, Pairwise};
use crate::kernel::{CubicSpline, Gaussian, Kernel, Lucy, Quintic, SeedCubic, WendlandC2, WendlandC4};
use crate::neighbour::{CHUNK, NeighbourList};
use crate::noise::{NoiseKind, StepKey, Stream, stream_seed};
use crate::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
use crate::pair::lj::{LennardJones, LjParams};
use crate::pair::{PairEvaluator, PairTable, StepContext, Sum, Vector};
use crate::sph::Sdpd;
use crate::sph::field::SphField;
use crate::system::{Particles, SimBox};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use sha2::{Digest, Sha256};

/// Instantaneous thermodynamics at the current step.
#[derive(Clone, Copy, Debug, Default)]
pub struct Thermo {
    pub step: u64,
    pub time: f64,
    /// Kinetic temperature Σ m v² / (D N − D).
    pub temperature: f64,
    /// P = (Σ m v² + W_C + W_D + W_R) / (D V).
    pub pressure: f64,
    pub kinetic_energy: f64,
    pub potential_energy: f64,
    /// W_C, W_D, W_R.
    pub virial: [f64; 3],
}

/// One trajectory frame, in tag order, flattened (N × D).
#[derive(Clone, Debug)]
pub struct Frame {
    pub step: u64,
    pub time: f64,
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub images: Vec<i32>,
}

/// The dimension- and physics-erased face of a simulation, used by the run
/// loop once per step (the inner loops stay monomorphised).
pub trait Engine: Send {
    fn dimension(&self) -> usize;
    fn particles(&self) -> usize;
    fn step(&self) -> u64;
    fn dt(&self) -> f64;
    /// Advances one step; on instability returns the cause and leaves the
    /// state at the last good step.
    fn advance(&mut self) -> std::result::Result<(), String>;
    fn thermo(&self) -> Thermo;
    fn frame(&self) -> Frame;
    fn box_edges(&self) -> Vec<f64>;
    /// Species index of each particle, in tag order.
    fn species_by_tag(&self) -> Vec<i32>;
    fn momentum(&self) -> Vec<f64>;
    fn state_digest(&self) -> String;
    fn checkpoint(&self) -> Checkpoint;
    /// Post-equilibration samples (step, kT, P).
    fn samples(&self) -> &[(u64, f64, f64)];
    fn neighbour_builds(&self) -> u64;
    /// Mean particle density (SPH fields only).
    fn mean_density(&self) -> Option<f64>;
    /// Largest |f|/m at the current step.
    fn max_acceleration(&self) -> f64;
    /// From the next step on: tally the pressure tensor by part (`stress`),
    /// and keep the neighbour list for sampling sweeps (`sweeps`).
    fn observe(&mut self, stress: bool, sweeps: bool);
    /// The pressure tensor of the last step by part, each already divided by
    /// V: kinetic (1/V)Σ m v_α v_β, then the pair parts conservative,
    /// dissipative, random ([`crate::driver`] has the convention); `None`
    /// unless [`Engine::observe`] asked for it.
    fn pressure_tensor(&self) -> Option<[Tensor; 4]>;
    /// (Σ_i |∇_i U|², Σ_i ∇_i² U) at the current positions.
    fn configurational(&mut self) -> std::result::Result<(f64, f64), String>;
    /// Masses in tag order.
    fn masses_by_tag(&self) -> Vec<f64>;
    fn volume(&self) -> f64;
}

pub struct Simulation<const D: usize, F: ForceField<D>> {
    field: F,
    sim_box: SimBox<D>,
    p: Particles<D>,
    nl: NeighbourList<D>,
    step: u64,
    dt: f64,
    kind: IntegratorKind,
    lambda: f64,
    seed: u64,
    n_species: usize,
    equilibration: u64,
    /// Half the largest cutoff: the largest displacement allowed in one step.
    max_step_move: f64,
    tally: ForceTally,
    /// Tally the pressure tensor by part ([`Engine::observe`]).
    stress: bool,
    samples: Vec<(u64, f64, f64)>,
    // Scratch.
    xn: Vec<Vector<D>>,
    vt: Vec<Vector<D>>,
    vn: Vec<Vector<D>>,
    fnew: Vec<Vector<D>>,
    imgn: Vec<[i32; D]>,
}

impl<const D: usize, F: ForceField<D>> Simulation<D, F> {
    fn ctx(&self, step: u64) -> StepContext {
        StepContext {
            noise: StepKey::new(self.seed, self.field.noise_stream(), step, 0),
            inv_sqrt_dt: 1.0 / self.dt.sqrt(),
            stress: self.stress,
        }
    }

    fn new_from(field: F, case: &ResolvedCase, p: Particles<D>, skin: f64) -> Self {
        let c = &case.case;
        let sim_box = SimBox::new(Vector::<D>::from_iterator(c.system.box_.iter().copied()));
        let cutoff = field.max_cutoff();
        let mut nl = NeighbourList::new(cutoff, skin, sim_box, p.len());
        if field.sweeps_per_step() > 1 {
            nl.keep_list();
        }
        let n = p.len();
        Simulation {
            field,
            sim_box,
            nl,
            step: 0,
            dt: c.integrator.dt,
            kind: c.integrator.kind,
            lambda: c.integrator.lambda.unwrap_or(0.5),
            seed: c.system.seed,
            n_species: c.particles.len(),
            equilibration: c.integrator.equilibration,
            max_step_move: 0.5 * cutoff,
            tally: ForceTally::default(),
            stress: false,
            samples: Vec::new(),
            xn: vec![Vector::<D>::zeros(); n],
            vt: vec![Vector::<D>::zeros(); n],
            vn: vec![Vector::<D>::zeros(); n],
            fnew: vec![Vector::<D>::zeros(); n],
            imgn: vec![[0; D]; n],
            p,
        }
    }

    /// A fresh start: particles placed and velocities drawn from the case's seed.
    pub fn create(field: F, case: &ResolvedCase) -> Self {
        let p = initial_particles::<D>(case);
        let mut s = Self::new_from(field, case, p, effective_skin(case));
        let perm = s.nl.sort_permutation(&s.p.x);
        s.p.permute(&perm);
        s.field.permute(&perm);
        s.field.predict(0.0);
        let ctx = s.ctx(0);
        let inp = ForceInput {
            sim_box: &s.sim_box,
            x: &s.p.x,
            v: &s.p.v,
            tag: &s.p.tag,
            species: &s.p.species,
            n_species: s.n_species,
        };
        s.tally = s.field.forces(&ctx, &inp, &s.p.mass, &mut s.nl, true, &mut s.p.f);
        s.field.commit(0.0);
        s
    }

    /// Continues exactly from a checkpoint.
    pub fn restore(field: F, case: &ResolvedCase, ck: &Checkpoint) -> Result<Self> {
        let n = ck.tag.len();
        let vecs =
            |flat: &[f64]| -> Vec<Vector<D>> { flat.chunks_exact(D).map(Vector::<D>::from_column_slice).collect() };
        let p = Particles {
            x: vecs(&ck.x),
            v: vecs(&ck.v),
            f: vecs(&ck.f),
            img: ck.img.chunks_exact(D).map(|c| std::array::from_fn(|k| c[k])).collect(),
            tag: ck.tag.clone(),
            species: ck.species.clone(),
            inv_mass: ck.mass.iter().map(|m| 1.0 / m).collect(),
            mass: ck.mass.clone(),
        };
        if p.x.len() != n || p.img.len() != n {
            return Err(Error::input("(checkpoint)", "particles", "the arrays have inconsistent lengths"));
        }
        let mut s = Self::new_from(field, case, p, ck.skin);
        s.field.restore_state(&ck.field_state).map_err(|e| Error::input("(checkpoint)", "field state", e))?;
        s.step = ck.step;
        s.samples = ck.samples.clone();
        s.tally = ForceTally { virial: ck.virial, energy: ck.energy, ..Default::default() };
        // The list as it was: built from the reference positions, in the
        // stored (already cell-sorted) order.
        let x_ref = vecs(&ck.x_ref);
        if x_ref.len() != n || !s.nl.is_cell_sorted(&x_ref) {
            return Err(Error::input(
                "(checkpoint)",
                "x_ref",
                "the particles are not stored in the cell order of the neighbour list's reference positions",
            ));
        }
        s.nl.build(&x_ref);
        s.nl.builds = ck.builds;
        Ok(s)
    }

    fn kinetic_sum(&self) -> f64 {
        // Fixed chunks, summed in chunk order: thread-count independent.
        let parts: Vec<f64> = self
            .p
            .v
            .par_chunks(CHUNK)
            .zip(self.p.mass.par_chunks(CHUNK))
            .map(|(v, m)| v.iter().zip(m).map(|(v, m)| m * v.norm_squared()).sum::<f64>())
            .collect();
        parts.iter().sum()
    }

    fn tag_order(&self) -> Vec<u32> {
        self.p.index_of_tags()
    }
}

/// The skin (the case's, or its physics' default), clamped so that
/// cutoff + skin stays within half the shortest edge.
pub fn effective_skin(case: &ResolvedCase) -> f64 {
    let (asked, skin) = skin_asked_and_used(case);
    if skin < asked {
        log::warn!("neighbour skin reduced from {asked} to {skin} to fit the box");
    }
    skin
}

/// [`effective_skin`] without the warning.
pub fn effective_skin_quiet(case: &ResolvedCase) -> f64 {
    skin_asked_and_used(case).1
}

fn skin_asked_and_used(case: &ResolvedCase) -> (f64, f64) {
    let rc = case.max_cutoff();
    let lmin = case.case.system.box_.iter().copied().fold(f64::INFINITY, f64::min);
    let asked = case
        .case
        .neighbour
        .skin
        .unwrap_or_else(|| case.pairs.iter().map(|p| p.physics.default_skin()).fold(0.0, f64::max));
    (asked, asked.min(0.5 * lmin - rc).max(0.0))
}

impl<const D: usize, F: ForceField<D>> Engine for Simulation<D, F> {
    fn dimension(&self) -> usize {
        D
    }
    fn particles(&self) -> usize {
        self.p.len()
    }
    fn step(&self) -> u64 {
        self.step
    }
    fn dt(&self) -> f64 {
        self.dt
    }

    fn advance(&mut self) -> std::result::Result<(), String> {
        let dt = self.dt;
        let hdt = 0.5 * dt;
        let lim2 = self.max_step_move * self.max_step_move;
        let lambda = self.lambda;
        let kind = self.kind;
        let b = self.sim_box;
        // 1. Predict positions and the velocity the force is evaluated at.
        let bad: Option<usize> = {
            let (x, v, f, im, img) = (&self.p.x, &self.p.v, &self.p.f, &self.p.inv_mass, &self.p.img);
            self.xn
                .par_chunks_mut(CHUNK)
                .zip(self.vt.par_chunks_mut(CHUNK))
                .zip(self.imgn.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((xn, vt), imgn))| {
                    let mut bad = None;
                    for l in 0..xn.len() {
                        let i = c * CHUNK + l;
                        let a = f[i] * im[i];
                        let disp = match kind {
                            IntegratorKind::Vv => {
                                vt[l] = v[i] + a * hdt;
                                vt[l] * dt
                            }
                            IntegratorKind::GwVv => {
                                vt[l] = v[i] + a * (lambda * dt);
                                v[i] * dt + a * (hdt * dt)
                            }
                        };
                        // The check comes first: a refused displacement is
                        // never wrapped or used.
                        let d2 = disp.norm_squared();
                        if d2.is_nan() || d2 > lim2 {
                            bad = bad.or(Some(i));
                            continue;
                        }
                        xn[l] = x[i] + disp;
                        imgn[l] = img[i];
                        b.wrap(&mut xn[l], &mut imgn[l]);
                    }
                    bad
                })
                .flatten()
                .min()
        };
        let next = self.step + 1;
        if let Some(i) = bad {
            let d = match kind {
                IntegratorKind::Vv => self.vt[i] * dt,
                IntegratorKind::GwVv => self.p.v[i] * dt + self.p.f[i] * self.p.inv_mass[i] * (hdt * dt),
            };
            let dn = d.norm();
            return Err(if d.iter().all(|c| c.is_finite()) {
                let dn = match dn {
                    x if x < 1e6 => format!("{x:.4}"),
                    x if x.is_finite() => format!("{x:.4e}"),
                    _ => "more than 1e154".into(),
                };
                format!(
                    "particle tag {} would move {dn} in one step, more than half the cutoff ({:.4}); reduce integrator.dt",
                    self.p.tag[i], self.max_step_move
                )
            } else {
                format!("non-finite position or velocity of particle tag {}", self.p.tag[i])
            });
        }
        // 2. Re-sort if the list must be rebuilt (the rebuild itself happens
        //    in the force sweep).
        let rebuild = self.nl.needs_rebuild(&self.xn);
        if rebuild {
            let perm = self.nl.sort_permutation(&self.xn);
            self.p.permute(&perm);
            permute_vec(&mut self.xn, &perm);
            permute_vec(&mut self.vt, &perm);
            permute_vec(&mut self.imgn, &perm);
            self.field.permute(&perm);
        }
        // 3. Forces at the predicted state (and field state).
        self.field.predict(dt);
        let ctx = self.ctx(next);
        let inp = ForceInput {
            sim_box: &self.sim_box,
            x: &self.xn,
            v: &self.vt,
            tag: &self.p.tag,
            species: &self.p.species,
            n_species: self.n_species,
        };
        let tally = self.field.forces(&ctx, &inp, &self.p.mass, &mut self.nl, rebuild, &mut self.fnew);
        if let Some((i, why)) = self.field.bad_particle(dt) {
            return Err(format!("particle tag {}: {why}", self.p.tag[i]));
        }
        // 4. Final velocities, with a finiteness check.
        let bad: Option<usize> = {
            let (v, f, fnew, vt, im) = (&self.p.v, &self.p.f, &self.fnew, &self.vt, &self.p.inv_mass);
            self.vn
                .par_chunks_mut(CHUNK)
                .enumerate()
                .map(|(c, vn)| {
                    let mut bad = None;
                    for (l, vnl) in vn.iter_mut().enumerate() {
                        let i = c * CHUNK + l;
                        *vnl = match kind {
                            IntegratorKind::Vv => vt[i] + fnew[i] * (im[i] * hdt),
                            IntegratorKind::GwVv => v[i] + (f[i] + fnew[i]) * (im[i] * hdt),
                        };
                        if bad.is_none()
                            && !(vnl.iter().all(|c| c.is_finite()) && fnew[i].iter().all(|c| c.is_finite()))
                        {
                            bad = Some(i);
                        }
                    }
                    bad
                })
                .flatten()
                .min()
        };
        if let Some(i) = bad {
            return Err(format!("non-finite force or velocity on particle tag {}", self.p.tag[i]));
        }
        std::mem::swap(&mut self.p.x, &mut self.xn);
        std::mem::swap(&mut self.p.v, &mut self.vn);
        std::mem::swap(&mut self.p.f, &mut self.fnew);
        std::mem::swap(&mut self.p.img, &mut self.imgn);
        self.field.commit(dt);
        self.step = next;
        self.tally = tally;
        if self.step > self.equilibration {
            let t = self.thermo();
            self.samples.push((self.step, t.temperature, t.pressure));
        }
        Ok(())
    }

    fn thermo(&self) -> Thermo {
        let n = self.p.len() as f64;
        let mv2 = self.kinetic_sum();
        let dof = D as f64 * (n - 1.0);
        let w = self.tally.virial_total();
        Thermo {
            step: self.step,
            time: self.step as f64 * self.dt,
            temperature: mv2 / dof,
            pressure: (mv2 + w) / (D as f64 * self.sim_box.volume()),
            kinetic_energy: 0.5 * mv2,
            potential_energy: self.tally.energy + self.field.field_energy(&self.p.mass),
            virial: self.tally.virial,
        }
    }

    fn frame(&self) -> Frame {
        let order = self.tag_order();
        let mut f = Frame {
            step: self.step,
            time: self.step as f64 * self.dt,
            positions: Vec::with_capacity(order.len() * D),
            velocities: Vec::with_capacity(order.len() * D),
            images: Vec::with_capacity(order.len() * D),
        };
        for &i in &order {
            let i = i as usize;
            f.positions.extend(self.p.x[i].iter());
            f.velocities.extend(self.p.v[i].iter());
            f.images.extend(self.p.img[i].iter());
        }
        f
    }

    fn box_edges(&self) -> Vec<f64> {
        self.sim_box.l.iter().copied().collect()
    }

    fn species_by_tag(&self) -> Vec<i32> {
        self.tag_order().iter().map(|&i| self.p.species[i as usize] as i32).collect()
    }

    fn momentum(&self) -> Vec<f64> {
        self.p.momentum().iter().copied().collect()
    }

    /// SHA-256 over, in tag order, the exact bit patterns of each particle's
    /// wrapped position, image counts and velocity, then of its field state
    /// (SPH: ρ, ρ̇), little-endian.
    fn state_digest(&self) -> String {
        let mut h = Sha256::new();
        let state = self.field.state();
        let n = self.p.len().max(1);
        for i in self.tag_order() {
            let i = i as usize;
            for k in 0..D {
                h.update(self.p.x[i][k].to_bits().to_le_bytes());
            }
            for k in 0..D {
                h.update(self.p.img[i][k].to_le_bytes());
            }
            for k in 0..D {
                h.update(self.p.v[i][k].to_bits().to_le_bytes());
            }
            for c in state.chunks_exact(n) {
                h.update(c[i].to_bits().to_le_bytes());
            }
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    fn checkpoint(&self) -> Checkpoint {
        let flat = |v: &[Vector<D>]| -> Vec<f64> { v.iter().flat_map(|x| x.iter().copied()).collect() };
        Checkpoint {
            dimension: D,
            step: self.step,
            seed: self.seed,
            dt: self.dt,
            skin: self.nl.skin(),
            virial: self.tally.virial,
            energy: self.tally.energy,
            x: flat(&self.p.x),
            v: flat(&self.p.v),
            f: flat(&self.p.f),
            x_ref: flat(self.nl.x_ref()),
            img: self.p.img.iter().flat_map(|c| c.iter().copied()).collect(),
            tag: self.p.tag.clone(),
            species: self.p.species.clone(),
            mass: self.p.mass.clone(),
            samples: self.samples.clone(),
            box_edges: self.sim_box.l.iter().copied().collect(),
            cutoff: self.field.max_cutoff(),
            field_state: self.field.state(),
            observers: Vec::new(),
            builds: self.nl.builds,
            case_text: String::new(),
            species_names: Vec::new(),
        }
    }

    fn samples(&self) -> &[(u64, f64, f64)] {
        &self.samples
    }

    fn neighbour_builds(&self) -> u64 {
        self.nl.builds
    }

    fn mean_density(&self) -> Option<f64> {
        self.field.mean_density()
    }

    fn max_acceleration(&self) -> f64 {
        self.p.f.par_iter().zip(self.p.inv_mass.par_iter()).map(|(f, im)| f.norm() * im).reduce(|| 0.0, f64::max)
    }

    fn observe(&mut self, stress: bool, sweeps: bool) {
        self.stress = stress;
        if sweeps {
            self.nl.keep_list();
        }
    }

    fn pressure_tensor(&self) -> Option<[Tensor; 4]> {
        let pairs = self.tally.stress?;
        // Fixed chunks, summed in chunk order: thread-count independent.
        let parts: Vec<Tensor> = self
            .p
            .v
            .par_chunks(CHUNK)
            .zip(self.p.mass.par_chunks(CHUNK))
            .map(|(v, m)| {
                let mut t = [0.0; 9];
                for (v, m) in v.iter().zip(m) {
                    add_outer(&mut t, &(v * *m), v);
                }
                t
            })
            .collect();
        let mut kin = [0.0; 9];
        for t in &parts {
            for (a, b) in kin.iter_mut().zip(t) {
                *a += b;
            }
        }
        let inv_v = 1.0 / self.sim_box.volume();
        let scale = |t: &Tensor| -> Tensor { std::array::from_fn(|k| t[k] * inv_v) };
        Some([scale(&kin), scale(&pairs[0]), scale(&pairs[1]), scale(&pairs[2])])
    }

    fn configurational(&mut self) -> std::result::Result<(f64, f64), String> {
        let inp = ForceInput {
            sim_box: &self.sim_box,
            x: &self.p.x,
            v: &self.p.v,
            tag: &self.p.tag,
            species: &self.p.species,
            n_species: self.n_species,
        };
        self.field.configurational(&inp, &self.p.mass, &mut self.nl)
    }

    fn masses_by_tag(&self) -> Vec<f64> {
        self.tag_order().iter().map(|&i| self.p.mass[i as usize]).collect()
    }

    fn volume(&self) -> f64 {
        self.sim_box.volume()
    }
}

fn permute_vec<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[u32]) {
    *v = crate::system::permuted(v, perm);
}

/// Places the particles (species in case order, tags 0..N in that order) and
/// draws Maxwell–Boltzmann velocities with zero total momentum, rescaled to
/// exactly kT over D N − D degrees of freedom.
pub fn initial_particles<const D: usize>(case: &ResolvedCase) -> Particles<D> {
    let c = &case.case;
    let l = Vector::<D>::from_iterator(c.system.box_.iter().copied());
    let vol: f64 = l.iter().product();
    let mut rng_x = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::InitialPositions));
    let mut rng_v = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::InitialVelocities));
    let mut p = Particles {
        x: vec![],
        v: vec![],
        f: vec![],
        img: vec![],
        tag: vec![],
        species: vec![],
        mass: vec![],
        inv_mass: vec![],
    };
    for (s, spec) in c.particles.iter().enumerate() {
        let mut push = |x: Vector<D>| {
            p.tag.push(p.x.len() as u32);
            p.x.push(x);
            p.species.push(s as u16);
            p.mass.push(spec.mass);
        };
        if spec.lattice.is_some() {
            let a = spec.spacing.unwrap_or(1.0);
            let cells = crate::case::lattice_cells(&c.system.box_, a);
            let n: [usize; D] = std::array::from_fn(|k| cells[k]);
            let total: usize = n.iter().product();
            for idx in 0..total {
                let mut rem = idx;
                let mut x = Vector::<D>::zeros();
                for k in 0..D {
                    let ik = rem % n[k];
                    rem /= n[k];
                    x[k] = (ik as f64 + 0.5) * l[k] / n[k] as f64;
                }
                push(x);
            }
        } else {
            let count = spec.count.unwrap_or_else(|| (spec.number_density.unwrap_or(0.0) * vol).round() as u64);
            for _ in 0..count {
                let mut x = Vector::<D>::from_fn(|k, _| rng_x.random::<f64>() * l[k]);
                let mut img = [0; D];
                SimBox::new(l).wrap(&mut x, &mut img);
                push(x);
            }
        }
    }
    let n = p.x.len();
    let kt = c.system.kt;
    p.v = p
        .mass
        .iter()
        .map(|m| {
            let s = (kt / m).sqrt();
            Vector::<D>::from_fn(|_, _| s * Distribution::<f64>::sample(&StandardNormal, &mut rng_v))
        })
        .collect();
    let mtot: f64 = p.mass.iter().sum();
    let pcm: Vector<D> = p.v.iter().zip(&p.mass).map(|(v, m)| v * *m).sum();
    let vcm = pcm / mtot;
    for v in p.v.iter_mut() {
        *v -= vcm;
    }
    if kt > 0.0 {
        let mv2: f64 = p.v.iter().zip(&p.mass).map(|(v, m)| m * v.norm_squared()).sum();
        let scale = (kt * D as f64 * (n as f64 - 1.0) / mv2).sqrt();
        for v in p.v.iter_mut() {
            *v *= scale;
        }
    }
    for (s, spec) in c.particles.iter().enumerate() {
        if spec.initial_flow.as_deref() == Some("taylor-green") && D == 2 {
            // u = U sin(kx) cos(ky), v = −U cos(kx) sin(ky), k = 2π/L.
            let u = spec.flow_amplitude.unwrap_or(0.0);
            let k = 2.0 * std::f64::consts::PI / l[0];
            for i in (0..n).filter(|&i| p.species[i] as usize == s) {
                let (x, y) = (p.x[i][0], p.x[i][1]);
                p.v[i][0] += u * (k * x).sin() * (k * y).cos();
                p.v[i][1] -= u * (k * x).cos() * (k * y).sin();
            }
        }
    }
    p.inv_mass = p.mass.iter().map(|m| 1.0 / m).collect();
    p.f = vec![Vector::<D>::zeros(); n];
    p.img = vec![[0; D]; n];
    p
}

/// The force-field parts a case names; physics it does not name is absent
/// from the evaluator type altogether.
struct Parts {
    soft: Option<SoftRepulsion>,
    tstat: Option<DpdThermostat>,
    lj: Option<LennardJones>,
}

fn build_parts(case: &ResolvedCase) -> Parts {
    let ns = case.case.particles.len();
    let kt = case.case.system.kt;
    let mut soft = PairTable::new(ns, SoftParams::default());
    let mut tstat = PairTable::new(ns, ThermostatParams::default());
    let mut tstat_noise = PairTable::new(ns, NoiseKind::Gaussian);
    let mut lj = PairTable::new(ns, LjParams::default());
    let (mut has_soft, mut has_tstat, mut has_lj) = (false, false, false);
    for p in &case.pairs {
        let a = case.species_index(&p.between[0]).unwrap_or(0);
        let b = case.species_index(&p.between[1]).unwrap_or(0);
        match &p.physics {
            PairPhysics::Dpd(d) => {
                soft.set(a, b, SoftParams::new(d.a, d.cutoff));
                tstat.set(a, b, ThermostatParams::new(d.gamma, kt, d.cutoff, d.s));
                tstat_noise.set(a, b, d.noise);
                has_soft = true;
                has_tstat = true;
            }
            PairPhysics::DpdTstat(d) => {
                tstat.set(a, b, ThermostatParams::new(d.gamma, kt, d.cutoff, d.s));
                tstat_noise.set(a, b, d.noise);
                has_tstat = true;
            }
            PairPhysics::Lj(d) => {
                lj.set(a, b, LjParams::new(d.epsilon, d.sigma, d.cutoff, d.shift));
                has_lj = true;
            }
            PairPhysics::Wca(d) => {
                lj.set(a, b, LjParams::new(d.epsilon, d.sigma, 2f64.powf(1.0 / 6.0) * d.sigma, true));
                has_lj = true;
            }
            // Built by `sph_engine`.
            PairPhysics::Sdpd(_) | PairPhysics::Sph(_) => {}
        }
    }
    Parts {
        soft: has_soft.then_some(SoftRepulsion { table: soft }),
        tstat: has_tstat.then(|| DpdThermostat::new(tstat, tstat_noise)),
        lj: has_lj.then_some(LennardJones { table: lj }),
    }
}

/// The engine of one force field, fresh or from a checkpoint.
pub fn engine_of<const D: usize, F: ForceField<D> + 'static>(
    field: F,
    case: &ResolvedCase,
    restart: Option<&Checkpoint>,
) -> Result<Box<dyn Engine>> {
    Ok(match restart {
        Some(ck) => Box::new(Simulation::<D, F>::restore(field, case, ck)?),
        None => Box::new(Simulation::<D, F>::create(field, case)),
    })
}

/// Builds the engine of a case (fresh, or from a checkpoint), choosing the
/// evaluator type from the physics the case names.
pub fn build_engine(case: &ResolvedCase, restart: Option<&Checkpoint>) -> Result<Box<dyn Engine>> {
    match case.case.system.dimension {
        2 => with_dim::<2>(case, restart),
        _ => with_dim::<3>(case, restart),
    }
}

fn with_dim<const D: usize>(case: &ResolvedCase, restart: Option<&Checkpoint>) -> Result<Box<dyn Engine>> {
    fn make<const D: usize, E: PairEvaluator<D> + 'static>(
        e: E,
        case: &ResolvedCase,
        restart: Option<&Checkpoint>,
    ) -> Result<Box<dyn Engine>> {
        engine_of(Pairwise::new(e), case, restart)
    }
    if let Some((spec, noisy)) = case.pairs.iter().find_map(|p| p.physics.sph()) {
        return sph_engine::<D>(spec, noisy, case, restart);
    }
    let parts = build_parts(case);
    match (parts.soft, parts.tstat, parts.lj) {
        (Some(s), Some(t), None) => make::<D, _>(Sum(s, t), case, restart),
        (Some(s), Some(t), Some(l)) => make::<D, _>(Sum(Sum(s, t), l), case, restart),
        (None, Some(t), Some(l)) => make::<D, _>(Sum(l, t), case, restart),
        (None, Some(t), None) => make::<D, _>(t, case, restart),
        (None, None, Some(l)) => make::<D, _>(l, case, restart),
        (Some(s), None, None) => make::<D, _>(s, case, restart),
        (Some(s), None, Some(l)) => make::<D, _>(Sum(s, l), case, restart),
        (None, None, None) => Err(Error::Other("the case names no pair physics".into())),
    }
}

/// The SPH/SDPD engine of a case: the kernel is a type parameter (one
/// monomorphised force loop per kernel); `noisy` is false for `sph`.
fn sph_engine<const D: usize>(
    spec: &SphSpec,
    noisy: bool,
    case: &ResolvedCase,
    restart: Option<&Checkpoint>,
) -> Result<Box<dyn Engine>> {
    fn go<K: Kernel, const D: usize>(
        spec: &SphSpec,
        kt: f64,
        case: &ResolvedCase,
        restart: Option<&Checkpoint>,
    ) -> Result<Box<dyn Engine>> {
        let pair = Sdpd::<K, D>::new(spec.h, spec.form(), spec.eta, spec.zeta, kt).with_noise(spec.noise);
        let n = case.particle_count() as usize;
        engine_of(SphField::new(pair, spec.eos(), spec.density_mode(), n, spec.rho0), case, restart)
    }
    let kt = if noisy { case.case.system.kt } else { 0.0 };
    match spec.kernel.as_str() {
        k if k == SeedCubic::NAME => go::<SeedCubic, D>(spec, kt, case, restart),
        k if k == Lucy::NAME => go::<Lucy, D>(spec, kt, case, restart),
        k if k == Quintic::NAME => go::<Quintic, D>(spec, kt, case, restart),
        k if k == WendlandC2::NAME => go::<WendlandC2, D>(spec, kt, case, restart),
        k if k == WendlandC4::NAME => go::<WendlandC4, D>(spec, kt, case, restart),
        k if k == CubicSpline::NAME => go::<CubicSpline, D>(spec, kt, case, restart),
        k if k == Gaussian::NAME => go::<Gaussian, D>(spec, kt, case, restart),
        k => Err(Error::Other(format!("unknown kernel `{k}`"))),
    }
}
