//! Pair evaluators: small pure functions of one pair's geometry, plugged into the
//! generic neighbour-loop driver ([`crate::driver`]) by static dispatch.
//!
//! # Adding a pair physics
//! Write a type holding its per-species-pair parameter table and implement
//! [`PairEvaluator`]: given a [`PairGeom`] (r_ij = r_i − r_j under the minimum
//! image, v_ij, the two tags, the species-pair index) return the force **on i**
//! split into its conservative, dissipative and random parts. The driver applies
//! the opposite force to j, so Newton's third law holds to the last bit, and it
//! tallies the virial of each part separately (see [`crate::driver`] for the
//! pressure convention). Compose physics with [`Sum`]; the equations and their
//! source go into the doc comment of the evaluator. A noisy evaluator owns
//! its [`Stream`] (a new one gets its own id in the registry,
//! [`crate::noise::Stream`]) and draws with [`StepContext::key`]; its
//! thermostat, if it has one, is also offered as data ([`PairEvaluator::friction`]).
//!
//! Beside the evaluator, in the same file, goes its spec: the serde struct a
//! case gives ([`spec::PairSpec`]: keys, cutoff, parts, speed, checks). The
//! files a new pair model touches are listed in [`crate::case::pairs`]
//! ("Adding a pair model"): its own file here (and its `pub mod` line below),
//! its line in the registry, its table in `src/setup/forces.rs`.

pub mod dpd;
pub mod dpd_ext;
pub mod lj;
pub mod spec;

use crate::noise::{StepKey, Stream};

pub use crate::geom::Vector;

/// What an evaluator sees of one pair (i, j).
#[derive(Clone, Copy, Debug)]
pub struct PairGeom<const D: usize> {
    /// r_ij = r_i − r_j (minimum image).
    pub rij: Vector<D>,
    /// |r_ij|².
    pub r2: f64,
    /// |r_ij| and 1/|r_ij| (the driver takes one square root and one division
    /// per pair inside the largest cutoff, shared by all evaluators).
    pub r: f64,
    pub inv_r: f64,
    /// v_ij = v_i − v_j (the velocities the integrator asks the force at).
    pub vij: Vector<D>,
    /// Stable tags of i and j.
    pub tag_i: u32,
    pub tag_j: u32,
    /// Index of the (unordered) species pair in the evaluator's tables.
    pub kind: usize,
}

#[cfg(test)]
impl<const D: usize> PairGeom<D> {
    /// A pair as the driver hands it over (`ForceInput::geom`): r² first,
    /// then r = √r², 1/r; species pair 0. For unit tests of evaluators.
    pub(crate) fn of(rij: Vector<D>, vij: Vector<D>, tag_i: u32, tag_j: u32) -> Self {
        let r2 = rij.norm_squared();
        let r = r2.sqrt();
        PairGeom { rij, r2, r, inv_r: 1.0 / r, vij, tag_i, tag_j, kind: 0 }
    }
}

/// The force on i from j, by part, and the pair's potential energy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairForce<const D: usize> {
    pub conservative: Vector<D>,
    pub dissipative: Vector<D>,
    pub random: Vector<D>,
    /// Potential energy of the conservative part.
    pub energy: f64,
}

impl<const D: usize> PairForce<D> {
    #[inline]
    pub fn zero() -> Self {
        PairForce {
            conservative: Vector::<D>::zeros(),
            dissipative: Vector::<D>::zeros(),
            random: Vector::<D>::zeros(),
            energy: 0.0,
        }
    }
    #[inline]
    pub fn total(&self) -> Vector<D> {
        self.conservative + self.dissipative + self.random
    }
}

/// Per-step context handed to evaluators: what keys this step's noise (seed,
/// step, sub-step) and the factor 1/√Δt of the random force. Each noisy
/// evaluator draws from its own stream ([`StepContext::key`] with the
/// evaluator's [`Stream`]), so two noisy evaluators on one pair never share
/// numbers.
#[derive(Clone, Copy, Debug)]
pub struct StepContext {
    pub seed: u64,
    /// The step the noise belongs to (the evaluation that ends step s is keyed by s).
    pub step: u64,
    /// The stage within a step (splitting schemes); 0 otherwise. Change it
    /// with [`StepContext::with_substep`], which re-keys the streams.
    pub substep: u8,
    /// The time step, and 1/√Δt.
    pub dt: f64,
    pub inv_sqrt_dt: f64,
    /// Tally the pressure tensor by part this step (an observable needs it).
    pub stress: bool,
    /// The key of every stream at (seed, step, sub-step), by stream id:
    /// built once per step, read per pair.
    keys: [StepKey; Stream::SLOTS],
}

