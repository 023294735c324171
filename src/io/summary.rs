//! `summary.json`: the contract with users and external checks. Fields may be
//! added, never renamed.

use crate::error::{Error, Result};
use crate::observe::{ConfigurationalResult, DiffusionResult, VelocityDistributionResult, ViscosityResult};
use crate::stats::MeanEstimate;
use serde::Serialize;
use std::path::Path;

#[derive(Clone, Debug, Serialize)]
pub struct Observables {
    /// Kinetic temperature, D N − D degrees of freedom, post-equilibration
    /// steps, read at the end of each step (every integrator).
    pub temperature: MeanEstimate,
    /// `baoab` only: the kinetic temperature read right after the thermostat
    /// sweep of each step (mid-step velocities); at Δt = 0.04 it differs from
    /// `temperature` by ≈ 2 %.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_after_thermostat: Option<MeanEstimate>,
    /// Kinetic plus the virial of all pair-force parts (as LAMMPS pair dpd).
    pub pressure: MeanEstimate,
    /// Total momentum Σ m v at the last step.
    pub momentum: Vec<f64>,
    /// Taylor–Green cases only: the measured kinetic-energy decay rate and 4νk².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kinetic_energy_decay_rate: Option<DecayRate>,
    /// SPH/SDPD only: the mean particle density at the last step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// `[[observe]] kind = "viscosity"`: Green–Kubo shear viscosity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub viscosity: Option<ViscosityResult>,
    /// `vacf` and `msd`: one entry per method and species.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub diffusion: Vec<DiffusionResult>,
    /// `configurational-temperature`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_configurational: Option<ConfigurationalResult>,
    /// Kinetic temperature per axis, at the samples of `velocity-distribution`
    /// or `configurational-temperature`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_components: Option<Vec<MeanEstimate>>,
    /// `velocity-distribution`: Kolmogorov–Smirnov test against Maxwell–Boltzmann.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_distribution: Option<VelocityDistributionResult>,
    /// The results of observables added since, each under its own key
    /// (written by the observable itself: [`crate::observe::Results::extra`]).
    #[serde(flatten, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub extra: std::collections::BTreeMap<String, serde_json::Value>,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct DecayRate {
    pub value: f64,
    pub analytic: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub fluctus_version: String,
    pub case: String,
    /// "ok", "unstable", "interrupted" or "error".
    pub status: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    pub dimension: usize,
    pub particles: usize,
    /// The step the run ended at.
    pub steps: u64,
    /// `integrator.steps` of the case.
    pub steps_requested: u64,
    pub dt: f64,
    pub threads: usize,
    pub seed: u64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    /// SHA-256 of the final positions (wrapped), images and velocities: exact
    /// bit patterns, little-endian, in tag order.
    pub state_digest: String,
    pub neighbour_builds: u64,
    pub observables: Observables,
    /// Files written beside the summary (time series and plots).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<String>,
    /// What the observables could not do as asked.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// The checkpoint step a `--restart` continued from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restarted_from_step: Option<u64>,
}

impl Summary {
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Other(e.to_string()))?;
        write_atomic(path, &(text + "\n"))
    }
}

/// Writes `text` to a temporary file unique to this process and renames it
/// over `path`: a reader sees the old file or the new one, never a torn one.
pub(crate) fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = crate::io::unique_tmp(path);
    if let Err(e) = std::fs::write(&tmp, text) {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(&tmp, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Writes a minimal summary with status "error" (for failures after the
/// output folder exists). `previous` is the text of the summary this one
/// replaces (a failed restart): it is kept under `"previous"` (parsed when
/// it is JSON, else as the raw text), so nothing already written is lost.
pub fn write_error(path: &Path, case: &str, message: &str, previous: Option<&str>) -> Result<()> {
    let mut v = serde_json::json!({
        "fluctus_version": env!("CARGO_PKG_VERSION"),
        "case": case,
        "status": "error",
        "message": message,
    });
    if let Some(text) = previous {
        v["previous"] = serde_json::from_str(text).unwrap_or_else(|_| serde_json::Value::String(text.to_string()));
    }
    write_atomic(path, &(serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"))
}
