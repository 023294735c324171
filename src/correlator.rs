//! Time correlations over long windows at small cost (issue "NVT
//! statistics"): a multiple-tau correlator, the running integral of a
//! correlation on its lag grid (Green–Kubo), and the mean-squared
//! displacement with every time origin by FFT.
//!
//! # Multiple-tau correlator (Ramírez, Sukumaran, Vorselaars & Likhtman,
//! J. Chem. Phys. 133, 154103 (2010))
//! Level 0 keeps the last p samples and correlates each new sample with them
//! (lags 0 … p−1). Every m samples of level k are averaged into one sample of
//! level k+1, which does the same at lags j·m^{k+1}, j = p/m … p−1. A window of
//! p·m^{L−1} samples costs L·p products per sample and channel. The averaging
//! smooths: for a correlation time τ a level-k point (block b = m^k) carries a
//! relative bias ≈ (b/τ)²/12 at lags ≳ b (derived here for an exponential:
//! the correlation of two block means is e^{−t/τ} [sinh(b/2τ)/(b/2τ)]²), which
//! p/m ≥ 8 keeps below 0.2 % at lags ≤ τ.
//!
//! # MSD with all time origins (Kneller et al., Comput. Phys. Commun. 91, 191
//! (1995); "nMoldyn")
//! MSD(n) = 1/(T−n) Σ_k (x_{k+n} − x_k)² = S1(n) − 2 S2(n), with
//! S2(n) = 1/(T−n) Σ_k x_k x_{k+n} from one zero-padded FFT and S1 by a running
//! sum, O(T log T) per coordinate.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// Multiple-tau correlation of `channels` scalar series sampled together:
/// the autocorrelation ⟨x(0) x(t)⟩ ([`MultiTau::push`]) or the
/// cross-correlation ⟨a(0) b(t)⟩ of two series ([`MultiTau::push_pair`]),
/// averaged over channels.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct MultiTau {
    channels: usize,
    p: usize,
    m: usize,
    levels: usize,
    /// Shift registers of the earlier factor, [level][slot][channel].
    shift: Vec<f64>,
    /// Newest slot and number of filled slots per level.
    head: Vec<usize>,
    filled: Vec<usize>,
    /// Σ over channels of products, and their count, [level][lag index].
    corr: Vec<f64>,
    count: Vec<u64>,
    /// The running block sums feeding the next level, [level][channel], of
    /// the earlier and of the later factor.
    acc: Vec<f64>,
    acc_b: Vec<f64>,
    nacc: Vec<usize>,
    scratch: Vec<f64>,
    scratch_b: Vec<f64>,
}

impl MultiTau {
    /// `p` points per level (a multiple of `m`), averaging factor `m` ≥ 2,
    /// `levels` ≥ 1: the longest lag is (p − 1)·m^{levels−1} samples.
    pub fn new(channels: usize, p: usize, m: usize, levels: usize) -> Self {
        assert!(m >= 2 && p >= m && p.is_multiple_of(m) && levels >= 1 && channels >= 1, "bad multiple-tau shape");
        MultiTau {
            channels,
            p,
            m,
            levels,
            shift: vec![0.0; levels * p * channels],
            head: vec![0; levels],
            filled: vec![0; levels],
            corr: vec![0.0; levels * p],
            count: vec![0; levels * p],
            acc: vec![0.0; levels * channels],
            acc_b: vec![0.0; levels * channels],
            nacc: vec![0; levels],
            scratch: vec![0.0; channels],
            scratch_b: vec![0.0; channels],
        }
    }

    /// Adds one sample of every channel (autocorrelation).
    pub fn push(&mut self, x: &[f64]) {
        self.push_pair(x, x);
    }

