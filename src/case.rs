//! Case and model files (TOML): parsing, `--set` overrides, model resolution
//! and validation. Unknown keys are rejected; every error names the file, the
//! key and what is allowed.
//!
//! A case names its system, particle species, pair interactions (a model from
//! `models/` plus inline overrides), integrator and outputs. The key names are a
//! contract (see the README); new keys may be added, none renamed.

use crate::error::{Error, Result};
use crate::noise::{COUNTER_FIELD_LIMIT, NoiseKind};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub system: SystemSpec,
    pub particles: Vec<ParticleSpec>,
    #[serde(default)]
    pub pair: Vec<toml::Table>,
    pub integrator: IntegratorSpec,
    #[serde(default)]
    pub output: OutputSpec,
    #[serde(default)]
    pub neighbour: NeighbourSpec,
    /// The observables to measure (`[[observe]]`); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub observe: Vec<ObserveSpec>,
}

/// One `[[observe]]` entry. All sampling runs after `integrator.equilibration`.
/// The correlation observables split the production run into `segments`
/// equal, independent segments (default 8): each gives its own estimate and
/// the errors are the segments' standard error. `window` is the longest lag
/// (time units) and may be at most half a segment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ObserveSpec {
    /// Green–Kubo shear viscosity from the traceless pressure tensor,
    /// sampled every step (the random stress is white: its lag-0 term needs
    /// every step; README, "Observables").
    Viscosity {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
    },
    /// Velocity autocorrelation per species and D from its integral.
    Vacf {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
    },
    /// Mean-squared displacement per species (all time origins) and D from
    /// its slope, fitted from `fit_from` (default window/4) to `window`.
    Msd {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fit_from: Option<f64>,
    },
    /// Radial distribution function of all particles up to `r_max`
    /// (default: half the shortest box edge), `bins` shells (default 100).
    Rdf {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        r_max: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        bins: Option<u64>,
    },
    /// Velocity-component histograms per species and a Kolmogorov–Smirnov
    /// test against Maxwell–Boltzmann at the case's kT.
    VelocityDistribution {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        bins: Option<u64>,
    },
    /// Configurational temperature of the conservative forces (and the
    /// per-component kinetic temperatures).
    ConfigurationalTemperature {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
    },
}

impl ObserveSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            ObserveSpec::Viscosity { .. } => "viscosity",
            ObserveSpec::Vacf { .. } => "vacf",
            ObserveSpec::Msd { .. } => "msd",
            ObserveSpec::Rdf { .. } => "rdf",
            ObserveSpec::VelocityDistribution { .. } => "velocity-distribution",
            ObserveSpec::ConfigurationalTemperature { .. } => "configurational-temperature",
        }
    }
    /// Sampling interval in steps (its default per kind).
    pub fn every(&self) -> u64 {
        match self {
            ObserveSpec::Viscosity { .. } => 1,
            ObserveSpec::Vacf { every, .. } => every.unwrap_or(1),
            ObserveSpec::Msd { every, .. } => every.unwrap_or(10),
            ObserveSpec::Rdf { every, .. } => every.unwrap_or(100),
            ObserveSpec::VelocityDistribution { every, .. } => every.unwrap_or(100),
            ObserveSpec::ConfigurationalTemperature { every, .. } => every.unwrap_or(10),
        }
    }
    pub fn segments(&self) -> u64 {
        match self {
            ObserveSpec::Viscosity { segments, .. }
            | ObserveSpec::Vacf { segments, .. }
            | ObserveSpec::Msd { segments, .. } => segments.unwrap_or(8),
            _ => 1,
        }
    }
    pub fn window(&self) -> Option<f64> {
        match self {
            ObserveSpec::Viscosity { window, .. }
            | ObserveSpec::Vacf { window, .. }
            | ObserveSpec::Msd { window, .. } => Some(*window),
            _ => None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    pub dimension: usize,
    #[serde(rename = "box")]
    pub box_: Vec<f64>,
    #[serde(rename = "kT")]
    pub kt: f64,
    pub seed: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    pub species: String,
    #[serde(default = "one")]
    pub mass: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub number_density: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// A flow added to the thermal velocities: "taylor-green" (2-D:
    /// u = U sin(kx) cos(ky), v = −U cos(kx) sin(ky), k = 2π/L).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_flow: Option<String>,
    /// U of `initial_flow`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow_amplitude: Option<f64>,
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum IntegratorKind {
    /// Velocity-Verlet, dissipative force at the half-step velocity (λ = ½).
    #[serde(rename = "vv")]
    Vv,
    /// Groot–Warren modified velocity-Verlet with λ.
    #[serde(rename = "gw-vv")]
    GwVv,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    pub kind: IntegratorKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    pub dt: f64,
    pub steps: u64,
    #[serde(default)]
    pub equilibration: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    #[serde(default = "hundred")]
    pub thermo_every: u64,
    #[serde(default)]
    pub trajectory_every: u64,
    #[serde(default)]
    pub checkpoint_every: u64,
}

fn hundred() -> u64 {
    100
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { thermo_every: 100, trajectory_every: 0, checkpoint_every: 0 }
    }
}

/// Neighbour-list settings (an extension of the core contract).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeighbourSpec {
    /// Verlet skin beyond the largest cutoff. The default 0 rebuilds the list
    /// in every force sweep: for DPD fluids (thermal speeds ≈ 1, Δt ≈ 0.01–0.04,
    /// r_c = 1) some particle crosses half of any affordable skin within a
    /// step or two, and the sweep costs less than a list 2–3 times longer
    /// (measured, N = 24 000, 2 threads: skin 0 / 0.1 / 0.2 / 0.3 give 3.73 /
    /// 3.23 / 2.76 / 2.45 M particle-steps/s at Δt = 0.04 and 3.71 / 3.40 /
    /// 3.67 / 3.76 M at Δt = 0.01). Slow, dense or long-ranged physics wants
    /// a skin: SPH/SDPD pairs default to 0.2 h (see [`PairPhysics::default_skin`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin: Option<f64>,
}

/// The physics of one `[[pair]]` entry once its model is resolved.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PairPhysics {
    /// Groot–Warren DPD: soft repulsion plus the DPD thermostat.
    Dpd(DpdSpec),
    /// DPD thermostat only (dissipative + random), as LAMMPS dpd/tstat.
    DpdTstat(TstatSpec),
    /// Lennard-Jones, truncated (and shifted when `shift`).
    Lj(LjSpec),
    /// Weeks–Chandler–Andersen: LJ cut at 2^{1/6} σ and shifted.
    Wca(WcaSpec),
    /// SDPD (Español & Revenga 2003): SPH with thermal fluctuations at kT.
    Sdpd(SphSpec),
    /// Deterministic SPH (no fluctuations, whatever kT).
    Sph(SphSpec),
}

