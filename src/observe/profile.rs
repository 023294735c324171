//! Profiles along one axis (`kind = "profile"`): the number density, mass
//! density and mass-averaged velocity of the mobile particles in `bins`
//! slabs, each a mean over segments with its standard error.
//!
//! With a reverse-Poiseuille forcing across the same axis
//! ([`crate::body::external`]; Backer et al., J. Chem. Phys. 122, 154503
//! (2005)), each segment's flow profile is fitted to
//! u(z) = A s(z) ζ(z) (h − ζ(z)), h = L/2, ζ = z (s = +1) below h and
//! ζ = z − h (s = −1) above: least squares over the bins, each bin's model
//! value the average of the parabola over the bin (exact for a parabola).
//! The viscosity is η = ρ g / (2A), ρ the segment's mean mass density of
//! the accelerated particles: mean and standard error over segments. A
//! uniform flow u₀ is fitted with A: the centre of mass drifts, because the
//! net force g m (N₋ − N₊) of the two halves fluctuates and nothing in a
//! momentum-conserving fluid damps it; it does not change A.
//!
//! The kinetic temperature per slab is taken about the slab's streaming
//! velocity u_b (the segment's mass-averaged velocity of the slab; LAMMPS's
//! `compute temp/profile` does the same per sample):
//! kT_b = Σ m |v − u_b|² / (D N_b) = (Σ m v² − 2 u_b·Σ m v + |u_b|² Σ m) / (D N_b),
//! the sums over the segment's samples of the slab's particles. A driven
//! flow's streaming kinetic energy is in the run's `kT` (the thermostat acts
//! on relative velocities and does not remove it); this is the thermal part
//! alone. The streaming velocity varies across a slab of width w by
//! γ̇ w, which adds (γ̇ w)² m / 12 / D to kT_b: use bins narrow enough.

use super::ObserveContext;
use super::common::{Estimate, Results, Segments, Series};
use super::plan::PlanInput;
use crate::sim::Frame;
use serde::{Deserialize, Serialize};

/// A driven flow as the profile needs it: g, the flow component and the
/// axis across the flow; for a reverse-Poiseuille forcing that axis is cut
/// in halves, for a channel the fluid lies between the wall surfaces at
/// `lo` and `hi` (`hi` may exceed the box edge: the channel wraps). The
/// viscosity takes the mass density of the profile's particles: count the
/// species the forcing drives.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Forcing {
    pub(super) g: f64,
    pub(super) flow: usize,
    pub(super) across: usize,
    pub(super) channel: Option<(f64, f64)>,
    /// Channel: the layer next to each wall face left out of the fit.
    pub(super) layer: f64,
}

/// The case's driven flow the profile can fit: the first reverse-Poiseuille
/// forcing; or else a constant acceleration along one axis with walls
/// (`shape = "slab"`) across another, the channel the widest gap between
/// wall surfaces.
pub(super) fn forcing_of(case: &crate::case::ResolvedCase) -> Option<Forcing> {
    use crate::case::{AccelerationKind, Amount, BodyShape};
    let c = &case.case;
    let d = c.system.dimension;
    let rp = c.acceleration.iter().find_map(|a| match (a.kind, &a.g, a.flow, a.across) {
        (AccelerationKind::ReversePoiseuille, Amount::Number(g), Some(f), Some(x)) => {
            Some(Forcing { g: *g, flow: f.index(), across: x.index(), channel: None, layer: 0.0 })
        }
        _ => None,
    });
    if rp.is_some() {
        return rp;
    }
    let walls: Vec<(usize, f64, f64)> = c
        .body
        .iter()
        .filter(|b| b.shape == BodyShape::Slab)
        .flat_map(|b| {
            let n = b.normal(d);
            b.centers.iter().filter_map(move |x| x.get(n).map(|&z| (n, z, b.half_width())))
        })
        .collect();
    let across = walls.first()?.0;
    if walls.iter().any(|w| w.0 != across) {
        return None;
    }
    let (g, flow) = c.acceleration.iter().find_map(|a| match (a.kind, &a.g) {
        (AccelerationKind::Constant, Amount::List(g)) => {
            let nz: Vec<usize> = (0..g.len()).filter(|&k| g[k] != 0.0).collect();
            (nz.len() == 1 && nz[0] != across).then(|| (g[nz[0]], nz[0]))
        }
        _ => None,
    })?;
    let l = c.system.box_[across];
    let mut w: Vec<(f64, f64)> = walls.iter().map(|&(_, z, h)| (z.rem_euclid(l), h)).collect();
    w.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The gap after each wall up to the next one (the last: to the first + L).
    let (mut lo, mut hi) = (0.0, f64::NEG_INFINITY);
    for k in 0..w.len() {
        let (z, h) = w[k];
        let (z2, h2) = if k + 1 < w.len() { w[k + 1] } else { (w[0].0 + l, w[0].1) };
        let (a, b) = (z + h, z2 - h2);
        if b - a > hi - lo {
            (lo, hi) = (a, b);
        }
    }
    (hi > lo).then_some(Forcing { g, flow, across, channel: Some((lo, hi)), layer: 0.0 })
}