    /// Adds one sample of both series of every channel: the result is
    /// ⟨a(0) b(t)⟩. At the coarse levels both are block-averaged alike, and
    /// a lag j·m^k ≥ (p/m)·m^k puts b's block wholly after a's.
    pub fn push_pair(&mut self, a: &[f64], b: &[f64]) {
        debug_assert_eq!(a.len(), self.channels);
        debug_assert_eq!(b.len(), self.channels);
        let (p, c) = (self.p, self.channels);
        self.scratch.copy_from_slice(a);
        self.scratch_b.copy_from_slice(b);
        for k in 0..self.levels {
            let h = (self.head[k] + 1) % p;
            self.head[k] = h;
            self.filled[k] = (self.filled[k] + 1).min(p);
            let base = k * p * c;
            self.shift[base + h * c..base + (h + 1) * c].copy_from_slice(&self.scratch);
            let shift = &self.shift[base..base + p * c];
            let row = |j: usize| {
                let slot = (h + p - j) % p;
                &shift[slot * c..(slot + 1) * c]
            };
            let (filled, b) = (self.filled[k], &self.scratch_b);
            let (corr, count) = (&mut self.corr[k * p..(k + 1) * p], &mut self.count[k * p..(k + 1) * p]);
            let mut j = 0;
            while j + LAGS <= filled {
                let s = dots::<LAGS>(std::array::from_fn(|l| row(j + l)), b);
                corr[j..j + LAGS].iter_mut().zip(s).for_each(|(x, s)| *x += s);
                j += LAGS;
            }
            for j in j..filled {
                corr[j] += dots::<1>([row(j)], b)[0];
            }
            count[..filled].iter_mut().for_each(|x| *x += 1);
            // Feed the next level with the means of m samples.
            let acc = &mut self.acc[k * c..(k + 1) * c];
            let acc_b = &mut self.acc_b[k * c..(k + 1) * c];
            for ((x, y), (va, vb)) in acc.iter_mut().zip(acc_b.iter_mut()).zip(self.scratch.iter().zip(&self.scratch_b))
            {
                *x += va;
                *y += vb;
            }
            self.nacc[k] += 1;
            if self.nacc[k] < self.m {
                break;
            }
            let inv = 1.0 / self.m as f64;
            for (s, x) in self.scratch.iter_mut().zip(acc.iter_mut()) {
                *s = *x * inv;
                *x = 0.0;
            }
            for (s, x) in self.scratch_b.iter_mut().zip(acc_b.iter_mut()) {
                *s = *x * inv;
                *x = 0.0;
            }
            self.nacc[k] = 0;
        }
    }

    /// (lag in samples, mean over channels of ⟨x(0) x(lag)⟩) for every lag
    /// with at least one product, in increasing lag order.
    pub fn result(&self) -> Vec<(u64, f64)> {
        let mut out = Vec::new();
        for k in 0..self.levels {
            let first = if k == 0 { 0 } else { self.p / self.m };
            let scale = (self.m as u64).pow(k as u32);
            for j in first..self.p {
                let n = self.count[k * self.p + j];
                if n > 0 {
                    out.push((j as u64 * scale, self.corr[k * self.p + j] / (n as f64 * self.channels as f64)));
                }
            }
        }
        out
    }
}

/// Lags whose channel sums [`dots`] forms together.
const LAGS: usize = 8;

/// Σ_ch rows[l][ch] · b[ch] for each of `G` rows, every sum in channel order
/// from −0.0 — the order and start of `Iterator::sum` over the products, so
/// each is bitwise the one-row sum — but `G` independent chains at a time:
/// one row's sum is a chain of dependent additions, latency-bound, and the
/// velocity correlator's rows hold thousands of channels.
fn dots<const G: usize>(rows: [&[f64]; G], b: &[f64]) -> [f64; G] {
    let rows = rows.map(|r| &r[..b.len()]);
    let mut s = [-0.0; G];
    for (ch, &y) in b.iter().enumerate() {
        for l in 0..G {
            s[l] += rows[l][ch] * y;
        }
    }
    s
}

/// The running integral ∫₀^t C(s) ds of a correlation on a (non-uniform,
/// increasing) lag grid by the trapezoid rule: one value per grid point,
/// the first 0.
pub fn running_integral(t: &[f64], c: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.len());
    let mut s = 0.0;
    for k in 0..t.len() {
        if k > 0 {
            s += 0.5 * (t[k] - t[k - 1]) * (c[k] + c[k - 1]);
        }
        out.push(s);
    }
    out
}

