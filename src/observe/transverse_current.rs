//! Shear viscosity from the decay of transverse momentum fluctuations
//! (`kind = "transverse-current"`), an equilibrium estimate that needs no
//! stress tensor: it checks the Green–Kubo stress sum, every part of it,
//! independently.
//!
//! # The method (Hansen & McDonald, *Theory of Simple Liquids*, 4th ed.,
//! §8.3–8.4; Palmer, Phys. Rev. E 49, 359 (1994); Hess, J. Chem. Phys. 116,
//! 209 (2002))
//! The transverse current of wave vector k = k ê_α, velocity component
//! β ⊥ α, is j_β(k, t) = Σ_i m_i v_iβ e^{−i k x_iα}. Linearised
//! hydrodynamics gives ∂_t j_β = −(η/ρ) k² j_β, so its autocorrelation
//! C⊥(k, t) = ⟨j_β(k, t) j_β(k, 0)*⟩ decays as C⊥(k, 0) e^{−ν k² t}, ν = η/ρ
//! with ρ the mass density (C⊥(k, 0) = Σ m_i kT by equipartition). At finite k
//! the decay is that of a wave-vector-dependent η(k), which falls with k (the
//! stress relaxes over a finite time and range); η = lim_{k→0} η(k).
//!
//! # What is computed
//! The wave numbers k_n = 2πn/L along each box axis, n = 1 … `modes` (axes of
//! equal edge share a k and are averaged), both transverse components, real
//! and imaginary parts, all correlated by the multiple-tau correlator per
//! segment. Per k, on the segments' mean Ĉ(t) = C⊥(t)/C⊥(0):
//! * η(k) from the exact zero-frequency relation of the memory equation
//!   ∂_t C⊥(k, t) = −(k²/ρ) ∫₀^t G(k, t − s) C⊥(k, s) ds (Hansen & McDonald
//!   §8.4, eq. 8.4.12 ff.; its Laplace transform at zero frequency):
//!   ∫₀^∞ Ĉ(k, t) dt = ρ/(k² η(k)), η(k) = ∫₀^∞ G(k, t) dt. The decay of Ĉ is
//!   not one exponential in DPD (the stress has memory: a rate fitted to
//!   ln Ĉ rises with the lateness of the fitted lags, by 8 % between
//!   Ĉ ≈ 0.9 and Ĉ ≈ 0.3 at k = 2π/8 in the standard fluid), so a fitted
//!   rate depends on where it is fitted; the integral does not;
//! * the integral: exact for an exponential between neighbouring lags
//!   (h (c₁ − c₂)/ln(c₁/c₂), the trapezoid where c₁ = c₂), from t = 0 to the
//!   last lag t_c before Ĉ first falls below CUT, plus the tail past t_c,
//!   A e^{−λ_L t_c}/λ_L, from the weighted least-squares line of ln Ĉ (weights
//!   Ĉ², the noise of Ĉ being about the same at every lag) on the lags where
//!   TAIL_HIGH ≥ Ĉ ≥ CUT before that fall;
//! * `rate` = 1/∫Ĉ dt, the mean decay rate, so that η(k) = ρ λ(k)/k² as for
//!   an exponential; `fit_from`/`fit_to` the lags of the tail's line,
//!   `integral_to` = t_c and `tail_fraction` the tail's share of the integral;
//! * η: the k → 0 limit of the Lorentzian η(k) = η₀/(1 + a k²), i.e. the
//!   least-squares line of 1/η(k) against k² through the computed modes
//!   (with one mode, its η(k) itself).
//!
//! Every error is the jackknife over segments: the whole estimate (the
//! normalisation, the integral, the tail's line, the extrapolation) redone
//! with each segment left out, σ² = (K−1)/K Σ (θ_j − θ̄)², on the lags (t_c
//! and the tail's) chosen once on all segments.

use super::ObserveContext;
use super::common::{Estimate, Results, Segments, Series, TAU_M, TAU_P, clip, multitau_levels, window_lags};
use super::plan::{PlanInput, mb};
use crate::case::ObserveSpec;
use crate::correlator::MultiTau;
use crate::sim::Frame;
use serde::{Deserialize, Serialize};