/// SPH/SDPD parameters (README, "SPH and SDPD").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphSpec {
    /// Kernel name ([`crate::kernel::KERNEL_NAMES`]).
    #[serde(default = "lucy")]
    pub kernel: String,
    /// Kernel support radius (W = 0 for r ≥ h; LAMMPS's `h`).
    pub h: f64,
    /// Shear viscosity η.
    pub eta: f64,
    /// Bulk viscosity ζ (`general` form only).
    #[serde(default)]
    pub zeta: f64,
    /// "ideal" (p = c0² ρ) or "tait" (p = c0² ρ0/γ [(ρ/ρ0)^γ − 1] + background).
    #[serde(default = "tait")]
    pub eos: String,
    /// Sound speed (at ρ0 for Tait).
    pub c0: f64,
    /// Reference density (Tait) and initial density (continuity).
    #[serde(default = "onef")]
    pub rho0: f64,
    #[serde(default = "seven")]
    pub tait_gamma: f64,
    #[serde(default)]
    pub background_pressure: f64,
    /// "general", "morris" or "central" ([`crate::sph::ViscousForm`]).
    #[serde(default = "general")]
    pub viscous_form: String,
    /// "summation" or "continuity".
    #[serde(default = "summation")]
    pub density: String,
    /// "gaussian" (default) or "uniform" Wiener increments (same covariance).
    #[serde(default)]
    pub noise: NoiseKind,
    /// Set to true to run above the time-step limits' refusal factor.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_large_dt: bool,
}

fn lucy() -> String {
    "lucy".into()
}
fn tait() -> String {
    "tait".into()
}
fn general() -> String {
    "general".into()
}
fn summation() -> String {
    "summation".into()
}
fn onef() -> f64 {
    1.0
}
fn seven() -> f64 {
    7.0
}

/// `run` refuses a time step this many times above the smallest SPH limit
/// (unless `allow_large_dt`); above 1× it warns.
pub const DT_REFUSE_FACTOR: f64 = 4.0;

/// One time-step limit: its name, the formula as printed, and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct DtLimit {
    pub name: &'static str,
    pub formula: String,
    pub value: f64,
}

impl SphSpec {
    /// The explicit-integration limits of Morris, Fox & Zhu (J. Comput.
    /// Phys. 136, 214 (1997), eqs. 23–25) with *their* smoothing length
    /// h_s = h/2 (their cubic spline has support 2 h_s; our `h` is the
    /// support radius): Δt ≤ 0.25 h_s/c0 (acoustic CFL), Δt ≤ 0.125 h_s²/ν
    /// (viscous, ν = η/ρ0), Δt ≤ 0.25 √(h_s/|a|max) (force, when the largest
    /// acceleration is known).
    pub fn time_step_limits(&self, max_accel: Option<f64>) -> Vec<DtLimit> {
        let hs = 0.5 * self.h;
        let mut v = vec![DtLimit {
            name: "acoustic (CFL)",
            formula: format!("0.25 h_s / c0 = 0.25 × {hs} / {}", self.c0),
            value: 0.25 * hs / self.c0,
        }];
        let nu = self.eta / self.rho0;
        if nu > 0.0 {
            v.push(DtLimit {
                name: "viscous",
                formula: format!("0.125 h_s² / ν = 0.125 × {hs}² / {nu}"),
                value: 0.125 * hs * hs / nu,
            });
        }
        if let Some(a) = max_accel.filter(|a| *a > 0.0 && a.is_finite()) {
            v.push(DtLimit {
                name: "force",
                formula: format!("0.25 √(h_s / |a|max) = 0.25 √({hs} / {a:.4e})"),
                value: 0.25 * (hs / a).sqrt(),
            });
        }
        v
    }