/// MSD(n) = ⟨(x_{k+n} − x_k)²⟩ over every origin k, n = 0 … T−1, of one
/// (unwrapped) coordinate series.
pub fn msd_fft(x: &[f64]) -> Vec<f64> {
    let t = x.len();
    if t == 0 {
        return Vec::new();
    }
    // S2 by the Wiener–Khinchin theorem on a zero-padded copy.
    let n = (2 * t).next_power_of_two();
    let mut planner = FftPlanner::<f64>::new();
    let (fwd, inv) = (planner.plan_fft_forward(n), planner.plan_fft_inverse(n));
    let mut buf: Vec<Complex<f64>> =
        x.iter().map(|&v| Complex::new(v, 0.0)).chain(std::iter::repeat(Complex::new(0.0, 0.0))).take(n).collect();
    fwd.process(&mut buf);
    for z in buf.iter_mut() {
        *z = Complex::new(z.norm_sqr(), 0.0);
    }
    inv.process(&mut buf);
    // S1 by the recursion on Σ x_k² with the two ends removed step by step.
    let sq: Vec<f64> = x.iter().map(|v| v * v).collect();
    let mut q = 2.0 * sq.iter().sum::<f64>();
    let mut out = Vec::with_capacity(t);
    for m in 0..t {
        if m > 0 {
            q -= sq[m - 1] + sq[t - m];
        }
        let norm = (t - m) as f64;
        let s2 = buf[m].re / n as f64 / norm;
        out.push(q / norm - 2.0 * s2);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// An Ornstein–Uhlenbeck series of unit variance and correlation time
    /// `tau` samples: x_{n+1} = φ x_n + √(1 − φ²) ξ, φ = e^{−1/τ}; its
    /// autocorrelation is exactly φ^t = e^{−t/τ}.
    fn ou(rng: &mut Xoshiro256PlusPlus, n: usize, tau: f64) -> impl Iterator<Item = f64> + '_ {
        let phi = (-1.0 / tau).exp();
        let s = (1.0 - phi * phi).sqrt();
        let mut x: f64 = StandardNormal.sample(rng);
        (0..n).map(move |_| {
            let v = x;
            x = phi * x + s * Distribution::<f64>::sample(&StandardNormal, rng);
            v
        })
    }

    /// Each lag's channel sum is the plain `Iterator::sum` of its products,
    /// bit for bit, eight lags at a time or one (signed zeros included: all
    /// products −0.0 sum to −0.0 in both).
    #[test]
    fn lag_sums_are_the_plain_sums() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let c = 37;
        let rows: Vec<Vec<f64>> =
            (0..8).map(|_| (0..c).map(|_| Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect()).collect();
        let b: Vec<f64> = (0..c).map(|_| Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
        let plain = |r: &[f64], b: &[f64]| r.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let eight = dots::<8>(std::array::from_fn(|l| &rows[l][..]), &b);
        for l in 0..8 {
            assert_eq!(eight[l].to_bits(), plain(&rows[l], &b).to_bits());
            assert_eq!(dots::<1>([&rows[l][..]], &b)[0].to_bits(), eight[l].to_bits());
        }
        let (z, one) = ([-0.0; 3], [1.0; 3]);
        assert_eq!(dots::<1>([&z[..]], &one)[0].to_bits(), plain(&z, &one).to_bits());
        assert_eq!(dots::<1>([&z[..]], &one)[0].to_bits(), (-0.0f64).to_bits());
    }

    /// Level 0 of the correlator against the direct double sum: lag j of
    /// sample n adds Σ_ch x_{n−j} x_n (in channel order) — the same bits,
    /// through the warm-up (fewer than p samples: lag groups of one) and after.
    #[test]
    fn level_zero_is_the_direct_sum() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let (c, p, n) = (13, 16, 60);
        let xs: Vec<Vec<f64>> =
            (0..n).map(|_| (0..c).map(|_| Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect()).collect();
        let mut m = MultiTau::new(c, p, 2, 3);
        xs.iter().for_each(|x| m.push(x));
        let got = m.result();
        for j in 0..p {
            let (mut sum, mut cnt) = (0.0, 0u64);
            for i in j..n {
                sum += xs[i - j].iter().zip(&xs[i]).map(|(a, b)| a * b).sum::<f64>();
                cnt += 1;
            }
            let want = sum / (cnt as f64 * c as f64);
            assert_eq!(got[j].0, j as u64);
            assert_eq!(got[j].1.to_bits(), want.to_bits(), "lag {j}");
        }
    }

    /// A white-noise flux, as the random stress of DPD: J_n = −γ v_n +
    /// σ ξ_n/√Δt drives v_{n+1} = v_n + Δt J_n (γ = 1, σ² = 2, Δt = 0.01).
    /// Σ J Δt = v_N − v_0 stays bounded, so the Green–Kubo integral of ⟨JJ⟩
    /// is exactly 0: the lag-0 term Δt C(0)/2 ≈ σ²/2 = 1 (white, ∝ 1/Δt in
    /// C(0)) must be cancelled by the negative tail of the cross-correlation
    /// ⟨ξ(0) v(t)⟩. Sampled every step through the correlator and the
    /// trapezoid, 16 series of 2·10⁵ steps: the integral to 10/γ is 0 within
    /// 4 standard errors plus 0.01 (multiple-tau averaging of the tail,
    /// (b/τ)²/12 with b ≤ 64 steps, τ = 100, on a tail of weight 1, beyond
    /// lag 64); the lag-0 term alone is 1 within 2 %.
    #[test]
    fn white_noise_flux_integrates_to_its_einstein_value() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
        let (gamma, sigma, dt): (f64, f64, f64) = (1.0, 2f64.sqrt(), 0.01);
        let mut ints = Vec::new();
        let mut lag0 = Vec::new();
        for _ in 0..16 {
            let mut c = MultiTau::new(1, 16, 2, 8);
            let mut v: f64 = StandardNormal.sample(&mut rng);
            for _ in 0..200_000 {
                let xi: f64 = StandardNormal.sample(&mut rng);
                let j = -gamma * v + sigma * xi / dt.sqrt();
                c.push(&[j]);
                v += dt * j;
            }
            let r: Vec<(u64, f64)> = c.result().into_iter().filter(|x| x.0 <= 1000).collect();
            let t: Vec<f64> = r.iter().map(|x| x.0 as f64 * dt).collect();
            let cv: Vec<f64> = r.iter().map(|x| x.1).collect();
            ints.push(*running_integral(&t, &cv).last().unwrap());
            lag0.push(0.5 * dt * cv[0]);
        }
        let n = ints.len() as f64;
        let m = ints.iter().sum::<f64>() / n;
        let se = (ints.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
        eprintln!("white-noise flux: GK integral {m:.4} ± {se:.4}, lag-0 term {:.4}", lag0.iter().sum::<f64>() / n);
        assert!(m.abs() < 4.0 * se + 0.01, "GK integral {m} ± {se}");
        let l0 = lag0.iter().sum::<f64>() / n;
        assert!((l0 - 1.0).abs() < 0.02, "lag-0 term {l0}");
    }

    /// Sixteen independent OU series (τ = 20 samples, 8·10⁵ samples each)
    /// through the correlator (p = 16, m = 2, 12 levels): at every lag up to
    /// 4τ the mean over series is e^{−t/τ} within 4 standard errors of that
    /// mean (from the scatter of the series) plus the block-averaging bias
    /// bound (b/τ)²/12·e^{−t/τ} + 1e-3 (module doc). The Green–Kubo running
    /// integral to 10τ is τ (the exact integral; the trapezoid on the grid is
    /// within 0.5 %) within 4 standard errors plus that bound.
    #[test]
    fn ornstein_uhlenbeck_through_the_correlator_and_the_integral() {
        let tau = 20.0;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
        let (mut curves, mut integrals) = (Vec::new(), Vec::new());
        for _ in 0..16 {
            let mut c = MultiTau::new(1, 16, 2, 12);
            for v in ou(&mut rng, 800_000, tau) {
                c.push(&[v]);
            }
            let r = c.result();
            let t: Vec<f64> = r.iter().map(|x| x.0 as f64).collect();
            let y: Vec<f64> = r.iter().map(|x| x.1).collect();
            let gk = running_integral(&t, &y);
            let k10 = t.iter().position(|&s| s >= 10.0 * tau).expect("window past 10 τ");
            integrals.push(gk[k10]);
            curves.push(r);
        }
        let n = curves.len() as f64;
        let mean_se = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / n;
            (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt())
        };
        for (k, &(lag, _)) in curves[0].iter().enumerate() {
            let t = lag as f64;
            if t > 4.0 * tau {
                break;
            }
            let (m, se) = mean_se(&curves.iter().map(|c| c[k].1).collect::<Vec<_>>());
            let level = (lag as f64 / 16.0).log2().ceil().max(0.0);
            let block = 2f64.powf(level);
            let exact = (-t / tau).exp();
            let bias = (block / tau).powi(2) / 12.0 * exact + 1e-3;
            assert!((m - exact).abs() < 4.0 * se + bias, "lag {lag}: {m:.5} ± {se:.5}, exact {exact:.5}");
        }
        let (m, se) = mean_se(&integrals);
        eprintln!("GK integral to 10 τ: {m:.4} ± {se:.4} (exact {tau})");
        assert!((m - tau).abs() < 4.0 * se + 0.005 * tau, "integral {m} ± {se}");
    }

    /// Several channels are averaged: two channels holding x and 3x give the
    /// mean of ⟨x x⟩ and ⟨9 x x⟩, and lag 0 is the mean square exactly.
    #[test]
    fn channels_are_averaged() {
        let mut c = MultiTau::new(2, 8, 2, 3);
        let xs = [1.0, -2.0, 0.5, 3.0];
        for &x in &xs {
            c.push(&[x, 3.0 * x]);
        }
        let r = c.result();
        let ms: f64 = xs.iter().map(|x| x * x).sum::<f64>() / 4.0;
        assert_eq!(r[0].0, 0);
        ::approx::assert_relative_eq!(r[0].1, 5.0 * ms, max_relative = 1e-14);
        // Lag 1: (1·−2 + −2·0.5 + 0.5·3)/3, times (1 + 9)/2.
        ::approx::assert_relative_eq!(r[1].1, 5.0 * (-2.0 - 1.0 + 1.5) / 3.0, max_relative = 1e-14);
    }

    /// Cross-correlation: b = x shifted by 3 samples gives ⟨x(0) b(t)⟩
    /// peaked at lag 3 with the mean square, and ⟨a(0) b(t)⟩ against the
    /// direct sum at lags 0 … 7 (level 0, exact).
    #[test]
    fn cross_correlation_is_one_sided() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
        let x: Vec<f64> = (0..2000).map(|_| StandardNormal.sample(&mut rng)).collect();
        let y: Vec<f64> = (0..2000).map(|k| if k >= 3 { x[k - 3] } else { 0.0 }).collect();
        let mut c = MultiTau::new(1, 8, 2, 4);
        for k in 0..2000 {
            c.push_pair(&[x[k]], &[y[k]]);
        }
        let r = c.result();
        for (lag, v) in r.iter().take(8) {
            let n = *lag as usize;
            let direct: f64 = (0..2000 - n).map(|k| x[k] * y[k + n]).sum::<f64>() / (2000 - n) as f64;
            ::approx::assert_relative_eq!(*v, direct, max_relative = 1e-12, epsilon = 1e-14);
        }
        assert!(r[3].1 > 0.9 && r[1].1.abs() < 0.1, "{:?}", &r[..5]);
    }

    /// The FFT MSD equals the direct double sum, is exact for ballistic
    /// motion (v² n²), and grows as 2·D·n for a random walk with step
    /// variance 2D: 64 walkers × 3 axes × 4096 steps, MSD(n)/n within 4
    /// standard errors (walker scatter) of 2D for n ≤ 256.
    #[test]
    fn msd_of_ballistic_and_diffusive_trajectories() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let x: Vec<f64> = (0..300).map(|_| StandardNormal.sample(&mut rng)).collect();
        let m = msd_fft(&x);
        for n in [0usize, 1, 7, 150, 299] {
            let direct: f64 = (0..300 - n).map(|k| (x[k + n] - x[k]).powi(2)).sum::<f64>() / (300 - n) as f64;
            ::approx::assert_relative_eq!(m[n], direct, max_relative = 1e-9, epsilon = 1e-12);
        }
        let v = 0.37;
        let ball: Vec<f64> = (0..1000).map(|k| 5.0 + v * k as f64).collect();
        for (n, &m) in msd_fft(&ball).iter().enumerate().step_by(37) {
            ::approx::assert_relative_eq!(m, (v * n as f64).powi(2), max_relative = 1e-8, epsilon = 1e-8);
        }
        let d: f64 = 0.53;
        let step = (2.0f64 * d).sqrt();
        let mut per_walker: Vec<Vec<f64>> = Vec::new();
        for _ in 0..64 {
            let mut sum = vec![0.0; 4096];
            for _ in 0..3 {
                let mut pos = 0.0;
                let walk: Vec<f64> = (0..4096)
                    .map(|_| {
                        pos += step * Distribution::<f64>::sample(&StandardNormal, &mut rng);
                        pos
                    })
                    .collect();
                for (s, v) in sum.iter_mut().zip(msd_fft(&walk)) {
                    *s += v / 3.0;
                }
            }
            per_walker.push(sum);
        }
        for n in [1usize, 4, 16, 64, 256] {
            let vals: Vec<f64> = per_walker.iter().map(|w| w[n] / n as f64).collect();
            let mean = vals.iter().sum::<f64>() / 64.0;
            let se = (vals.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 63.0 / 64.0).sqrt();
            assert!((mean - 2.0 * d).abs() < 4.0 * se, "n {n}: MSD/n {mean:.4} ± {se:.4}, want {}", 2.0 * d);
        }
    }
}
