//! The summary's own samples: (step, kT, P) after every production step,
//! from which `summary.json` takes the temperature and pressure with their
//! block-averaged errors. Kept in the checkpoint, so a restarted run's
//! statistics cover the whole run.

use crate::sim::Engine;

/// (step, kinetic temperature, pressure) after every step past `start`,
/// and, for schemes that read it (`baoab`), the kinetic temperature right
/// after the thermostat sweep of the same steps.
#[derive(Clone, Debug, Default)]
pub struct ThermoSamples {
    start: u64,
    pub samples: Vec<(u64, f64, f64)>,
    pub after_thermostat: Vec<f64>,
}

impl ThermoSamples {
    /// Samples after step `equilibration`; `saved` and `saved_after` are
    /// those of a checkpoint.
    pub fn new(equilibration: u64, saved: Vec<(u64, f64, f64)>, saved_after: Vec<f64>) -> Self {
        ThermoSamples { start: equilibration, samples: saved, after_thermostat: saved_after }
    }
    /// After a good step.
    pub fn sample(&mut self, e: &dyn Engine) {
        if e.step() > self.start {
            let t = e.thermo();
            self.samples.push((t.step, t.temperature, t.pressure));
            if let Some(k) = t.temperature_after_thermostat {
                self.after_thermostat.push(k);
            }
        }
    }
}