    pub fn eos(&self) -> crate::eos::Eos {
        match self.eos.as_str() {
            "ideal" => crate::eos::Eos::Ideal { c: self.c0 },
            _ => crate::eos::Eos::tait(self.c0, self.rho0, self.tait_gamma, self.background_pressure),
        }
    }
    pub fn form(&self) -> crate::sph::ViscousForm {
        crate::sph::ViscousForm::parse(&self.viscous_form).unwrap_or(crate::sph::ViscousForm::General)
    }
    pub fn density_mode(&self) -> crate::sph::DensityMode {
        crate::sph::DensityMode::parse(&self.density).unwrap_or(crate::sph::DensityMode::Summation)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DpdSpec {
    pub a: f64,
    pub gamma: f64,
    pub cutoff: f64,
    /// Weight exponent: w_D = w^s, w_R = w^{s/2} (2 = standard).
    #[serde(default = "two")]
    pub s: f64,
    #[serde(default)]
    pub noise: NoiseKind,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TstatSpec {
    pub gamma: f64,
    pub cutoff: f64,
    #[serde(default = "two")]
    pub s: f64,
    #[serde(default)]
    pub noise: NoiseKind,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LjSpec {
    pub epsilon: f64,
    pub sigma: f64,
    pub cutoff: f64,
    #[serde(default)]
    pub shift: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WcaSpec {
    pub epsilon: f64,
    pub sigma: f64,
}

fn two() -> f64 {
    2.0
}

impl PairPhysics {
    /// The kind's name as case and model files spell it.
    pub fn kind(&self) -> &'static str {
        match self {
            PairPhysics::Dpd(_) => "dpd",
            PairPhysics::DpdTstat(_) => "dpd-tstat",
            PairPhysics::Lj(_) => "lj",
            PairPhysics::Wca(_) => "wca",
            PairPhysics::Sdpd(_) => "sdpd",
            PairPhysics::Sph(_) => "sph",
        }
    }
    /// The SPH parameters and whether fluctuations are on, for SPH/SDPD.
    pub fn sph(&self) -> Option<(&SphSpec, bool)> {
        match self {
            PairPhysics::Sdpd(p) => Some((p, true)),
            PairPhysics::Sph(p) => Some((p, false)),
            _ => None,
        }
    }
    /// The neighbour skin used when the case gives none: 0 for DPD-like
    /// physics (see [`NeighbourSpec`]), 0.2 h for SPH/SDPD, whose particles
    /// move ≈ 0.01 h per step (measured in `bench/`, README).
    pub fn default_skin(&self) -> f64 {
        match self.sph() {
            Some((p, _)) => 0.2 * p.h,
            None => 0.0,
        }
    }
    /// γ of the DPD thermostat part, if there is one.
    pub fn thermostat_gamma(&self) -> Option<f64> {
        match self {
            PairPhysics::Dpd(p) => Some(p.gamma),
            PairPhysics::DpdTstat(p) => Some(p.gamma),
            _ => None,
        }
    }
    /// (ε, σ) of a Lennard-Jones part, if there is one.
    pub fn lj_scales(&self) -> Option<(f64, f64)> {
        match self {
            PairPhysics::Lj(p) => Some((p.epsilon, p.sigma)),
            PairPhysics::Wca(p) => Some((p.epsilon, p.sigma)),
            _ => None,
        }
    }
    /// Largest range at which this physics acts.
    pub fn cutoff(&self) -> f64 {
        match self {
            PairPhysics::Dpd(p) => p.cutoff,
            PairPhysics::DpdTstat(p) => p.cutoff,
            PairPhysics::Lj(p) => p.cutoff,
            PairPhysics::Wca(p) => 2f64.powf(1.0 / 6.0) * p.sigma,
            PairPhysics::Sdpd(p) | PairPhysics::Sph(p) => p.h,
        }
    }
}

/// Pair kinds that exist without a model file.
pub const BUILTIN_KINDS: [&str; 6] = ["dpd", "dpd-tstat", "lj", "wca", "sdpd", "sph"];

/// One resolved `[[pair]]`.
#[derive(Clone, Debug, Serialize)]
pub struct ResolvedPair {
    pub between: [String; 2],
    /// The model name as the case gave it.
    pub model: String,
    /// The model file it came from, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_file: Option<String>,
    pub physics: PairPhysics,
}

/// A parsed, resolved and validated case.
#[derive(Clone, Debug)]
pub struct ResolvedCase {
    /// Path of the case file as given.
    pub file: String,
    /// Case file stem (default output folder name).
    pub name: String,
    pub case: Case,
    pub pairs: Vec<ResolvedPair>,
}

impl ResolvedCase {
    pub fn species_index(&self, name: &str) -> Option<usize> {
        self.case.particles.iter().position(|p| p.species == name)
    }
    pub fn max_cutoff(&self) -> f64 {
        self.pairs.iter().map(|p| p.physics.cutoff()).fold(0.0, f64::max)
    }
    /// The resolved case as a case file (`fluctus check --emit-case`): each
    /// pair's model expanded into its built-in kind and every parameter, so
    /// that `check` and `run` accept it again and it runs the same trajectory
    /// bit for bit (floats are written in their shortest exact form). Comments
    /// at the top name the model each pair came from.
    pub fn to_toml(&self) -> String {
        let mut v = toml::Table::try_from(&self.case).unwrap_or_default();
        let mut head = format!("# {} resolved by fluctus {}\n", self.file, env!("CARGO_PKG_VERSION"));
        let pairs: Vec<toml::Value> = self
            .pairs
            .iter()
            .enumerate()
            .map(|(n, p)| {
                let mut t = toml::Table::try_from(&p.physics).unwrap_or_default();
                t.remove("kind");
                t.insert(
                    "between".into(),
                    toml::Value::Array(p.between.iter().map(|s| toml::Value::String(s.clone())).collect()),
                );
                t.insert("model".into(), toml::Value::String(p.physics.kind().into()));
                let from = p.model_file.as_ref().map_or(String::new(), |f| format!(" ({f})"));
                head += &format!("# pair.{n}: model `{}`{from}\n", p.model);
                toml::Value::Table(t)
            })
            .collect();
        v.insert("pair".into(), toml::Value::Array(pairs));
        head + &toml::to_string(&v).unwrap_or_default()
    }
    /// Total particle count the case creates.
    pub fn particle_count(&self) -> u64 {
        (0..self.case.particles.len()).map(|s| self.species_count(s)).sum()
    }
    /// Particles of species `s` (index in case order) the case creates.
    pub fn species_count(&self, s: usize) -> u64 {
        let l = &self.case.system.box_;
        let vol: f64 = l.iter().product();
        let Some(p) = self.case.particles.get(s) else { return 0 };
        if let Some(c) = p.count {
            c
        } else if let Some(rho) = p.number_density {
            (rho * vol).round() as u64
        } else {
            lattice_cells(l, p.spacing.unwrap_or(1.0)).iter().product::<usize>() as u64
        }
    }
}

/// Checks `integrator.dt` against the SPH/SDPD limits: a warning per limit
/// exceeded, an input error above [`DT_REFUSE_FACTOR`] times the smallest
/// (unless the pair sets `allow_large_dt = true`).
pub fn check_time_step(rc: &ResolvedCase, max_accel: Option<f64>) -> Result<Vec<String>> {
    let dt = rc.case.integrator.dt;
    let mut warnings = Vec::new();
    for (n, p) in rc.pairs.iter().enumerate() {
        let Some((spec, _)) = p.physics.sph() else { continue };
        let limits = spec.time_step_limits(max_accel);
        let list: Vec<String> = limits.iter().map(|l| format!("{} {} = {:.4e}", l.name, l.formula, l.value)).collect();
        let min = limits.iter().map(|l| l.value).fold(f64::INFINITY, f64::min);
        if dt > DT_REFUSE_FACTOR * min && !spec.allow_large_dt {
            return Err(Error::input(
                &rc.file,
                "integrator.dt",
                format!(
                    "{dt} is more than {DT_REFUSE_FACTOR}× the smallest time-step limit of pair.{n} ({min:.4e}): {}; reduce dt, or set pair.{n}.allow_large_dt = true to run anyway",
                    list.join("; ")
                ),
            ));
        }
        for l in limits.iter().filter(|l| dt > l.value) {
            warnings.push(format!(
                "integrator.dt = {dt} is above the {} limit of pair.{n}: {} = {:.4e}",
                l.name, l.formula, l.value
            ));
        }
    }
    Ok(warnings)
}

/// Sites per axis of a simple-cubic (square in 2-D) lattice of spacing `a`
/// filling the box (the validation requires `a` to divide every edge).
pub fn lattice_cells(box_: &[f64], a: f64) -> Vec<usize> {
    box_.iter().map(|l| ((l / a).round() as usize).max(1)).collect()
}

/// Applies one `--set PATH=VALUE` to a TOML table. Path components that are
/// integers index arrays (`pair.0.a`); VALUE is a TOML value (`0.02`, `[8,8,8]`,
/// `"gw-vv"`), or a bare string if it does not parse as one.
pub fn apply_set(table: &mut toml::Table, assignment: &str) -> Result<()> {
    let bad = |m: &str| Error::input("--set", assignment, m);
    let (path, value) =
        assignment.split_once('=').ok_or_else(|| bad("expected PATH=VALUE, e.g. integrator.dt=0.02"))?;
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.to_string())),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad("empty path component"));
    }
    let mut cur: &mut toml::Value =
        table.entry(parts[0].to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for (depth, part) in parts.iter().enumerate().skip(1) {
        cur = match cur {
            toml::Value::Table(t) => {
                t.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let idx: usize = part
                    .parse()
                    .map_err(|_| bad(&format!("`{}` is an array: index it with a number", parts[..depth].join("."))))?;
                let len = a.len();
                a.get_mut(idx).ok_or_else(|| {
                    bad(&format!("index {idx} is out of range (`{}` has {len} entries)", parts[..depth].join(".")))
                })?
            }
            _ => {
                return Err(bad(&format!("`{}` is a value, not a table", parts[..depth].join("."))));
            }
        };
    }
    *cur = value;
    Ok(())
}

/// Deserializes `value` into `T`, naming the failing key (`prefix.key`).
fn typed<T: DeserializeOwned>(value: toml::Value, file: &str, prefix: &str) -> Result<T> {
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        let inner = dotted(&e.path().to_string());
        let key = match (prefix.is_empty(), inner == ".") {
            (true, _) => inner,
            (false, true) => prefix.to_string(),
            (false, false) => format!("{prefix}.{inner}"),
        };
        let mut message = plain_types(e.into_inner().message().trim());
        if message.contains("missing field `seed`") {
            message.push_str(" (the seed is required: fluctus has no hidden default seed)");
        }
        Error::input(file, key, message)
    })
}

