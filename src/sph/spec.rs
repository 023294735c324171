//! The spec of an SPH/SDPD pair (`model = "sdpd"` or `"sph"`): its
//! parameters as a case gives them, their checks, and the explicit
//! time-step limits (docs/physics.md, "SPH: density and forces").

use super::{DensityMode, ViscousForm};
use crate::eos::{Eos, EosKind};
use crate::error::Result;
use crate::kernel::KernelKind;
use crate::noise::NoiseKind;
use crate::pair::spec::{Checker, PairSpec, Part};
use serde::{Deserialize, Serialize};

/// SPH/SDPD parameters (docs/physics.md, "SPH: density and forces"; README, "SPH and SDPD").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphSpec {
    /// The kernel ([`KernelKind`]).
    #[serde(default = "lucy")]
    pub kernel: KernelKind,
    /// Kernel support radius (W = 0 for r ≥ h; LAMMPS's `h`).
    pub h: f64,
    /// Shear viscosity η.
    pub eta: f64,
    /// Bulk viscosity ζ (`general` form only).
    #[serde(default)]
    pub zeta: f64,
    /// ideal (p = c0² ρ) or tait (p = c0² ρ0/γ [(ρ/ρ0)^γ − 1] + background).
    #[serde(default = "tait")]
    pub eos: EosKind,
    /// Sound speed (at ρ0 for Tait).
    pub c0: f64,
    /// Reference density (Tait) and initial density (continuity).
    #[serde(default = "onef")]
    pub rho0: f64,
    #[serde(default = "seven")]
    pub tait_gamma: f64,
    #[serde(default)]
    pub background_pressure: f64,
    /// general, morris or central ([`ViscousForm`]).
    #[serde(default = "general")]
    pub viscous_form: ViscousForm,
    /// summation or continuity ([`DensityMode`]).
    #[serde(default = "summation")]
    pub density: DensityMode,
    /// "gaussian" (default) or "uniform" Wiener increments (same covariance).
    #[serde(default)]
    pub noise: NoiseKind,
    /// Set to true to run above the time-step limits' refusal factor.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_large_dt: bool,
}

fn lucy() -> KernelKind {
    KernelKind::Lucy
}
fn tait() -> EosKind {
    EosKind::Tait
}
fn general() -> ViscousForm {
    ViscousForm::General
}
fn summation() -> DensityMode {
    DensityMode::Summation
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

    pub fn eos(&self) -> Eos {
        match self.eos {
            EosKind::Ideal => Eos::Ideal { c: self.c0 },
            EosKind::Tait => Eos::tait(self.c0, self.rho0, self.tait_gamma, self.background_pressure),
        }
    }
}

impl PairSpec for SphSpec {
    const KEYS: &'static [&'static str] = &[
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
    ];
    fn cutoff(&self) -> f64 {
        self.h
    }
    fn parts(&self) -> &'static [Part] {
        &[Part::SPH]
    }
    /// The sound speed c0.
    fn speed(&self, _m: f64) -> f64 {
        self.c0
    }
    /// Ranges, and the combinations that exist.
    fn validate(&self, c: &Checker<'_>) -> Result<()> {
        c.positive("h", self.h)?;
        c.non_negative("eta", self.eta)?;
        c.non_negative("zeta", self.zeta)?;
        c.positive("c0", self.c0)?;
        c.positive("rho0", self.rho0)?;
        if !(self.tait_gamma.is_finite() && self.tait_gamma > 1.0) {
            return Err(c.fail("tait_gamma", format!("must be > 1 (got {})", self.tait_gamma)));
        }
        c.finite("background_pressure", self.background_pressure)?;
        if self.eos == EosKind::Ideal && self.background_pressure != 0.0 {
            return Err(c.fail("background_pressure", "only with eos = \"tait\" (the ideal p = c0² ρ has none)"));
        }
        if self.zeta != 0.0 && self.viscous_form != ViscousForm::General {
            return Err(c.fail(
                "zeta",
                format!("bulk viscosity needs viscous_form = \"general\" (`{}` is incompressible)", self.viscous_form),
            ));
        }
        // The friction matrix a 1 + b e e must stay positive: a = (D+2)η/D − ζ ≥ 0.
        let dim = c.dimension;
        let zmax = (dim as f64 + 2.0) * self.eta / dim as f64;
        if self.zeta > zmax {
            return Err(c.fail("zeta", format!("must be ≤ (D+2)η/D = {zmax} in {dim}-D (got {})", self.zeta)));
        }
        Ok(())
    }
}
