//! The summary's own samples: (step, kT, P) after every production step,
//! from which `summary.json` takes the temperature and pressure with their
//! block-averaged errors. Kept in the checkpoint, so a restarted run's
//! statistics cover the whole run.

use crate::sim::Engine;

/// (step, kinetic temperature, pressure) after every step past `start`.
#[derive(Clone, Debug, Default)]
pub struct ThermoSamples {
    start: u64,
    pub samples: Vec<(u64, f64, f64)>,
}

impl ThermoSamples {
    /// Samples after step `equilibration`; `saved` are those of a checkpoint.
    pub fn new(equilibration: u64, saved: Vec<(u64, f64, f64)>) -> Self {
        ThermoSamples { start: equilibration, samples: saved }
    }
    /// After a good step.
    pub fn sample(&mut self, e: &dyn Engine) {
        if e.step() > self.start {
            let t = e.thermo();
            self.samples.push((t.step, t.temperature, t.pressure));
        }
    }
}