/// The integral of Ĉ runs to where Ĉ first falls below CUT; its tail's rate
/// is fitted on TAIL_HIGH ≥ Ĉ ≥ CUT (module doc).
pub(crate) const CUT: f64 = 0.2;
pub(crate) const TAIL_HIGH: f64 = 0.5;

/// One wave vector's result in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ModeResult {
    /// |k| = 2πn/L.
    pub k: f64,
    /// n and the axes it runs along ("x", "xyz", …).
    pub n: u64,
    pub axes: String,
    /// λ(k) = 1/∫₀^∞ Ĉ dt, the mean decay rate of Ĉ, and its error (null, as
    /// the fields below, when Ĉ does not fall below CUT in the window).
    pub rate: f64,
    pub rate_stderr: f64,
    /// η(k) = ρλ/k².
    pub viscosity: f64,
    pub viscosity_stderr: f64,
    /// The lags the tail's rate was fitted on.
    pub fit_from: f64,
    pub fit_to: f64,
    /// t_c, where the integral over the lags stops and the tail starts.
    pub integral_to: f64,
    /// The tail's share of ∫Ĉ dt.
    pub tail_fraction: f64,
}

/// `observables.transverse_current`.
#[derive(Clone, Debug, Serialize)]
pub struct TransverseCurrentResult {
    /// η = lim_{k→0} η(k) (Lorentzian through the modes) and its error.
    pub viscosity: Estimate,
    /// How η was had: "lorentzian k → 0 over N modes", or "none: the one
    /// fitted mode, k = …".
    pub extrapolation: String,
    /// ρ, the mass density of the counted particles.
    pub mass_density: f64,
    /// Every wave vector, in the order of the CSV's `acf_<q>` columns.
    pub modes: Vec<ModeResult>,
    pub segments: usize,
}

/// A wave vector group: the axes of one edge length and n.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Mode {
    axes: Vec<usize>,
    n: u64,
    k: f64,
}

#[derive(Serialize, Deserialize)]
pub(super) struct TransverseCurrent {
    seg: Segments,
    every: u64,
    window: u64,
    levels: usize,
    dim: usize,
    modes: Vec<Mode>,
    /// 2π/L per axis.
    k1: Vec<f64>,
    /// Tag-order indices of the counted particles and their masses.
    members: Vec<usize>,
    mass: Vec<f64>,
    mass_density: f64,
    cur: Option<(u64, Vec<MultiTau>)>,
    /// Per finished segment, per mode: (lag in samples, C⊥).
    done: Vec<Vec<Vec<(u64, f64)>>>,
}

/// The wave-vector groups of a box: axes of equal edge together, n = 1 … modes.
fn modes_of(edges: &[f64], dim: usize, modes: u64) -> Vec<Mode> {
    let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
    for (a, &l) in edges.iter().enumerate().take(dim) {
        match groups.iter_mut().find(|g| (g.0 - l).abs() <= 1e-12 * l) {
            Some(g) => g.1.push(a),
            None => groups.push((l, vec![a])),
        }
    }
    groups.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut out = Vec::new();
    for (l, axes) in groups {
        for n in 1..=modes {
            out.push(Mode { axes: axes.clone(), n, k: 2.0 * std::f64::consts::PI * n as f64 / l });
        }
    }
    out.sort_by(|a, b| a.k.total_cmp(&b.k));
    out
}

