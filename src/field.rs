//! Force fields: what the integrator asks for the forces. A force field may
//! carry per-particle state of its own (SPH's density) with a rate: a
//! working copy that the integrator drifts where its scheme says
//! ([`ForceField::drift_state`]) and accepts at the end of a good step; the
//! committed state is permuted with the particles and stored in checkpoints. [`Pairwise`] is the stateless field
//! of a [`PairEvaluator`] (DPD, LJ, …); [`crate::sph::field::SphField`] is
//! SPH/SDPD.

use crate::driver::{CurvatureAcc, ForceInput, ForceScratch, ForceTally, SweepScratch, compute_forces, curvature_sums};
use crate::neighbour::NeighbourList;
use crate::pair::{PairEvaluator, StepContext, Vector};

pub trait ForceField<const D: usize>: Send + Sync {
    /// The interaction range (the neighbour list's cutoff).
    fn max_cutoff(&self) -> f64;
    /// Forces at the trial state (storage order) into `f`, and the rates of
    /// the field's working state there. With `rebuild`, the list is rebuilt
    /// at `inp.x` in the first sweep.
    fn forces(
        &mut self,
        ctx: &StepContext,
        inp: &ForceInput<'_, D>,
        mass: &[f64],
        nl: &mut NeighbourList<D>,
        rebuild: bool,
        f: &mut [Vector<D>],
    ) -> ForceTally;
    /// Start of a step (after any re-sort): the working state is set to
    /// the committed one.
    fn start_state(&mut self) {}
    /// Moves the working state by `h` times its current rate (the last
    /// [`ForceField::forces`] set it): an integrator places these drifts
    /// where its scheme needs them (velocity-Verlet: ½Δt before the forces,
    /// ½Δt after). Fields without a rate do nothing. Returns whether the
    /// state moved (and needs checking again).
    fn drift_state(&mut self, _h: f64) -> bool {
        false
    }
    /// End of a good step: the working state becomes the committed one.
    fn accept_state(&mut self) {}
    /// The particles were re-ordered: new index k holds old index perm[k]
    /// (the committed state moves; call before [`ForceField::start_state`]).
    fn permute(&mut self, _perm: &[u32]) {}
    /// The field's per-particle state, flattened, in storage order (for
    /// checkpoints and the state digest); empty if it has none.
    fn state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restores [`ForceField::state`].
    fn restore_state(&mut self, state: &[f64]) -> std::result::Result<(), String> {
        if state.is_empty() { Ok(()) } else { Err("the checkpoint holds field state this physics has none of".into()) }
    }
    /// A particle whose working state is unphysical, with the reason.
    fn bad_state(&self) -> Option<(usize, String)> {
        None
    }
    /// The thermostat of the pair as data ([`PairEvaluator::friction`]).
    #[inline(always)]
    fn friction(&self, _g: &crate::pair::PairGeom<D>, _visit: &mut impl FnMut(crate::pair::PairFriction)) {}
    /// The stream of most of the field's friction ([`PairEvaluator::friction_stream`]).
    fn friction_stream(&self) -> Option<crate::noise::Stream> {
        None
    }
    /// Energy held by the field state (SPH: Σ m u(ρ)); pair potentials are
    /// tallied by the sweep instead.
    fn field_energy(&self, _mass: &[f64], _species: &[u16]) -> f64 {
        0.0
    }
    /// Sweeps of the neighbour list per force evaluation (SPH summation: a
    /// density sweep, then the force sweep).
    fn sweeps_per_step(&self) -> usize {
        1
    }
    /// Mean density, for fields that have one.
    fn mean_density(&self) -> Option<f64> {
        None
    }
    /// The sums (Σ_i |∇_i U|², Σ_i ∇_i² U) of the configurational
    /// temperature at `inp.x`, on the stored list (which must have been
    /// kept: [`NeighbourList::keep_list`]); an error names why this physics
    /// has none.
    fn configurational(
        &mut self,
        _inp: &ForceInput<'_, D>,
        _mass: &[f64],
        _nl: &mut NeighbourList<D>,
    ) -> std::result::Result<(f64, f64), String> {
        Err("this physics has no configurational temperature".into())
    }
}

/// The force field of a pure pair evaluator.
pub struct Pairwise<const D: usize, E> {
    pub eval: E,
    scratch: ForceScratch<D>,
    curvature: SweepScratch<CurvatureAcc<D>>,
}

impl<const D: usize, E> Pairwise<D, E> {
    pub fn new(eval: E) -> Self {
        Pairwise { eval, scratch: ForceScratch::default(), curvature: SweepScratch::default() }
    }
}

impl<const D: usize, E: PairEvaluator<D>> ForceField<D> for Pairwise<D, E> {
    fn max_cutoff(&self) -> f64 {
        self.eval.max_cutoff()
    }
    fn forces(
        &mut self,
        ctx: &StepContext,
        inp: &ForceInput<'_, D>,
        _mass: &[f64],
        nl: &mut NeighbourList<D>,
        rebuild: bool,
        f: &mut [Vector<D>],
    ) -> ForceTally {
        compute_forces(&self.eval, ctx, inp, nl, rebuild, &mut self.scratch, f)
    }
    #[inline(always)]
    fn friction(&self, g: &crate::pair::PairGeom<D>, visit: &mut impl FnMut(crate::pair::PairFriction)) {
        self.eval.friction(g, visit);
    }
    fn friction_stream(&self) -> Option<crate::noise::Stream> {
        self.eval.friction_stream()
    }
    fn configurational(
        &mut self,
        inp: &ForceInput<'_, D>,
        _mass: &[f64],
        nl: &mut NeighbourList<D>,
    ) -> std::result::Result<(f64, f64), String> {
        if !E::CURVATURE {
            return Err("a pair physics of this case has no curvature (configurational temperature)".into());
        }
        Ok(curvature_sums(&self.eval, inp, nl, &mut self.curvature))
    }
}
