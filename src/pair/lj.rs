//! Lennard-Jones, truncated and (optionally) shifted; WCA is the special case
//! r_c = 2^{1/6} σ with the shift (Weeks, Chandler & Andersen, J. Chem. Phys. 54,
//! 5237 (1971)).
//!
//! U(r) = 4ε[(σ/r)¹² − (σ/r)⁶] − U(r_c)·[shift],  F = 24ε[2(σ/r)¹² − (σ/r)⁶] r_ij / r²,
//! for r < r_c; zero beyond.

use super::spec::{Checker, PairSpec, Part};
use super::{PairEvaluator, PairForce, PairGeom, PairTable, StepContext, Vector};
use crate::error::Result;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LjParams {
    pub epsilon: f64,
    pub sigma: f64,
    pub cutoff: f64,
    /// Energy subtracted inside the cutoff (U(r_c) when shifted, else 0).
    pub shift: f64,
}

impl LjParams {
    pub fn new(epsilon: f64, sigma: f64, cutoff: f64, shifted: bool) -> Self {
        let sr6 = (sigma / cutoff).powi(6);
        let shift = if shifted { 4.0 * epsilon * (sr6 * sr6 - sr6) } else { 0.0 };
        LjParams { epsilon, sigma, cutoff, shift }
    }
}

#[derive(Clone, Debug)]
pub struct LennardJones {
    pub table: PairTable<LjParams>,
}

impl<const D: usize> PairEvaluator<D> for LennardJones {
    fn max_cutoff(&self) -> f64 {
        self.table.entries.iter().map(|p| p.cutoff).fold(0.0, f64::max)
    }
    #[inline(always)]
    fn eval(&self, g: &PairGeom<D>, _ctx: &StepContext) -> PairForce<D> {
        let p = self.table.get(g.kind);
        let mut f = PairForce::zero();
        if g.r2 < p.cutoff * p.cutoff && p.epsilon != 0.0 {
            let inv_r2 = 1.0 / g.r2;
            let sr2 = p.sigma * p.sigma * inv_r2;
            let sr6 = sr2 * sr2 * sr2;
            f.conservative = g.rij * (24.0 * p.epsilon * (2.0 * sr6 * sr6 - sr6) * inv_r2);
            f.energy = 4.0 * p.epsilon * (sr6 * sr6 - sr6) - p.shift;
        }
        f
    }
    const CURVATURE: bool = true;
    /// u′ = −(24ε/r)(2(σ/r)¹² − (σ/r)⁶), u″ = (24ε/r²)(26(σ/r)¹² − 7(σ/r)⁶).
    /// The force's jump at a truncation (unshifted or shifted: u′(r_c) ≠ 0)
    /// would add a δ-shell term to ∇²U that is left out (it vanishes for WCA,
    /// whose force is zero at r_c).
    fn curvature(&self, g: &PairGeom<D>) -> (Vector<D>, f64) {
        let p = self.table.get(g.kind);
        if g.r2 < p.cutoff * p.cutoff && p.epsilon != 0.0 {
            let inv_r2 = 1.0 / g.r2;
            let sr2 = p.sigma * p.sigma * inv_r2;
            let sr6 = sr2 * sr2 * sr2;
            let e24 = 24.0 * p.epsilon;
            let du_r = -e24 * (2.0 * sr6 * sr6 - sr6) * inv_r2; // u′/r
            let d2u = e24 * (26.0 * sr6 * sr6 - 7.0 * sr6) * inv_r2;
            (g.rij * (-du_r), d2u + (D as f64 - 1.0) * du_r)
        } else {
            (Vector::<D>::zeros(), 0.0)
        }
    }
}

/// `model = "lj"`: Lennard-Jones cut at `cutoff`, shifted to zero there when
/// `shift`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LjSpec {
    pub epsilon: f64,
    pub sigma: f64,
    pub cutoff: f64,
    #[serde(default)]
    pub shift: bool,
}

/// `model = "wca"`: LJ cut at its minimum 2^{1/6} σ and shifted.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WcaSpec {
    pub epsilon: f64,
    pub sigma: f64,
}

impl WcaSpec {
    /// The same force as LJ cut at its minimum r_c = 2^{1/6} σ and shifted.
    pub fn lj(&self) -> LjSpec {
        LjSpec { epsilon: self.epsilon, sigma: self.sigma, cutoff: 2f64.powf(1.0 / 6.0) * self.sigma, shift: true }
    }
}

impl PairSpec for LjSpec {
    const KEYS: &'static [&'static str] = &["epsilon", "sigma", "cutoff", "shift"];
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    fn parts(&self) -> &'static [Part] {
        &[Part::LJ]
    }
    /// √(ε/m).
    fn speed(&self, m: f64) -> f64 {
        (self.epsilon / m).sqrt()
    }
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.non_negative("epsilon", self.epsilon)?;
        c.positive("sigma", self.sigma)?;
        c.positive("cutoff", self.cutoff)
    }
}

impl PairSpec for WcaSpec {
    const KEYS: &'static [&'static str] = &["epsilon", "sigma"];
    /// r_c = 2^{1/6} σ.
    fn cutoff(&self) -> f64 {
        self.lj().cutoff
    }
    fn parts(&self) -> &'static [Part] {
        self.lj().parts()
    }
    fn speed(&self, m: f64) -> f64 {
        self.lj().speed(m)
    }
    /// As `lj`, without a cutoff of its own.
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.non_negative("epsilon", self.epsilon).and_then(|_| c.positive("sigma", self.sigma))
    }
}