impl TransverseCurrent {
    pub(super) fn new(spec: &ObserveSpec, modes: u64, ctx: &ObserveContext) -> Self {
        let window = window_lags(spec, ctx.dt);
        let members: Vec<usize> = ctx.members.iter().flatten().copied().collect();
        let mass: Vec<f64> = members.iter().map(|&i| ctx.mass[i]).collect();
        let volume: f64 = ctx.edges.iter().take(ctx.dim).product();
        TransverseCurrent {
            seg: ctx.segments(spec.segments()),
            every: spec.every(),
            window,
            levels: multitau_levels(window),
            dim: ctx.dim,
            modes: modes_of(&ctx.edges, ctx.dim, modes),
            k1: ctx.edges.iter().take(ctx.dim).map(|l| 2.0 * std::f64::consts::PI / l).collect(),
            mass_density: mass.iter().sum::<f64>() / volume,
            members,
            mass,
            cur: None,
            done: Vec::new(),
        }
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    fn channels(&self, m: &Mode) -> usize {
        channels(m, self.dim)
    }

    pub(super) fn sample(&mut self, step: u64, f: &Frame) {
        let Some((k, _)) = self.seg.locate(step) else { return };
        if self.cur.as_ref().is_some_and(|c| c.0 != k) {
            self.close();
        }
        let levels = self.levels;
        if self.cur.is_none() {
            let c = self.modes.iter().map(|m| MultiTau::new(self.channels(m), TAU_P, TAU_M, levels)).collect();
            self.cur = Some((k, c));
        }
        let d = self.dim;
        let mut sums: Vec<Vec<f64>> = self.modes.iter().map(|m| vec![0.0; self.channels(m)]).collect();
        for (&i, &m) in self.members.iter().zip(&self.mass) {
            let x = &f.positions[i * d..(i + 1) * d];
            let v = &f.velocities[i * d..(i + 1) * d];
            for (q, mode) in self.modes.iter().enumerate() {
                let mut c = 0;
                for &a in &mode.axes {
                    // e^{−i k x}: (cos kx, −sin kx).
                    let (s, co) = (self.k1[a] * mode.n as f64 * x[a]).sin_cos();
                    for (b, &vb) in v.iter().enumerate() {
                        if b == a {
                            continue;
                        }
                        sums[q][c] += m * vb * co;
                        sums[q][c + 1] -= m * vb * s;
                        c += 2;
                    }
                }
            }
        }
        if let Some(cur) = self.cur.as_mut() {
            for (c, s) in cur.1.iter_mut().zip(&sums) {
                c.push(s);
            }
        }
        if step + self.every > self.seg.start + (k + 1) * self.seg.len {
            self.close();
        }
    }

    fn close(&mut self) {
        if let Some((_, c)) = self.cur.take() {
            self.done.push(c.into_iter().map(|m| clip(m.result(), self.window)).collect());
        }
    }

    pub(super) fn finish(&mut self, ctx: &ObserveContext, res: &mut Results) {
        self.cur = None;
        let kseg = self.done.len();
        if kseg < 2 {
            res.warnings.push(format!(
                "transverse-current: {kseg} complete segment(s) sampled; at least 2 are needed for an error"
            ));
            return;
        }
        let dts = ctx.dt * self.every as f64;
        let t: Vec<f64> = self.done[0][0].iter().map(|r| r.0 as f64 * dts).collect();
        let rows = |q: usize, skip: Option<usize>| -> Vec<&Vec<(u64, f64)>> {
            self.done.iter().enumerate().filter(|(s, _)| Some(*s) != skip).map(|(_, seg)| &seg[q]).collect()
        };
        // The lags each mode's integral uses, from the full data; then the
        // full estimate and the K leave-one-out ones on them.
        let full_means: Vec<Vec<f64>> =
            (0..self.modes.len()).map(|q| normalised_mean(&rows(q, None), t.len())).collect();
        let ranges: Vec<Option<Range>> = full_means.iter().map(|c| range_of(&t, c)).collect();
        let estimate = |skip: Option<usize>| -> (Vec<Option<Fit>>, Option<f64>) {
            let fits: Vec<Option<Fit>> = (0..self.modes.len())
                .map(|q| {
                    let c = normalised_mean(&rows(q, skip), t.len());
                    ranges[q].as_ref().and_then(|r| integral_on(&t, &c, r)).map(|mut f| {
                        f.eta = self.mass_density * f.rate / (self.modes[q].k * self.modes[q].k);
                        f
                    })
                })
                .collect();
            let eta0 = extrapolate(&self.modes, &fits);
            (fits, eta0)
        };
        let (full, eta0) = estimate(None);
        let jack: Vec<(Vec<Option<Fit>>, Option<f64>)> = (0..kseg).map(|s| estimate(Some(s))).collect();
        let jk_err = |vals: Vec<Option<f64>>| -> f64 {
            let v: Vec<f64> = vals.into_iter().flatten().collect();
            if v.len() < kseg {
                return f64::NAN;
            }
            let n = v.len() as f64;
            let m = v.iter().sum::<f64>() / n;
            ((n - 1.0) / n * v.iter().map(|x| (x - m).powi(2)).sum::<f64>()).sqrt()
        };
        let mut modes = Vec::new();
        let mut cols = vec![("time".to_string(), t.clone())];
        for (q, mode) in self.modes.iter().enumerate() {
            let per_seg: Vec<Vec<f64>> = self.done.iter().map(|seg| normalised_mean(&[&seg[q]], t.len())).collect();
            let (c, c_se) = super::common::seg_stats(&per_seg);
            cols.push((format!("acf_{}", q + 1), c));
            cols.push((format!("acf_{}_stderr", q + 1), c_se));
            let axes: String = mode.axes.iter().map(|&a| ["x", "y", "z"][a]).collect();
            let pick = |g: fn(&Fit) -> f64| full[q].as_ref().map_or(f64::NAN, g);
            let err = |g: fn(&Fit) -> f64| {
                if full[q].is_none() {
                    return f64::NAN;
                }
                jk_err(jack.iter().map(|j| j.0[q].as_ref().map(g)).collect())
            };
            modes.push(ModeResult {
                k: mode.k,
                n: mode.n,
                axes: axes.clone(),
                rate: pick(|f| f.rate),
                rate_stderr: err(|f| f.rate),
                viscosity: pick(|f| f.eta),
                viscosity_stderr: err(|f| f.eta),
                fit_from: pick(|f| f.from),
                fit_to: pick(|f| f.to),
                integral_to: pick(|f| f.integral_to),
                tail_fraction: pick(|f| f.tail),
            });
            if full[q].is_none() {
                let c = &full_means[q];
                let reach = t.last().copied().unwrap_or(0.0);
                // How long Ĉ would take to reach CUT at the rate it has so far.
                let hint = log_fit(&t, c, 1.0, f64::NEG_INFINITY)
                    .filter(|f| f.rate > 0.0)
                    .map(|f| {
                        format!(
                            "; at the rate seen so far ({:.3}) that needs a window of ≈ {:.3}",
                            f.rate,
                            1.2 * (1.0 / CUT).ln() / f.rate
                        )
                    })
                    .unwrap_or_default();
                res.warnings.push(format!(
                    "transverse-current: k = {:.4} (n = {} along {axes}): Ĉ(t) does not fall below {CUT} within the window {reach} (with at least 3 lags on {TAIL_HIGH} ≥ Ĉ ≥ {CUT} for its tail){hint}; its rate and viscosity are null",
                    mode.k,
                    mode.n,
                ));
            }
        }
        let fitted = full.iter().filter(|f| f.is_some()).count();
        if let Some(eta) = eta0 {
            let err = jk_err(jack.iter().map(|j| j.1).collect());
            let extrapolation = match full.iter().zip(&self.modes).find(|(f, _)| f.is_some()) {
                Some((_, m)) if fitted == 1 => format!("none: the one fitted mode, k = {:.4}", m.k),
                _ => format!("lorentzian k → 0 over {fitted} modes"),
            };
            let out = TransverseCurrentResult {
                viscosity: Estimate { value: eta, stderr: err },
                extrapolation,
                mass_density: self.mass_density,
                modes,
                segments: kseg,
            };
            if let Ok(v) = serde_json::to_value(&out) {
                res.extra.insert("transverse_current".into(), v);
            }
        } else {
            res.warnings.push("transverse-current: no wave vector could be fitted; no viscosity".into());
        }
        res.series.push(Series { name: "transverse_current".into(), columns: cols });
    }
}

/// Channels of a mode: per axis α of the group, per β ≠ α, re and im.
fn channels(m: &Mode, dim: usize) -> usize {
    m.axes.len() * (dim - 1) * 2
}

/// One mode's integral estimate: λ = 1/∫Ĉ, the tail's fitted lags, t_c,
/// the tail's share, and η(k) (filled in by the caller).
#[derive(Clone, Copy, Debug)]
struct Fit {
    rate: f64,
    from: f64,
    to: f64,
    integral_to: f64,
    tail: f64,
    eta: f64,
}

/// The mean over `rows` (segments) of C⊥ on the first `n` lags, over its lag-0 value.
fn normalised_mean(rows: &[&Vec<(u64, f64)>], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n];
    for r in rows {
        for (a, b) in c.iter_mut().zip(r.iter()) {
            *a += b.1;
        }
    }
    let c0 = c.first().copied().unwrap_or(0.0);
    if c0 > 0.0 {
        c.iter_mut().for_each(|x| *x /= c0);
    }
    c
}

