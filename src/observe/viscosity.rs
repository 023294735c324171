//! Green–Kubo shear viscosity from the pressure-tensor autocorrelation
//! (`kind = "viscosity"`), per production segment, with the contribution
//! of each part of the tensor.

use super::plan::PlanInput;
use crate::case::ObserveSpec;
use crate::correlator::{MultiTau, running_integral};
use crate::geom::Tensor;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

use super::ObserveContext;
use super::common::{
    Estimate, Results, Segments, Series, TAU_M, TAU_P, clip, multitau_levels, plateau, rising, seg_stats, window_lags,
};

#[derive(Clone, Debug, Serialize)]
pub struct ViscosityResult {
    /// η: the plateau of I(t) = V/kT ∫₀^t C(s) ds (total pressure tensor),
    /// R, the 1/σ²-weighted mean of the segments' mean I(t) over the lags
    /// from `plateau_time` = t* (half the window) to the window (see the
    /// module doc of [`crate::observe`]); `stderr` over segments.
    pub value: f64,
    pub stderr: f64,
    pub plateau_time: f64,
    /// R − Ī(t*): how much the integral still rises across the range (noise
    /// about 0 on a plateau; a warning when it exceeds twice its error).
    pub tail: f64,
    /// The contribution of each part (kinetic, conservative, dissipative,
    /// random), I_p(t) = V/kT ∫₀^t ½[⟨P_p(0)P(s)⟩ + ⟨P(0)P_p(s)⟩] ds read
    /// with the same weights; they sum to the total.
    pub parts: BTreeMap<String, Estimate>,
    /// The kT in V/kT: the mean kinetic temperature of the production run.
    #[serde(rename = "kT")]
    pub kt: f64,
    pub segments: usize,
    /// Each segment's own plateau read (the same weights), in segment
    /// order; their mean is `value` and sd/√K is `stderr`. One stray segment, or a drift
    /// along the run, shows here.
    pub segment_values: Vec<f64>,
    /// Which pressure-tensor components were correlated:
    /// "symmetric-traceless" (central forces) or "off-diagonal" (non-central
    /// SDPD forms; see `shear_components`).
    pub components: String,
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
pub(super) fn shear_components(t: &Tensor, dim: usize, central: bool, out: &mut Vec<f64>) {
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
pub(super) struct Viscosity {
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
    pub(super) fn new(spec: &ObserveSpec, ctx: &ObserveContext) -> Self {
        let window = window_lags(spec, ctx.dt);
        Viscosity {
            seg: ctx.segments(spec.segments()),
            window,
            levels: multitau_levels(window),
            dim: ctx.dim,
            central: ctx.central,
            cur: None,
            done: Vec::new(),
        }
    }

    /// Every production step (the random stress is white: its lag-0 term
    /// needs every step).
    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.locate(step).is_some()
    }

    /// The step's pressure tensor by part.
    pub(super) fn sample(&mut self, step: u64, p: &[Tensor; 4]) {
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
    /// `kt`: the mean kinetic temperature of the production run.
    pub(super) fn finish(&mut self, ctx: &ObserveContext, volume: f64, kt: f64, res: &mut Results) {
        let dt = ctx.dt;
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
        let Some(pl) = plateau(&t, &eta_rows) else {
            res.warnings.push("viscosity: the window holds fewer than 2 lags; no viscosity".into());
            return;
        };
        if let Some(w) = rising("viscosity", &t, &pl, "a longer window (and run) would move it") {
            res.warnings.push(w);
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
            let (m, _) = seg_stats(rows);
            parts.insert(PART_NAMES[q].to_string(), pl.over(rows));
            cols.push((format!("viscosity_{}", PART_NAMES[q]), m));
        }
        res.viscosity = Some(ViscosityResult {
            value: pl.value,
            stderr: pl.stderr,
            plateau_time: t[pl.from],
            tail: pl.tail,
            parts,
            kt,
            segments: self.done.len(),
            segment_values: pl.row_values.clone(),
            components: if self.central { "symmetric-traceless" } else { "off-diagonal" }.into(),
        });
        res.series.push(Series { name: "stress_acf".into(), columns: cols });
    }
}

/// The plan's note on the box's slowest shear mode ([`super::plan::ShearScale`]): its
/// decay time τ_L, and a warning when the window is shorter than 2τ_L: the
/// plateau is read on the window's second half, which then starts before
/// the kinetic part of the running integral levels (at about τ_L), so the
/// read comes out low.
fn slowest_mode(p: &PlanInput) -> String {
    let Some(sh) = &p.shear else {
        return "; no estimate of eta for this physics, so the window is not checked against the box's slowest shear mode".into();
    };
    let l = p.edges.iter().copied().fold(0.0, f64::max);
    let tau = sh.time(2.0 * std::f64::consts::PI / l);
    let mut s = format!(
        "; the box's slowest shear mode (k = 2 pi / {l}) decays in tau_L = rho L^2 / (4 pi^2 eta) = {tau:.3} time units (rho = {:.4}, eta ≈ {:.4} from {}): the kinetic part of the integral rises until about tau_L",
        sh.rho, sh.eta, sh.source
    );
    if p.window < 2.0 * tau {
        s += &format!(
            "  <- window {} < 2 tau_L: the plateau read (the window's second half) starts before the integral levels and eta will read low; use a window of at least {:.1}",
            p.window,
            (2.0 * tau).ceil()
        );
    }
    s
}

/// Its `fluctus check` line (after the window) and the numbers it holds.
pub(super) fn plan(p: &PlanInput) -> (String, f64) {
    let mut comps = Vec::new();
    shear_components(&[0.0; 9], p.d, p.central, &mut comps);
    let comps = if p.central {
        format!("the {} symmetric traceless components (central forces)", comps.len())
    } else {
        format!("the {} off-diagonal components, unsymmetrised (non-central SDPD viscous form)", comps.len())
    };
    let mut text = format!(
        " (multiple-tau, {} levels of {TAU_P}, lags to {}); the force sweep tallies the pressure tensor by part (kinetic, conservative, dissipative, random) every step; correlates {comps}",
        p.levels, p.reach
    );
    text += &slowest_mode(p);
    (text, 0.0)
}