#[derive(Clone, Debug, Serialize)]
pub struct ReversePoiseuilleResult {
    /// η = ρ g / (2A), over segments.
    pub viscosity: Estimate,
    /// The fitted A = ρ g / (2η) and the largest |u| of the fitted profile, A h²/4.
    pub amplitude: Estimate,
    /// The uniform flow fitted with it: the drift of the centre of mass
    /// (the net forcing g m (N₋ − N₊) fluctuates); it leaves A unchanged.
    pub offset: Estimate,
    pub peak_velocity: f64,
    /// The mean mass density of the driven particles.
    pub mass_density: f64,
    pub g: f64,
    /// Root-mean-square residual of the fit against the mean profile's
    /// error (≈ 1 when the profile is parabolic within its noise).
    pub fit_residual: f64,
}

/// Flow between walls under a constant acceleration g: per segment, the
/// least-squares parabola u(ζ) = c₀ + c₁ζ + c₂ζ² over the bins wholly in
/// the channel and at least `wall_layer` from both wall faces (ζ from the
/// lower face; each bin's model value the parabola's bin average,
/// ζ_m² + w²/12 for ζ²), whose curvature gives η = −ρ g / (2 c₂), ρ the
/// mass density of the driven particles in the fitted bins, and whose
/// roots (the bulk flow extrapolated to the walls) the no-slip planes.
/// Within about a cutoff of the faces the fluid feels the wall's sites and
/// runs slower than the bulk parabola: fitting those bins too biases η low
/// (by 5 % for the standard fluid with `wall_layer = 0`).
#[derive(Clone, Debug, Serialize)]
pub struct ChannelResult {
    pub viscosity: Estimate,
    /// Where the fitted flow vanishes, as distances from the nominal wall
    /// surfaces into the fluid (negative: inside the wall).
    pub no_slip_lower: Estimate,
    pub no_slip_upper: Estimate,
    /// The nominal wall surfaces (lower, upper; the upper wrapped into the
    /// box) and the channel width between them.
    pub walls: [f64; 2],
    pub width: f64,
    pub peak_velocity: f64,
    /// The mean mass density of the driven particles in the channel.
    pub mass_density: f64,
    pub g: f64,
    /// Root-mean-square residual of the fit against the mean profile's
    /// error (≈ 1 when the profile is parabolic within its noise).
    pub fit_residual: f64,
    pub fit_bins: usize,
    pub wall_layer: f64,
    /// The number density over the channel's middle half, and the largest
    /// relative deviation from it of a bin at least half a unit length from
    /// both walls (where and how much).
    pub bulk_number_density: f64,
    pub largest_density_deviation: f64,
    pub largest_density_deviation_at: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ProfileResult {
    pub axis: String,
    pub bins: usize,
    pub segments: usize,
    /// The kinetic temperature of the profile's particles about the
    /// streaming velocity of their slab (count-weighted over slabs; mean and
    /// error over segments): the thermal part of the run's `kT`.
    #[serde(rename = "kT_about_flow", skip_serializing_if = "Option::is_none")]
    pub kt_about_flow: Option<Estimate>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reverse_poiseuille: Option<ReversePoiseuilleResult>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channel: Option<ChannelResult>,
}

/// One segment's profiles: number and mass density, velocity components.
struct SegProfile {
    number: Vec<f64>,
    mass: Vec<f64>,
    u: Vec<Vec<f64>>,
    /// kT about the streaming velocity (NaN for an empty bin or a segment
    /// without the kinetic sums).
    kt: Vec<f64>,
}

/// Per segment and bin: samples, Σ count, Σ mass, Σ m v (D per bin).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Profile {
    seg: Segments,
    every: u64,
    axis: usize,
    bins: usize,
    dim: usize,
    length: f64,
    /// Cross-section volume of one bin.
    bin_volume: f64,
    /// Species counted (all mobile species when none were named).
    on: Vec<bool>,
    samples: Vec<u64>,
    count: Vec<Vec<f64>>,
    mass: Vec<Vec<f64>>,
    momentum: Vec<Vec<f64>>,
    forcing: Option<Forcing>,
    /// Σ m v·v per segment and bin, written to checkpoints after the
    /// observables' older state ([`super::Observers::save`]); empty for a
    /// segment begun before a restart from a checkpoint without it.
    #[serde(skip)]
    pub(super) kinetic: Vec<Vec<f64>>,
}