/// A TOML syntax error as `line L, column C: what` (duplicate keys are
/// syntax errors in TOML and are named by the parser).
fn syntax_error(file: &str, text: &str, e: &toml::de::Error) -> Error {
    let mut message = e.message().trim().to_string();
    let at = e.span().map(|sp| {
        let before = text.get(..sp.start).unwrap_or(text);
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        // The text the error points at (a duplicate key's name, say).
        let here = text.get(sp.clone()).unwrap_or("").trim();
        if !here.is_empty() && here.len() <= 60 && !here.contains('\n') {
            message = format!("{message} (at `{here}`)");
        }
        format!("line {line}, column {col}: ")
    });
    Error::input(file, "(syntax)", format!("not valid TOML at {}{message}", at.unwrap_or_default()))
}

/// Serde's wording of the expected types, in the words of the case file.
fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    // Longer patterns first.
    for (rust, plain) in [
        ("internally tagged enum ObserveSpec", "a table with a `kind`"),
        ("a sequence", "an array"),
        ("a map", "a table"),
        ("a boolean", "true or false"),
        ("unit variant", "value"),
    ] {
        m = m.replace(rust, plain);
    }
    let words: Vec<String> = m
        .split(' ')
        .map(|w| {
            let core = w.trim_end_matches([',', '.', ';', ')']);
            let tail = &w[core.len()..];
            let plain = match core {
                "f64" | "f32" => "a number",
                "u64" | "u32" | "u16" | "u8" | "usize" => "a whole number ≥ 0",
                "i64" | "i32" => "a whole number",
                _ => return w.to_string(),
            };
            format!("{plain}{tail}")
        })
        .collect();
    let mut m = words.join(" ");
    // `struct FooSpec` / `struct Case` → a table.
    while let Some(i) = m.find("struct ") {
        let rest = &m[i + 7..];
        let end = rest.find(|c: char| !c.is_alphanumeric() && c != '_').unwrap_or(rest.len());
        m = format!("{}a table{}", &m[..i], &rest[end..]);
    }
    m.replace("a a table", "a table")
}

/// `particles[0].count` → `particles.0.count`: one spelling of key paths, the
/// one `--set` takes.
fn dotted(path: &str) -> String {
    path.replace('[', ".").replace(']', "")
}

/// Reads and resolves a case file, applying `--set` overrides first.
pub fn load(path: &Path, sets: &[String]) -> Result<ResolvedCase> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(&file, "(file)", format!("cannot read: {e}")))?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(&file, &text, &e))?;
    for s in sets {
        apply_set(&mut table, s)?;
    }
    let case: Case = typed(toml::Value::Table(table), &file, "")?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into());
    let model_dirs = model_search_path(path);
    let mut pairs = Vec::new();
    for (n, raw) in case.pair.iter().enumerate() {
        pairs.push(resolve_pair(raw, n, &file, &model_dirs)?);
    }
    let rc = ResolvedCase { file, name, case, pairs };
    validate(&rc)?;
    Ok(rc)
}

/// Where model files are looked up: `$FLUCTUS_MODELS`, then `models/` beside
/// and above the case file's folder, then `./models`.
pub fn model_search_path(case_path: &Path) -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Ok(p) = std::env::var("FLUCTUS_MODELS") {
        dirs.extend(std::env::split_paths(&p));
    }
    let parent = case_path.parent().unwrap_or(Path::new("."));
    let parent = if parent.as_os_str().is_empty() { Path::new(".") } else { parent };
    dirs.push(parent.join("models"));
    dirs.push(parent.join("..").join("models"));
    dirs.push(PathBuf::from("models"));
    dirs
}

