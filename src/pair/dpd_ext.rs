//! DPD with separate friction along and across the line of centres
//! (Junghans, Praprotnik & Kremer, Soft Matter 4, 156 (2008); LAMMPS
//! `pair_style dpd/ext`, `dpd/ext/tstat`, doc `pair_dpd_ext`).
//!
//! For r = |r_ij| < r_c, e = r_ij/r, P = I − e eᵀ, w = 1 − r/r_c:
//!
//! F_ij = a w e
//!      − γ∥ w∥² (e·v_ij) e           + σ∥ w∥ α_ij Δt^{−½} e
//!      − γ⊥ w⊥² P v_ij               + σ⊥ w⊥ P ξ_ij Δt^{−½},
//!
//! w∥ = w^{s∥}, w⊥ = w^{s⊥}, σ∥² = 2γ∥kT, σ⊥² = 2γ⊥kT. The exponents are
//! LAMMPS's: they weight the **random** force (the dissipative weight is
//! their square), so s∥ = 1 is Groot–Warren DPD (`dpd` with s = 2, whose
//! exponent weights the dissipative force). α_ij = α_ji is a unit variate of
//! [`Stream::DpdPair`], exactly as `dpd`'s θ_ij, so `dpd-ext` with γ⊥ = 0 and
//! s∥ = 1 is `dpd` to the last bit. ξ_ij is a D-vector of independent unit
//! variates of its own stream, [`Stream::DpdTransverse`], drawn for the pair
//! of tags in sorted order and signed: ξ_ij = +ξ when tag_i < tag_j, −ξ
//! otherwise, so ξ_ij = −ξ_ji and the pair force is antisymmetric.
//!
//! Fluctuation–dissipation: the random force's covariance per step is
//! 2 kT Δt⁻¹ (γ∥ w∥² e eᵀ + γ⊥ w⊥² P), twice kT times the friction
//! tensor (tested). The transverse force is perpendicular to r_ij, so it adds
//! nothing to the pressure (r_ij·F = 0); it is non-central, so the stress
//! r_ij ⊗ F it tallies is not symmetric and angular momentum is not kept.
//!
//! The parallel part is [`DpdThermostat`] (its exponent s = 2 s∥); this file
//! adds [`TransverseThermostat`] and the two specs.

use super::dpd::DpdThermostat;
use super::spec::{Checker, PairSpec, Part};
use super::{PairEvaluator, PairForce, PairGeom, PairTable, StepContext, Vector};
use crate::error::Result;
use crate::noise::{NoiseKind, Stream};
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The transverse thermostat of one species pair; σ⊥ = √(2γ⊥kT) is derived.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransverseParams {
    pub gamma: f64,
    pub sigma: f64,
    pub cutoff: f64,
    pub inv_cutoff: f64,
    /// The exponent s⊥ of the random weight w⊥ = w^{s⊥} (dissipative w⊥²).
    pub s: f64,
}

impl TransverseParams {
    pub fn new(gamma: f64, kt: f64, cutoff: f64, s: f64) -> Self {
        TransverseParams { gamma, sigma: (2.0 * gamma * kt).sqrt(), cutoff, inv_cutoff: 1.0 / cutoff, s }
    }
}

/// −γ⊥ w⊥² P v_ij + σ⊥ w⊥ P ξ_ij Δt^{−½}.
#[derive(Clone, Debug)]
pub struct TransverseThermostat {
    pub table: PairTable<TransverseParams>,
    /// Shape of the components of ξ_ij for each species pair.
    pub noise: PairTable<NoiseKind>,
}

impl<const D: usize> PairEvaluator<D> for TransverseThermostat {
    fn max_cutoff(&self) -> f64 {
        self.table.entries.iter().map(|p| p.cutoff).fold(0.0, f64::max)
    }
    #[inline(always)]
    fn eval(&self, g: &PairGeom<D>, ctx: &StepContext) -> PairForce<D> {
        let p = self.table.get(g.kind);
        let mut f = PairForce::zero();
        if g.r2 < p.cutoff * p.cutoff && p.gamma > 0.0 {
            let w = 1.0 - g.r * p.inv_cutoff;
            let wr = if p.s == 1.0 { w } else { w.powf(p.s) };
            let e: Vector<D> = g.rij * g.inv_r;
            let v_perp = g.vij - e * e.dot(&g.vij);
            f.dissipative = v_perp * (-p.gamma * wr * wr);
            if p.sigma > 0.0 {
                let mut rng = ctx.key(Stream::DpdTransverse).pair(g.tag_i, g.tag_j);
                let kind = *self.noise.get(g.kind);
                let xi: Vector<D> = Vector::<D>::from_fn(|_, _| match kind {
                    NoiseKind::Gaussian => StandardNormal.sample(&mut rng),
                    NoiseKind::Uniform => 3f64.sqrt() * (2.0 * rand_philox::u32_to_unit_f64(rng.next_u32()) - 1.0),
                });
                let sign = if g.tag_i < g.tag_j { 1.0 } else { -1.0 };
                let xi_perp = xi - e * e.dot(&xi);
                f.random = xi_perp * (sign * p.sigma * wr * ctx.inv_sqrt_dt);
            }
        }
        f
    }
    /// No conservative part.
    const CURVATURE: bool = true;
}

