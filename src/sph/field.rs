//! The SPH/SDPD force field: per-particle density state, a density pass
//! (summation) and the force pass, on the generic driver ([`crate::driver::sweep`]).
//!
//! # Time integration of the density
//! * `summation`: ρ_i = Σ_j m_j W_ij (j = i included) at the predicted
//!   positions, in a sweep of its own before the force sweep (seed eq. 37).
//! * `continuity`: ρ̇_i from the force sweep, the density moved by the
//!   drifts the integrator places ([`ForceField::drift_state`]); with
//!   velocity-Verlet, the half-step scheme of LAMMPS `fix sph`:
//!   ρ(t + ½Δt) = ρ(t) + ½Δt ρ̇(t) is the density the forces at t + Δt see,
//!   and ρ(t + Δt) = ρ(t + ½Δt) + ½Δt ρ̇(t + Δt) with ρ̇ from the force sweep.
//!   The initial density is the case's ρ₀ on every particle (LAMMPS
//!   `set ... sph/rho`).

use super::{DensityMode, Sdpd, SphPoint};
use crate::driver::{Accum, ForceInput, ForceTally, PairVisitor, SweepScratch, sweep};
use crate::eos::Eos;
use crate::field::ForceField;
use crate::kernel::Kernel;
use crate::neighbour::{CHUNK, NeighbourList};
use crate::pair::{StepContext, Vector};
use crate::reduce::ordered_sum;
use rayon::prelude::*;

/// Force and density rate of one particle.
#[derive(Clone, Copy, Debug)]
struct SphAcc<const D: usize> {
    f: Vector<D>,
    drho: f64,
}

impl<const D: usize> Accum for SphAcc<D> {
    #[inline(always)]
    fn zero() -> Self {
        SphAcc { f: Vector::<D>::zeros(), drho: 0.0 }
    }
    #[inline(always)]
    fn add(&mut self, o: &Self) {
        self.f += o.f;
        self.drho += o.drho;
    }
}

/// The pair of particles i and j: the one fluid's (`MIX` false), or the
/// entry of their species pair (`None`: the species do not interact).
struct Pairs<'a, K: Kernel, const D: usize, const MIX: bool> {
    one: &'a Sdpd<K, D>,
    table: &'a [Option<Sdpd<K, D>>],
    species: &'a [u16],
    n_species: usize,
}

impl<K: Kernel, const D: usize, const MIX: bool> Clone for Pairs<'_, K, D, MIX> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<K: Kernel, const D: usize, const MIX: bool> Copy for Pairs<'_, K, D, MIX> {}

impl<'a, K: Kernel, const D: usize, const MIX: bool> Pairs<'a, K, D, MIX> {
    #[inline(always)]
    fn of(&self, i: usize, j: usize) -> Option<&'a Sdpd<K, D>> {
        if MIX {
            self.table[self.species[i] as usize * self.n_species + self.species[j] as usize].as_ref()
        } else {
            Some(self.one)
        }
    }
}

/// Density summation: every pair counts, two sites of one rigid body too
/// (a site's density is that of the fluid it stands in for; no force acts
/// between them).
struct DensityVisitor<'a, K: Kernel, const D: usize, const MIX: bool> {
    pairs: Pairs<'a, K, D, MIX>,
    mass: &'a [f64],
    range2: f64,
}

impl<K: Kernel, const D: usize, const MIX: bool> PairVisitor<D> for DensityVisitor<'_, K, D, MIX> {
    type Acc = f64;
    #[inline(always)]
    fn range2(&self) -> f64 {
        self.range2
    }
    #[inline(always)]
    fn visit(&self, i: usize, j: usize, _rij: Vector<D>, r2: f64, _tally: &mut ForceTally) -> Option<(f64, f64)> {
        let w = self.pairs.of(i, j)?.kernel.w(r2.sqrt());
        Some((self.mass[j] * w, self.mass[i] * w))
    }
}

