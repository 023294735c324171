//! Dissipative particle dynamics (Groot & Warren, J. Chem. Phys. 107, 4423 (1997);
//! generalised weights as LAMMPS `pair_style dpd/ext`).
//!
//! For r = |r_ij| < r_c, with e = r_ij/r, w = 1 − r/r_c:
//!
//! F_ij = [ a w − γ w^s (e·v_ij) + σ w^{s/2} θ_ij Δt^{−½} ] e,   σ² = 2γkT,
//!
//! s = 2 being the standard choice (w_D = w_R², w_R = w). θ_ij = θ_ji is a
//! zero-mean unit-variance variate of the counter-based pair stream
//! ([`crate::noise`], stream [`Stream::DpdPair`]). The fluctuation–dissipation
//! theorem fixes σ from γ and kT; σ is derived, never given.
//!
//! [`SoftRepulsion`] is the conservative part (U = ½ a r_c w²); [`DpdThermostat`]
//! the dissipative and random parts, which can sit on top of any conservative
//! force (LAMMPS `pair_style dpd/tstat`). Groot–Warren DPD is their [`Sum`](super::Sum).

use super::spec::{Checker, PairSpec, Part};
use super::{PairEvaluator, PairForce, PairFriction, PairGeom, PairTable, StepContext, Vector};
use crate::error::Result;
use crate::noise::{NoiseKind, Stream};
use serde::{Deserialize, Serialize};

/// The soft conservative force a w(r) e, U = ½ a r_c w².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SoftParams {
    pub a: f64,
    pub cutoff: f64,
    pub inv_cutoff: f64,
}

impl SoftParams {
    pub fn new(a: f64, cutoff: f64) -> Self {
        SoftParams { a, cutoff, inv_cutoff: 1.0 / cutoff }
    }
}

#[derive(Clone, Debug)]
pub struct SoftRepulsion {
    pub table: PairTable<SoftParams>,
}

impl<const D: usize> PairEvaluator<D> for SoftRepulsion {
    fn max_cutoff(&self) -> f64 {
        self.table.entries.iter().map(|p| p.cutoff).fold(0.0, f64::max)
    }
    #[inline(always)]
    fn eval(&self, g: &PairGeom<D>, _ctx: &StepContext) -> PairForce<D> {
        let p = self.table.get(g.kind);
        let mut f = PairForce::zero();
        if g.r2 < p.cutoff * p.cutoff {
            let w = 1.0 - g.r * p.inv_cutoff;
            f.conservative = g.rij * (p.a * w * g.inv_r);
            f.energy = 0.5 * p.a * p.cutoff * w * w;
        }
        f
    }
    const CURVATURE: bool = true;
    /// u = ½ a r_c w²: u′ = −a w, u″ = a/r_c, so
    /// ∇_i² u = a/r_c − (D−1) a w / r (3-D: a(3/r_c − 2/r)).
    fn curvature(&self, g: &PairGeom<D>) -> (Vector<D>, f64) {
        let p = self.table.get(g.kind);
        if g.r2 < p.cutoff * p.cutoff {
            let w = 1.0 - g.r * p.inv_cutoff;
            (g.rij * (p.a * w * g.inv_r), p.a * p.inv_cutoff - (D as f64 - 1.0) * p.a * w * g.inv_r)
        } else {
            (Vector::<D>::zeros(), 0.0)
        }
    }
}

/// DPD thermostat parameters of one species pair. `sigma` = √(2γkT) is derived.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThermostatParams {
    pub gamma: f64,
    pub sigma: f64,
    pub cutoff: f64,
    pub inv_cutoff: f64,
    /// Weight exponent s: w_D = w^s, w_R = w^{s/2}.
    pub s: f64,
}

impl ThermostatParams {
    pub fn new(gamma: f64, kt: f64, cutoff: f64, s: f64) -> Self {
        ThermostatParams { gamma, sigma: (2.0 * gamma * kt).sqrt(), cutoff, inv_cutoff: 1.0 / cutoff, s }
    }
}

/// Dissipative −γ w^s (e·v_ij) e plus random σ w^{s/2} θ_ij Δt^{−½} e.
#[derive(Clone, Debug)]
pub struct DpdThermostat {
    pub table: PairTable<ThermostatParams>,
    /// Shape of θ_ij for each species pair.
    pub noise: PairTable<NoiseKind>,
    /// True when every species pair has s = 2, so w^s = w² and w^{s/2} = w
    /// avoid `powf` in the inner loop.
    pub standard_weights: bool,
    /// The stream θ_ij is drawn from: [`Stream::DpdPair`] for the case's DPD
    /// thermostat; another thermostat on the same pairs (a wall's, a body's)
    /// takes a stream of its own ([`DpdThermostat::with_stream`]), a new id
    /// added to the registry for it.
    pub stream: Stream,
}

