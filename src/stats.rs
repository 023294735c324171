//! Means with honest error bars: Flyvbjerg–Petersen block averaging
//! (H. Flyvbjerg & H. G. Petersen, J. Chem. Phys. 91, 461 (1989)).
//!
//! The series is halved repeatedly by averaging neighbouring pairs; at each
//! level k with n_k blocks the naive standard error s_k = sd_k/√n_k and its own
//! uncertainty s_k/√(2(n_k − 1)) are computed. Correlated data make s_k grow with
//! k until the blocks are longer than the correlation time, then it plateaus.
//! The reported error is the first level whose s_k agrees with the next level's
//! within that uncertainty (the plateau); if no plateau is reached before fewer
//! than [`MIN_BLOCKS`] blocks remain, the largest s_k seen is reported and the
//! estimate is flagged as not converged.

use serde::Serialize;

/// Fewest blocks a level may have to take part in the plateau search.
pub const MIN_BLOCKS: usize = 16;

/// A mean with its error. With no samples the mean is NaN, and with fewer
/// than two the error is NaN: both are written as JSON `null` (never a
/// made-up 0 ± 0).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct MeanEstimate {
    #[serde(serialize_with = "finite_or_null")]
    pub mean: f64,
    #[serde(serialize_with = "finite_or_null")]
    pub stderr: f64,
    pub samples: usize,
    /// Blocking level (block length 2^level) at which the plateau was read.
    pub block_level: u32,
    /// False when the blocking curve never reached a plateau (stderr is then
    /// the largest value seen, likely an underestimate).
    pub converged: bool,
}

/// A float as itself, or `null` when it is not finite.
pub fn finite_or_null<S: serde::Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_finite() { s.serialize_f64(*x) } else { s.serialize_none() }
}

impl MeanEstimate {
    /// `mean ± stderr` with `prec` decimals, or what is missing.
    pub fn display(&self, prec: usize) -> String {
        match self.samples {
            0 => "(no samples)".into(),
            1 => format!("{:.prec$} (one sample, no error)", self.mean),
            _ => format!("{:.prec$} ± {:.prec$}", self.mean, self.stderr),
        }
    }
}

/// The blocking curve: for each level k (block length 2^k) with at least two
/// blocks, (number of blocks, s_k, uncertainty of s_k).
pub fn blocking_curve(data: &[f64]) -> Vec<(usize, f64, f64)> {
    let mut levels = Vec::new();
    let mut cur: Vec<f64> = data.to_vec();
    while cur.len() >= 2 {
        let m = cur.len();
        let mu = cur.iter().sum::<f64>() / m as f64;
        let var = cur.iter().map(|x| (x - mu) * (x - mu)).sum::<f64>() / (m as f64 - 1.0);
        let s = (var / m as f64).sqrt();
        levels.push((m, s, s / (2.0 * (m as f64 - 1.0)).sqrt()));
        cur = cur.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
    }
    levels
}

/// Mean and Flyvbjerg–Petersen standard error of a time series.
pub fn block_average(data: &[f64]) -> MeanEstimate {
    let n = data.len();
    let mean = if n > 0 { data.iter().sum::<f64>() / n as f64 } else { f64::NAN };
    if n < 2 {
        // No error can be estimated (no mean either without samples).
        return MeanEstimate { mean, stderr: f64::NAN, samples: n, block_level: 0, converged: false };
    }
    let usable: Vec<(usize, f64, f64)> = blocking_curve(data).into_iter().filter(|l| l.0 >= MIN_BLOCKS).collect();
    if usable.is_empty() {
        let s = blocking_curve(data)[0].1;
        return MeanEstimate { mean, stderr: s, samples: n, block_level: 0, converged: false };
    }
    // The plateau: the first level from which the curve stays within the
    // uncertainty of that level for the rest of the usable levels.
    for k in 0..usable.len().saturating_sub(1) {
        let (_, s, ds) = usable[k];
        if usable[k + 1..].iter().all(|l| l.1 - s <= 2.0 * ds.max(l.2)) && usable[k + 1].1 - s <= ds {
            let stderr = usable[k..].iter().map(|l| l.1).fold(s, f64::max).min(s + ds);
            return MeanEstimate { mean, stderr, samples: n, block_level: k as u32, converged: true };
        }
    }
    let (k, s) = usable.iter().enumerate().map(|(k, l)| (k, l.1)).fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    MeanEstimate { mean, stderr: s, samples: n, block_level: k as u32, converged: false }
}