fn resolve_pair(raw: &toml::Table, n: usize, file: &str, model_dirs: &[PathBuf]) -> Result<ResolvedPair> {
    let key = |k: &str| format!("pair.{n}.{k}");
    let mut inline = raw.clone();
    let between = match inline.remove("between") {
        Some(v) => typed::<[String; 2]>(v, file, &key("between"))?,
        None => {
            return Err(Error::input(
                file,
                key("between"),
                "missing: give the two species, e.g. between = [\"fluid\", \"fluid\"]",
            ));
        }
    };
    // `kind` (the key model files use) is accepted as another name of `model`.
    let model_value = match (inline.remove("model"), inline.remove("kind")) {
        (Some(m), Some(k)) if m != k => {
            return Err(Error::input(
                file,
                key("kind"),
                format!("`kind` is another name of `model`; give one of them (got model = {m}, kind = {k})"),
            ));
        }
        (m, k) => m.or(k),
    };
    let model = match model_value {
        Some(toml::Value::String(s)) if !is_model_name(&s) => {
            return Err(Error::input(
                file,
                key("model"),
                format!(
                    "`{s}` is not a model name: a name of letters, digits, '-', '_' and '.' (not starting with '.') naming a file in a models folder, or one of {}",
                    BUILTIN_KINDS.join(", ")
                ),
            ));
        }
        Some(toml::Value::String(s)) => s,
        Some(_) => {
            return Err(Error::input(
                file,
                key("model"),
                "must be a string: a model in models/ or one of dpd, dpd-tstat, lj, wca, sdpd, sph",
            ));
        }
        None => {
            return Err(Error::input(
                file,
                key("model"),
                "missing: a model in models/ or one of dpd, dpd-tstat, lj, wca, sdpd, sph",
            ));
        }
    };
    // Model file: `kind`, optional `description`/`reference`, then parameters.
    let mut params = toml::Table::new();
    let mut model_file = None;
    let kind = match model_dirs.iter().map(|d| d.join(format!("{model}.toml"))).find(|p| p.is_file()) {
        Some(mf) => {
            let mname = mf.display().to_string();
            let text = std::fs::read_to_string(&mf)
                .map_err(|e| Error::input(&mname, "(file)", format!("cannot read: {e}")))?;
            let mut t: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(&mname, &text, &e))?;
            t.remove("description");
            t.remove("reference");
            t.remove("number_density");
            let kind = match t.remove("kind") {
                Some(toml::Value::String(k)) => k,
                _ => {
                    return Err(Error::input(
                        &mname,
                        "kind",
                        format!("missing or not a string: one of {}", BUILTIN_KINDS.join(", ")),
                    ));
                }
            };
            if !BUILTIN_KINDS.contains(&kind.as_str()) {
                return Err(Error::input(
                    &mname,
                    "kind",
                    format!("unknown kind `{kind}`: allowed are {}", BUILTIN_KINDS.join(", ")),
                ));
            }
            // Check the model's own keys against its kind, naming the model file.
            check_kind_keys(&kind, &t, &mname, "")?;
            params = t;
            model_file = Some(mname);
            kind
        }
        None if BUILTIN_KINDS.contains(&model.as_str()) => model.clone(),
        None => {
            let looked: Vec<String> = model_dirs.iter().map(|d| d.display().to_string()).collect();
            return Err(Error::input(
                file,
                key("model"),
                format!(
                    "unknown model `{model}`: no {model}.toml in {} and not a built-in kind ({})",
                    looked.join(", "),
                    BUILTIN_KINDS.join(", ")
                ),
            ));
        }
    };
    check_kind_keys(&kind, &inline, file, &format!("pair.{n}"))?;
    for (k, v) in inline {
        params.insert(k, v);
    }
    let v = toml::Value::Table(params);
    let prefix = format!("pair.{n}");
    let physics = match kind.as_str() {
        "dpd" => PairPhysics::Dpd(typed(v, file, &prefix)?),
        "dpd-tstat" => PairPhysics::DpdTstat(typed(v, file, &prefix)?),
        "lj" => PairPhysics::Lj(typed(v, file, &prefix)?),
        "sdpd" => PairPhysics::Sdpd(typed(v, file, &prefix)?),
        "sph" => PairPhysics::Sph(typed(v, file, &prefix)?),
        _ => PairPhysics::Wca(typed(v, file, &prefix)?),
    };
    Ok(ResolvedPair { between, model, model_file, physics })
}

/// A model name stays inside the model folders: no path separators, no
/// leading dot (so no `..`), nothing but letters, digits, `-`, `_`, `.`.
fn is_model_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.len() <= 128
        && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// Rejects keys the kind does not know, before merging (so the error names the
/// file the key came from).
fn check_kind_keys(kind: &str, t: &toml::Table, file: &str, prefix: &str) -> Result<()> {
    let allowed: &[&str] = match kind {
        "dpd" => &["a", "gamma", "cutoff", "s", "noise"],
        "dpd-tstat" => &["gamma", "cutoff", "s", "noise"],
        "lj" => &["epsilon", "sigma", "cutoff", "shift"],
        "sdpd" | "sph" => &[
            "kernel",
            "h",
            "eta",
            "zeta",
            "eos",
            "c0",
            "rho0",
            "tait_gamma",
            "background_pressure",
            "viscous_form",
            "density",
            "noise",
            "allow_large_dt",
        ],
        _ => &["epsilon", "sigma"],
    };
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            return Err(Error::input(
                file,
                key,
                format!("unknown key for a `{kind}` pair: allowed are between, model, {}", allowed.join(", ")),
            ));
        }
    }
    Ok(())
}

