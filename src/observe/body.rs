//! The rigid bodies (`kind = "body"`): the kinetic temperatures of the free
//! bodies (equipartition: is each body's share ½kT per degree of freedom?)
//! and the force and torque on the held and moving ones (drag), each with
//! its block error, and their time series.
//!
//! Translational: kT_t = ⟨Σ_b M_b V_b² / (1 − M_b/M_tot)⟩ / (D n_free). The
//! factor is the total-momentum constraint: with Σ m v = 0 over fluid and
//! bodies, ⟨V²⟩ = D kT (1/M − 1/M_tot); it is applied only when every body
//! is free (otherwise the momentum is not conserved). Rotational:
//! kT_r = ⟨Σ_b ω_b · I_b ω_b⟩ / (r n_free), r = 3 (3-D) or 1 (2-D).
//! Force and torque: the mean over held and moving bodies at each sample
//! (the drag on one held body, or the average over several).

use super::ObserveContext;
use super::common::{Results, Segments, Series};
use super::plan::PlanInput;
use crate::body::{BodyReport, Motion};
use crate::stats::{MeanEstimate, block_average};
use serde::{Deserialize, Serialize};

/// What the summary's `observables.body` holds.
#[derive(Clone, Debug, Serialize)]
pub struct BodyResult {
    pub bodies: usize,
    pub free: usize,
    pub held: usize,
    pub samples: usize,
    /// Free bodies: kT from their translation and from their rotation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub translational_temperature: Option<MeanEstimate>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_temperature: Option<MeanEstimate>,
    /// Held and moving bodies: mean force (D components) and torque (3 in
    /// 3-D, 1 about z in 2-D) per body.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub force: Vec<MeanEstimate>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub torque: Vec<MeanEstimate>,
    /// Held and moving bodies one by one: the mean force over the
    /// production window from the impulse they took (ΔI/Δt between the first
    /// and last sample: every step counts, so it is far less noisy than the
    /// sampled force), and their sum. This is the drag: it includes the
    /// momentum of the bounce-back, which the sampled `force` and `torque`
    /// (the pair forces on the sites) leave out.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held_bodies: Vec<HeldForce>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub total_held_force: Option<Vec<f64>>,
    /// Mobile particles found inside a body after a bounce-back, summed over
    /// the steps run by this process (0 unless bodies touch).
    pub intrusions: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct HeldForce {
    pub first_tag: u32,
    /// ΔI/Δt, D components, and its standard error from the same quotient
    /// over 16 consecutive blocks of the window.
    pub force_from_impulse: Vec<f64>,
    pub force_from_impulse_stderr: Vec<f64>,
    /// ΔI_angular/Δt (3 in 3-D, z in 2-D), and its error.
    pub torque_from_impulse: Vec<f64>,
    pub torque_from_impulse_stderr: Vec<f64>,
}

/// Blocks of the production window for the impulse-based force's error.
const IMPULSE_BLOCKS: u64 = 16;

/// A held body's (step, first tag, impulse, angular impulse) at a sample.
type Mark = (u64, u32, [f64; 3], [f64; 3]);

/// One sample per due step: the free bodies' temperatures and the held
/// bodies' mean force and torque.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct BodyObserver {
    seg: Segments,
    every: u64,
    steps: Vec<u64>,
    kt_t: Vec<f64>,
    kt_r: Vec<f64>,
    /// D + r numbers per sample.
    drag: Vec<f64>,
    dim: usize,
    total_mass: f64,
    counts: (usize, usize, usize),
    /// Held bodies: (step, tag, impulse, angular impulse) at the first
    /// sample of each block of the window, and at the latest sample.
    marks: Vec<Vec<Mark>>,
    last_impulse: Vec<Mark>,
    blocks: Segments,
    last_block: Option<u64>,
    intrusions: u64,
}