impl Profile {
    pub(super) fn new(
        every: u64,
        segments: u64,
        axis: usize,
        bins: usize,
        on: Vec<bool>,
        forcing: Option<Forcing>,
        ctx: &ObserveContext,
    ) -> Self {
        let k = segments as usize;
        let vol: f64 = ctx.edges.iter().product();
        Profile {
            seg: ctx.segments(segments),
            every,
            axis,
            bins,
            dim: ctx.dim,
            length: ctx.edges[axis],
            bin_volume: vol / bins as f64,
            on,
            samples: vec![0; k],
            count: vec![vec![0.0; bins]; k],
            mass: vec![vec![0.0; bins]; k],
            momentum: vec![vec![0.0; bins * ctx.dim]; k],
            forcing: forcing.filter(|f| f.across == axis),
            kinetic: vec![vec![0.0; bins]; k],
        }
    }

    /// The kinetic sums for a state restored without them: none for the
    /// segments already begun, zeros for the rest.
    pub(super) fn fresh_kinetic(&self) -> Vec<Vec<f64>> {
        self.samples.iter().map(|&n| if n > 0 { Vec::new() } else { vec![0.0; self.bins] }).collect()
    }

    /// The restored kinetic sums fit this profile (one entry per segment,
    /// each empty or one per bin).
    pub(super) fn kinetic_fits(&self) -> bool {
        self.kinetic.len() == self.samples.len() && self.kinetic.iter().all(|v| v.is_empty() || v.len() == self.bins)
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    pub(super) fn sample(&mut self, step: u64, f: &Frame, ctx: &ObserveContext) {
        let Some((k, _)) = self.seg.locate(step) else { return };
        let k = k as usize;
        let d = self.dim;
        self.samples[k] += 1;
        let kinetic = !self.kinetic[k].is_empty();
        for members in ctx.members.iter().enumerate().filter(|(s, _)| self.on[*s]).map(|(_, m)| m) {
            for &i in members {
                let z = f.positions[i * d + self.axis];
                let b = ((z / self.length * self.bins as f64) as usize).min(self.bins - 1);
                let m = ctx.mass[i];
                self.count[k][b] += 1.0;
                self.mass[k][b] += m;
                let mut v2 = 0.0;
                for a in 0..d {
                    let v = f.velocities[i * d + a];
                    self.momentum[k][b * d + a] += m * v;
                    v2 += v * v;
                }
                if kinetic {
                    self.kinetic[k][b] += m * v2;
                }
            }
        }
    }

    pub(super) fn finish(&self, res: &mut Results) {
        let (d, nb) = (self.dim, self.bins);
        let used: Vec<usize> = (0..self.samples.len()).filter(|&k| self.samples[k] > 0).collect();
        if used.is_empty() {
            return;
        }
        let per_seg = |k: usize| {
            let n = self.samples[k] as f64;
            let rho_n: Vec<f64> = self.count[k].iter().map(|c| c / (n * self.bin_volume)).collect();
            let rho_m: Vec<f64> = self.mass[k].iter().map(|c| c / (n * self.bin_volume)).collect();
            let u: Vec<Vec<f64>> = (0..d)
                .map(|a| {
                    (0..nb)
                        .map(|b| {
                            if self.mass[k][b] > 0.0 { self.momentum[k][b * d + a] / self.mass[k][b] } else { f64::NAN }
                        })
                        .collect()
                })
                .collect();
            let kt: Vec<f64> = (0..nb)
                .map(|b| {
                    let (c, mb) = (self.count[k][b], self.mass[k][b]);
                    match self.kinetic[k].get(b) {
                        Some(&k2) if c > 0.0 && mb > 0.0 => {
                            let p2: f64 = (0..d).map(|a| self.momentum[k][b * d + a].powi(2)).sum();
                            // Σ m v² − 2 u·P + u² M with u = P/M: Σ m v² − P²/M.
                            (k2 - p2 / mb) / (d as f64 * c)
                        }
                        _ => f64::NAN,
                    }
                })
                .collect();
            SegProfile { number: rho_n, mass: rho_m, u, kt }
        };
        let segs: Vec<_> = used.iter().map(|&k| per_seg(k)).collect();
        let stats = |get: &dyn Fn(&SegProfile) -> &Vec<f64>| {
            let rows: Vec<Vec<f64>> = segs.iter().map(|s| get(s).clone()).collect();
            super::seg_stats(&rows)
        };
        let width = self.length / nb as f64;
        let centre: Vec<f64> = (0..nb).map(|b| (b as f64 + 0.5) * width).collect();
        let axes = ["x", "y", "z"];
        let (n_mean, n_se) = stats(&|s| &s.number);
        let (m_mean, m_se) = stats(&|s| &s.mass);
        let mut columns = vec![
            ("position".to_string(), centre.clone()),
            ("number_density".into(), n_mean),
            ("number_density_stderr".into(), n_se),
            ("mass_density".into(), m_mean),
            ("mass_density_stderr".into(), m_se),
        ];
        // kT per bin over the segments that have it; the profile's kT the
        // count-weighted mean over bins of each segment.
        let with_kt: Vec<(usize, &SegProfile)> =
            used.iter().copied().zip(&segs).filter(|(_, s)| s.kt.iter().any(|x| x.is_finite())).collect();
        let (kt_columns, kt_whole) = if with_kt.is_empty() {
            (None, None)
        } else {
            let rows: Vec<Vec<f64>> = with_kt.iter().map(|(_, s)| s.kt.clone()).collect();
            let whole: Vec<Vec<f64>> = with_kt
                .iter()
                .map(|&(k, s)| {
                    let (num, den) =
                        s.kt.iter()
                            .zip(&self.count[k])
                            .filter(|(t, _)| t.is_finite())
                            .fold((0.0, 0.0), |(n, c), (t, w)| (n + t * w, c + w));
                    vec![num / den]
                })
                .collect();
            let (m, se) = super::seg_stats(&whole);
            (Some(super::seg_stats(&rows)), Some((Estimate { value: m[0], stderr: se[0] }, whole.len())))
        };
        if kt_whole.is_some_and(|(_, n)| n < used.len()) {
            res.warnings.push(format!(
                "profile: the kT about the flow covers {} of {} segments (the others began before a restart from a checkpoint without its sums)",
                kt_whole.map_or(0, |(_, n)| n),
                used.len()
            ));
        }
        let mut flow_profile = None;
        for a in 0..d {
            let (u, u_se) = stats(&|s| &s.u[a]);
            if self.forcing.as_ref().is_some_and(|f| f.flow == a) {
                flow_profile = Some((u.clone(), u_se.clone()));
            }
            columns.push((format!("velocity_{}", axes[a]), u));
            columns.push((format!("velocity_{}_stderr", axes[a]), u_se));
        }
        if let Some((kt, kt_se)) = kt_columns {
            columns.push(("kT".into(), kt));
            columns.push(("kT_stderr".into(), kt_se));
        }
        let mut result = ProfileResult {
            axis: axes[self.axis].into(),
            bins: nb,
            segments: used.len(),
            kt_about_flow: kt_whole.map(|(e, _)| e),
            reverse_poiseuille: None,
            channel: None,
        };
        if let (Some(fc), Some((lo, hi)), Some((u, u_se))) =
            (&self.forcing, self.forcing.as_ref().and_then(|f| f.channel), &flow_profile)
        {
            let (ch, fit) = self.channel_fit(fc, (lo, hi), &used, &segs, u, u_se, &columns[1].1);
            columns.push(("channel_fit".into(), fit));
            if ch.is_none() {
                res.warnings.push(format!(
                    "profile: no channel fit: fewer than 4 bins lie wholly in the channel of width {:.4} at least wall_layer = {} from both walls (more bins, or a thinner wall_layer)",
                    hi - lo,
                    fc.layer
                ));
            }
            if used.len() < 2 {
                res.warnings.push("profile: one segment, so the channel viscosity has no error".into());
            }
            result.channel = ch;
        } else if let (Some(fc), Some((u, u_se))) = (&self.forcing, flow_profile) {
            let model = parabola_bins(self.length, nb);
            // Least squares for u = u₀ + A f(z): the uniform u₀ is the
            // centre of mass's drift (the forcing's net force, g m (N₋ − N₊),
            // fluctuates and nothing damps the total momentum); with every
            // bin filled Σf = 0 and A is the one-parameter fit's.
            let fit_of = |u: &[f64]| -> (f64, f64) {
                let (n, sf, sff, su, suf) = u
                    .iter()
                    .zip(&model)
                    .filter(|(u, _)| u.is_finite())
                    .fold((0.0, 0.0, 0.0, 0.0, 0.0), |(n, sf, sff, su, suf), (u, f)| {
                        (n + 1.0, sf + f, sff + f * f, su + u, suf + u * f)
                    });
                let det = n * sff - sf * sf;
                ((su * sff - sf * suf) / det, (n * suf - sf * su) / det)
            };
            // Each segment: its amplitude and the mass density of the profile's particles.
            let rho_seg: Vec<f64> = used
                .iter()
                .map(|&k| self.mass[k].iter().sum::<f64>() / (self.samples[k] as f64 * self.bin_volume * nb as f64))
                .collect();
            let fits: Vec<(f64, f64)> = segs.iter().map(|s| fit_of(&s.u[fc.flow])).collect();
            let amps: Vec<f64> = fits.iter().map(|f| f.1).collect();
            let offsets: Vec<f64> = fits.iter().map(|f| f.0).collect();
            let etas: Vec<f64> = amps.iter().zip(&rho_seg).map(|(a, r)| r * fc.g / (2.0 * a)).collect();
            let est = |v: &[f64]| -> Estimate {
                let (m, se) = super::seg_stats(&v.iter().map(|x| vec![*x]).collect::<Vec<_>>());
                Estimate { value: m[0], stderr: se[0] }
            };
            let (amp, offset) = (est(&amps), est(&offsets));
            let h = 0.5 * self.length;
            let resid = {
                let terms: Vec<f64> = u
                    .iter()
                    .zip(&u_se)
                    .zip(&model)
                    .filter(|((u, s), _)| u.is_finite() && s.is_finite() && **s > 0.0)
                    .map(|((u, s), f)| ((u - offset.value - amp.value * f) / s).powi(2))
                    .collect();
                (terms.iter().sum::<f64>() / terms.len().max(1) as f64).sqrt()
            };
            let rho = rho_seg.iter().sum::<f64>() / rho_seg.len() as f64;
            result.reverse_poiseuille = Some(ReversePoiseuilleResult {
                viscosity: est(&etas),
                amplitude: amp,
                offset,
                peak_velocity: amp.value.abs() * h * h / 4.0,
                mass_density: rho,
                g: fc.g,
                fit_residual: resid,
            });
            columns
                .push(("reverse_poiseuille_fit".into(), model.iter().map(|f| offset.value + amp.value * f).collect()));
            if used.len() < 2 {
                res.warnings.push("profile: one segment, so the reverse-Poiseuille viscosity has no error".into());
            }
        }
        if let Ok(v) = serde_json::to_value(&result) {
            res.extra.insert("profile".into(), v);
        }
        res.series.push(Series { name: "profile".into(), columns });
    }
}

impl Profile {
    /// The channel fit ([`ChannelResult`]) and its bin-averaged curve from
    /// the mean coefficients (NaN outside the channel).
    #[allow(clippy::too_many_arguments)]
    fn channel_fit(
        &self,
        fc: &Forcing,
        (lo, hi): (f64, f64),
        used: &[usize],
        segs: &[SegProfile],
        u: &[f64],
        u_se: &[f64],
        number: &[f64],
    ) -> (Option<ChannelResult>, Vec<f64>) {
        let nb = self.bins;
        let l = self.length;
        let w = l / nb as f64;
        let width = hi - lo;
        // ζ of each bin's lower edge from the lower wall surface.
        let zeta0: Vec<f64> = (0..nb)
            .map(|b| {
                let z = (b as f64 * w - lo).rem_euclid(l);
                // A bin edge on the lower face by rounding is on it.
                if z > l - 1e-9 * l { 0.0 } else { z }
            })
            .collect();
        let inside: Vec<usize> = (0..nb).filter(|&b| zeta0[b] + w <= width * (1.0 + 1e-12)).collect();
        let tol = 1e-12 * width;
        let layer = fc.layer;
        let fitted: Vec<usize> = inside
            .iter()
            .copied()
            .filter(|&b| zeta0[b] >= layer - tol && zeta0[b] + w <= width - layer + tol)
            .collect();
        let mid = |b: usize| zeta0[b] + 0.5 * w;
        let basis = |b: usize| [1.0, mid(b), mid(b).powi(2) + w * w / 12.0];
        let fit = |u: &[f64]| -> Option<[f64; 3]> {
            let mut a = nalgebra::Matrix3::<f64>::zeros();
            let mut r = nalgebra::Vector3::<f64>::zeros();
            for &b in fitted.iter().filter(|&&b| u[b].is_finite()) {
                let f = basis(b);
                for i in 0..3 {
                    r[i] += f[i] * u[b];
                    for j in 0..3 {
                        a[(i, j)] += f[i] * f[j];
                    }
                }
            }
            let c = a.lu().solve(&r)?;
            Some([c[0], c[1], c[2]])
        };
        let nan = vec![f64::NAN; nb];
        if fitted.len() < 4 {
            return (None, nan);
        }
        let roots = |c: &[f64; 3]| -> (f64, f64) {
            let disc = (c[1] * c[1] - 4.0 * c[0] * c[2]).max(0.0).sqrt();
            let (r1, r2) = ((-c[1] - disc) / (2.0 * c[2]), (-c[1] + disc) / (2.0 * c[2]));
            (r1.min(r2), r1.max(r2))
        };
        let mut etas = Vec::new();
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        let mut coef = Vec::new();
        let mut rhos = Vec::new();
        for (s, &k) in segs.iter().zip(used) {
            let Some(c) = fit(&s.u[fc.flow]) else { continue };
            let m: f64 = fitted.iter().map(|&b| self.mass[k][b]).sum();
            let rho = m / (self.samples[k] as f64 * self.bin_volume * fitted.len() as f64);
            etas.push(-rho * fc.g / (2.0 * c[2]));
            let (a, b) = roots(&c);
            lower.push(a);
            upper.push(width - b);
            coef.push(c);
            rhos.push(rho);
        }
        if coef.is_empty() {
            return (None, nan);
        }
        let est = |v: &[f64]| -> Estimate {
            let (m, se) = super::seg_stats(&v.iter().map(|x| vec![*x]).collect::<Vec<_>>());
            Estimate { value: m[0], stderr: se[0] }
        };
        let cm: [f64; 3] = std::array::from_fn(|i| coef.iter().map(|c| c[i]).sum::<f64>() / coef.len() as f64);
        let mut curve = nan;
        for &b in &inside {
            let f = basis(b);
            curve[b] = cm[0] * f[0] + cm[1] * f[1] + cm[2] * f[2];
        }
        let terms: Vec<f64> = fitted
            .iter()
            .filter(|&&b| u[b].is_finite() && u_se[b].is_finite() && u_se[b] > 0.0)
            .map(|&b| ((u[b] - curve[b]) / u_se[b]).powi(2))
            .collect();
        let resid = (terms.iter().sum::<f64>() / terms.len().max(1) as f64).sqrt();
        // Density: the middle half as the bulk, every bin ≥ ½ from both walls.
        let central: Vec<f64> =
            inside.iter().filter(|&&b| mid(b) >= 0.25 * width && mid(b) <= 0.75 * width).map(|&b| number[b]).collect();
        let bulk = central.iter().sum::<f64>() / central.len().max(1) as f64;
        let (mut dev, mut at) = (0.0, f64::NAN);
        for &b in inside.iter().filter(|&&b| zeta0[b] >= 0.5 && zeta0[b] + w <= width - 0.5) {
            let x = (number[b] / bulk - 1.0).abs();
            if x > dev || at.is_nan() {
                (dev, at) = (x, (b as f64 + 0.5) * w);
            }
        }
        let peak = cm[0] - cm[1] * cm[1] / (4.0 * cm[2]);
        let ch = ChannelResult {
            viscosity: est(&etas),
            no_slip_lower: est(&lower),
            no_slip_upper: est(&upper),
            walls: [lo.rem_euclid(l), hi.rem_euclid(l)],
            width,
            peak_velocity: peak,
            mass_density: rhos.iter().sum::<f64>() / rhos.len() as f64,
            g: fc.g,
            fit_residual: resid,
            fit_bins: fitted.len(),
            wall_layer: layer,
            bulk_number_density: bulk,
            largest_density_deviation: dev,
            largest_density_deviation_at: at,
        };
        (Some(ch), curve)
    }
}

/// The reverse-Poiseuille shape s(z) ζ(h − ζ) averaged over each of `nb`
/// bins of a length `l` (h = l/2): bins that straddle z = h average the
/// two halves' branches.
fn parabola_bins(l: f64, nb: usize) -> Vec<f64> {
    let h = 0.5 * l;
    // ∫ ζ(h − ζ) dζ = hζ²/2 − ζ³/3.
    let prim = |z: f64| -> f64 {
        if z <= h {
            h * z * z / 2.0 - z * z * z / 3.0
        } else {
            let y = z - h;
            // The first half's whole integral, then minus the second's.
            h.powi(3) / 6.0 - (h * y * y / 2.0 - y * y * y / 3.0)
        }
    };
    let w = l / nb as f64;
    (0..nb).map(|b| (prim((b + 1) as f64 * w) - prim(b as f64 * w)) / w).collect()
}

/// Its `fluctus check` line and the numbers it holds.
pub(super) fn plan(bins: usize, segments: usize, p: &PlanInput) -> (String, f64) {
    (format!("; {bins} bins, {} samples per segment", p.samples), (segments * bins * (2 + p.d)) as f64 * 8.0)
}

#[cfg(test)]
mod tests {
    use super::super::ObserveContext;
    use super::*;