fn validate(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    if s.dimension != 2 && s.dimension != 3 {
        return err("system.dimension", format!("must be 2 or 3 (got {})", s.dimension));
    }
    if s.box_.len() != s.dimension {
        return err(
            "system.box",
            format!("must have {} edge lengths, one per dimension (got {})", s.dimension, s.box_.len()),
        );
    }
    if let Some(l) = s.box_.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
        return err("system.box", format!("edge lengths must be finite and > 0 (got {l})"));
    }
    if !(s.kt.is_finite() && s.kt >= 0.0) {
        return err("system.kT", format!("must be ≥ 0 (got {})", s.kt));
    }
    if s.seed >= COUNTER_FIELD_LIMIT {
        return err("system.seed", format!("must be an integer 0 ≤ seed < 2^48 (got {})", s.seed));
    }
    if c.particles.is_empty() {
        return err("particles", "at least one [[particles]] species is required".into());
    }
    for (n, p) in c.particles.iter().enumerate() {
        let k = |x: &str| format!("particles.{n}.{x}");
        if p.species.trim().is_empty() || p.species.chars().any(|c| c.is_control()) {
            return err(&k("species"), format!("must be a name (got {:?})", p.species));
        }
        if c.particles[..n].iter().any(|q| q.species == p.species) {
            return err(&k("species"), format!("species `{}` is defined twice", p.species));
        }
        if !(p.mass.is_finite() && p.mass > 0.0) {
            return err(&k("mass"), format!("must be > 0 (got {})", p.mass));
        }
        let ways = p.number_density.is_some() as u8 + p.count.is_some() as u8 + p.lattice.is_some() as u8;
        if ways != 1 {
            return err(
                &k("number_density"),
                "give exactly one of number_density, count, or lattice (with spacing)".into(),
            );
        }
        if let Some(rho) = p.number_density
            && !(rho.is_finite() && rho > 0.0)
        {
            return err(&k("number_density"), format!("must be > 0 (got {rho})"));
        }
        if p.count == Some(0) {
            return err(&k("count"), "must be ≥ 1".into());
        }
        if let Some(l) = &p.lattice {
            if l != "sc" {
                return err(
                    &k("lattice"),
                    format!("unknown lattice `{l}`: allowed is \"sc\" (simple cubic; square in 2-D)"),
                );
            }
            match p.spacing {
                Some(a) if a.is_finite() && a > 0.0 => {}
                Some(a) => return err(&k("spacing"), format!("must be > 0 (got {a})")),
                None => return err(&k("spacing"), "required with lattice".into()),
            }
            let a = p.spacing.unwrap_or(1.0);
            for (axis, &l) in s.box_.iter().enumerate() {
                let m = l / a;
                if m.round() < 1.0 || (m - m.round()).abs() > 1e-9 * m.max(1.0) {
                    return err(
                        &k("spacing"),
                        format!(
                            "must divide every box edge (edge {axis} is {l}, {l}/{a} = {m:.6}); choose a spacing L/n"
                        ),
                    );
                }
            }
            if let Some(q) = c.particles[..n].iter().position(|q| q.lattice.is_some()) {
                return err(
                    &k("lattice"),
                    format!(
                        "particles.{q} is already on a lattice; two lattices would put particles on the same sites (place the others with number_density or count)"
                    ),
                );
            }
        } else if p.spacing.is_some() {
            return err(&k("spacing"), "only allowed with lattice".into());
        }
    }
    if rc.pairs.is_empty() {
        return err("pair", "at least one [[pair]] is required".into());
    }
    for (n, p) in rc.pairs.iter().enumerate() {
        let k = |x: &str| format!("pair.{n}.{x}");
        for sp in &p.between {
            if rc.species_index(sp).is_none() {
                let names: Vec<&str> = c.particles.iter().map(|p| p.species.as_str()).collect();
                return err(&k("between"), format!("unknown species `{sp}`: defined are {}", names.join(", ")));
            }
        }
        let pos = |key: &str, v: f64, strict: bool| -> Result<()> {
            if !v.is_finite() || v < 0.0 || (strict && v == 0.0) {
                let rel = if strict { "> 0" } else { "≥ 0" };
                return Err(Error::input(f, k(key), format!("must be {rel} (got {v})")));
            }
            Ok(())
        };
        match &p.physics {
            PairPhysics::Dpd(d) => {
                if !d.a.is_finite() {
                    return err(&k("a"), format!("must be finite (got {})", d.a));
                }
                pos("gamma", d.gamma, false)?;
                pos("cutoff", d.cutoff, true)?;
                pos("s", d.s, true)?;
            }
            PairPhysics::DpdTstat(d) => {
                pos("gamma", d.gamma, false)?;
                pos("cutoff", d.cutoff, true)?;
                pos("s", d.s, true)?;
            }
            PairPhysics::Lj(d) => {
                pos("epsilon", d.epsilon, false)?;
                pos("sigma", d.sigma, true)?;
                pos("cutoff", d.cutoff, true)?;
            }
            PairPhysics::Wca(d) => {
                pos("epsilon", d.epsilon, false)?;
                pos("sigma", d.sigma, true)?;
            }
            PairPhysics::Sdpd(d) | PairPhysics::Sph(d) => {
                validate_sph(d, s.dimension, f, &k)?;
                if rc.pairs.len() != 1 || c.particles.len() != 1 {
                    return err(
                        &k("model"),
                        format!(
                            "a `{}` pair must be the only [[pair]] and act on the only species (one fluid); this version has no SPH mixtures",
                            p.physics.kind()
                        ),
                    );
                }
            }
        }
        // The same species pair may combine physics (e.g. wca + dpd-tstat) but
        // not hold the same part twice.
        for (m, q) in rc.pairs[..n].iter().enumerate() {
            let same = {
                let mut a = p.between.clone();
                let mut b = q.between.clone();
                a.sort();
                b.sort();
                a == b
            };
            if same && p.physics.parts().iter().any(|x| q.physics.parts().contains(x)) {
                return err(
                    &k("model"),
                    format!(
                        "species pair ({}, {}) already has this force part from pair.{m}",
                        p.between[0], p.between[1]
                    ),
                );
            }
        }
    }
    for (a, pa) in c.particles.iter().enumerate() {
        for pb in &c.particles[a..] {
            let named = rc.pairs.iter().any(|p| {
                (p.between[0] == pa.species && p.between[1] == pb.species)
                    || (p.between[1] == pa.species && p.between[0] == pb.species)
            });
            if !named {
                log::warn!(
                    "{f}: no [[pair]] between `{}` and `{}`: they do not interact and are not thermostatted against each other",
                    pa.species,
                    pb.species
                );
            }
        }
    }
    let rcut = rc.max_cutoff();
    if let Some((k, l)) = s.box_.iter().enumerate().find(|(_, l)| **l < 2.0 * rcut) {
        return err(
            "system.box",
            format!("edge {k} is {l}, shorter than two cutoffs (2 × {rcut}); make the box larger"),
        );
    }
    let it = &c.integrator;
    if !(it.dt.is_finite() && it.dt > 0.0) {
        return err("integrator.dt", format!("must be > 0 (got {})", it.dt));
    }
    check_dt_scale(rc)?;
    match (it.kind, it.lambda) {
        (IntegratorKind::Vv, Some(_)) => {
            return err("integrator.lambda", "only for kind = \"gw-vv\" (\"vv\" is λ = ½ by construction)".into());
        }
        (IntegratorKind::GwVv, None) => {
            return err("integrator.lambda", "required for kind = \"gw-vv\" (Groot–Warren use 0.65)".into());
        }
        (IntegratorKind::GwVv, Some(l)) if !(0.0..=1.0).contains(&l) => {
            return err("integrator.lambda", format!("must be in [0, 1] (got {l})"));
        }
        _ => {}
    }
    if it.equilibration > it.steps {
        return err("integrator.equilibration", format!("must be ≤ steps ({}) (got {})", it.steps, it.equilibration));
    }
    if let Some(skin) = c.neighbour.skin
        && !(skin.is_finite() && skin >= 0.0)
    {
        return err("neighbour.skin", format!("must be ≥ 0 (got {skin})"));
    }
    for (n, p) in c.particles.iter().enumerate() {
        let k = |x: &str| format!("particles.{n}.{x}");
        match (&p.initial_flow, p.flow_amplitude) {
            (None, None) => {}
            (None, Some(_)) => return err(&k("flow_amplitude"), "only allowed with initial_flow".into()),
            (Some(f), u) => {
                if f != "taylor-green" {
                    return err(&k("initial_flow"), format!("unknown flow `{f}`: allowed is \"taylor-green\""));
                }
                if s.dimension != 2 || (s.box_[0] - s.box_[1]).abs() > 1e-12 * s.box_[0] {
                    return err(&k("initial_flow"), "\"taylor-green\" needs a square 2-D box".into());
                }
                match u {
                    Some(u) if u.is_finite() => {}
                    _ => return err(&k("flow_amplitude"), "required with initial_flow: a finite U".into()),
                }
            }
        }
    }
    if let Some((spec, true)) = rc.pairs.iter().find_map(|p| p.physics.sph())
        && s.kt > 0.0
        && spec.density_mode() == crate::sph::DensityMode::Continuity
        && (it.kind != IntegratorKind::GwVv || it.lambda != Some(1.0))
    {
        log::warn!(
            "{f}: continuity density with a half-step (λ < 1) velocity went unstable after ≈ 5000 steps at Δt = 0.01 in the measured 3-D SDPD fluid; LAMMPS fix sph (and cases/sdpd-equilibrium.toml) use gw-vv with lambda = 1"
        );
    }
    if let Some((spec, _)) = rc.pairs.iter().find_map(|p| p.physics.sph())
        && spec.density_mode() == crate::sph::DensityMode::Continuity
    {
        let vol: f64 = s.box_.iter().product();
        let mass_density = c.particles[0].mass * rc.particle_count() as f64 / vol;
        if (mass_density / spec.rho0 - 1.0).abs() > 1e-3 {
            log::warn!(
                "{f}: continuity density starts every particle at rho0 = {} but the particles fill the box at a mass density of {mass_density:.6}; set pair.0.rho0 or the particles' mass",
                spec.rho0
            );
        }
    }
    let n = rc.particle_count();
    if n < 2 {
        return err("particles", format!("the case creates {n} particle(s); at least 2 are needed"));
    }
    validate_observe(rc)?;
    if n >= u32::MAX as u64 {
        return err("particles", format!("the case creates {n} particles; at most 2^32 − 1 are supported"));
    }
    Ok(())
}

