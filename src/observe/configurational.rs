//! The configurational temperature of the conservative forces
//! (`kind = "configurational-temperature"`), kT_conf = ⟨Σ|∇U|²⟩ / ⟨Σ∇²U⟩,
//! from one extra sweep of the engine per sample.

use super::plan::PlanInput;
use crate::sim::Engine;
use crate::stats::block_average;
use serde::{Deserialize, Serialize};

use super::ObserveContext;
use super::common::{Results, Segments, Series};

#[derive(Clone, Debug, Serialize)]
pub struct ConfigurationalResult {
    /// kT_conf = ⟨Σ|∇U|²⟩ / ⟨Σ∇²U⟩.
    pub mean: f64,
    /// Delta method on block averages of Σ|∇U|² − kT_conf Σ∇²U.
    pub stderr: f64,
    pub samples: usize,
}

/// The sums (Σ_i |∇_i U|², Σ_i ∇_i² U) of each sampled production step.
/// (Saved as the tuple (seg, every, num, den) it was: postcard writes a
/// struct as the tuple of its fields.)
#[derive(Serialize, Deserialize)]
pub(super) struct Configurational {
    seg: Segments,
    every: u64,
    /// Σ|∇U|² per sample.
    num: Vec<f64>,
    /// Σ∇²U per sample.
    den: Vec<f64>,
}

impl Configurational {
    pub(super) fn new(every: u64, ctx: &ObserveContext) -> Self {
        Configurational { seg: ctx.segments(1), every, num: Vec::new(), den: Vec::new() }
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    /// Adds the sums at the engine's current positions, or says why the
    /// physics has none.
    pub(super) fn sample(&mut self, e: &mut dyn Engine) -> Result<(), String> {
        let (num, den) = e.configurational()?;
        self.num.push(num);
        self.den.push(den);
        Ok(())
    }

    pub(super) fn finish(&self, res: &mut Results) {
        let (num, den) = (&self.num, &self.den);
        if num.is_empty() {
            return;
        }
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
}

/// Its `fluctus check` line and the numbers it holds (two per sample).
pub(super) fn plan(p: &PlanInput) -> (String, f64) {
    (format!("; {} samples, each one extra force sweep for Σ|∇U|² and Σ∇²U", p.production / p.every), 0.0)
}
