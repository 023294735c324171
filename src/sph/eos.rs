//! Equations of state for SPH/SDPD (docs/physics.md, "Equations of state").
//!
//! * Ideal (isothermal): p = c² ρ.
//! * Tait (Monaghan 1994; Batchelor's form): p = p₀[(ρ/ρ_r)^γ − 1] + p_b, with
//!   p₀ = c₀² ρ_r / γ so that c₀ is the sound speed at ρ_r — LAMMPS's
//!   `sph/taitwater` and `sdpd/taitwater/isothermal` use γ = 7 and
//!   B = c₀² ρ₀ / 7, and no background pressure.

/// The equation of state a case names (`eos = "tait"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EosKind {
    Ideal,
    Tait,
}

impl std::fmt::Display for EosKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            EosKind::Ideal => "ideal",
            EosKind::Tait => "tait",
        })
    }
}

/// An equation of state p(ρ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Eos {
    Ideal { c: f64 },
    Tait { p0: f64, rho_r: f64, gamma: f64, background: f64 },
}

impl Eos {
    /// Tait with the LAMMPS convention p₀ = c₀² ρ_r / γ.
    pub fn tait(c0: f64, rho_r: f64, gamma: f64, background: f64) -> Self {
        Eos::Tait { p0: c0 * c0 * rho_r / gamma, rho_r, gamma, background }
    }

    /// p(ρ).
    #[inline(always)]
    pub fn pressure(&self, rho: f64) -> f64 {
        match *self {
            Eos::Ideal { c } => c * c * rho,
            Eos::Tait { p0, rho_r, gamma, background } => p0 * ((rho / rho_r).powf(gamma) - 1.0) + background,
        }
    }

    /// Internal energy per unit mass, u(ρ) with du/dρ = p/ρ² (up to a
    /// constant): ideal c² ln ρ; Tait p₀ρ^(γ−1)/((γ−1)ρ_r^γ) + (p₀ − p_b)/ρ.
    /// Σ m u(ρ) plus the kinetic energy is conserved by inviscid SPH.
    pub fn internal_energy(&self, rho: f64) -> f64 {
        match *self {
            Eos::Ideal { c } => c * c * rho.ln(),
            Eos::Tait { p0, rho_r, gamma, background } => {
                p0 * (rho / rho_r).powf(gamma) / ((gamma - 1.0) * rho) + (p0 - background) / rho
            }
        }
    }

    /// The sound speed c(ρ) = √(dp/dρ).
    pub fn sound_speed(&self, rho: f64) -> f64 {
        match *self {
            Eos::Ideal { c } => c,
            Eos::Tait { p0, rho_r, gamma, .. } => (p0 * gamma / rho_r * (rho / rho_r).powf(gamma - 1.0)).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tait_follows_the_lammps_convention() {
        let e = Eos::tait(10.0, 1.0, 7.0, 0.0);
        assert_eq!(e.pressure(1.0), 0.0);
        ::approx::assert_relative_eq!(e.sound_speed(1.0), 10.0, max_relative = 1e-14);
        // B[(ρ/ρ0)^7 − 1] with B = c0² ρ0 / 7.
        ::approx::assert_relative_eq!(e.pressure(1.01), 100.0 / 7.0 * (1.01f64.powi(7) - 1.0), max_relative = 1e-14);
        let b = Eos::tait(10.0, 1.0, 7.0, 2.5);
        ::approx::assert_relative_eq!(b.pressure(1.0), 2.5);
    }

    /// du/dρ = p/ρ², against a central difference, for both forms.
    #[test]
    fn internal_energy_is_the_integral() {
        for e in [Eos::Ideal { c: 3.0 }, Eos::tait(12.0, 1.3, 7.0, 1.0), Eos::tait(5.0, 0.8, 1.4, 0.0)] {
            for rho in [0.7, 1.0, 1.3, 2.0] {
                let h = 1e-6 * rho;
                let fd = (e.internal_energy(rho + h) - e.internal_energy(rho - h)) / (2.0 * h);
                ::approx::assert_relative_eq!(e.pressure(rho) / (rho * rho), fd, max_relative = 1e-6, epsilon = 1e-9);
            }
        }
    }

    /// c² = dp/dρ, against a central difference, for both forms.
    #[test]
    fn sound_speed_is_the_derivative() {
        for e in [Eos::Ideal { c: 3.0 }, Eos::tait(12.0, 1.3, 7.0, 1.0), Eos::tait(5.0, 0.8, 1.4, 0.0)] {
            for rho in [0.7, 1.0, 1.3, 2.0] {
                let h = 1e-6 * rho;
                let fd = (e.pressure(rho + h) - e.pressure(rho - h)) / (2.0 * h);
                ::approx::assert_relative_eq!(e.sound_speed(rho).powi(2), fd, max_relative = 1e-7);
            }
        }
    }
}