/// The shortest time in which a particle crosses the largest cutoff: at the
/// thermal speed √(kT/m) of the lightest species, the sound speed c0 of
/// SPH/SDPD, or the speed √(a/m), √(ε/m) the conservative forces give. `None`
/// when nothing moves (kT = 0 and no force scale).
pub fn crossing_time(rc: &ResolvedCase) -> Option<f64> {
    let c = &rc.case;
    let m = c.particles.iter().map(|p| p.mass).fold(f64::INFINITY, f64::min);
    let mut v = (c.system.kt / m).sqrt();
    for p in &rc.pairs {
        let speed = match &p.physics {
            PairPhysics::Dpd(d) => (d.a.abs() / m).sqrt(),
            PairPhysics::Lj(d) => (d.epsilon / m).sqrt(),
            PairPhysics::Wca(d) => (d.epsilon / m).sqrt(),
            PairPhysics::Sdpd(d) | PairPhysics::Sph(d) => d.c0,
            PairPhysics::DpdTstat(_) => 0.0,
        };
        v = v.max(speed);
    }
    let t = rc.max_cutoff() / v;
    (t.is_finite() && t > 0.0).then_some(t)
}

/// Below this fraction of [`crossing_time`] a time step is refused: nothing
/// would move within any affordable number of steps.
pub const DT_FLOOR: f64 = 1e-12;

/// `integrator.dt` against the case's own time scale: refused below
/// [`DT_FLOOR`] × the crossing time, warned when one step at the fastest
/// speed crosses half the cutoff (the run would stop as unstable at once) or
/// when γ Δt / m ≥ 1 for a DPD thermostat (the explicit friction update
/// overshoots).
fn check_dt_scale(rc: &ResolvedCase) -> Result<()> {
    let dt = rc.case.integrator.dt;
    let f = rc.file.as_str();
    let Some(tau) = crossing_time(rc) else { return Ok(()) };
    if dt < DT_FLOOR * tau {
        return Err(Error::input(
            f,
            "integrator.dt",
            format!(
                "{dt} is below {DT_FLOOR:e} of the time a particle needs to cross the cutoff ({tau:.4e}): nothing would move; \
                 choose dt of order 1e-3 to 1e-2 of that time"
            ),
        ));
    }
    // SPH/SDPD have their own, stricter limits (`check_time_step`).
    let sph = rc.pairs.iter().any(|p| p.physics.sph().is_some());
    if dt > 0.5 * tau && !sph {
        log::warn!(
            "{f}: integrator.dt = {dt} lets the fastest particles cross half the cutoff in one step (crossing time {tau:.4e}); \
             the run will most likely stop as unstable within its first steps"
        );
    }
    let m = rc.case.particles.iter().map(|p| p.mass).fold(f64::INFINITY, f64::min);
    for (n, p) in rc.pairs.iter().enumerate() {
        if let Some(g) = p.physics.thermostat_gamma()
            && g * dt / m >= 1.0
        {
            log::warn!(
                "{f}: pair.{n}: gamma dt / m = {:.3} ≥ 1: the explicit friction overshoots; keep it well below 1",
                g * dt / m
            );
        }
    }
    Ok(())
}