/// The force sweep; with `MIX`, pairs of two sites of one rigid body are
/// left out (the `general` and `morris` forces are not central: between
/// sites they would give the body a spurious torque).
struct ForceVisitor<'a, K: Kernel, const D: usize, const MIX: bool> {
    pairs: Pairs<'a, K, D, MIX>,
    inp: &'a ForceInput<'a, D>,
    pts: &'a [SphPoint],
    ctx: &'a StepContext,
    range2: f64,
    /// Whether there are rigid bodies (`inp.body` is not empty).
    bodies: bool,
}

impl<K: Kernel, const D: usize, const MIX: bool> PairVisitor<D> for ForceVisitor<'_, K, D, MIX> {
    type Acc = SphAcc<D>;
    #[inline(always)]
    fn range2(&self) -> f64 {
        self.range2
    }
    fn tally_stress(&self) -> bool {
        self.ctx.stress
    }
    #[inline(always)]
    fn visit(
        &self,
        i: usize,
        j: usize,
        rij: Vector<D>,
        r2: f64,
        tally: &mut ForceTally,
    ) -> Option<(SphAcc<D>, SphAcc<D>)> {
        if MIX && self.bodies && self.inp.same_body::<true>(i, j) {
            return None;
        }
        let pair = self.pairs.of(i, j)?;
        let g = self.inp.geom(i, j, rij, r2);
        let out = pair.eval(&g, &self.pts[i], &self.pts[j], self.ctx);
        let ft = out.force.total();
        tally.add_pair(&rij, &out.force);
        Some((SphAcc { f: ft, drho: out.drho_i }, SphAcc { f: -ft, drho: out.drho_j }))
    }
}

/// Per-particle sums of the configurational temperature of U = Σ_i m_i u(ρ_i):
/// the pressure force, G_i = Σ_j m_j W′_ij e_ij (= ∇_i ρ_i), S_i =
/// Σ_j m_j² W′_ij² (= Σ_{k≠i} |∇_k ρ_i|²) and L_i = Σ_j m_j ∇²W_ij.
#[derive(Clone, Copy, Debug)]
struct CurvAcc<const D: usize> {
    f: Vector<D>,
    g: Vector<D>,
    s: f64,
    l: f64,
}

impl<const D: usize> Accum for CurvAcc<D> {
    #[inline(always)]
    fn zero() -> Self {
        CurvAcc { f: Vector::<D>::zeros(), g: Vector::<D>::zeros(), s: 0.0, l: 0.0 }
    }
    #[inline(always)]
    fn add(&mut self, o: &Self) {
        self.f += o.f;
        self.g += o.g;
        self.s += o.s;
        self.l += o.l;
    }
}

struct CurvVisitor<'a, K: Kernel, const D: usize> {
    pair: &'a Sdpd<K, D>,
    pts: &'a [SphPoint],
    range2: f64,
}

impl<K: Kernel, const D: usize> PairVisitor<D> for CurvVisitor<'_, K, D> {
    type Acc = CurvAcc<D>;
    fn range2(&self) -> f64 {
        self.range2
    }
    fn visit(
        &self,
        i: usize,
        j: usize,
        rij: Vector<D>,
        r2: f64,
        _t: &mut ForceTally,
    ) -> Option<(CurvAcc<D>, CurvAcc<D>)> {
        let r = r2.sqrt();
        let k = &self.pair.kernel;
        let (dw, lap) = (k.dw(r), k.laplacian(r));
        let e = rij / r;
        let (pi, pj) = (&self.pts[i], &self.pts[j]);
        let f = e * (-pi.mass * pj.mass * (pi.p_rho2 + pj.p_rho2) * dw);
        Some((
            CurvAcc { f, g: e * (pj.mass * dw), s: pj.mass * pj.mass * dw * dw, l: pj.mass * lap },
            CurvAcc { f: -f, g: e * (-pi.mass * dw), s: pi.mass * pi.mass * dw * dw, l: pi.mass * lap },
        ))
    }
}