/// `model = "dpd-ext"`: the soft repulsion, the parallel DPD thermostat
/// and the transverse one (LAMMPS `dpd/ext`: `pair_coeff I J a γ∥ γ⊥ s∥ s⊥ r_c`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DpdExtSpec {
    /// Repulsion amplitude a.
    pub a: f64,
    /// γ∥, the friction along e; σ∥ = √(2γ∥kT).
    pub gamma_parallel: f64,
    /// γ⊥, the friction across e; σ⊥ = √(2γ⊥kT).
    pub gamma_perpendicular: f64,
    /// s∥: the random weight w^{s∥} (dissipative w^{2s∥}); 1 is Groot–Warren.
    #[serde(default = "one")]
    pub s_parallel: f64,
    /// s⊥: the transverse random weight w^{s⊥} (dissipative w^{2s⊥}).
    #[serde(default = "one")]
    pub s_perpendicular: f64,
    /// r_c of every part.
    pub cutoff: f64,
    /// The shape of α_ij and of the components of ξ_ij.
    #[serde(default)]
    pub noise: NoiseKind,
}

/// `model = "dpd-ext-tstat"`: the two thermostats alone, to put on any
/// conservative force (LAMMPS `dpd/ext/tstat`: `pair_coeff I J γ∥ γ⊥ s∥ s⊥ r_c`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DpdExtTstatSpec {
    pub gamma_parallel: f64,
    pub gamma_perpendicular: f64,
    #[serde(default = "one")]
    pub s_parallel: f64,
    #[serde(default = "one")]
    pub s_perpendicular: f64,
    pub cutoff: f64,
    #[serde(default)]
    pub noise: NoiseKind,
}

fn one() -> f64 {
    1.0
}

/// The two thermostats' parameters, whichever spec gave them.
pub struct ExtThermostats {
    pub gamma_parallel: f64,
    pub gamma_perpendicular: f64,
    pub s_parallel: f64,
    pub s_perpendicular: f64,
    pub cutoff: f64,
    pub noise: NoiseKind,
}

impl ExtThermostats {
    /// The parallel part as [`DpdThermostat`] parameters (its exponent
    /// weights the dissipative force: s = 2 s∥).
    pub fn parallel(&self, kt: f64) -> super::dpd::ThermostatParams {
        super::dpd::ThermostatParams::new(self.gamma_parallel, kt, self.cutoff, 2.0 * self.s_parallel)
    }
    pub fn transverse(&self, kt: f64) -> TransverseParams {
        TransverseParams::new(self.gamma_perpendicular, kt, self.cutoff, self.s_perpendicular)
    }
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.non_negative("gamma_parallel", self.gamma_parallel)?;
        c.non_negative("gamma_perpendicular", self.gamma_perpendicular)?;
        c.positive("s_parallel", self.s_parallel)?;
        c.positive("s_perpendicular", self.s_perpendicular)?;
        c.positive("cutoff", self.cutoff)
    }
}

impl DpdExtSpec {
    pub fn thermostats(&self) -> ExtThermostats {
        ExtThermostats {
            gamma_parallel: self.gamma_parallel,
            gamma_perpendicular: self.gamma_perpendicular,
            s_parallel: self.s_parallel,
            s_perpendicular: self.s_perpendicular,
            cutoff: self.cutoff,
            noise: self.noise,
        }
    }
}

impl DpdExtTstatSpec {
    pub fn thermostats(&self) -> ExtThermostats {
        ExtThermostats {
            gamma_parallel: self.gamma_parallel,
            gamma_perpendicular: self.gamma_perpendicular,
            s_parallel: self.s_parallel,
            s_perpendicular: self.s_perpendicular,
            cutoff: self.cutoff,
            noise: self.noise,
        }
    }
}

const EXT_KEYS: [&str; 6] =
    ["gamma_parallel", "gamma_perpendicular", "s_parallel", "s_perpendicular", "cutoff", "noise"];

impl PairSpec for DpdExtSpec {
    const KEYS: &'static [&'static str] =
        &["a", EXT_KEYS[0], EXT_KEYS[1], EXT_KEYS[2], EXT_KEYS[3], EXT_KEYS[4], EXT_KEYS[5]];
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    fn parts(&self) -> &'static [Part] {
        &[Part::SOFT, Part::THERMOSTAT, Part::TRANSVERSE]
    }
    /// √(|a|/m).
    fn speed(&self, m: f64) -> f64 {
        (self.a.abs() / m).sqrt()
    }
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.finite("a", self.a)?;
        self.thermostats().validate(c)
    }
}

impl PairSpec for DpdExtTstatSpec {
    const KEYS: &'static [&'static str] = &EXT_KEYS;
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    fn parts(&self) -> &'static [Part] {
        &[Part::THERMOSTAT, Part::TRANSVERSE]
    }
    fn speed(&self, _m: f64) -> f64 {
        0.0
    }
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        self.thermostats().validate(c)
    }
}

/// The parallel and transverse thermostats together.
pub type ExtThermostat = super::Sum<DpdThermostat, TransverseThermostat>;