/// `[[observe]]`: one of each kind, sampling that fits the production run.
fn validate_observe(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let dt = c.integrator.dt;
    let production = c.integrator.steps.saturating_sub(c.integrator.equilibration);
    for (n, o) in c.observe.iter().enumerate() {
        let k = |x: &str| format!("observe.{n}.{x}");
        let err = |key: &str, m: String| Err(Error::input(f, k(key), m));
        if c.observe[..n].iter().any(|q| q.kind() == o.kind()) {
            return err("kind", format!("`{}` is requested twice; one entry per kind", o.kind()));
        }
        let every = o.every();
        if every == 0 {
            return err("every", "must be ≥ 1 (steps between samples)".into());
        }
        let segments = o.segments();
        if segments == 0 {
            return err("segments", "must be ≥ 1".into());
        }
        if production < every * segments {
            return err(
                "kind",
                format!(
                    "the production run (integrator.steps − equilibration = {production} steps) is shorter than {segments} segment(s) of one sample every {every} steps"
                ),
            );
        }
        if let Some(w) = o.window() {
            let seg_time = (production / segments) as f64 * dt;
            if !(w.is_finite() && w > 0.0) {
                return err("window", format!("must be > 0 (time units; got {w})"));
            }
            if w < 2.0 * every as f64 * dt {
                return err(
                    "window",
                    format!("must span at least two samples ({} time units)", 2.0 * every as f64 * dt),
                );
            }
            if w > 0.5 * seg_time {
                return err(
                    "window",
                    format!(
                        "is {w}, more than half a segment: a segment is (steps − equilibration) / segments × dt = {production} / {segments} × {dt} = {seg_time}, so at most {}; lengthen the run, use fewer segments or a shorter window",
                        0.5 * seg_time
                    ),
                );
            }
        }
        match o {
            ObserveSpec::Msd { window, fit_from: Some(a), .. } if !(a.is_finite() && *a >= 0.0 && a < window) => {
                return err("fit_from", format!("must be ≥ 0 and below the window {window} (got {a})"));
            }
            ObserveSpec::Rdf { r_max, bins, .. } => {
                let half = 0.5 * c.system.box_.iter().copied().fold(f64::INFINITY, f64::min);
                if let Some(r) = r_max
                    && !(r.is_finite() && *r > 0.0 && *r <= half)
                {
                    return err(
                        "r_max",
                        format!("must be > 0 and at most half the shortest box edge, {half} (got {r})"),
                    );
                }
                if *bins == Some(0) {
                    return err("bins", "must be ≥ 1".into());
                }
            }
            ObserveSpec::VelocityDistribution { bins, .. } => {
                if *bins == Some(0) {
                    return err("bins", "must be ≥ 1".into());
                }
                if c.system.kt <= 0.0 {
                    return err(
                        "kind",
                        "velocity-distribution tests against Maxwell–Boltzmann at system.kT, which is 0".into(),
                    );
                }
            }
            ObserveSpec::ConfigurationalTemperature { .. } => {
                for (p, pair) in rc.pairs.iter().enumerate() {
                    if let Some((spec, _)) = pair.physics.sph()
                        && spec.density_mode() != crate::sph::DensityMode::Summation
                    {
                        return Err(Error::input(
                            f,
                            format!("pair.{p}.density"),
                            "configurational-temperature needs density = \"summation\" (with continuity the density, and so U, is not a function of the positions)".to_string(),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// SPH/SDPD parameters: names, ranges, and the combinations that exist.
fn validate_sph(d: &SphSpec, dim: usize, file: &str, k: &dyn Fn(&str) -> String) -> Result<()> {
    use crate::sph::{DensityMode, ViscousForm};
    let fail = |key: &str, m: String| -> Result<()> { Err(Error::input(file, k(key), m)) };
    if !crate::kernel::KERNEL_NAMES.contains(&d.kernel.as_str()) {
        return fail(
            "kernel",
            format!("unknown kernel `{}`: allowed are {}", d.kernel, crate::kernel::KERNEL_NAMES.join(", ")),
        );
    }
    for (key, v, lo, strict) in [
        ("h", d.h, 0.0, true),
        ("eta", d.eta, 0.0, false),
        ("zeta", d.zeta, 0.0, false),
        ("c0", d.c0, 0.0, true),
        ("rho0", d.rho0, 0.0, true),
        ("tait_gamma", d.tait_gamma, 1.0, true),
    ] {
        if !v.is_finite() || v < lo || (strict && v == lo) {
            let rel = if strict { ">" } else { "≥" };
            return fail(key, format!("must be {rel} {lo} (got {v})"));
        }
    }
    if !d.background_pressure.is_finite() {
        return fail("background_pressure", format!("must be finite (got {})", d.background_pressure));
    }
    if d.eos != "ideal" && d.eos != "tait" {
        return fail("eos", format!("unknown equation of state `{}`: allowed are ideal, tait", d.eos));
    }
    if d.eos == "ideal" && d.background_pressure != 0.0 {
        return fail("background_pressure", "only with eos = \"tait\" (the ideal p = c0² ρ has none)".into());
    }
    let Some(form) = ViscousForm::parse(&d.viscous_form) else {
        return fail(
            "viscous_form",
            format!("unknown form `{}`: allowed are {}", d.viscous_form, ViscousForm::NAMES.join(", ")),
        );
    };
    if DensityMode::parse(&d.density).is_none() {
        return fail("density", format!("unknown mode `{}`: allowed are {}", d.density, DensityMode::NAMES.join(", ")));
    }
    if d.zeta != 0.0 && form != ViscousForm::General {
        return fail(
            "zeta",
            format!("bulk viscosity needs viscous_form = \"general\" (`{}` is incompressible)", d.viscous_form),
        );
    }
    // The friction matrix a 1 + b e e must stay positive: a = (D+2)η/D − ζ ≥ 0.
    let zmax = (dim as f64 + 2.0) * d.eta / dim as f64;
    if d.zeta > zmax {
        return fail("zeta", format!("must be ≤ (D+2)η/D = {zmax} in {dim}-D (got {})", d.zeta));
    }
    Ok(())
}

/// The force parts a physics contributes (for duplicate detection).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Soft,
    Thermostat,
    Lj,
    Sph,
}

impl PairPhysics {
    pub fn parts(&self) -> Vec<Part> {
        match self {
            PairPhysics::Dpd(_) => vec![Part::Soft, Part::Thermostat],
            PairPhysics::DpdTstat(_) => vec![Part::Thermostat],
            PairPhysics::Lj(_) | PairPhysics::Wca(_) => vec![Part::Lj],
            PairPhysics::Sdpd(_) | PairPhysics::Sph(_) => vec![Part::Sph],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_overrides_nested_and_indexed_keys() {
        let mut t: toml::Table =
            toml::from_str("[system]\nbox = [10.0, 10.0, 10.0]\n[integrator]\ndt = 0.04\n[[pair]]\na = 25.0\n")
                .unwrap();
        apply_set(&mut t, "integrator.dt=0.02").unwrap();
        apply_set(&mut t, "pair.0.a=18.75").unwrap();
        apply_set(&mut t, "system.box=[8,8,8]").unwrap();
        apply_set(&mut t, "integrator.kind=gw-vv").unwrap();
        assert_eq!(t["integrator"]["dt"].as_float(), Some(0.02));
        assert_eq!(t["pair"][0]["a"].as_float(), Some(18.75));
        assert_eq!(t["system"]["box"].as_array().unwrap().len(), 3);
        assert_eq!(t["integrator"]["kind"].as_str(), Some("gw-vv"));
        assert!(apply_set(&mut t, "pair.3.a=1").is_err());
        assert!(apply_set(&mut t, "pair.x.a=1").is_err());
        assert!(apply_set(&mut t, "nonsense").is_err());
    }
}