impl StepContext {
    pub fn new(seed: u64, step: u64, dt: f64) -> Self {
        StepContext {
            seed,
            step,
            substep: 0,
            dt,
            inv_sqrt_dt: 1.0 / dt.sqrt(),
            stress: false,
            keys: Self::keys_of(seed, step, 0),
        }
    }
    /// The same step at stage `substep` of a splitting scheme.
    pub fn with_substep(self, substep: u8) -> Self {
        StepContext { substep, keys: Self::keys_of(self.seed, self.step, substep), ..self }
    }
    fn keys_of(seed: u64, step: u64, substep: u8) -> [StepKey; Stream::SLOTS] {
        let mut keys = [StepKey::new(seed, Stream::DpdPair, step, substep); Stream::SLOTS];
        for s in Stream::ALL {
            keys[s as usize] = StepKey::new(seed, s, step, substep);
        }
        keys
    }
    /// The noise key of `stream` at this step and sub-step.
    #[inline(always)]
    pub fn key(&self, stream: Stream) -> StepKey {
        self.keys[stream as usize]
    }
}

/// A pair physics. Implementations must be pure: the same geometry and context
/// give the same force, bit for bit, and swapping i and j (r_ij → −r_ij,
/// v_ij → −v_ij, tags swapped) negates every part exactly.
pub trait PairEvaluator<const D: usize>: Sync + Send {
    /// Largest cutoff over all species pairs (the neighbour list's range).
    fn max_cutoff(&self) -> f64;
    /// The force on i from j. Pairs beyond the species pair's cutoff return zero.
    fn eval(&self, g: &PairGeom<D>, ctx: &StepContext) -> PairForce<D>;
    /// Whether [`PairEvaluator::curvature`] is implemented (the
    /// configurational temperature needs it).
    const CURVATURE: bool = false;
    /// The conservative force on i, −∇_i u(r_ij), and ∇_i² u(r_ij) =
    /// u″ + (D−1) u′/r, the pair's term of the Laplacian sum of the
    /// configurational temperature (docs/physics.md, "Observables"; the same term
    /// belongs to j). Zero beyond the cutoff; physics without a conservative
    /// part return zeros.
    fn curvature(&self, _g: &PairGeom<D>) -> (Vector<D>, f64) {
        (Vector::<D>::zeros(), 0.0)
    }
    /// The thermostat of this physics as data of the pair: one
    /// [`PairFriction`] per noisy part acting on it (none by default). A
    /// scheme that applies friction and noise pairwise (a splitting
    /// integrator) uses this instead of the summed force.
    #[inline(always)]
    fn friction(&self, _g: &PairGeom<D>, _visit: &mut impl FnMut(PairFriction)) {}
    /// The stream a [`PairFriction`] of this physics most often draws from
    /// (none without a thermostat): a sweep may compute that stream's first
    /// noise blocks for many pairs at once. A hint for speed only: a part on
    /// another stream draws its own.
    fn friction_stream(&self) -> Option<crate::noise::Stream> {
        None
    }
}

/// The thermostat of one pair as data: the dissipative force on i is
/// −`gamma_wd` (e·v_ij) e, the random force `sigma_wr` θ_ij Δt^{−½} e with θ_ij
/// from `stream` (σ² = 2γkT per species pair, so `sigma_wr`² = 2 kT `gamma_wd`
/// when w_D = w_R²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairFriction {
    pub gamma_wd: f64,
    pub sigma_wr: f64,
    pub stream: Stream,
    pub noise: crate::noise::NoiseKind,
}

/// Two physics acting on the same pairs (e.g. WCA plus a DPD thermostat).
#[derive(Clone, Debug)]
pub struct Sum<A, B>(pub A, pub B);

impl<const D: usize, A: PairEvaluator<D>, B: PairEvaluator<D>> PairEvaluator<D> for Sum<A, B> {
    #[inline]
    fn max_cutoff(&self) -> f64 {
        self.0.max_cutoff().max(self.1.max_cutoff())
    }
    #[inline(always)]
    fn eval(&self, g: &PairGeom<D>, ctx: &StepContext) -> PairForce<D> {
        let a = self.0.eval(g, ctx);
        let b = self.1.eval(g, ctx);
        PairForce {
            conservative: a.conservative + b.conservative,
            dissipative: a.dissipative + b.dissipative,
            random: a.random + b.random,
            energy: a.energy + b.energy,
        }
    }
    const CURVATURE: bool = A::CURVATURE && B::CURVATURE;
    #[inline]
    fn curvature(&self, g: &PairGeom<D>) -> (Vector<D>, f64) {
        let (fa, la) = self.0.curvature(g);
        let (fb, lb) = self.1.curvature(g);
        (fa + fb, la + lb)
    }
    #[inline(always)]
    fn friction(&self, g: &PairGeom<D>, visit: &mut impl FnMut(PairFriction)) {
        self.0.friction(g, visit);
        self.1.friction(g, visit);
    }
    fn friction_stream(&self) -> Option<crate::noise::Stream> {
        self.0.friction_stream().or(self.1.friction_stream())
    }
}