/// A line through ln Ĉ: its rate (minus the slope), intercept and lags.
#[derive(Clone, Copy, Debug)]
struct LogLine {
    rate: f64,
    intercept: f64,
    from: f64,
    to: f64,
}

/// The lags where high ≥ Ĉ ≥ low, before Ĉ first falls below `low` (all
/// lags if it never does).
fn lags_between(c: &[f64], high: f64, low: f64) -> Vec<usize> {
    let end = c.iter().position(|&x| x < low).unwrap_or(c.len());
    (0..end).filter(|&i| c[i] <= high && c[i] >= low && c[i] > 0.0).collect()
}

/// The weighted (Ĉ²) least-squares line of ln Ĉ on the lags `idx`; `None`
/// with fewer than 3 lags or a non-positive Ĉ among them.
fn line(t: &[f64], c: &[f64], idx: &[usize]) -> Option<LogLine> {
    if idx.len() < 3 || idx.iter().any(|&i| c[i] <= 0.0) {
        return None;
    }
    let pts: Vec<(f64, f64, f64)> = idx.iter().map(|&i| (t[i], c[i].ln(), c[i] * c[i])).collect();
    let sw: f64 = pts.iter().map(|p| p.2).sum();
    let mx = pts.iter().map(|p| p.2 * p.0).sum::<f64>() / sw;
    let my = pts.iter().map(|p| p.2 * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts.iter().map(|p| p.2 * (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| p.2 * (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| {
        let slope = sxy / sxx;
        LogLine { rate: -slope, intercept: my - slope * mx, from: pts[0].0, to: pts[pts.len() - 1].0 }
    })
}

/// The line of ln Ĉ on the lags where high ≥ Ĉ ≥ low (see [`lags_between`]).
fn log_fit(t: &[f64], c: &[f64], high: f64, low: f64) -> Option<LogLine> {
    line(t, c, &lags_between(c, high, low))
}

/// The lags an integral uses, chosen once on the full data: the jackknife's
/// leave-one-out estimates reuse them, so that each is a smooth function
/// of its data (a range re-chosen per sample, where a noisy Ĉ first
/// crosses CUT, is not, and the jackknife then misses that part of the
/// error: over 9 seeds of the standard fluid χ² 20.5/8 at k = 4π/8).
#[derive(Clone, Debug)]
struct Range {
    /// t_c's index, the last lag before Ĉ first falls below CUT.
    last: usize,
    /// The tail line's lags.
    tail: Vec<usize>,
}

/// The full data's range (module doc); `None` if Ĉ does not fall below CUT
/// in the window, or the late lags do not give a positive rate.
fn range_of(t: &[f64], c: &[f64]) -> Option<Range> {
    let end = c.iter().position(|&x| x < CUT)?;
    let tail = lags_between(c, TAIL_HIGH, CUT);
    line(t, c, &tail).filter(|l| l.rate > 0.0)?;
    Some(Range { last: end.checked_sub(1)?, tail })
}

/// ∫₀^∞ Ĉ dt (module doc) on a range: the lags to t_c, exact for an
/// exponential between neighbours (the trapezoid where a value is not
/// positive), plus the exponential tail past t_c at the rate of the tail's
/// lags. `None` if those lags give no positive rate.
fn integral_on(t: &[f64], c: &[f64], r: &Range) -> Option<Fit> {
    let l = line(t, c, &r.tail).filter(|l| l.rate > 0.0)?;
    let e = r.last;
    let mut body = 0.0;
    for i in 0..e {
        let (h, c1, c2) = (t[i + 1] - t[i], c[i], c[i + 1]);
        let log_exact = c1 > 0.0 && c2 > 0.0 && (c1 - c2).abs() > 1e-12 * c1;
        body += if log_exact { h * (c1 - c2) / (c1 / c2).ln() } else { 0.5 * h * (c1 + c2) };
    }
    let tail = (l.intercept - l.rate * t[e]).exp() / l.rate;
    let total = body + tail;
    Some(Fit { rate: 1.0 / total, from: l.from, to: l.to, integral_to: t[e], tail: tail / total, eta: f64::NAN })
}

/// ∫₀^∞ Ĉ dt on the range `c` itself gives.
#[cfg(test)]
fn integral(t: &[f64], c: &[f64]) -> Option<Fit> {
    integral_on(t, c, &range_of(t, c)?)
}

/// η₀ from the modes' η(k): the line 1/η = (1 + a k²)/η₀ through the fitted
/// modes by least squares in k² (one mode: its η). `None` without a fit or
/// with a non-positive intercept.
fn extrapolate(modes: &[Mode], fits: &[Option<Fit>]) -> Option<f64> {
    let pts: Vec<(f64, f64)> =
        modes.iter().zip(fits).filter_map(|(m, f)| f.map(|f| (m.k * m.k, 1.0 / f.eta))).collect();
    match pts.len() {
        0 => None,
        1 => Some(1.0 / pts[0].1),
        _ => {
            let slope = crate::stats::ls_slope(&pts);
            let n = pts.len() as f64;
            let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
            let intercept = my - slope * mx;
            (intercept > 0.0).then(|| 1.0 / intercept)
        }
    }
}

/// The plan's note on which modes the window can fit: mode k decays in
/// τ_k = ρ/(ηk²) ([`super::plan::ShearScale`]), so Ĉ falls below CUT at
/// about ln(1/CUT) τ_k = 1.6 τ_k if it decays as one exponential, later as
/// it does (the stress's memory slows the late decay; at L = 16 the k = 2π/16
/// mode of the standard fluid, τ_k ≈ 25, needed a window of ≈ 48). A mode
/// whose 1.6 τ_k passes the window is named: it will not be fitted.
fn reach(m: &[Mode], p: &PlanInput) -> String {
    let Some(sh) = &p.shear else { return String::new() };
    let times: Vec<String> = m.iter().map(|m| format!("{:.2}", sh.time(m.k))).collect();
    let mut s = format!(
        "; their decay times rho / (eta k^2) = {} (eta ≈ {:.4} from {}): a mode is fitted once C falls below {CUT}, at about 1.6 to 2 of its decay times",
        times.join(", "),
        sh.eta,
        sh.source
    );
    let lost: Vec<String> =
        m.iter().filter(|m| (1.0 / CUT).ln() * sh.time(m.k) > p.window).map(|m| format!("{:.3}", m.k)).collect();
    if !lost.is_empty() {
        s += &format!(
            "  <- window {} too short for k = {}: not fitted (lengthen the window to about 2 decay times)",
            p.window,
            lost.join(", ")
        );
    }
    s
}

/// Its `fluctus check` line (after the window) and the numbers it holds.
pub(super) fn plan(modes: u64, p: &PlanInput) -> (String, f64) {
    let m = modes_of(&p.edges, p.d, modes);
    let channels: usize = m.iter().map(|m| channels(m, p.d)).sum();
    let ks: Vec<String> = m.iter().map(|m| format!("{:.3}", m.k)).collect();
    let numbers = (channels * p.levels * (TAU_P + 3)) as f64;
    let mut text = format!(
        " (multiple-tau, {} levels of {TAU_P}, lags to {}); {} wave vectors, k = {}; {channels} current channels, ≈ {:.2} MB",
        p.levels,
        p.reach,
        m.len(),
        ks.join(", "),
        mb(numbers)
    );
    text += &reach(&m, p);
    (text, numbers)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cubic box gives one group per n, sorted by k; a box with one
    /// longer edge puts that axis's modes first (an equal k of another
    /// group stays its own mode, after it).
    #[test]
    fn wave_vectors_of_a_box() {
        let m = modes_of(&[8.0, 8.0, 8.0], 3, 2);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].axes, vec![0, 1, 2]);
        ::approx::assert_relative_eq!(m[1].k, 2.0 * std::f64::consts::PI / 4.0, max_relative = 1e-15);
        let m = modes_of(&[8.0, 8.0, 16.0], 3, 2);
        assert_eq!(
            m.iter().map(|m| (m.axes.clone(), m.n)).collect::<Vec<_>>(),
            vec![(vec![2], 1), (vec![2], 2), (vec![0, 1], 1), (vec![0, 1], 2)]
        );
    }

    /// A multiple-tau-like grid: 32 lags of 0.05, then 16 per level at
    /// twice the spacing, to t ≈ 51.
    fn grid() -> Vec<f64> {
        let mut t: Vec<f64> = (0..32).map(|i| 0.05 * i as f64).collect();
        let (mut h, mut x) = (0.05, 31.0 * 0.05);
        while x < 30.0 {
            h *= 2.0;
            for _ in 0..16 {
                x += h;
                t.push(x);
            }
        }
        t
    }

    /// An exact e^{−λt} on a multiple-tau grid: ∫Ĉ = 1/λ to rounding (the
    /// rule is exact for an exponential between lags and in the tail).
    #[test]
    fn the_integral_of_an_exponential() {
        let t = grid();
        let c: Vec<f64> = t.iter().map(|&t| (-0.7 * t).exp()).collect();
        let f = integral(&t, &c).expect("an integral");
        ::approx::assert_relative_eq!(f.rate, 0.7, max_relative = 1e-12);
        assert!((-0.7 * f.integral_to).exp() >= CUT && (-0.7 * f.to).exp() >= CUT && f.from < f.to);
        ::approx::assert_relative_eq!(f.tail, (-0.7 * f.integral_to).exp(), max_relative = 1e-9);
        // Never below CUT: no integral.
        let flat: Vec<f64> = t.iter().map(|_| 0.5).collect();
        assert!(integral(&t, &flat).is_none());
    }

    /// A transverse current with a Maxwell memory G(t) = (η/τ) e^{−t/τ}:
    /// Ĉ(s) = (1 + sτ)/(τs² + s + a), a = k²η/ρ, two exponentials (the fast
    /// one's amplitude negative: Ĉ starts flat, as a current with memory
    /// does). Exact ∫Ĉ = 1/a. With a = 0.17, τ = 0.5 (about the standard
    /// DPD fluid at k = 2π/8) the rule gives 1/a within 1.7·10⁻⁵ (what is
    /// left of the fast part in the tail's line; bound 5·10⁻⁵), where a rate fitted on
    /// 0.75 ≥ Ĉ ≥ 0.25 would be 10 % high.
    #[test]
    fn the_integral_of_a_current_with_memory() {
        let (a, tau) = (0.17_f64, 0.5_f64);
        let d = (1.0 - 4.0 * a * tau).sqrt();
        let (s1, s2) = ((-1.0 + d) / (2.0 * tau), (-1.0 - d) / (2.0 * tau));
        let (a1, a2) = ((1.0 + s1 * tau) / (tau * (s1 - s2)), (1.0 + s2 * tau) / (tau * (s2 - s1)));
        let t = grid();
        let c: Vec<f64> = t.iter().map(|&t| a1 * (s1 * t).exp() + a2 * (s2 * t).exp()).collect();
        let f = integral(&t, &c).expect("an integral");
        ::approx::assert_relative_eq!(f.rate, a, max_relative = 5e-5);
        let mid = log_fit(&t, &c, 0.75, 0.25).expect("a line");
        assert!(mid.rate / a - 1.0 > 0.09, "the mid-range rate {} against {a}", mid.rate);
    }

    /// η(k) = η₀/(1 + a k²) exactly at three k: η₀ back.
    #[test]
    fn lorentzian_extrapolation() {
        let modes: Vec<Mode> = (1..=3).map(|n| Mode { axes: vec![0], n, k: 0.5 * n as f64 }).collect();
        let fits: Vec<Option<Fit>> = modes
            .iter()
            .map(|m| {
                Some(Fit {
                    rate: 0.0,
                    from: 0.0,
                    to: 0.0,
                    integral_to: 0.0,
                    tail: 0.0,
                    eta: 0.9 / (1.0 + 0.3 * m.k * m.k),
                })
            })
            .collect();
        ::approx::assert_relative_eq!(extrapolate(&modes, &fits).unwrap(), 0.9, max_relative = 1e-12);
    }
}