impl BodyObserver {
    pub(super) fn new(every: u64, ctx: &ObserveContext) -> Self {
        BodyObserver {
            seg: ctx.segments(1),
            every,
            steps: Vec::new(),
            kt_t: Vec::new(),
            kt_r: Vec::new(),
            drag: Vec::new(),
            dim: ctx.dim,
            total_mass: ctx.mass.iter().sum(),
            counts: (0, 0, 0),
            marks: Vec::new(),
            last_impulse: Vec::new(),
            blocks: ctx.segments(IMPULSE_BLOCKS.min(ctx.production).max(1)),
            last_block: None,
            intrusions: 0,
        }
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    fn rot_dof(&self) -> usize {
        if self.dim == 2 { 1 } else { 3 }
    }

    pub(super) fn sample(&mut self, step: u64, bodies: &[BodyReport]) {
        let d = self.dim;
        let r = self.rot_dof();
        let free: Vec<&BodyReport> = bodies.iter().filter(|b| b.motion == Motion::Free).collect();
        let held: Vec<&BodyReport> = bodies.iter().filter(|b| b.motion != Motion::Free).collect();
        self.counts = (bodies.len(), free.len(), held.len());
        self.steps.push(step);
        self.intrusions = bodies.first().map_or(0, |b| b.intrusions);
        let impulses: Vec<_> = held.iter().map(|b| (step, b.first_tag, b.impulse, b.angular_impulse)).collect();
        let block = if self.blocks.len > 0 { self.blocks.locate(step).map(|(k, _)| k) } else { None };
        if block.is_some() && block != self.last_block {
            self.marks.push(impulses.clone());
            self.last_block = block;
        }
        self.last_impulse = impulses;
        if !free.is_empty() {
            let conserved = held.is_empty();
            let (mut t, mut w) = (0.0, 0.0);
            for b in &free {
                let v2: f64 = b.velocity[..d].iter().map(|x| x * x).sum();
                let share = if conserved { 1.0 - b.mass / self.total_mass } else { 1.0 };
                t += b.mass * v2 / share;
                // ω · I ω with ω in the body frame: the report's angular
                // velocity is in the space frame, I about the principal axes.
                w += rot_energy2(b);
            }
            self.kt_t.push(t / (d * free.len()) as f64);
            self.kt_r.push(w / (r * free.len()) as f64);
        }
        if !held.is_empty() {
            let n = held.len() as f64;
            for k in 0..d {
                self.drag.push(held.iter().map(|b| b.force[k]).sum::<f64>() / n);
            }
            let ks: &[usize] = if d == 2 { &[2] } else { &[0, 1, 2] };
            for &k in ks {
                self.drag.push(held.iter().map(|b| b.torque[k]).sum::<f64>() / n);
            }
        }
    }

    pub(super) fn finish(&self, ctx: &ObserveContext, res: &mut Results) {
        let (bodies, free, held) = self.counts;
        let d = self.dim;
        let r = self.rot_dof();
        let w = d + r;
        let comp = |k: usize| -> Vec<f64> { self.drag.chunks_exact(w).map(|c| c[k]).collect() };
        let result = BodyResult {
            bodies,
            free,
            held,
            samples: self.steps.len(),
            translational_temperature: (!self.kt_t.is_empty()).then(|| block_average(&self.kt_t)),
            rotational_temperature: (!self.kt_r.is_empty()).then(|| block_average(&self.kt_r)),
            force: if self.drag.is_empty() { Vec::new() } else { (0..d).map(|k| block_average(&comp(k))).collect() },
            torque: if self.drag.is_empty() { Vec::new() } else { (d..w).map(|k| block_average(&comp(k))).collect() },
            held_bodies: self.held_forces(ctx.dt),
            total_held_force: None,
            intrusions: self.intrusions,
        };
        let mut result = result;
        if !result.held_bodies.is_empty() {
            result.total_held_force =
                Some((0..d).map(|k| result.held_bodies.iter().map(|h| h.force_from_impulse[k]).sum()).collect());
        }
        if self.intrusions > 0 {
            res.warnings.push(format!(
                "body: {} times a mobile particle was left inside a body after the bounce-back (bodies touching?)",
                self.intrusions
            ));
        }
        if let Some(t) = &result.translational_temperature
            && t.samples > 1
            && ctx.kt > 0.0
            && ((t.mean - ctx.kt) / t.stderr).abs() > 4.0
        {
            res.warnings.push(format!(
                "body: the free bodies' translational kT is {} against system.kT = {} (more than 4 standard errors off)",
                t.display(4),
                ctx.kt
            ));
        }
        if let Ok(v) = serde_json::to_value(&result) {
            res.extra.insert("body".into(), v);
        }
        let mut columns = vec![
            ("step".into(), self.steps.iter().map(|&s| s as f64).collect::<Vec<f64>>()),
            ("time".into(), self.steps.iter().map(|&s| s as f64 * ctx.dt).collect()),
        ];
        if !self.kt_t.is_empty() {
            columns.push(("translational_temperature".into(), self.kt_t.clone()));
            columns.push(("rotational_temperature".into(), self.kt_r.clone()));
        }
        if !self.drag.is_empty() {
            let axes = ["x", "y", "z"];
            for k in 0..d {
                columns.push((format!("force_{}", axes[k]), comp(k)));
            }
            let names: &[&str] = if d == 2 { &["z"] } else { &axes };
            for (k, a) in names.iter().enumerate() {
                columns.push((format!("torque_{a}"), comp(d + k)));
            }
        }
        res.series.push(Series { name: "body".into(), columns });
    }
}

impl BodyObserver {
    /// ΔI/Δt of each held body between the first and the latest sample,
    /// and the standard error of the blocks' quotients.
    fn held_forces(&self, dt: f64) -> Vec<HeldForce> {
        let d = self.dim;
        let mut ends = self.marks.clone();
        if ends.last().is_some_and(|m| m.first().map(|x| x.0) != self.last_impulse.first().map(|x| x.0)) {
            ends.push(self.last_impulse.clone());
        }
        let Some(first) = ends.first() else { return Vec::new() };
        let ks: Vec<usize> = if d == 2 { vec![2] } else { vec![0, 1, 2] };
        let quotient = |a: &Mark, b: &Mark| {
            let t = (b.0 - a.0) as f64 * dt;
            let f: Vec<f64> = (0..d).map(|k| (b.2[k] - a.2[k]) / t).collect();
            let tq: Vec<f64> = ks.iter().map(|&k| (b.3[k] - a.3[k]) / t).collect();
            (f, tq)
        };
        let stderr = |rows: &[Vec<f64>], k: usize| -> f64 {
            let n = rows.len();
            if n < 2 {
                return f64::NAN;
            }
            let m = rows.iter().map(|r| r[k]).sum::<f64>() / n as f64;
            (rows.iter().map(|r| (r[k] - m).powi(2)).sum::<f64>() / ((n - 1) * n) as f64).sqrt()
        };
        (0..first.len())
            .filter_map(|b| {
                let path: Vec<_> = ends.iter().filter_map(|m| m.get(b)).collect();
                let (a, z) = (path.first()?, path.last()?);
                if z.0 <= a.0 || path.iter().any(|x| x.1 != a.1) {
                    return None;
                }
                let (force, torque) = quotient(a, z);
                let blocks: Vec<_> = path.windows(2).map(|w| quotient(w[0], w[1])).collect();
                let fs: Vec<Vec<f64>> = blocks.iter().map(|x| x.0.clone()).collect();
                let ts: Vec<Vec<f64>> = blocks.iter().map(|x| x.1.clone()).collect();
                Some(HeldForce {
                    first_tag: a.1,
                    force_from_impulse_stderr: (0..force.len()).map(|k| stderr(&fs, k)).collect(),
                    torque_from_impulse_stderr: (0..torque.len()).map(|k| stderr(&ts, k)).collect(),
                    force_from_impulse: force,
                    torque_from_impulse: torque,
                })
            })
            .collect()
    }
}

/// ω · I ω (twice the rotational kinetic energy) of a body from its report:
/// ω in the body frame is q⁻¹ Ω.
fn rot_energy2(b: &BodyReport) -> f64 {
    let q = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
        b.orientation[0],
        b.orientation[1],
        b.orientation[2],
        b.orientation[3],
    ));
    let w = q.inverse_transform_vector(&nalgebra::Vector3::from(b.angular_velocity));
    (0..3).map(|k| b.inertia[k] * w[k] * w[k]).sum()
}

/// Its `fluctus check` line and the numbers it holds (up to 8 per sample).
pub(super) fn plan(p: &PlanInput) -> (String, f64) {
    let samples = p.production / p.every;
    (format!("; {samples} samples of the bodies' temperatures, force and torque"), 8.0 * samples as f64)
}