/// Least-squares slope of y on x; NaN for fewer than two points.
pub fn ls_slope(p: &[(f64, f64)]) -> f64 {
    if p.len() < 2 {
        return f64::NAN;
    }
    let n = p.len() as f64;
    let (mx, my) = (p.iter().map(|q| q.0).sum::<f64>() / n, p.iter().map(|q| q.1).sum::<f64>() / n);
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// A constant offset (a total energy, a pressure far from zero) moves
    /// the mean and leaves the error and every blocking level as they were:
    /// the variances are sums of squares about the mean, which keep the
    /// digits of a small spread at a large mean (⟨x²⟩ − ⟨x⟩² would not).
    /// Bound: each shifted sample is rounded by ≤ 1e9·2⁻⁵³ ≈ 1.1e-7 against a
    /// spread of 1.15, so the errors agree to ≈ 1e-7; 1e-5 is the tolerance.
    #[test]
    fn a_constant_offset_moves_the_mean_only() {
        let data = ar1(0.5, 4096, 21);
        let shifted: Vec<f64> = data.iter().map(|x| x + 1e9).collect();
        let (a, b) = (block_average(&data), block_average(&shifted));
        assert!((b.mean - 1e9 - a.mean).abs() < 1e-6, "{} against {}", b.mean - 1e9, a.mean);
        assert!((b.stderr / a.stderr - 1.0).abs() < 1e-5, "error {} with the offset, {} without", b.stderr, a.stderr);
        for (la, lb) in blocking_curve(&data).iter().zip(blocking_curve(&shifted)) {
            assert_eq!(la.0, lb.0);
            assert!(
                (lb.1 / la.1 - 1.0).abs() < 1e-5,
                "{} blocks: s = {} with the offset, {} without",
                la.0,
                lb.1,
                la.1
            );
        }
    }

    /// Input that cannot give an error is flagged, never a made-up 0 ± 0.
    #[test]
    fn short_or_strongly_correlated_series_are_flagged() {
        assert!(!block_average(&[]).converged);
        assert!(block_average(&[]).mean.is_nan() && block_average(&[]).stderr.is_nan());
        assert_eq!(block_average(&[2.5]).mean, 2.5);
        assert!(block_average(&[2.5]).stderr.is_nan());
        let json = serde_json::to_string(&block_average(&[])).unwrap();
        assert!(
            json.contains("\"mean\":null") && json.contains("\"stderr\":null") && json.contains("\"samples\":0"),
            "{json}"
        );
        assert!(!block_average(&[1.0]).converged);
        // Two samples give the plain standard error s/√n = |a − b|/2, flagged
        // as not converged (fewer than MIN_BLOCKS blocks).
        let two = block_average(&[1.0, 4.0]);
        assert_eq!((two.mean, two.stderr, two.samples, two.converged), (2.5, 1.5, 2, false));
        // A slow drift never plateaus: flagged, and the error reported is the
        // largest of the usable levels (the least optimistic; a drift's curve
        // rises with the block length, so its first level would understate).
        let drift: Vec<f64> = (0..4096).map(|k| (k as f64 / 4096.0 * 3.0).sin()).collect();
        let est = block_average(&drift);
        assert!(!est.converged);
        let usable: Vec<_> = blocking_curve(&drift).into_iter().filter(|l| l.0 >= MIN_BLOCKS).collect();
        let (k, top) = usable.iter().enumerate().max_by(|a, b| a.1.1.total_cmp(&b.1.1)).unwrap();
        assert!(top.1 > 10.0 * usable[0].1, "the drift's curve rises: {usable:?}");
        assert_eq!((est.stderr, est.block_level), (top.1, k as u32), "{usable:?}");
    }

    /// A stationary AR(1) series x_t = φ x_{t−1} + z_t (σ² = 1/(1−φ²)).
    fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len() as f64
    }

    /// The sample standard deviation (n − 1 in the denominator).
    fn sample_sd(v: &[f64]) -> f64 {
        let mu = mean(v);
        (v.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    }

    fn ar1(phi: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let z0: f64 = StandardNormal.sample(&mut rng);
        let mut x = z0 / (1.0 - phi * phi).sqrt();
        (0..n)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut rng);
                x = phi * x + z;
                x
            })
            .collect()
    }

    /// Var of the mean of b consecutive AR(1) values:
    /// σ²/b² [b + 2 Σ_{d=1}^{b−1} (b − d) φ^d].
    fn var_mean(phi: f64, b: usize) -> f64 {
        let mut s = b as f64;
        let mut p = 1.0;
        for d in 1..b {
            p *= phi;
            s += 2.0 * (b - d) as f64 * p;
        }
        s / (1.0 - phi * phi) / (b * b) as f64
    }

    /// The expectation of s_k² at blocking level k of an AR(1) series of n
    /// values (block length B = 2^k, n_k = n/B blocks Y_j, Ȳ = x̄):
    /// E Σ (Y_j − Ȳ)² = n_k [Var Y − Var x̄], so
    /// E s_k² = (Var Y − Var x̄)/(n_k − 1). Its square root against the exact
    /// error √Var x̄ is the bias of reading the curve at level k.
    fn expected_s(phi: f64, n: usize, k: u32) -> f64 {
        let b = 1usize << k;
        ((var_mean(phi, b) - var_mean(phi, n)) / ((n / b) as f64 - 1.0)).sqrt()
    }

    /// One long AR(1) series (φ = 0.9, τ_int = 19 steps, n = 2^18): the block
    /// error lies within 3 of its own uncertainties (s_k/√(2(n_k − 1)) at the
    /// level it was read, plus one for the cap the plateau rule may add) of
    /// E s_k at that level, which is within 2 % below the exact error (the
    /// bias of a finite block length, computed from the AR(1) correlations,
    /// not assumed); the naive error is far below.
    #[test]
    fn block_error_of_ar1_matches_theory() {
        let (phi, n) = (0.9, 1 << 18);
        let data = ar1(phi, n, 3);
        let exact = var_mean(phi, n).sqrt();
        let est = block_average(&data);
        assert!(est.converged);
        let k = est.block_level;
        let (nk, _, ds) = blocking_curve(&data).into_iter().filter(|l| l.0 >= MIN_BLOCKS).nth(k as usize).unwrap();
        assert_eq!(nk, n >> k);
        let want = expected_s(phi, n, k);
        let bias = want / exact - 1.0;
        assert!((-0.02..=0.0).contains(&bias), "level {k}: E s_k / exact − 1 = {bias}");
        assert!(
            est.stderr > want - 3.0 * ds && est.stderr < want + 4.0 * ds,
            "block {} vs E s_k {want} ± {ds} (level {k}; exact {exact})",
            est.stderr
        );
        let naive = (1.0 / (1.0 - phi * phi) / n as f64).sqrt();
        assert!(est.stderr > 3.0 * naive);
    }

    /// The claim every "k σ" test leans on, over 48 independent series
    /// (φ = 0.9, n = 2^15): the block errors are right on average (their
    /// mean within 3 standard errors of the exact error: the plateau level's
    /// s_k alone would be ≈ 5 % low, E s_k computed, and the rule's cap at
    /// s_k + its uncertainty makes up for it), and the scatter of the means about the truth is what
    /// the errors say: the pulls (x̄ − 0)/stderr have a standard deviation
    /// within 1 ± 0.3 (3σ of an sd estimated from 48 values is ± 0.31). The
    /// error bar's own scatter over seeds, measured 8.8 % of the exact error
    /// at n/τ_int ≈ 1700, is about twice one level's s_k/√(2(n_k − 1))
    /// (4.4 %): the level read varies from series to series. It must stay
    /// below 12 % (the measured value + 3σ of an sd from 48 values).
    #[test]
    fn block_errors_cover_the_scatter_over_seeds() {
        let (phi, n, seeds) = (0.9, 1 << 15, 48);
        let exact = var_mean(phi, n).sqrt();
        let mut pulls = Vec::new();
        let mut errs = Vec::new();
        let mut dss = Vec::new();
        let mut biased = Vec::new();
        for seed in 0..seeds {
            let data = ar1(phi, n, 1000 + seed);
            let est = block_average(&data);
            let curve: Vec<_> = blocking_curve(&data).into_iter().filter(|l| l.0 >= MIN_BLOCKS).collect();
            dss.push(curve[est.block_level as usize].2);
            biased.push(expected_s(phi, n, est.block_level));
            pulls.push(est.mean / est.stderr);
            errs.push(est.stderr);
        }
        let (m, sd) = (mean, sample_sd);
        let (me, se) = (m(&errs), sd(&errs) / (seeds as f64).sqrt());
        let level = m(&biased);
        assert!((me - exact).abs() < 3.0 * se, "mean block error {me} ± {se} vs exact {exact} (E s_k {level})");
        assert!(level / exact > 0.9 && level < exact, "E s_k / exact at the levels read: {}", level / exact);
        let sp = sd(&pulls);
        assert!((sp - 1.0).abs() < 0.3, "sd of the pulls {sp}");
        let scatter = sd(&errs) / exact;
        assert!(
            scatter < 0.12,
            "the block errors scatter by {scatter} of the exact error (one level's: {})",
            m(&dss) / exact
        );
    }

    /// The uncertainty the blocking curve gives each s_k, s_k/√(2(m−1)), is
    /// the scatter of s_k over independent series: 20 000 series of m = 16
    /// Gaussian numbers. For Gaussian data the sample sd has mean c₄σ and
    /// sd σ√(1 − c₄²) (c₄ = √(2/(m−1)) Γ(m/2)/Γ((m−1)/2)), so the scatter
    /// of s_0 over the mean quoted uncertainty is √(1 − c₄²)√(2(m−1))/c₄ =
    /// 1.0080 at m = 16, to within 3 × its Monte Carlo error (≈ 0.5 %:
    /// the sd of a sample sd over n series, 1/√(2n)). m + 1 in place of
    /// m − 1 gives 1.073.
    #[test]
    fn blocking_uncertainty_is_the_scatter_of_s() {
        use statrs::function::gamma::ln_gamma;
        let (m, n) = (16usize, 20_000usize);
        let (mut s0, mut quoted) = (Vec::with_capacity(n), 0.0);
        for k in 0..n {
            let level = blocking_curve(&ar1(0.0, m, 1000 + k as u64))[0];
            assert_eq!(level.0, m);
            s0.push(level.1);
            quoted += level.2 / n as f64;
        }
        let sd = sample_sd(&s0);
        let mf = m as f64;
        let c4 = (2.0 / (mf - 1.0)).sqrt() * (ln_gamma(mf / 2.0) - ln_gamma((mf - 1.0) / 2.0)).exp();
        let expected = (1.0 - c4 * c4).sqrt() * (2.0 * (mf - 1.0)).sqrt() / c4;
        let ratio = sd / quoted;
        let err = ratio / (2.0 * n as f64).sqrt();
        assert!(
            (ratio - expected).abs() < 3.0 * err,
            "scatter of s_0 / quoted uncertainty {ratio:.4} against {expected:.4} ± {err:.4}"
        );
    }
}