/// SPH/SDPD on one fluid, or on a mixture of species (rigid bodies' sites
/// among them).
///
/// # Mixtures (Bian, Litvinov, Qian, Ellero & Adams, Phys. Fluids 24, 012002 (2012))
/// Each species pair (s, t) has its own [`Sdpd`] (kernel support, η, ζ,
/// viscous form, noise), or none (no force and no share of each other's
/// density). The density of i sums over every species it pairs with,
/// ρ_i = m_i W_{s_i s_i}(0) + Σ_j m_j W_{s_i s_j}(r_ij), two sites of one
/// body included; its pressure is p_{s_i}(ρ_i), the equation of state of
/// the (s_i, s_i) pair. The pair force on i from j is [`Sdpd::eval`] with the
/// (s_i, s_j) parameters, exactly antisymmetric; between two sites of one
/// rigid body no force acts (see [`crate::driver::ForceInput::same_body`]).
pub struct SphField<K: Kernel, const D: usize> {
    /// The pair of species 0 with itself (the one fluid's).
    pub pair: Sdpd<K, D>,
    pub mode: DensityMode,
    /// The pair of each species pair s·n + t (empty for one fluid).
    table: Vec<Option<Sdpd<K, D>>>,
    /// Per species: its equation of state and its self term W_ss(0).
    eos_of: Vec<Eos>,
    w0_of: Vec<f64>,
    /// The longest support.
    h_max: f64,
    /// ρ and ρ̇ at the current time (committed).
    rho: Vec<f64>,
    drho: Vec<f64>,
    /// ρ and ρ̇ at the trial state of the step in progress.
    rho_t: Vec<f64>,
    drho_t: Vec<f64>,
    pts: Vec<SphPoint>,
    acc: Vec<SphAcc<D>>,
    dscratch: SweepScratch<f64>,
    fscratch: SweepScratch<SphAcc<D>>,
}

impl<K: Kernel, const D: usize> SphField<K, D> {
    /// `rho0` is the initial density of every particle (continuity mode).
    pub fn new(pair: Sdpd<K, D>, eos: Eos, mode: DensityMode, n: usize, rho0: f64) -> Self {
        SphField {
            pair,
            mode,
            table: Vec::new(),
            eos_of: vec![eos],
            w0_of: vec![pair.kernel.w(0.0)],
            h_max: pair.kernel.h,
            rho: vec![rho0; n],
            drho: vec![0.0; n],
            rho_t: vec![rho0; n],
            drho_t: vec![0.0; n],
            pts: vec![SphPoint::default(); n],
            acc: vec![SphAcc::zero(); n],
            dscratch: SweepScratch::default(),
            fscratch: SweepScratch::default(),
        }
    }

    /// A mixture of `eos.len()` species: `table[s·n + t]` the pair of
    /// species s and t (symmetric; `None`: they do not interact), `eos[s]`
    /// the equation of state of species s, whose pair with itself must be
    /// in the table. Summation density only (`mode` must be it: the
    /// continuity density would need each species' initial density).
    pub fn mixture(table: Vec<Option<Sdpd<K, D>>>, eos: Vec<Eos>, mode: DensityMode, n: usize) -> Result<Self, String> {
        let ns = eos.len();
        if ns == 0 || table.len() != ns * ns {
            return Err(format!("a mixture of {ns} species needs {} pairs (got {})", ns * ns, table.len()));
        }
        if mode != DensityMode::Summation {
            return Err("an SPH mixture needs density = \"summation\"".into());
        }
        let mut w0_of = Vec::with_capacity(ns);
        for s in 0..ns {
            match &table[s * ns + s] {
                Some(p) => w0_of.push(p.kernel.w(0.0)),
                None => return Err(format!("species {s} has no SPH pair with itself")),
            }
        }
        let h_max = table.iter().flatten().map(|p| p.kernel.h).fold(0.0, f64::max);
        let pair = table[0].expect("checked above");
        let mut f = SphField::new(pair, eos[0], mode, n, 0.0);
        f.table = table;
        f.eos_of = eos;
        f.w0_of = w0_of;
        f.h_max = h_max;
        Ok(f)
    }