/// A thermostat that the integrator applies pair by pair (a splitting
/// scheme, [`crate::integrate::split`]): it adds no force to the sweep, and
/// offers its [`PairFriction`] data. Wraps thermostat parts only (it has no
/// conservative part, so its curvature is zero).
#[derive(Clone, Debug)]
pub struct FrictionOnly<E>(pub E);

impl<const D: usize, E: PairEvaluator<D>> PairEvaluator<D> for FrictionOnly<E> {
    #[inline]
    fn max_cutoff(&self) -> f64 {
        self.0.max_cutoff()
    }
    #[inline(always)]
    fn eval(&self, _g: &PairGeom<D>, _ctx: &StepContext) -> PairForce<D> {
        PairForce::zero()
    }
    const CURVATURE: bool = true;
    #[inline(always)]
    fn friction(&self, g: &PairGeom<D>, visit: &mut impl FnMut(PairFriction)) {
        self.0.friction(g, visit);
    }
    fn friction_stream(&self) -> Option<crate::noise::Stream> {
        self.0.friction_stream()
    }
}

/// Species-pair table: symmetric, `n × n`, indexed by `kind = a * n + b`.
#[derive(Clone, Debug)]
pub struct PairTable<P> {
    pub n_species: usize,
    pub entries: Vec<P>,
}

impl<P: Clone> PairTable<P> {
    pub fn new(n_species: usize, fill: P) -> Self {
        PairTable { n_species, entries: vec![fill; n_species * n_species] }
    }
    pub fn set(&mut self, a: usize, b: usize, p: P) {
        self.entries[a * self.n_species + b] = p.clone();
        self.entries[b * self.n_species + a] = p;
    }
    #[inline]
    pub fn get(&self, kind: usize) -> &P {
        &self.entries[kind]
    }
}

#[cfg(test)]
mod tests {
    use super::dpd::{SoftParams, SoftRepulsion};
    use super::*;

    /// A physics without a curvature (the trait's default).
    struct Flat;
    impl<const D: usize> PairEvaluator<D> for Flat {
        fn max_cutoff(&self) -> f64 {
            1.0
        }
        fn eval(&self, _g: &PairGeom<D>, _ctx: &StepContext) -> PairForce<D> {
            PairForce::zero()
        }
    }

    /// A sum has a curvature only when both parts have one: the
    /// configurational temperature of a sum with a part that has none is
    /// refused (`Pairwise::configurational`), never computed from the other
    /// part alone. (Every shipped evaluator has one, so only a part like
    /// `Flat` can tell `&&` from `||`.)
    #[test]
    fn a_sum_has_a_curvature_only_when_both_parts_have_one() {
        // Compared at run time (a `const` assertion would make a wrong rule
        // a build failure, which mutation testing cannot tell from a typo).
        let has = [
            <SoftRepulsion as PairEvaluator<3>>::CURVATURE,
            <Flat as PairEvaluator<3>>::CURVATURE,
            <Sum<SoftRepulsion, SoftRepulsion> as PairEvaluator<3>>::CURVATURE,
            <Sum<Flat, SoftRepulsion> as PairEvaluator<3>>::CURVATURE,
            <Sum<SoftRepulsion, Flat> as PairEvaluator<2>>::CURVATURE,
            <Sum<Flat, Flat> as PairEvaluator<3>>::CURVATURE,
        ];
        assert_eq!(has, [true, false, true, false, false, false]);
        // …and the sum's curvature is the parts' sum.
        let soft = SoftRepulsion { table: PairTable::new(1, SoftParams::new(25.0, 1.0)) };
        let g = PairGeom::of(Vector::<3>::new(0.3, -0.2, 0.4), Vector::zeros(), 3, 9);
        let (f1, l1) = soft.curvature(&g);
        let (f2, l2) = Sum(soft.clone(), soft.clone()).curvature(&g);
        assert_eq!((f2, l2), (f1 + f1, l1 + l1));
        assert!(l1 != 0.0 && f1 != Vector::<3>::zeros());
    }
}