    /// 40 steps of `n` particles of mass `m`, one species, in a box
    /// lx × lx × lz.
    fn context(n: usize, m: f64, lx: f64, lz: f64) -> ObserveContext {
        ObserveContext {
            dim: 3,
            dt: 0.01,
            start: 0,
            production: 40,
            names: vec!["fluid".into()],
            mass: vec![m; n],
            edges: vec![lx, lx, lz],
            kt: 1.0,
            central: true,
            members: vec![(0..n).collect()],
            forcing: None,
            cutoff: 1.0,
        }
    }

    /// A fluid moving exactly as the reverse-Poiseuille solution with a
    /// known amplitude A_k and a uniform drift in each segment: the
    /// observable gives back η = ρ g / (2A) per segment, their mean and
    /// error, the drift, and the density.
    #[test]
    fn a_parabolic_flow_gives_back_its_viscosity() {
        let (lx, lz) = (4.0, 8.0);
        let (nx, nz) = (4usize, 1600usize);
        let n = nx * nx * nz;
        let m = 1.5;
        let ctx = context(n, m, lx, lz);
        let g = 0.02;
        let forcing = Forcing { g, flow: 0, across: 2, channel: None, layer: 0.0 };
        let mut p = Profile::new(1, 4, 2, 16, vec![true], Some(forcing), &ctx);
        let h = 0.5 * lz;
        let amp = |k: u64| 0.05 * (1.0 + 0.02 * (k as f64 - 1.5));
        // A centre-of-mass drift of 0.003 (k + 1) in segment k: mean 0.0075.
        let drift = |k: u64| 0.003 * (k + 1) as f64;
        for step in 1..=40u64 {
            let a = amp((step - 1) / 10);
            let mut f = crate::sim::Frame { step, time: 0.0, positions: vec![], velocities: vec![], images: vec![] };
            for i in 0..n {
                let (ix, iy, iz) = (i % nx, (i / nx) % nx, i / (nx * nx));
                let z = (iz as f64 + 0.5) * lz / nz as f64;
                let (s, zeta) = if z < h { (1.0, z) } else { (-1.0, z - h) };
                f.positions.extend([(ix as f64 + 0.5) * lx / nx as f64, (iy as f64 + 0.5) * lx / nx as f64, z]);
                f.velocities.extend([drift((step - 1) / 10) + a * s * zeta * (h - zeta), 0.0, 0.0]);
            }
            p.sample(step, &f, &ctx);
        }
        let mut res = Results::default();
        p.finish(&mut res);
        let out = &res.extra["profile"]["reverse_poiseuille"];
        // The drift is fitted, and leaves A alone (the residual: the
        // sampled layers against the bin-averaged parabola, ~4e-5).
        let u0 = out["offset"]["value"].as_f64().unwrap();
        assert!((u0 - 0.0075).abs() < 1e-12, "{}", out["offset"]);
        assert!(out["fit_residual"].as_f64().unwrap() < 1e-3, "{out}");
        let rho = n as f64 * m / (lx * lx * lz);
        assert!((out["mass_density"].as_f64().unwrap() - rho).abs() < 1e-12);
        let etas: Vec<f64> = (0..4).map(|k| rho * g / (2.0 * amp(k))).collect();
        let mean = etas.iter().sum::<f64>() / 4.0;
        let sd = (etas.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
        let eta = &out["viscosity"];
        assert!((eta["value"].as_f64().unwrap() / mean - 1.0).abs() < 1e-5, "{eta} vs {mean}");
        assert!((eta["stderr"].as_f64().unwrap() / (sd / 2.0) - 1.0).abs() < 1e-3, "{eta} vs {}", sd / 2.0);
    }

    /// A flow constant in each of 8 slabs, u_b = 0.1 b along x, with every
    /// particle off it by ±δ in each component (balanced in every slab):
    /// the kT about the flow is m δ² in every bin and overall, however
    /// fast the slabs stream (the run's kT would add m⟨u_b²⟩/3), and a
    /// state restored without the kinetic sums drops the segments begun.
    #[test]
    fn the_temperature_about_the_flow_leaves_the_streaming_out() {
        let (lx, lz) = (4.0, 8.0);
        let (nx, nz) = (4usize, 64usize);
        let n = nx * nx * nz;
        let (m, delta) = (2.0, 0.3);
        let ctx = context(n, m, lx, lz);
        let mut p = Profile::new(1, 4, 2, 8, vec![true], None, &ctx);
        let frame = |step: u64| {
            let mut f = crate::sim::Frame { step, time: 0.0, positions: vec![], velocities: vec![], images: vec![] };
            for i in 0..n {
                let (ix, iy, iz) = (i % nx, (i / nx) % nx, i / (nx * nx));
                let z = (iz as f64 + 0.5) * lz / nz as f64;
                let ub = 0.1 * (z / lz * 8.0).floor();
                let s = if (ix + iy + step as usize).is_multiple_of(2) { delta } else { -delta };
                f.positions.extend([(ix as f64 + 0.5) * lx / nx as f64, (iy as f64 + 0.5) * lx / nx as f64, z]);
                f.velocities.extend([ub + s, s, -s]);
            }
            f
        };
        let finish = |p: &Profile| {
            let mut res = Results::default();
            p.finish(&mut res);
            let kt = res.extra["profile"]["kT_about_flow"]["value"].as_f64().unwrap();
            assert!((kt / (m * delta * delta) - 1.0).abs() < 1e-12, "{kt}");
            res
        };
        for step in 1..=40u64 {
            p.sample(step, &frame(step), &ctx);
        }
        let res = finish(&p);
        let col = &res.series[0].columns.iter().find(|(c, _)| c == "kT").unwrap().1;
        assert!(col.iter().all(|t| (t / (m * delta * delta) - 1.0).abs() < 1e-12), "{col:?}");
        assert!(res.warnings.is_empty(), "{:?}", res.warnings);
        // Restored after 15 steps from a state without the kinetic sums:
        // segments 0 and 1 (steps 1-20) go without; 2 and 3 carry kT.
        let mut q = Profile::new(1, 4, 2, 8, vec![true], None, &ctx);
        for step in 1..=15u64 {
            q.sample(step, &frame(step), &ctx);
        }
        q.kinetic = q.fresh_kinetic();
        assert!(q.kinetic_fits());
        for step in 16..=40u64 {
            q.sample(step, &frame(step), &ctx);
        }
        let res = finish(&q);
        assert!(res.warnings.iter().any(|w| w.contains("covers 2 of 4 segments")), "{:?}", res.warnings);
    }

    /// Poiseuille flow u = A ζ(h − ζ) in a channel between wall faces at
    /// z = 1 and 11 (no particle outside): the channel fit gives back
    /// η = ρ g / (2A), the no-slip planes at the faces and a flat density,
    /// with the wall layer left out of the fit.
    #[test]
    fn a_channel_flow_gives_back_its_viscosity_and_walls() {
        let (lx, lz) = (4.0, 12.0);
        let (nx, nz) = (4usize, 2000usize);
        let n = nx * nx * nz;
        let ctx = context(n, 1.0, lx, lz);
        let g = 0.005;
        let forcing = Forcing { g, flow: 0, across: 2, channel: Some((1.0, 11.0)), layer: 1.0 };
        let mut p = Profile::new(1, 4, 2, 48, vec![true], Some(forcing), &ctx);
        let h = 10.0;
        let amp = |k: u64| 0.01 * (1.0 + 0.03 * (k as f64 - 1.5));
        for step in 1..=40u64 {
            let a = amp((step - 1) / 10);
            let mut f = crate::sim::Frame { step, time: 0.0, positions: vec![], velocities: vec![], images: vec![] };
            for i in 0..n {
                let (ix, iy, iz) = (i % nx, (i / nx) % nx, i / (nx * nx));
                let zeta = (iz as f64 + 0.5) * h / nz as f64;
                f.positions.extend([
                    (ix as f64 + 0.5) * lx / nx as f64,
                    (iy as f64 + 0.5) * lx / nx as f64,
                    1.0 + zeta,
                ]);
                f.velocities.extend([a * zeta * (h - zeta), 0.0, 0.0]);
            }
            p.sample(step, &f, &ctx);
        }
        let mut res = Results::default();
        p.finish(&mut res);
        let out = &res.extra["profile"]["channel"];
        let v = |x: &serde_json::Value| x.as_f64().unwrap();
        let rho = n as f64 / (lx * lx * h);
        assert!((v(&out["mass_density"]) / rho - 1.0).abs() < 1e-9, "{out}");
        assert_eq!(out["fit_bins"], 32, "{out}");
        let etas: Vec<f64> = (0..4).map(|k| rho * g / (2.0 * amp(k))).collect();
        let mean = etas.iter().sum::<f64>() / 4.0;
        // Bin averages of points on a grid are the parabola's to O((h/nz)²).
        assert!((v(&out["viscosity"]["value"]) / mean - 1.0).abs() < 1e-5, "{out} vs {mean}");
        for side in ["no_slip_lower", "no_slip_upper"] {
            assert!(v(&out[side]["value"]).abs() < 1e-4, "{side}: {out}");
        }
        assert!(v(&out["largest_density_deviation"]) < 1e-9, "{out}");
        assert_eq!(out["walls"][0], 1.0);
        assert_eq!(out["walls"][1], 11.0);
    }

    #[test]
    fn the_bin_averaged_shape_is_the_parabola_averaged() {
        // A fine binning approaches the point values, and the bin averages
        // sum to the integral: the two halves cancel.
        let l = 10.0;
        let f = parabola_bins(l, 1000);
        let sum: f64 = f.iter().sum::<f64>() * (l / 1000.0);
        assert!(sum.abs() < 1e-9, "{sum}");
        // A parabola's bin average is its midpoint value + w² f''/24 (f'' = ∓2).
        let w = l / 1000.0;
        for (b, sign) in [(0usize, 1.0), (249, 1.0), (499, 1.0), (500, -1.0), (749, -1.0), (999, -1.0)] {
            let mid = (b as f64 + 0.5) * w;
            let zeta = if mid < 5.0 { mid } else { mid - 5.0 };
            let want = sign * (zeta * (5.0 - zeta) - w * w / 12.0);
            assert!((f[b] - want).abs() < 1e-12, "bin {b}: {} vs {want}", f[b]);
        }
    }
}