    /// [`ForceField::forces`] of one fluid (`MIX` false) or a mixture.
    fn forces_of<const MIX: bool>(
        &mut self,
        ctx: &StepContext,
        inp: &ForceInput<'_, D>,
        mass: &[f64],
        nl: &mut NeighbourList<D>,
        rebuild: bool,
        f: &mut [Vector<D>],
    ) -> ForceTally {
        debug_assert_eq!(self.rho.len(), inp.x.len(), "field sized for another particle count");
        let range2 = self.h_max * self.h_max;
        let pairs: Pairs<'_, K, D, MIX> =
            Pairs { one: &self.pair, table: &self.table, species: inp.species, n_species: self.eos_of.len() };
        let mut rebuild = rebuild;
        if self.mode == DensityMode::Summation {
            let dv = DensityVisitor { pairs, mass, range2 };
            sweep(&dv, inp.sim_box, inp.x, nl, rebuild, &mut self.dscratch, &mut self.rho_t);
            // The self term of each particle's species (one fluid: species 0).
            let w0 = &self.w0_of;
            self.rho_t
                .par_iter_mut()
                .zip(mass.par_iter())
                .zip(inp.species.par_iter())
                .with_min_len(CHUNK)
                .for_each(|((r, m), &s)| *r += m * w0[s as usize]);
            // The force sweep reads the list the density sweep stored (see
            // `sweeps_per_step`; kept even without a skin).
            rebuild = false;
        }
        let eos = &self.eos_of;
        self.pts
            .par_iter_mut()
            .zip(self.rho_t.par_iter())
            .zip(mass.par_iter())
            .zip(inp.species.par_iter())
            .with_min_len(CHUNK)
            .for_each(|(((p, &rho), &m), &s)| {
                *p = SphPoint::new(rho, eos[s as usize].pressure(rho), m);
            });
        let fv = ForceVisitor { pairs, inp, pts: &self.pts, ctx, range2, bodies: !inp.body.is_empty() };
        let tally = sweep(&fv, inp.sim_box, inp.x, nl, rebuild, &mut self.fscratch, &mut self.acc);
        f.par_iter_mut().zip(self.acc.par_iter()).zip(self.drho_t.par_iter_mut()).with_min_len(CHUNK).for_each(
            |((f, a), d)| {
                *f = a.f;
                *d = a.drho;
            },
        );
        tally
    }

    /// The committed densities (storage order).
    pub fn density(&self) -> &[f64] {
        &self.rho
    }
}

impl<K: Kernel, const D: usize> ForceField<D> for SphField<K, D> {
    fn max_cutoff(&self) -> f64 {
        self.h_max
    }

    fn forces(
        &mut self,
        ctx: &StepContext,
        inp: &ForceInput<'_, D>,
        mass: &[f64],
        nl: &mut NeighbourList<D>,
        rebuild: bool,
        f: &mut [Vector<D>],
    ) -> ForceTally {
        if self.table.is_empty() {
            self.forces_of::<false>(ctx, inp, mass, nl, rebuild, f)
        } else {
            self.forces_of::<true>(ctx, inp, mass, nl, rebuild, f)
        }
    }

    fn start_state(&mut self) {
        self.rho_t.copy_from_slice(&self.rho);
        self.drho_t.copy_from_slice(&self.drho);
    }

    /// Continuity only: ρ ← ρ + h ρ̇ (the summation density is a function
    /// of the positions and set by the density sweep).
    fn drift_state(&mut self, h: f64) -> bool {
        if self.mode == DensityMode::Continuity {
            self.rho_t.par_iter_mut().zip(self.drho_t.par_iter()).with_min_len(CHUNK).for_each(|(r, d)| *r += h * d);
        }
        self.mode == DensityMode::Continuity
    }

    fn accept_state(&mut self) {
        std::mem::swap(&mut self.rho, &mut self.rho_t);
        std::mem::swap(&mut self.drho, &mut self.drho_t);
    }

    /// The working arrays need no permuting: `start_state`, called after
    /// any re-sort, rewrites them.
    fn permute(&mut self, perm: &[u32]) {
        for v in [&mut self.rho, &mut self.drho] {
            *v = crate::system::permuted(v, perm);
        }
    }

    /// ρ then ρ̇, each in storage order.
    fn state(&self) -> Vec<f64> {
        let mut s = self.rho.clone();
        s.extend_from_slice(&self.drho);
        s
    }