impl DpdThermostat {
    pub fn new(table: PairTable<ThermostatParams>, noise: PairTable<NoiseKind>) -> Self {
        let standard_weights = table.entries.iter().all(|p| p.s == 2.0);
        DpdThermostat { table, noise, standard_weights, stream: Stream::DpdPair }
    }
    /// The same thermostat drawing from `stream`.
    pub fn with_stream(mut self, stream: Stream) -> Self {
        self.stream = stream;
        self
    }
    /// The weights (w^s, w^{s/2}) at r < r_c, w = 1 − r/r_c.
    #[inline(always)]
    fn weights(&self, p: &ThermostatParams, r: f64) -> (f64, f64) {
        let w = 1.0 - r * p.inv_cutoff;
        if self.standard_weights { (w * w, w) } else { (w.powf(p.s), w.powf(0.5 * p.s)) }
    }
}

impl<const D: usize> PairEvaluator<D> for DpdThermostat {
    fn max_cutoff(&self) -> f64 {
        self.table.entries.iter().map(|p| p.cutoff).fold(0.0, f64::max)
    }
    #[inline(always)]
    fn eval(&self, g: &PairGeom<D>, ctx: &StepContext) -> PairForce<D> {
        let p = self.table.get(g.kind);
        let mut f = PairForce::zero();
        if g.r2 < p.cutoff * p.cutoff && p.gamma > 0.0 {
            let (wd, wr) = self.weights(p, g.r);
            let e: Vector<D> = g.rij * g.inv_r;
            let ev = e.dot(&g.vij);
            f.dissipative = e * (-p.gamma * wd * ev);
            // At kT = 0 the random part is exactly zero and costs no draw.
            if p.sigma > 0.0 {
                let theta = ctx.key(self.stream).pair_variate(g.tag_i, g.tag_j, *self.noise.get(g.kind));
                f.random = e * (p.sigma * wr * theta * ctx.inv_sqrt_dt);
            }
        }
        f
    }
    /// No conservative part.
    const CURVATURE: bool = true;
    /// γ w^s and σ w^{s/2} of the pair: the force above is
    /// −γ w^s (e·v_ij) e + σ w^{s/2} θ_ij Δt^{−½} e with θ_ij from `stream`.
    #[inline(always)]
    fn friction(&self, g: &PairGeom<D>, visit: &mut impl FnMut(PairFriction)) {
        let p = self.table.get(g.kind);
        if g.r2 < p.cutoff * p.cutoff && p.gamma > 0.0 {
            let (wd, wr) = self.weights(p, g.r);
            visit(PairFriction {
                gamma_wd: p.gamma * wd,
                sigma_wr: p.sigma * wr,
                stream: self.stream,
                noise: *self.noise.get(g.kind),
            });
        }
    }
    fn friction_stream(&self) -> Option<Stream> {
        Some(self.stream)
    }
}

/// `model = "dpd"`: Groot–Warren DPD, the soft repulsion plus the DPD
/// thermostat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DpdSpec {
    /// Repulsion amplitude a (Groot–Warren water: 25 at ρ = 3).
    pub a: f64,
    /// Friction γ of the thermostat part; σ = √(2γkT) follows.
    pub gamma: f64,
    /// r_c of both parts.
    pub cutoff: f64,
    /// Weight exponent: w_D = w^s, w_R = w^{s/2} (2 = standard).
    #[serde(default = "two")]
    pub s: f64,
    /// The shape of θ_ij.
    #[serde(default)]
    pub noise: NoiseKind,
}

/// `model = "dpd-tstat"`: the DPD thermostat alone (dissipative + random),
/// as LAMMPS `dpd/tstat`, to put on any conservative force.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TstatSpec {
    /// Friction γ; σ = √(2γkT) follows.
    pub gamma: f64,
    /// r_c of the weights (may differ from the conservative force's range).
    pub cutoff: f64,
    /// Weight exponent s (as `dpd`).
    #[serde(default = "two")]
    pub s: f64,
    /// Gaussian or uniform θ_ij.
    #[serde(default)]
    pub noise: NoiseKind,
}

