//! Observables a case asks for (`[[observe]]`): sampled after every step of
//! the production run, finished into `summary.json` fields and time series.
//! Nothing here runs, and nothing is tallied, unless a case names it: the
//! pressure tensor by part is only summed in the force sweep while the
//! `viscosity` observable is on ([`Engine::observe`]).
//!
//! # Segments and errors
//! The correlation observables (`viscosity`, `vacf`, `msd`) split the
//! production steps into K equal segments (`segments`, default 8). Each
//! segment is correlated on its own (its own correlator, its own time
//! origins), so the K estimates are independent up to the correlation across
//! a segment boundary, which is negligible when a segment is much longer than
//! the correlation time (`window` ≤ half a segment is enforced). Every
//! reported error is the standard error over segments, sd/√K.
//!
//! # The plateau
//! A Green–Kubo integral I(t) = ∫₀^t C is read at the plateau time t*, the
//! lag that balances the two errors of a truncated integral: the rise still
//! to come, b(t) = R − Ī(t) with R the mean of the segment-mean Ī over the
//! second half of the window, weighted by 1/σ² (the plateau, if the window
//! reaches one), and
//! the statistical error σ(t) of Ī(t) over segments, which grows with t.
//! t* minimises b(t)² + σ(t)². The value is Ī(t*), `stderr` is σ(t*), and
//! b(t*) is reported as `tail`. On a reached plateau b is noise and any
//! t* there is as good; if the window ends before the plateau, R is too low
//! and the rise beyond it is missed (the warnings say when |b(t*)| > σ(t*)).
//! The whole running integral is written out for inspection.

use crate::case::{ObserveSpec, ResolvedCase};
use crate::correlator::{MultiTau, msd_fft, running_integral};
use crate::driver::Tensor;
use crate::rdf::Rdf;
use crate::sim::{Engine, Frame};
use crate::stats::{MeanEstimate, block_average, ls_slope};
use crate::system::SimBox;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Points per multiple-tau level and the averaging factor (p/m = 8 keeps
/// the block-averaging bias below 0.2 % at lags ≤ the correlation time;
/// [`crate::correlator`]).
const TAU_P: usize = 16;
const TAU_M: usize = 2;

/// A named table of columns, written as `<name>.csv` and as
/// `/observables/<name>/<column>` in the H5MD file.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub columns: Vec<(String, Vec<f64>)>,
}

impl Series {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find(|c| c.0 == name).map(|c| c.1.as_slice())
    }
}

/// A value with its standard error.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub stderr: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ViscosityResult {
    /// η = V/kT ∫₀^{t*} C(t) dt, total pressure tensor.
    pub value: f64,
    pub stderr: f64,
    pub plateau_time: f64,
    /// The rise of the running integral from t* to 2t* (see the module doc).
    pub tail: f64,
    /// The contribution of each part (kinetic, conservative, dissipative,
    /// random): V/kT ∫₀^{t*} ½[⟨P_p(0)P(t)⟩ + ⟨P(0)P_p(t)⟩] dt; they sum to
    /// the total.
    pub parts: BTreeMap<String, Estimate>,
    /// The kT in V/kT: the mean kinetic temperature of the production run.
    #[serde(rename = "kT")]
    pub kt: f64,
    pub segments: usize,
    /// Each segment's own running integral at t*, in segment order; their
    /// mean is `value` and sd/√K is `stderr`. One stray segment, or a drift
    /// along the run, shows here.
    pub segment_values: Vec<f64>,
    /// Which pressure-tensor components were correlated:
    /// "symmetric-traceless" (central forces) or "off-diagonal" (non-central
    /// SDPD forms; see `shear_components`).
    pub components: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct DiffusionResult {
    /// "vacf" (∫⟨v(0)·v(t)⟩dt / D) or "msd" (slope / 2D).
    pub method: String,
    pub species: String,
    pub value: f64,
    pub stderr: f64,
    /// vacf: the plateau time; msd: the end of the fit.
    pub time: f64,
    /// vacf: the rise of the running integral from t* to 2t*.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tail: Option<f64>,
    /// msd: the start of the fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_from: Option<f64>,
    pub segments: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct ConfigurationalResult {
    /// kT_conf = ⟨Σ|∇U|²⟩ / ⟨Σ∇²U⟩.
    pub mean: f64,
    /// Delta method on block averages of Σ|∇U|² − kT_conf Σ∇²U.
    pub stderr: f64,
    pub samples: usize,
}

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

/// What the observables add to the summary and the outputs.
#[derive(Clone, Debug, Default)]
pub struct Results {
    pub viscosity: Option<ViscosityResult>,
    pub diffusion: Vec<DiffusionResult>,
    pub temperature_configurational: Option<ConfigurationalResult>,
    pub temperature_components: Option<Vec<MeanEstimate>>,
    pub velocity_distribution: Option<VelocityDistributionResult>,
    pub series: Vec<Series>,
    pub warnings: Vec<String>,
}

/// Which production segment a step belongs to.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct Segments {
    start: u64,
    len: u64,
    count: u64,
}

impl Segments {
    /// Segment k holds steps start + k·len + 1 … start + (k+1)·len.
    fn locate(&self, step: u64) -> Option<(u64, u64)> {
        if step <= self.start {
            return None;
        }
        let s = step - self.start - 1;
        let k = s / self.len;
        (k < self.count).then_some((k, s % self.len + 1))
    }
}