    fn restore_state(&mut self, state: &[f64]) -> std::result::Result<(), String> {
        let n = self.rho.len();
        if state.len() != 2 * n {
            return Err(format!("the checkpoint holds {} density values, the SPH state needs {}", state.len(), 2 * n));
        }
        self.rho.copy_from_slice(&state[..n]);
        self.drho.copy_from_slice(&state[n..]);
        self.rho_t.copy_from_slice(&self.rho);
        self.drho_t.copy_from_slice(&self.drho);
        Ok(())
    }

    fn bad_state(&self) -> Option<(usize, String)> {
        let ok = |(r, d): (&f64, &f64)| r.is_finite() && *r > 0.0 && d.is_finite();
        let bad = self
            .rho_t
            .par_iter()
            .zip(self.drho_t.par_iter())
            .enumerate()
            .with_min_len(CHUNK)
            .filter(|(_, rd)| !ok(*rd))
            .map(|(i, _)| i)
            .min()?;
        let (r, d) = (self.rho_t[bad], self.drho_t[bad]);
        Some((bad, format!("density {r} (rate {d}) is not positive and finite")))
    }

    /// The pressure part's configurational temperature, summation density
    /// only (then U = Σ_i m_i u(ρ_i) is a function of the positions, and its
    /// force is the symmetric pressure force):
    /// ∇_k U = −F_k, and with u′ = p/ρ², u″ = (c² − 2p/ρ)/ρ²,
    /// Σ_k ∇_k² U = Σ_i m_i [u″(ρ_i) (S_i + |G_i|²) + 2 u′(ρ_i) L_i]
    /// (sums as in `CurvAcc`: ∇_k ρ_i = −m_k W′_ik e_ik for k ≠ i,
    /// ∇_i ρ_i = G_i, Σ_k ∇_k² ρ_i = 2 L_i). The viscous and random parts are
    /// not conservative and do not enter.
    fn configurational(
        &mut self,
        inp: &ForceInput<'_, D>,
        mass: &[f64],
        nl: &mut NeighbourList<D>,
    ) -> std::result::Result<(f64, f64), String> {
        if !self.table.is_empty() {
            return Err(
                "the configurational temperature of SPH is derived here for one fluid, not for mixtures or bodies"
                    .into(),
            );
        }
        if self.mode != DensityMode::Summation {
            return Err("the configurational temperature of SPH needs density = \"summation\" (with continuity the density is not a function of the positions)".into());
        }
        let eos = self.eos_of[0];
        let pts: Vec<SphPoint> =
            self.rho.iter().zip(mass).map(|(&rho, &m)| SphPoint::new(rho, eos.pressure(rho), m)).collect();
        let h = self.pair.kernel.h;
        let v = CurvVisitor { pair: &self.pair, pts: &pts, range2: h * h };
        let mut out = vec![CurvAcc::zero(); inp.x.len()];
        let mut scratch = SweepScratch::default();
        sweep(&v, inp.sim_box, inp.x, nl, false, &mut scratch, &mut out);
        let lap: Vec<f64> = out
            .iter()
            .zip(&self.rho)
            .zip(mass)
            .map(|((a, &rho), &m)| {
                let p = eos.pressure(rho);
                let c = eos.sound_speed(rho);
                let du = p / (rho * rho);
                let d2u = (c * c - 2.0 * p / rho) / (rho * rho);
                m * (d2u * (a.s + a.g.norm_squared()) + 2.0 * du * a.l)
            })
            .collect();
        Ok((ordered_sum(&out, |a| a.f.norm_squared()), ordered_sum(&lap, |x| *x)))
    }

    /// Σ_i m_i u_{s_i}(ρ_i).
    fn field_energy(&self, mass: &[f64], species: &[u16]) -> f64 {
        let of = &self.eos_of;
        crate::reduce::ordered_sum_by(self.rho.len(), |i| {
            mass[i] * of[species[i] as usize].internal_energy(self.rho[i])
        })
    }

    fn sweeps_per_step(&self) -> usize {
        if self.mode == DensityMode::Summation { 2 } else { 1 }
    }

    fn mean_density(&self) -> Option<f64> {
        Some(ordered_sum(&self.rho, |r| *r) / self.rho.len().max(1) as f64)
    }
}
