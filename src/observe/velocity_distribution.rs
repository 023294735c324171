//! The velocity distribution (`kind = "velocity-distribution"`):
//! histograms of the standardised velocity components per species and a
//! Kolmogorov–Smirnov test against Maxwell–Boltzmann at the case's kT.

use super::plan::{PlanInput, mb};
use crate::sim::Frame;
use serde::{Deserialize, Serialize};

use super::ObserveContext;
use super::common::{Results, Segments, Series};

#[derive(Clone, Debug, Serialize)]
pub struct KsResult {
    pub species: String,
    pub ks_pvalue: f64,
    /// sup |F_n(u) − Φ(u)| over the pooled standardised components.
    pub ks_statistic: f64,
    pub samples: usize,
    /// The sample count the p-value uses: samples (1 − ρ₁)/(1 + ρ₁), ρ₁ the
    /// correlation of a component between consecutive sampled frames.
    pub effective_samples: f64,
    pub frame_correlation: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct VelocityDistributionResult {
    /// All species pooled (each standardised by its own √(kT/m)).
    pub ks_pvalue: f64,
    pub ks_statistic: f64,
    pub samples: usize,
    pub effective_samples: f64,
    pub frame_correlation: f64,
    /// kT of the Maxwell–Boltzmann reference (the case's).
    #[serde(rename = "kT")]
    pub kt: f64,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub species: Vec<KsResult>,
}

/// The Kolmogorov distribution's tail Q(λ) = 2 Σ_{k≥1} (−1)^{k−1} e^{−2k²λ²}
/// (Press et al., Numerical Recipes, §14.3), with Stephens' finite-n
/// argument λ = (√n + 0.12 + 0.11/√n) D.
pub fn ks_pvalue(d: f64, n: f64) -> f64 {
    let sn = n.sqrt();
    let lam = (sn + 0.12 + 0.11 / sn) * d;
    if lam < 0.2 {
        return 1.0;
    }
    let mut sum = 0.0;
    let mut sign = 1.0;
    for k in 1..=200 {
        let term = sign * (-2.0 * (k * k) as f64 * lam * lam).exp();
        sum += term;
        if term.abs() < 1e-16 * sum.abs() {
            break;
        }
        sign = -sign;
    }
    (2.0 * sum).clamp(0.0, 1.0)
}

/// sup |F_n − Φ| of a sample (sorted in place) against the standard normal.
pub fn ks_statistic_normal(u: &mut [f64]) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    let normal = Normal::standard();
    u.sort_by(f64::total_cmp);
    let n = u.len() as f64;
    let mut d: f64 = 0.0;
    for (k, &x) in u.iter().enumerate() {
        let f = normal.cdf(x);
        d = d.max((k as f64 + 1.0) / n - f).max(f - k as f64 / n);
    }
    d
}

const HIST_HALF: f64 = 5.0;

/// Velocity components standardised by √(kT/m) at the case's kT, pooled per
/// species over the sampled frames. (Saved as the pair (every, the rest) it
/// was: postcard writes a struct as the tuple of its fields, with nothing
/// between nested ones.)
#[derive(Serialize, Deserialize)]
pub(super) struct VelocityDistribution {
    every: u64,
    seg: Segments,
    kt: f64,
    dim: usize,
    bins: usize,
    members: Vec<Vec<usize>>,
    scale: Vec<f64>,
    u: Vec<Vec<f64>>,
    /// Σ u_k u_{k+1} and Σ u_k² over consecutive frames (ρ₁).
    lag1: Vec<(f64, f64)>,
    prev: Option<Vec<f64>>,
}