fn two() -> f64 {
    2.0
}

impl PairSpec for DpdSpec {
    const KEYS: &'static [&'static str] = &["a", "gamma", "cutoff", "s", "noise"];
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    fn parts(&self) -> &'static [Part] {
        &[Part::SOFT, Part::THERMOSTAT]
    }
    /// √(|a|/m).
    fn speed(&self, m: f64) -> f64 {
        (self.a.abs() / m).sqrt()
    }
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.finite("a", self.a)?;
        c.non_negative("gamma", self.gamma)?;
        c.positive("cutoff", self.cutoff)?;
        c.positive("s", self.s)
    }
}

impl PairSpec for TstatSpec {
    const KEYS: &'static [&'static str] = &["gamma", "cutoff", "s", "noise"];
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    fn parts(&self) -> &'static [Part] {
        &[Part::THERMOSTAT]
    }
    fn speed(&self, _m: f64) -> f64 {
        0.0
    }
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.non_negative("gamma", self.gamma)?;
        c.positive("cutoff", self.cutoff)?;
        c.positive("s", self.s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The neighbour list's range is the evaluator's `max_cutoff`: the
    /// largest cutoff of any species pair, here the unlike pair's 1.3 in a
    /// table whose like pairs reach 1.0 — each part on its own (a case
    /// always pairs them with equal cutoffs, which would mask a wrong one;
    /// a library user may hold either alone).
    #[test]
    fn max_cutoff_is_the_largest_pair_cutoff() {
        let mut soft = PairTable::new(2, SoftParams::new(25.0, 1.0));
        soft.set(0, 1, SoftParams::new(30.0, 1.3));
        let mut tstat = PairTable::new(2, ThermostatParams::new(4.5, 1.0, 1.0, 2.0));
        tstat.set(1, 0, ThermostatParams::new(4.5, 1.0, 1.3, 2.0));
        let soft = SoftRepulsion { table: soft };
        let tstat = DpdThermostat::new(tstat, PairTable::new(2, NoiseKind::Gaussian));
        assert_eq!(PairEvaluator::<3>::max_cutoff(&soft), 1.3);
        assert_eq!(PairEvaluator::<3>::max_cutoff(&tstat), 1.3);
        assert_eq!(PairEvaluator::<2>::max_cutoff(&soft), 1.3);
    }

    /// The soft repulsion ends at r_c in its curvature as in its force: a
    /// pair exactly at r_c (and beyond) gives zero force, energy, and
    /// Laplacian term. Inside, u″ = a/r_c ≠ 0, so a range test that let r_c
    /// itself in would add a/r_c for every pair at the cutoff.
    #[test]
    fn curvature_ends_where_the_force_ends() {
        let soft = SoftRepulsion { table: PairTable::new(1, SoftParams::new(25.0, 1.0)) };
        let ctx = StepContext::new(1, 0, 0.01);
        let geom = |rij: Vector<3>| PairGeom::of(rij, Vector::zeros(), 0, 1);
        for r in [1.0, 1.0 + 1e-12, 1.5] {
            let g = geom(Vector::<3>::new(r, 0.0, 0.0));
            assert_eq!(g.r2, r * r);
            let f = soft.eval(&g, &ctx);
            assert_eq!((f.conservative, f.energy), (Vector::zeros(), 0.0), "r = {r}");
            assert_eq!(soft.curvature(&g), (Vector::zeros(), 0.0), "r = {r}");
        }
        // Just inside: the closed form a/r_c − (D−1) a w/r → a/r_c.
        let lap = soft.curvature(&geom(Vector::<3>::new(0.0, 1.0 - 1e-9, 0.0))).1;
        assert!((lap - 25.0).abs() < 1e-6, "{lap}");
    }

    /// A `dpd` or `dpd-tstat` table without `s` has the standard weights
    /// (s = 2: w_D = (1 − r/r_c)², Groot & Warren 1997) and Gaussian θ.
    #[test]
    fn the_weight_exponent_defaults_to_the_standard_two() {
        let d: DpdSpec = toml::from_str("a = 25.0\ngamma = 4.5\ncutoff = 1.0\n").unwrap();
        assert_eq!((d.s, d.noise), (2.0, NoiseKind::Gaussian));
        let t: TstatSpec = toml::from_str("gamma = 4.5\ncutoff = 1.0\n").unwrap();
        assert_eq!((t.s, t.noise), (2.0, NoiseKind::Gaussian));
    }
}