/// Mean and standard error over segments, per index.
pub(crate) fn seg_stats(rows: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let k = rows.len();
    let n = rows.iter().map(|r| r.len()).min().unwrap_or(0);
    let mut mean = vec![0.0; n];
    let mut se = vec![f64::NAN; n];
    for j in 0..n {
        let m = rows.iter().map(|r| r[j]).sum::<f64>() / k as f64;
        mean[j] = m;
        if k > 1 {
            let var = rows.iter().map(|r| (r[j] - m).powi(2)).sum::<f64>() / (k as f64 - 1.0);
            se[j] = (var / k as f64).sqrt();
        }
    }
    (mean, se)
}

/// The plateau index (see the module doc) of running integrals, one row per
/// segment on the lag grid `t`, and b(t*). `None` for fewer than 2 lags.
pub(crate) fn plateau(t: &[f64], rows: &[Vec<f64>]) -> Option<(usize, f64)> {
    let (mean, se) = seg_stats(rows);
    let n = mean.len().min(t.len());
    if n < 2 {
        return None;
    }
    // R: the second half of the window, each lag weighted by 1/σ² (the
    // noisiest lags at its end count least); plain mean without errors.
    let half = 0.5 * t[n - 1];
    let (mut sw, mut swx) = (0.0, 0.0);
    for i in (0..n).filter(|&i| t[i] >= half) {
        let w = if se[i].is_finite() && se[i] > 0.0 { 1.0 / (se[i] * se[i]) } else { 1.0 };
        sw += w;
        swx += w * mean[i];
    }
    let r = swx / sw;
    let mut best: Option<(usize, f64, f64)> = None;
    for j in 1..n {
        let b = r - mean[j];
        let s = if se[j].is_finite() { se[j] } else { 0.0 };
        let cost = b * b + s * s;
        if best.is_none_or(|x| cost < x.1) {
            best = Some((j, cost, b));
        }
    }
    best.map(|(j, _, b)| (j, b))
}

fn multitau_levels(window_samples: u64) -> usize {
    let mut levels = 1;
    while ((TAU_P - 1) as u64) * (TAU_M as u64).pow(levels as u32 - 1) < window_samples {
        levels += 1;
    }
    levels
}

/// The lags of a multiple-tau result up to `window` samples.
fn clip(res: Vec<(u64, f64)>, window: u64) -> Vec<(u64, f64)> {
    res.into_iter().filter(|r| r.0 <= window).collect()
}

/// The components whose autocorrelations all equal the transverse momentum
/// flux's, ⟨P_yx(0)P_yx(t)⟩, in an isotropic fluid; `out` gets them.
/// * Central forces (symmetric P): the five independent traceless parts,
///   3-D xy, xz, yz (symmetrised), (xx−yy)/2, (yy−zz)/2; 2-D xy, (xx−yy)/2.
///   With ⟨P°_αβ P°_γδ⟩ = B(δ_αγ δ_βδ + δ_αδ δ_βγ − (2/D) δ_αβ δ_γδ), each
///   has autocorrelation B.
/// * Non-central forces (the `general` and `morris` SDPD forms): P is not
///   symmetric, ⟨P_αβ P_γδ⟩ = A δ_αβ δ_γδ + B δ_αγ δ_βδ + C δ_αδ δ_βγ with
///   B ≠ C, and the transverse momentum g_x(k ŷ) relaxes through P_yx, i.e.
///   B (a diagonal difference would give (B + C)/2). Then the off-diagonal
///   entries, unsymmetrised: 3-D all six, 2-D xy and yx.
fn shear_components(t: &Tensor, dim: usize, central: bool, out: &mut Vec<f64>) {
    out.clear();
    let p = |a: usize, b: usize| t[3 * a + b];
    match (dim, central) {
        (3, true) => out.extend([
            0.5 * (p(0, 1) + p(1, 0)),
            0.5 * (p(0, 2) + p(2, 0)),
            0.5 * (p(1, 2) + p(2, 1)),
            0.5 * (p(0, 0) - p(1, 1)),
            0.5 * (p(1, 1) - p(2, 2)),
        ]),
        (3, false) => out.extend([p(0, 1), p(1, 0), p(0, 2), p(2, 0), p(1, 2), p(2, 1)]),
        (_, true) => out.extend([0.5 * (p(0, 1) + p(1, 0)), 0.5 * (p(0, 0) - p(1, 1))]),
        (_, false) => out.extend([p(0, 1), p(1, 0)]),
    }
}

/// The pressure-tensor parts, in the order of the tally.
pub(crate) const PART_NAMES: [&str; 4] = ["kinetic", "conservative", "dissipative", "random"];

/// Green–Kubo viscosity, per segment.
///
/// The random stress P_R(t) is drawn fresh at step t: it is independent of
/// everything before, so ⟨A(0) P_R(t)⟩ = 0 for every A and every lag t ≥ 1
/// step. The later factor of each correlation therefore leaves it out,
/// C(t) = ⟨P(0) [P − P_R](t)⟩ for t ≥ 1, which is unbiased and removes the
/// white noise, the largest term of ⟨P²⟩ at small Δt, from that factor's
/// variance; lag 0 keeps the full ⟨P P⟩. Eight cross-correlators: (P, B),
/// (P_p, B) for the four parts, and (P, P_p) for the three non-random ones
/// (B = P − P_R), so that the part p gets ½[⟨P_p(0)P(t)⟩ + ⟨P(0)P_p(t)⟩]
/// with ⟨P(0)P_R(t)⟩ = 0 for t ≥ 1.
#[derive(Serialize, Deserialize)]
struct Viscosity {
    seg: Segments,
    window: u64,
    levels: usize,
    dim: usize,
    /// All pair forces central (symmetric pressure tensor).
    central: bool,
    cur: Option<(u64, Vec<MultiTau>, Lag0)>,
    done: Vec<SegmentCorrelations>,
}

