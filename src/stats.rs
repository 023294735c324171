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

    /// AR(1) series with known integrated correlation: the block error must
    /// agree with the exact asymptotic standard error of the mean within its
    /// own statistical uncertainty (here ~10 %), and the naive error must not.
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
        // A slow drift never plateaus.
        let drift: Vec<f64> = (0..4096).map(|k| (k as f64 / 4096.0 * 3.0).sin()).collect();
        assert!(!block_average(&drift).converged);
    }

    #[test]
    fn block_error_of_ar1_matches_theory() {
        let phi: f64 = 0.9;
        let n = 1 << 18;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let mut x = 0.0;
        let data: Vec<f64> = (0..n)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut rng);
                x = phi * x + z;
                x
            })
            .collect();
        // Var(x) = 1/(1−φ²); τ_int factor (1+φ)/(1−φ).
        let exact = ((1.0 / (1.0 - phi * phi)) * (1.0 + phi) / (1.0 - phi) / n as f64).sqrt();
        let est = block_average(&data);
        assert!(est.converged);
        assert!((est.stderr / exact - 1.0).abs() < 0.15, "block {} vs exact {}", est.stderr, exact);
        let naive = (1.0 / (1.0 - phi * phi) / n as f64).sqrt();
        assert!(est.stderr > 3.0 * naive);
    }
}