impl VelocityDistribution {
    /// `bins` histogram bins (default 100) over ±5 √(kT/m).
    pub(super) fn new(every: u64, bins: Option<u64>, ctx: &ObserveContext) -> Self {
        let (kt, members) = (ctx.kt, &ctx.members);
        VelocityDistribution {
            every,
            seg: ctx.segments(1),
            kt,
            dim: ctx.dim,
            bins: bins.unwrap_or(100) as usize,
            members: members.clone(),
            scale: ctx.mass.iter().map(|m| (m / kt).sqrt()).collect(),
            u: vec![Vec::new(); members.len()],
            lag1: vec![(0.0, 0.0); members.len()],
            prev: None,
        }
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    pub(super) fn sample(&mut self, step: u64, f: &Frame) {
        if self.seg.locate(step).is_none() {
            return;
        }
        let d = self.dim;
        let cur: Vec<f64> = f.velocities.iter().enumerate().map(|(q, v)| v * self.scale[q / d]).collect();
        for (s, m) in self.members.iter().enumerate() {
            for &i in m {
                let (a, b) = (i * d, (i + 1) * d);
                self.u[s].extend_from_slice(&cur[a..b]);
                if let Some(p) = &self.prev {
                    for q in a..b {
                        self.lag1[s].0 += p[q] * cur[q];
                        self.lag1[s].1 += 0.5 * (p[q] * p[q] + cur[q] * cur[q]);
                    }
                }
            }
        }
        self.prev = Some(cur);
    }
    pub(super) fn finish(&mut self, ctx: &ObserveContext, res: &mut Results) {
        let names = &ctx.names;
        if self.u.iter().all(|u| u.is_empty()) {
            res.warnings.push("velocity-distribution: no frame was sampled".into());
            return;
        }
        let test = |u: &mut Vec<f64>, rho: f64| -> (f64, f64, usize, f64) {
            let d = ks_statistic_normal(u);
            let n = u.len() as f64;
            let ne = if rho > 0.0 { n * (1.0 - rho) / (1.0 + rho) } else { n };
            (ks_pvalue(d, ne), d, u.len(), ne)
        };
        let rho = |l: &(f64, f64)| if l.1 > 0.0 { l.0 / l.1 } else { 0.0 };
        let width = 2.0 * HIST_HALF / self.bins as f64;
        let centres: Vec<f64> = (0..self.bins).map(|b| -HIST_HALF + (b as f64 + 0.5) * width).collect();
        let gauss: Vec<f64> =
            centres.iter().map(|u| (-0.5 * u * u).exp() / (2.0 * std::f64::consts::PI).sqrt()).collect();
        let mut cols = vec![("u".to_string(), centres), ("maxwell_boltzmann".to_string(), gauss)];
        let multi = self.members.iter().filter(|m| !m.is_empty()).count() > 1;
        let mut per = Vec::new();
        for (s, u) in self.u.iter_mut().enumerate() {
            if u.is_empty() {
                continue;
            }
            let mut h = vec![0.0; self.bins];
            for &x in u.iter() {
                let b = ((x + HIST_HALF) / width).floor();
                if b >= 0.0 && (b as usize) < self.bins {
                    h[b as usize] += 1.0;
                }
            }
            let norm = 1.0 / (u.len() as f64 * width);
            let tag = if multi { format!("_{}", names[s]) } else { String::new() };
            cols.push((format!("density{tag}"), h.iter().map(|x| x * norm).collect()));
            let r = rho(&self.lag1[s]);
            let (p, d, n, ne) = test(u, r);
            per.push(KsResult {
                species: names[s].clone(),
                ks_pvalue: p,
                ks_statistic: d,
                samples: n,
                effective_samples: ne,
                frame_correlation: r,
            });
        }
        let mut all: Vec<f64> = self.u.iter().flatten().copied().collect();
        let tot = self.lag1.iter().fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        let r = rho(&tot);
        let (p, d, n, ne) = test(&mut all, r);
        res.velocity_distribution = Some(VelocityDistributionResult {
            ks_pvalue: p,
            ks_statistic: d,
            samples: n,
            effective_samples: ne,
            frame_correlation: r,
            kt: self.kt,
            species: if multi { per } else { Vec::new() },
        });
        res.series.push(Series { name: "velocity_distribution".into(), columns: cols });
    }
}

/// Its `fluctus check` line and the numbers it holds: every velocity
/// component of every frame, for the KS test.
pub(super) fn plan(bins: Option<u64>, p: &PlanInput) -> (String, f64) {
    let numbers = p.per_particle(p.production / p.every);
    let text = format!(
        "; {} frames, {} bins; keeps every velocity component for the KS test, {numbers} numbers ≈ {:.1} MB",
        p.production / p.every,
        bins.unwrap_or(100),
        mb(numbers)
    );
    (text, numbers)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Q(λ) against tabulated Kolmogorov quantiles: P(√n D > 1.358) = 0.05,
    /// P(> 1.628) = 0.01 (n large).
    #[test]
    fn kolmogorov_tail_matches_the_table() {
        let n: f64 = 1e8;
        assert!((ks_pvalue(1.3581 / n.sqrt(), n) - 0.05).abs() < 2e-4);
        assert!((ks_pvalue(1.6276 / n.sqrt(), n) - 0.01).abs() < 1e-4);
        assert_eq!(ks_pvalue(0.0, 100.0), 1.0);
    }

    /// Under the null hypothesis the p-value is uniform: of 400 normal
    /// samples of 500, the fraction below 0.1 is 0.1 within 4σ. A 5 % wrong
    /// width (D ≈ 0.05 × 0.242 against a 1 % critical value of 0.0073 at
    /// n = 5·10⁴) is caught at p < 0.01 in at least 45 of 50 trials.
    #[test]
    fn ks_pvalue_is_uniform_under_the_null() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let mut normal = |n: usize, w: f64| -> Vec<f64> {
            (0..n).map(|_| w * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)).collect()
        };
        let trials = 400;
        let low = (0..trials).filter(|_| ks_pvalue(ks_statistic_normal(&mut normal(500, 1.0)), 500.0) < 0.1).count();
        let f = low as f64 / trials as f64;
        let sigma = (0.1 * 0.9 / trials as f64).sqrt();
        assert!((f - 0.1).abs() < 4.0 * sigma, "fraction of p < 0.1: {f}");
        let caught = (0..50).filter(|_| ks_pvalue(ks_statistic_normal(&mut normal(50_000, 1.05)), 5e4) < 0.01).count();
        assert!(caught >= 45, "wrong width caught {caught}/50");
    }
}