/// One segment's lags, C(t), and the four parts' symmetrised
/// cross-correlations.
type SegmentCorrelations = (Vec<u64>, Vec<f64>, [Vec<f64>; 4]);

/// Lag-0 sums of one segment: Σ ⟨P·P⟩ and Σ ⟨P_p·P⟩ (channel means).
#[derive(Clone, Copy, Default, Serialize, Deserialize)]
struct Lag0 {
    pp: f64,
    part: [f64; 4],
    n: u64,
}

impl Viscosity {
    fn sample(&mut self, step: u64, p: &[Tensor; 4]) {
        let Some((k, _)) = self.seg.locate(step) else { return };
        if self.cur.as_ref().is_some_and(|c| c.0 != k) {
            self.close();
        }
        let ch = match (self.dim, self.central) {
            (3, true) => 5,
            (3, false) => 6,
            _ => 2,
        };
        let levels = self.levels;
        let cur = self.cur.get_or_insert_with(|| {
            (k, (0..8).map(|_| MultiTau::new(ch, TAU_P, TAU_M, levels)).collect(), Lag0::default())
        });
        let mut total = [0.0; 9];
        for part in p {
            for (a, b) in total.iter_mut().zip(part) {
                *a += b;
            }
        }
        let (mut tot, mut parts) = (Vec::new(), vec![Vec::new(); 4]);
        shear_components(&total, self.dim, self.central, &mut tot);
        for (q, part) in p.iter().enumerate() {
            shear_components(part, self.dim, self.central, &mut parts[q]);
        }
        let b: Vec<f64> = tot.iter().zip(&parts[3]).map(|(t, r)| t - r).collect();
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / ch as f64;
        cur.2.pp += dot(&tot, &tot);
        for q in 0..4 {
            cur.2.part[q] += dot(&parts[q], &tot);
        }
        cur.2.n += 1;
        cur.1[0].push_pair(&tot, &b);
        for q in 0..4 {
            cur.1[1 + q].push_pair(&parts[q], &b);
        }
        for q in 0..3 {
            cur.1[5 + q].push_pair(&tot, &parts[q]);
        }
        if step == self.seg.start + (k + 1) * self.seg.len {
            self.close();
        }
    }
    fn close(&mut self) {
        let Some((_, c, l0)) = self.cur.take() else { return };
        let res: Vec<Vec<(u64, f64)>> = c.into_iter().map(|m| clip(m.result(), self.window)).collect();
        let lags: Vec<u64> = res[0].iter().map(|r| r.0).collect();
        let n = l0.n.max(1) as f64;
        let col = |q: usize| -> Vec<f64> { res[q].iter().map(|r| r.1).collect() };
        let mut cc = col(0);
        cc[0] = l0.pp / n;
        let parts: [Vec<f64>; 4] = std::array::from_fn(|q| {
            let x = col(1 + q);
            let y = if q < 3 { col(5 + q) } else { vec![0.0; x.len()] };
            let mut v: Vec<f64> = x.iter().zip(&y).map(|(a, b)| 0.5 * (a + b)).collect();
            v[0] = l0.part[q] / n;
            v
        });
        self.done.push((lags, cc, parts));
    }
    fn finish(&mut self, dt: f64, volume: f64, kt: f64, res: &mut Results) {
        self.cur = None; // an unfinished segment is dropped
        if self.done.is_empty() {
            res.warnings.push("viscosity: no complete segment was sampled".into());
            return;
        }
        let t: Vec<f64> = self.done[0].0.iter().map(|&l| l as f64 * dt).collect();
        let scale = volume / kt;
        let integral = |c: &[f64]| -> Vec<f64> { running_integral(&t, c).iter().map(|x| x * scale).collect() };
        let c_rows: Vec<Vec<f64>> = self.done.iter().map(|d| d.1.clone()).collect();
        let eta_rows: Vec<Vec<f64>> = c_rows.iter().map(|c| integral(c)).collect();
        let part_rows: Vec<Vec<Vec<f64>>> =
            (0..4).map(|q| self.done.iter().map(|d| integral(&d.2[q])).collect()).collect();
        let (c, c_se) = seg_stats(&c_rows);
        let (eta, eta_se) = seg_stats(&eta_rows);
        let (j, tail) = plateau(&t, &eta_rows).unwrap_or((t.len() - 1, f64::NAN));
        if tail.abs() > eta_se[j] {
            res.warnings.push(format!(
                "viscosity: the Green–Kubo integral still changes by {tail:+.3e} after t* = {} (more than its error {:.3e}); a longer window and run would move it",
                t[j], eta_se[j]
            ));
        }
        let mut parts = BTreeMap::new();
        let mut cols = vec![
            ("time".to_string(), t.clone()),
            ("acf".to_string(), c),
            ("acf_stderr".to_string(), c_se),
            ("viscosity".to_string(), eta.clone()),
            ("viscosity_stderr".to_string(), eta_se.clone()),
        ];
        for (q, rows) in part_rows.iter().enumerate() {
            let (m, se) = seg_stats(rows);
            parts.insert(PART_NAMES[q].to_string(), Estimate { value: m[j], stderr: se[j] });
            cols.push((format!("viscosity_{}", PART_NAMES[q]), m));
        }
        res.viscosity = Some(ViscosityResult {
            value: eta[j],
            stderr: eta_se[j],
            plateau_time: t[j],
            tail,
            parts,
            kt,
            segments: self.done.len(),
            segment_values: eta_rows.iter().map(|r| r[j]).collect(),
            components: if self.central { "symmetric-traceless" } else { "off-diagonal" }.into(),
        });
        res.series.push(Series { name: "stress_acf".into(), columns: cols });
    }
}

