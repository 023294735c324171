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
//! the accelerated particles: mean and standard error over segments.

use super::ObserveContext;
use super::common::{Estimate, Results, Segments, Series};
use super::plan::PlanInput;
use crate::sim::Frame;
use serde::{Deserialize, Serialize};

/// A reverse-Poiseuille forcing as the profile needs it: g, the flow
/// component, the axis cut in halves. The viscosity takes the mass density
/// of the profile's particles: count the species the forcing drives.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct Forcing {
    pub(super) g: f64,
    pub(super) flow: usize,
    pub(super) across: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct ReversePoiseuilleResult {
    /// η = ρ g / (2A), over segments.
    pub viscosity: Estimate,
    /// The fitted A = ρ g / (2η) and the largest |u| of the fitted profile, A h²/4.
    pub amplitude: Estimate,
    pub peak_velocity: f64,
    /// The mean mass density of the driven particles.
    pub mass_density: f64,
    pub g: f64,
    /// Root-mean-square residual of the fit against the mean profile's
    /// error (≈ 1 when the profile is parabolic within its noise).
    pub fit_residual: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ProfileResult {
    pub axis: String,
    pub bins: usize,
    pub segments: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reverse_poiseuille: Option<ReversePoiseuilleResult>,
}

/// One segment's profiles: number and mass density, velocity components.
struct SegProfile {
    number: Vec<f64>,
    mass: Vec<f64>,
    u: Vec<Vec<f64>>,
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
        }
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    pub(super) fn sample(&mut self, step: u64, f: &Frame, ctx: &ObserveContext) {
        let Some((k, _)) = self.seg.locate(step) else { return };
        let k = k as usize;
        let d = self.dim;
        self.samples[k] += 1;
        for members in ctx.members.iter().enumerate().filter(|(s, _)| self.on[*s]).map(|(_, m)| m) {
            for &i in members {
                let z = f.positions[i * d + self.axis];
                let b = ((z / self.length * self.bins as f64) as usize).min(self.bins - 1);
                let m = ctx.mass[i];
                self.count[k][b] += 1.0;
                self.mass[k][b] += m;
                for a in 0..d {
                    self.momentum[k][b * d + a] += m * f.velocities[i * d + a];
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
            SegProfile { number: rho_n, mass: rho_m, u }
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
        let mut flow_profile = None;
        for a in 0..d {
            let (u, u_se) = stats(&|s| &s.u[a]);
            if self.forcing.as_ref().is_some_and(|f| f.flow == a) {
                flow_profile = Some((u.clone(), u_se.clone()));
            }
            columns.push((format!("velocity_{}", axes[a]), u));
            columns.push((format!("velocity_{}_stderr", axes[a]), u_se));
        }
        let mut result =
            ProfileResult { axis: axes[self.axis].into(), bins: nb, segments: used.len(), reverse_poiseuille: None };
        if let (Some(fc), Some((u, u_se))) = (&self.forcing, flow_profile) {
            let model = parabola_bins(self.length, nb);
            let amp_of = |u: &[f64]| -> f64 {
                let (num, den) = u
                    .iter()
                    .zip(&model)
                    .filter(|(u, _)| u.is_finite())
                    .fold((0.0, 0.0), |(n, d), (u, f)| (n + u * f, d + f * f));
                num / den
            };
            // Each segment: its amplitude and the mass density of the profile's particles.
            let rho_seg: Vec<f64> = used
                .iter()
                .map(|&k| self.mass[k].iter().sum::<f64>() / (self.samples[k] as f64 * self.bin_volume * nb as f64))
                .collect();
            let amps: Vec<f64> = segs.iter().map(|s| amp_of(&s.u[fc.flow])).collect();
            let etas: Vec<f64> = amps.iter().zip(&rho_seg).map(|(a, r)| r * fc.g / (2.0 * a)).collect();
            let est = |v: &[f64]| -> Estimate {
                let (m, se) = super::seg_stats(&v.iter().map(|x| vec![*x]).collect::<Vec<_>>());
                Estimate { value: m[0], stderr: se[0] }
            };
            let amp = est(&amps);
            let h = 0.5 * self.length;
            let resid = {
                let terms: Vec<f64> = u
                    .iter()
                    .zip(&u_se)
                    .zip(&model)
                    .filter(|((u, s), _)| u.is_finite() && s.is_finite() && **s > 0.0)
                    .map(|((u, s), f)| ((u - amp.value * f) / s).powi(2))
                    .collect();
                (terms.iter().sum::<f64>() / terms.len().max(1) as f64).sqrt()
            };
            let rho = rho_seg.iter().sum::<f64>() / rho_seg.len() as f64;
            result.reverse_poiseuille = Some(ReversePoiseuilleResult {
                viscosity: est(&etas),
                amplitude: amp,
                peak_velocity: amp.value.abs() * h * h / 4.0,
                mass_density: rho,
                g: fc.g,
                fit_residual: resid,
            });
            columns.push(("reverse_poiseuille_fit".into(), model.iter().map(|f| amp.value * f).collect()));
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
pub(super) fn plan(bins: usize, p: &PlanInput) -> (String, f64) {
    (format!("; {bins} bins, {} samples per segment", p.samples), (bins * (2 + p.d)) as f64 * 8.0)
}

#[cfg(test)]
mod tests {
    use super::super::ObserveContext;
    use super::*;

    /// A fluid moving exactly as the reverse-Poiseuille solution with a
    /// known amplitude A_k in each segment: the observable gives back
    /// η = ρ g / (2A) per segment, their mean and error, and the density.
    #[test]
    fn a_parabolic_flow_gives_back_its_viscosity() {
        let (lx, lz) = (4.0, 8.0);
        let (nx, nz) = (4usize, 1600usize);
        let n = nx * nx * nz;
        let m = 1.5;
        let ctx = ObserveContext {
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
        };
        let g = 0.02;
        let forcing = Forcing { g, flow: 0, across: 2 };
        let mut p = Profile::new(1, 4, 2, 16, vec![true], Some(forcing), &ctx);
        let h = 0.5 * lz;
        let amp = |k: u64| 0.05 * (1.0 + 0.02 * (k as f64 - 1.5));
        for step in 1..=40u64 {
            let a = amp((step - 1) / 10);
            let mut f = crate::sim::Frame { step, time: 0.0, positions: vec![], velocities: vec![], images: vec![] };
            for i in 0..n {
                let (ix, iy, iz) = (i % nx, (i / nx) % nx, i / (nx * nx));
                let z = (iz as f64 + 0.5) * lz / nz as f64;
                let (s, zeta) = if z < h { (1.0, z) } else { (-1.0, z - h) };
                f.positions.extend([(ix as f64 + 0.5) * lx / nx as f64, (iy as f64 + 0.5) * lx / nx as f64, z]);
                f.velocities.extend([a * s * zeta * (h - zeta), 0.0, 0.0]);
            }
            p.sample(step, &f, &ctx);
        }
        let mut res = Results::default();
        p.finish(&mut res);
        let out = &res.extra["profile"]["reverse_poiseuille"];
        let rho = n as f64 * m / (lx * lx * lz);
        assert!((out["mass_density"].as_f64().unwrap() - rho).abs() < 1e-12);
        let etas: Vec<f64> = (0..4).map(|k| rho * g / (2.0 * amp(k))).collect();
        let mean = etas.iter().sum::<f64>() / 4.0;
        let sd = (etas.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
        let eta = &out["viscosity"];
        assert!((eta["value"].as_f64().unwrap() / mean - 1.0).abs() < 1e-5, "{eta} vs {mean}");
        assert!((eta["stderr"].as_f64().unwrap() / (sd / 2.0) - 1.0).abs() < 1e-3, "{eta} vs {}", sd / 2.0);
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