/// Tag-order indices of each species.
fn species_members(e: &dyn Engine) -> Vec<Vec<usize>> {
    let sp = e.species_by_tag();
    let n = sp.iter().map(|&s| s as usize + 1).max().unwrap_or(0);
    let mut m = vec![Vec::new(); n];
    for (i, &s) in sp.iter().enumerate() {
        m[s as usize].push(i);
    }
    m
}

/// Velocity autocorrelation per species, ⟨v_α(0) v_α(t)⟩ averaged over
/// particles and components; D = ∫ of it (= (1/D)∫⟨v(0)·v(t)⟩).
#[derive(Serialize, Deserialize)]
struct Vacf {
    seg: Segments,
    every: u64,
    window: u64,
    levels: usize,
    dim: usize,
    members: Vec<Vec<usize>>,
    cur: Option<(u64, Vec<MultiTau>)>,
    done: Vec<Vec<Vec<(u64, f64)>>>,
    buf: Vec<f64>,
}

impl Vacf {
    fn sample(&mut self, step: u64, f: &Frame) {
        let Some((k, _)) = self.seg.locate(step) else { return };
        if self.cur.as_ref().is_some_and(|c| c.0 != k) {
            self.close();
        }
        let (dim, levels) = (self.dim, self.levels);
        let members = &self.members;
        let cur = self.cur.get_or_insert_with(|| {
            (k, members.iter().map(|m| MultiTau::new((m.len() * dim).max(1), TAU_P, TAU_M, levels)).collect())
        });
        for (s, m) in self.members.iter().enumerate() {
            if m.is_empty() {
                continue;
            }
            self.buf.clear();
            for &i in m {
                self.buf.extend_from_slice(&f.velocities[i * dim..(i + 1) * dim]);
            }
            cur.1[s].push(&self.buf);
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
    fn finish(&mut self, dt: f64, names: &[String], res: &mut Results) {
        self.cur = None;
        if self.done.is_empty() {
            res.warnings.push("vacf: no complete segment was sampled".into());
            return;
        }
        let dts = dt * self.every as f64;
        let mut cols = Vec::new();
        for (s, m) in self.members.iter().enumerate() {
            if m.is_empty() {
                continue;
            }
            let t: Vec<f64> = self.done[0][s].iter().map(|r| r.0 as f64 * dts).collect();
            let c_rows: Vec<Vec<f64>> = self.done.iter().map(|seg| seg[s].iter().map(|r| r.1).collect()).collect();
            let d_rows: Vec<Vec<f64>> = c_rows.iter().map(|c| running_integral(&t, c)).collect();
            let (c, c_se) = seg_stats(&c_rows);
            let (d, d_se) = seg_stats(&d_rows);
            let (j, tail) = plateau(&t, &d_rows).unwrap_or((t.len() - 1, f64::NAN));
            if tail.abs() > d_se[j] {
                res.warnings.push(format!(
                    "vacf: D of species {} still changes by {tail:+.3e} after t* = {} (more than its error {:.3e}); a longer window would move it",
                    names[s], t[j], d_se[j]
                ));
            }
            res.diffusion.push(DiffusionResult {
                method: "vacf".into(),
                species: names[s].clone(),
                value: d[j],
                stderr: d_se[j],
                time: t[j],
                tail: Some(tail),
                fit_from: None,
                segments: self.done.len(),
            });
            if cols.is_empty() {
                cols.push(("time".to_string(), t.clone()));
            }
            let tag = if self.members.iter().filter(|m| !m.is_empty()).count() > 1 {
                format!("_{}", names[s])
            } else {
                String::new()
            };
            // ⟨v(0)·v(t)⟩ = D × the per-component mean.
            cols.push((format!("vacf{tag}"), c.iter().map(|x| x * self.dim as f64).collect()));
            cols.push((format!("vacf_stderr{tag}"), c_se.iter().map(|x| x * self.dim as f64).collect()));
            cols.push((format!("diffusion{tag}"), d));
            cols.push((format!("diffusion_stderr{tag}"), d_se));
        }
        res.series.push(Series { name: "vacf".into(), columns: cols });
    }
}

/// MSD per species with every time origin inside a segment (FFT); D from a
/// least-squares line through MSD(t) on [fit_from, window], / 2D.
#[derive(Serialize, Deserialize)]
struct Msd {
    seg: Segments,
    every: u64,
    window: u64,
    fit_from: f64,
    dim: usize,
    edges: Vec<f64>,
    members: Vec<Vec<usize>>,
    /// The current segment's unwrapped positions, frame after frame (tag order).
    cur: Option<(u64, Vec<Vec<f64>>)>,
    /// Per segment, per species: MSD at lags 0 … window.
    done: Vec<Vec<Vec<f64>>>,
}

impl Msd {
    fn sample(&mut self, step: u64, f: &Frame) {
        let Some((k, _)) = self.seg.locate(step) else { return };
        if self.cur.as_ref().is_some_and(|c| c.0 != k) {
            self.close();
        }
        let cur = self.cur.get_or_insert_with(|| (k, Vec::new()));
        let d = self.dim;
        cur.1.push(
            f.positions
                .iter()
                .zip(&f.images)
                .enumerate()
                .map(|(q, (x, im))| x + *im as f64 * self.edges[q % d])
                .collect(),
        );
        if step + self.every > self.seg.start + (k + 1) * self.seg.len {
            self.close();
        }
    }
    fn close(&mut self) {
        let Some((_, frames)) = self.cur.take() else { return };
        let d = self.dim;
        let lags = (self.window as usize + 1).min(frames.len());
        let mut per_species = Vec::new();
        let mut series = vec![0.0; frames.len()];
        for m in &self.members {
            let mut acc = vec![0.0; lags];
            for &i in m {
                for a in 0..d {
                    for (s, fr) in series.iter_mut().zip(&frames) {
                        *s = fr[i * d + a];
                    }
                    for (x, y) in acc.iter_mut().zip(msd_fft(&series)) {
                        *x += y;
                    }
                }
            }
            let n = m.len().max(1) as f64;
            per_species.push(acc.iter().map(|x| x / n).collect());
        }
        self.done.push(per_species);
    }
    fn finish(&mut self, dt: f64, names: &[String], res: &mut Results) {
        self.cur = None;
        if self.done.is_empty() {
            res.warnings.push("msd: no complete segment was sampled".into());
            return;
        }
        let dts = dt * self.every as f64;
        let mut cols = Vec::new();
        let multi = self.members.iter().filter(|m| !m.is_empty()).count() > 1;
        for (s, m) in self.members.iter().enumerate() {
            if m.is_empty() {
                continue;
            }
            let rows: Vec<Vec<f64>> = self.done.iter().map(|seg| seg[s].clone()).collect();
            let n = rows.iter().map(|r| r.len()).min().unwrap_or(0);
            let t: Vec<f64> = (0..n).map(|j| j as f64 * dts).collect();
            let (t_lo, t_hi) = (self.fit_from, t.last().copied().unwrap_or(0.0));
            let slopes: Vec<Vec<f64>> = rows
                .iter()
                .map(|r| {
                    let pts: Vec<(f64, f64)> =
                        t.iter().zip(r).filter(|(t, _)| **t >= t_lo - 1e-12 * dts).map(|(t, y)| (*t, *y)).collect();
                    vec![ls_slope(&pts) / (2.0 * self.dim as f64)]
                })
                .collect();
            let (dv, dse) = seg_stats(&slopes);
            res.diffusion.push(DiffusionResult {
                method: "msd".into(),
                species: names[s].clone(),
                value: dv[0],
                stderr: dse[0],
                time: t_hi,
                tail: None,
                fit_from: Some(t_lo),
                segments: self.done.len(),
            });
            let (mm, mse) = seg_stats(&rows);
            if cols.is_empty() {
                cols.push(("time".to_string(), t));
            }
            let tag = if multi { format!("_{}", names[s]) } else { String::new() };
            cols.push((format!("msd{tag}"), mm));
            cols.push((format!("msd_stderr{tag}"), mse));
        }
        res.series.push(Series { name: "msd".into(), columns: cols });
    }
}

fn rdf_frame<const D: usize>(rdf: &mut Rdf, f: &Frame, edges: &[f64]) {
    let x: Vec<crate::pair::Vector<D>> =
        f.positions.chunks_exact(D).map(crate::pair::Vector::<D>::from_column_slice).collect();
    let b = SimBox::new(crate::pair::Vector::<D>::from_column_slice(edges));
    rdf.add_frame(&x, &b);
}

/// Per-component kinetic temperatures Σ_i m_i v_iα² / (N − 1) (the total
/// momentum is conserved: N − 1 degrees of freedom per component).
fn component_temperatures(f: &Frame, mass: &[f64], dim: usize) -> Vec<f64> {
    let mut t = vec![0.0; dim];
    for (i, m) in mass.iter().enumerate() {
        for a in 0..dim {
            let v = f.velocities[i * dim + a];
            t[a] += m * v * v;
        }
    }
    let dof = mass.len() as f64 - 1.0;
    t.iter().map(|x| x / dof).collect()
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
/// species over the sampled frames.
#[derive(Serialize, Deserialize)]
struct VelDist {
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

impl VelDist {
    fn sample(&mut self, step: u64, f: &Frame) {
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
    fn finish(&mut self, names: &[String], res: &mut Results) {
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

/// A spec's window in samples (0 without a window).
fn window_lags(spec: &ObserveSpec, dt: f64) -> u64 {
    spec.window().map_or(0, |w| (w / (dt * spec.every() as f64)).round() as u64)
}

/// Whether every pair force of the case is central (a symmetric pressure
/// tensor): all but the `general` and `morris` SDPD viscous forms.
fn central_forces(case: &ResolvedCase) -> bool {
    case.pairs.iter().all(|p| p.physics.sph().is_none_or(|(s, _)| s.form() == crate::sph::ViscousForm::Central))
}

/// The numbers (8 bytes each) the largest buffers of one `[[observe]]`
/// entry hold: the VACF's multiple-tau channels, the MSD's unwrapped
/// positions of a segment, the velocity components the KS test keeps.
fn buffer_numbers(case: &ResolvedCase, spec: &ObserveSpec) -> f64 {
    let c = &case.case;
    let d = c.system.dimension;
    let n = case.particle_count() as usize;
    let production = c.integrator.steps.saturating_sub(c.integrator.equilibration);
    let every = spec.every().max(1);
    let samples = production / spec.segments().max(1) / every;
    match spec {
        ObserveSpec::Vacf { .. } => {
            let levels = multitau_levels(window_lags(spec, c.integrator.dt));
            (n * d) as f64 * levels as f64 * (TAU_P + 3) as f64
        }
        ObserveSpec::Msd { .. } => (n * d) as f64 * samples as f64,
        ObserveSpec::VelocityDistribution { .. } => (n * d) as f64 * (production / every) as f64,
        _ => 0.0,
    }
}

/// The bytes the observables' largest buffers hold ([`crate::memory`]).
pub fn buffer_bytes(case: &ResolvedCase) -> f64 {
    case.case.observe.iter().map(|o| 8.0 * buffer_numbers(case, o)).sum()
}

/// What each requested observable will do, for `fluctus check`: its
/// sampling, segments and window in steps and time units, what it makes the
/// force sweep tally, and the memory it holds (the largest buffers; 8-byte
/// numbers). One line per `[[observe]]` entry, in the case's order.
pub fn plan(case: &ResolvedCase) -> Vec<String> {
    let c = &case.case;
    let dt = c.integrator.dt;
    let d = c.system.dimension;
    let start = c.integrator.equilibration;
    let production = c.integrator.steps.saturating_sub(start);
    let n = case.particle_count();
    let mb = |numbers: f64| numbers * 8.0 / 1e6;
    let mut out = Vec::new();
    for spec in &c.observe {
        let every = spec.every();
        let k = spec.segments();
        let seg_steps = production / k;
        let samples = seg_steps / every;
        let mut s = format!(
            "{}: sampled every {every} step{} ({} time units) after step {start}",
            spec.kind(),
            if every == 1 { "" } else { "s" },
            every as f64 * dt
        );
        if let Some(w) = spec.window() {
            let lags = window_lags(spec, dt);
            s += &format!(
                "; {k} segment(s) of {seg_steps} steps ({} time units, {samples} samples); window {w} = {lags} lags",
                seg_steps as f64 * dt
            );
            let levels = multitau_levels(lags);
            let reach = ((TAU_P - 1) as u64) * (TAU_M as u64).pow(levels as u32 - 1);
            match spec {
                ObserveSpec::Viscosity { .. } => {
                    let central = central_forces(case);
                    let mut comps = Vec::new();
                    shear_components(&[0.0; 9], d, central, &mut comps);
                    let comps = if central {
                        format!("the {} symmetric traceless components (central forces)", comps.len())
                    } else {
                        format!(
                            "the {} off-diagonal components, unsymmetrised (non-central SDPD viscous form)",
                            comps.len()
                        )
                    };
                    s += &format!(
                        " (multiple-tau, {levels} levels of {TAU_P}, lags to {reach}); the force sweep tallies the pressure tensor by part (kinetic, conservative, dissipative, random) every step; correlates {comps}"
                    );
                }
                ObserveSpec::Vacf { .. } => {
                    let ch = (n as usize * d) as f64;
                    s += &format!(
                        " (multiple-tau, {levels} levels of {TAU_P}, lags to {reach}); {ch} velocity channels, ≈ {:.1} MB",
                        mb(buffer_numbers(case, spec))
                    );
                }
                ObserveSpec::Msd { window, fit_from, .. } => {
                    s += &format!(
                        "; slope fitted on {} … {window}; keeps a segment's unwrapped positions, {n} × {d} × {samples} numbers ≈ {:.1} MB",
                        fit_from.unwrap_or(0.25 * window),
                        mb(buffer_numbers(case, spec))
                    );
                }
                _ => {}
            }
        } else {
            let samples = production / every;
            match spec {
                ObserveSpec::Rdf { r_max, bins, .. } => {
                    let half = 0.5 * c.system.box_.iter().copied().fold(f64::INFINITY, f64::min);
                    s += &format!(
                        "; {samples} frames, all pairs up to r_max = {} in {} bins (one O(N²) pass per frame over {n} particles)",
                        r_max.unwrap_or(half),
                        bins.unwrap_or(100)
                    );
                }
                ObserveSpec::VelocityDistribution { bins, .. } => {
                    let numbers = buffer_numbers(case, spec);
                    s += &format!(
                        "; {samples} frames, {} bins; keeps every velocity component for the KS test, {numbers} numbers ≈ {:.1} MB",
                        bins.unwrap_or(100),
                        mb(numbers)
                    );
                }
                ObserveSpec::ConfigurationalTemperature { .. } => {
                    s += &format!("; {samples} samples, each one extra force sweep for Σ|∇U|² and Σ∇²U");
                }
                _ => {}
            }
        }
        out.push(s);
    }
    out
}

/// The observables of one run.
#[derive(Serialize, Deserialize)]
pub struct Observers {
    dim: usize,
    dt: f64,
    names: Vec<String>,
    mass: Vec<f64>,
    edges: Vec<f64>,
    viscosity: Option<Viscosity>,
    vacf: Option<Vacf>,
    msd: Option<Msd>,
    rdf: Option<(Segments, u64, Rdf, usize)>,
    veldist: Option<(u64, VelDist)>,
    conf: Option<(Segments, u64, Vec<f64>, Vec<f64>)>,
    /// Per-component kinetic temperatures at the velocity-distribution or
    /// configurational samples.
    components: Vec<Vec<f64>>,
    error: Option<String>,
    /// What the state's layout depends on (the `[[observe]]` entries, Δt,
    /// equilibration and steps); a restart resumes the state only if equal.
    layout: String,
}

impl Observers {
    /// The case's observables for `e`; tells the engine what to tally.
    pub fn new(case: &ResolvedCase, e: &mut dyn Engine) -> Self {
        let c = &case.case;
        let dim = c.system.dimension;
        let dt = c.integrator.dt;
        let start = c.integrator.equilibration;
        let production = c.integrator.steps.saturating_sub(start);
        let members = species_members(e);
        let mut o = Observers {
            dim,
            dt,
            names: c.particles.iter().map(|p| p.species.clone()).collect(),
            mass: e.masses_by_tag(),
            edges: e.box_edges(),
            viscosity: None,
            vacf: None,
            msd: None,
            rdf: None,
            veldist: None,
            conf: None,
            components: vec![Vec::new(); dim],
            error: None,
            layout: serde_json::to_string(&(&c.observe, dt.to_bits(), start, c.integrator.steps)).unwrap_or_default(),
        };
        for spec in &c.observe {
            let k = spec.segments();
            let every = spec.every();
            let seg = Segments { start, len: production / k, count: k };
            let window = window_lags(spec, dt);
            match spec {
                ObserveSpec::Viscosity { .. } => {
                    let central = central_forces(case);
                    o.viscosity = Some(Viscosity {
                        seg,
                        window,
                        levels: multitau_levels(window),
                        dim,
                        central,
                        cur: None,
                        done: Vec::new(),
                    })
                }
                ObserveSpec::Vacf { .. } => {
                    o.vacf = Some(Vacf {
                        seg,
                        every,
                        window,
                        levels: multitau_levels(window),
                        dim,
                        members: members.clone(),
                        cur: None,
                        done: Vec::new(),
                        buf: Vec::new(),
                    })
                }
                ObserveSpec::Msd { window: w, fit_from, .. } => {
                    o.msd = Some(Msd {
                        seg,
                        every,
                        window,
                        fit_from: fit_from.unwrap_or(0.25 * w),
                        dim,
                        edges: o.edges.clone(),
                        members: members.clone(),
                        cur: None,
                        done: Vec::new(),
                    })
                }
                ObserveSpec::Rdf { r_max, bins, .. } => {
                    let half = 0.5 * o.edges.iter().copied().fold(f64::INFINITY, f64::min);
                    let seg = Segments { start, len: production, count: 1 };
                    o.rdf = Some((seg, every, Rdf::new(r_max.unwrap_or(half), bins.unwrap_or(100) as usize), 0));
                }
                ObserveSpec::VelocityDistribution { bins, .. } => {
                    let seg = Segments { start, len: production, count: 1 };
                    let kt = c.system.kt;
                    o.veldist = Some((
                        every,
                        VelDist {
                            seg,
                            kt,
                            dim,
                            bins: bins.unwrap_or(100) as usize,
                            members: members.clone(),
                            scale: o.mass.iter().map(|m| (m / kt).sqrt()).collect(),
                            u: vec![Vec::new(); members.len()],
                            lag1: vec![(0.0, 0.0); members.len()],
                            prev: None,
                        },
                    ))
                }
                ObserveSpec::ConfigurationalTemperature { .. } => {
                    let seg = Segments { start, len: production, count: 1 };
                    o.conf = Some((seg, every, Vec::new(), Vec::new()));
                }
            }
        }
        e.observe(o.viscosity.is_some(), o.conf.is_some());
        o
    }

    /// The whole state (open and finished segments, correlators, buffers)
    /// for a checkpoint: postcard, numbers bit for bit. Empty without
    /// observables.
    pub fn save(&self) -> Vec<u8> {
        if self.is_empty() {
            return Vec::new();
        }
        postcard::to_allocvec(self).unwrap_or_default()
    }

    /// Continues from a checkpoint's [`Observers::save`], so that a run
    /// restarted from it reports the same observables, bit for bit, as the
    /// uninterrupted run. Refused (and `self` left as it is) when the saved
    /// state is unreadable or was laid out for other `[[observe]]` entries,
    /// Δt, equilibration or steps.
    pub fn restore(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let saved: Observers = postcard::from_bytes(bytes).map_err(|e| format!("unreadable observables state: {e}"))?;
        if saved.layout != self.layout {
            return Err("the checkpoint's observables were laid out for other [[observe]] entries, dt, \
                        equilibration or steps"
                .into());
        }
        *self = saved;
        Ok(())
    }

    pub fn is_empty(&self) -> bool {
        self.viscosity.is_none()
            && self.vacf.is_none()
            && self.msd.is_none()
            && self.rdf.is_none()
            && self.veldist.is_none()
            && self.conf.is_none()
    }

    /// After a good step. An observable that cannot be computed (a physics
    /// without configurational temperature) is reported once and dropped.
    pub fn sample(&mut self, e: &mut dyn Engine) {
        let step = e.step();
        if let Some(v) = self.viscosity.as_mut()
            && let Some(p) = e.pressure_tensor()
        {
            v.sample(step, &p);
        }
        let due = |seg: &Segments, every: u64| seg.locate(step).is_some_and(|(_, s)| s % every == 0);
        let need_frame = self.vacf.as_ref().is_some_and(|v| due(&v.seg, v.every))
            || self.msd.as_ref().is_some_and(|v| due(&v.seg, v.every))
            || self.rdf.as_ref().is_some_and(|r| due(&r.0, r.1))
            || self.veldist.as_ref().is_some_and(|v| due(&v.1.seg, v.0))
            || self.conf.as_ref().is_some_and(|c| due(&c.0, c.1));
        if !need_frame {
            return;
        }
        let f = e.frame();
        if let Some(v) = self.vacf.as_mut()
            && due(&v.seg, v.every)
        {
            v.sample(step, &f);
        }
        if let Some(v) = self.msd.as_mut()
            && due(&v.seg, v.every)
        {
            v.sample(step, &f);
        }
        if let Some(r) = self.rdf.as_mut()
            && due(&r.0, r.1)
        {
            match self.dim {
                2 => rdf_frame::<2>(&mut r.2, &f, &self.edges),
                _ => rdf_frame::<3>(&mut r.2, &f, &self.edges),
            }
            r.3 += 1;
        }
        let mut components = false;
        if let Some(v) = self.veldist.as_mut()
            && due(&v.1.seg, v.0)
        {
            v.1.sample(step, &f);
            components = true;
        }
        if let Some(c) = self.conf.as_mut()
            && due(&c.0, c.1)
        {
            match e.configurational() {
                Ok((num, den)) => {
                    c.2.push(num);
                    c.3.push(den);
                    components = true;
                }
                Err(why) => {
                    self.error = Some(format!("configurational-temperature: {why}"));
                    self.conf = None;
                }
            }
        }
        if components {
            for (a, t) in component_temperatures(&f, &self.mass, self.dim).into_iter().enumerate() {
                self.components[a].push(t);
            }
        }
    }

    /// The results; `kt` is the mean kinetic temperature of the production
    /// run (Green–Kubo's kT).
    pub fn finish(&mut self, kt: f64, volume: f64) -> Results {
        let mut res = Results::default();
        if let Some(e) = self.error.take() {
            res.warnings.push(e);
        }
        if let Some(v) = self.viscosity.as_mut() {
            v.finish(self.dt, volume, kt, &mut res);
        }
        if let Some(v) = self.vacf.as_mut() {
            v.finish(self.dt, &self.names, &mut res);
        }
        if let Some(v) = self.msd.as_mut() {
            v.finish(self.dt, &self.names, &mut res);
        }
        if let Some((_, _, rdf, frames)) = &self.rdf {
            if *frames == 0 {
                res.warnings.push("rdf: no frame was sampled".into());
            } else {
                let g = rdf.result(self.dim);
                res.series.push(Series {
                    name: "rdf".into(),
                    columns: vec![
                        ("r".into(), g.iter().map(|x| x.0).collect()),
                        ("g".into(), g.iter().map(|x| x.1).collect()),
                    ],
                });
            }
        }
        if let Some((_, v)) = self.veldist.as_mut() {
            v.finish(&self.names, &mut res);
        }
        if let Some((_, _, num, den)) = &self.conf
            && !num.is_empty()
        {
            let mn = num.iter().sum::<f64>() / num.len() as f64;
            let md = den.iter().sum::<f64>() / den.len() as f64;
            let r = mn / md;
            let z: Vec<f64> = num.iter().zip(den).map(|(a, b)| a - r * b).collect();
            let be = block_average(&z);
            res.temperature_configurational =
                Some(ConfigurationalResult { mean: r, stderr: be.stderr / md.abs(), samples: num.len() });
            let ratio: Vec<f64> = num.iter().zip(den).map(|(a, b)| a / b).collect();
            res.series.push(Series {
                name: "configurational_temperature".into(),
                columns: vec![
                    ("sample".into(), (0..num.len()).map(|k| k as f64).collect()),
                    ("grad_u_squared".into(), num.clone()),
                    ("laplacian_u".into(), den.clone()),
                    ("ratio".into(), ratio),
                ],
            });
        }
        if !self.components[0].is_empty() {
            res.temperature_components = Some(self.components.iter().map(|c| block_average(c)).collect());
        }
        res
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_cover_the_production_steps() {
        let s = Segments { start: 100, len: 50, count: 3 };
        assert_eq!(s.locate(100), None);
        assert_eq!(s.locate(101), Some((0, 1)));
        assert_eq!(s.locate(150), Some((0, 50)));
        assert_eq!(s.locate(151), Some((1, 1)));
        assert_eq!(s.locate(250), Some((2, 50)));
        assert_eq!(s.locate(251), None);
    }

    /// Running integrals 1 − e^{−t} plus independent random walks (σ = 0.01
    /// per √time) in 8 segments, window 20: b(t) ≈ e^{−t} falls and σ(t) =
    /// 0.01 √(t/8) grows; e^{−2t} + 1.25·10⁻⁵ t is smallest at t = 6.0 and
    /// flat beyond, so the noisy estimate must put t* in 4 … 20, where the
    /// value is 1 within 3σ + |b| + e^{−t*}. A slow linear rise that stops
    /// at t = 5 (SDPD's pressure part, much like) is read on its plateau,
    /// not at the first lag.
    #[test]
    fn plateau_balances_the_tail_against_the_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let dt: f64 = 0.05;
        let t: Vec<f64> = (0..400).map(|k| k as f64 * dt).collect();
        let mut walks = |shape: &dyn Fn(f64) -> f64| -> Vec<Vec<f64>> {
            (0..8)
                .map(|_| {
                    let mut walk = 0.0;
                    t.iter()
                        .map(|&t| {
                            let x: f64 = StandardNormal.sample(&mut rng);
                            walk += 0.01 * dt.sqrt() * x;
                            shape(t) + walk
                        })
                        .collect()
                })
                .collect()
        };
        let rows = walks(&|t: f64| 1.0 - (-t).exp());
        let (j, b) = plateau(&t, &rows).expect("a plateau");
        assert!(t[j] > 4.0, "t* = {}", t[j]);
        let (m, se) = seg_stats(&rows);
        assert!((m[j] - 1.0).abs() < 3.0 * se[j] + b.abs() + (-t[j]).exp(), "I(t*) = {} ± {}", m[j], se[j]);
        let ramp = walks(&|t: f64| 1.0 + 0.02 * t.min(5.0));
        let (j, _) = plateau(&t, &ramp).unwrap();
        let (m, se) = seg_stats(&ramp);
        assert!(t[j] > 3.5, "ramp read at t* = {}", t[j]);
        assert!((m[j] - 1.1).abs() < 3.0 * se[j] + 0.02 * (5.0 - t[j]).max(0.0), "ramp I(t*) = {} ± {}", m[j], se[j]);
    }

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
