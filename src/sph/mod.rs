//! Deterministic SPH and SDPD (smoothed dissipative particle dynamics) pair
//! physics; [`field`] drives them (density pass, force pass, density update).
//!
//! # Equations (docs/physics.md, "SPH: density and forces" and "SDPD fluctuations")
//! With the kernel W of support h, F_ij = −W′(r_ij)/r_ij ≥ 0 (so
//! ∇_i W_ij = −F_ij r_ij), e = r_ij/r, v_ij = v_i − v_j, and P_i = p_i/ρ_i²,
//! the force on i from j (Español & Revenga, Phys. Rev. E 67, 026705 (2003),
//! eq. 20 ff., written with masses as in Monaghan's symmetric SPH and as
//! LAMMPS `sdpd/taitwater/isothermal` does) has three parts:
//!
//! * **conservative** (symmetric pressure force, seed eq. 39):
//!   f_C = m_i m_j (P_i + P_j) F_ij r_ij — central.
//! * **dissipative** (viscous): f_D = −F′_ij [a v_ij + b (e·v_ij) e] with
//!   F′_ij = m_i m_j F_ij/(ρ_i ρ_j) (= F_ij/(d_i d_j), d the number density,
//!   for equal masses).
//! * **random**: a D-vector with ⟨f_R f_Rᵀ⟩ = 2kT F′_ij (a 1 + b e eᵀ)/Δt
//!   (fluctuation–dissipation, Español & Revenga eq. 26), from the pair's
//!   counter-based stream ([`crate::noise::Stream::SdpdPair`]), the same
//!   draws for i and j, so that f_R,ji = −f_R,ij exactly.
//!
//! The coefficients a, b of the three viscous forms ([`ViscousForm`]):
//!
//! | form | a | b | noise | angular momentum |
//! |---|---|---|---|---|
//! | `general` (η, ζ) | (D+2)η/D − ζ | (D+2)[ζ + (D−2)η/D] | A dW̄ˢ·e + B (tr dW/D) e | not conserved |
//! | `morris` (incompressible) | 2η | 0 | √(2kT a F′) dW·e | not conserved |
//! | `central` (incompressible) | 0 | 2(D+2)η | √(2kT b F′) dw e | conserved |
//!
//! In 3-D `general` is the seed's eq. 41, (5η/3 − ζ) v_ij + 5(ζ + η/3)(e·v_ij)e;
//! the D-dimensional coefficients are derived here from the SPH Laplacian
//! (2Σ V_j F_ij A_ji ≈ ∇²A) and grad-div (Σ V_j F_ij [(D+2)(e·A_ji)e − A_ji]
//! ≈ ∇∇·A) estimates applied to the Newtonian stress
//! η(∇v + ∇vᵀ − (2/D)∇·v 1) + ζ ∇·v 1. `morris` (Morris, Fox & Zhu 1997) and
//! `central` (seed eq. 42; the angular-momentum-conserving form of Hu & Adams
//! 2006 that Bian et al. 2012 use for colloids) are the two incompressible
//! simplifications, 2(D+2) = 10 in 3-D.
//!
//! The `general` noise: dW a D×D matrix of independent Wiener increments,
//! dWˢ its symmetric part (drawn directly: diagonal N(0, 1), off-diagonal
//! N(0, ½), D(D+1)/2 normals), dW̄ˢ = dWˢ − (tr dWˢ/D) 1, and
//! A² = 4kT a F′, B² = 2kT [D b − (D−2) a] F′ (physics.md §3; the D-general
//! B is derived here: ⟨(dW̄ˢe)(dW̄ˢe)ᵀ⟩ = ½ 1 + (½ − 1/D) e eᵀ and
//! ⟨(tr/D)²⟩ = 1/D per unit time). In 3-D with ζ = 0, A = B and the noise is
//! A dWˢ·e, which is what LAMMPS draws (six normals). In 2-D with ζ = 0,
//! b = 0 and B = 0. `morris` draws the full matrix (D² normals), `central` one
//! normal.
//!
//! **Density**: d ρ_i/dt = Σ_j m_j v_ij·∇_i W_ij = −Σ_j m_j F_ij (r_ij·v_ij)
//! (continuity, as LAMMPS's SPH styles), or ρ_i = Σ_j m_j W_ij with j = i
//! included (summation, seed eq. 37).
//!
//! At kT = 0 the random part is not evaluated at all (no draws), so SDPD at
//! kT = 0 is deterministic SPH bit for bit.

pub mod approx;
pub mod eos;
pub mod field;
pub mod kernel;
pub mod spec;

use crate::kernel::{Kernel, Smoothing};
use crate::noise::{NoiseKind, Stream};
use crate::pair::{PairForce, PairGeom, StepContext, Vector};
use rand_distr::{Distribution, StandardNormal};

/// The viscous force of a fluid (see the module table; `viscous_form` in a
/// case).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViscousForm {
    General,
    Morris,
    Central,
}

impl ViscousForm {
    pub fn name(&self) -> &'static str {
        match self {
            ViscousForm::General => "general",
            ViscousForm::Morris => "morris",
            ViscousForm::Central => "central",
        }
    }
    /// Whether the whole pair force (viscous and random parts too) lies
    /// along e, so that angular momentum is conserved.
    pub fn is_central(&self) -> bool {
        matches!(self, ViscousForm::Central)
    }
    /// The coefficients (a, b) of a v_ij + b (e·v_ij) e in D dimensions.
    pub fn coefficients(&self, dim: usize, eta: f64, zeta: f64) -> (f64, f64) {
        let d = dim as f64;
        match self {
            ViscousForm::General => ((d + 2.0) * eta / d - zeta, (d + 2.0) * (zeta + (d - 2.0) * eta / d)),
            ViscousForm::Morris => (2.0 * eta, 0.0),
            ViscousForm::Central => (0.0, 2.0 * (d + 2.0) * eta),
        }
    }
}

/// How the density is obtained (`density` in a case).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DensityMode {
    Summation,
    Continuity,
}

impl std::fmt::Display for ViscousForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::fmt::Display for DensityMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DensityMode::Summation => "summation",
            DensityMode::Continuity => "continuity",
        })
    }
}

/// What the pair force reads of one particle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SphPoint {
    /// 1/ρ.
    pub inv_rho: f64,
    /// p/ρ².
    pub p_rho2: f64,
    pub mass: f64,
}

impl SphPoint {
    /// From the density, the pressure and the mass.
    pub fn new(rho: f64, p: f64, mass: f64) -> Self {
        let inv_rho = 1.0 / rho;
        SphPoint { inv_rho, p_rho2: p * inv_rho * inv_rho, mass }
    }
}

/// The amplitudes of the random force, per √(F′/Δt).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Noise {
    Off,
    /// √(4kT a) on dWˢ·e, plus (√(2kT[Db − (D−2)a]) − √(4kT a)) on (tr dWˢ/D) e.
    General {
        sa: f64,
        sb_minus_sa: f64,
    },
    /// √(2kT a) on dW·e (full matrix).
    Full {
        s: f64,
    },
    /// √(2kT b) on a scalar normal times e.
    Central {
        s: f64,
    },
}

/// The SPH/SDPD pair force of one fluid (kernel K, support h).
#[derive(Clone, Copy, Debug)]
pub struct Sdpd<K: Kernel, const D: usize> {
    pub kernel: Smoothing<K, D>,
    pub form: ViscousForm,
    a: f64,
    b: f64,
    noise: Noise,
    kind: NoiseKind,
    /// Philox blocks one pair's increments take.
    blocks: usize,
    /// The stream the Wiener increments are drawn from.
    pub stream: Stream,
}

/// One pair's force on i and its contributions to dρ_i/dt and dρ_j/dt.
#[derive(Clone, Copy, Debug)]
pub struct SphPairOut<const D: usize> {
    pub force: PairForce<D>,
    pub drho_i: f64,
    pub drho_j: f64,
}

impl<K: Kernel, const D: usize> Sdpd<K, D> {
    /// `kt` = 0 gives deterministic SPH. The Wiener increments are standard
    /// normals; see [`Sdpd::with_noise`] for uniform ones.
    pub fn new(h: f64, form: ViscousForm, eta: f64, zeta: f64, kt: f64) -> Self {
        let (a, b) = form.coefficients(D, eta, zeta);
        let d = D as f64;
        let noise = if kt <= 0.0 {
            Noise::Off
        } else {
            match form {
                ViscousForm::General => {
                    let sa = (4.0 * kt * a).sqrt();
                    // In 3-D with ζ = 0, B = A exactly (b = a); keep it exact.
                    let sb =
                        if D == 3 && zeta == 0.0 { sa } else { (2.0 * kt * (d * b - (d - 2.0) * a)).max(0.0).sqrt() };
                    Noise::General { sa, sb_minus_sa: sb - sa }
                }
                ViscousForm::Morris => Noise::Full { s: (2.0 * kt * a).sqrt() },
                ViscousForm::Central => Noise::Central { s: (2.0 * kt * b).sqrt() },
            }
        };
        let mut s = Sdpd {
            kernel: Smoothing::new(h),
            form,
            a,
            b,
            noise,
            kind: NoiseKind::Gaussian,
            blocks: 1,
            stream: Stream::SdpdPair,
        };
        s.blocks = s.blocks_needed();
        s
    }

    fn blocks_needed(&self) -> usize {
        let draws = match self.form {
            ViscousForm::General => D * (D + 1) / 2,
            ViscousForm::Morris => D * D,
            ViscousForm::Central => 1,
        };
        // At most 5 (3-D `morris`, Gaussian: 9 normals), the largest arm of `random`.
        match self.kind {
            NoiseKind::Gaussian => draws.div_ceil(2),
            NoiseKind::Uniform => draws.div_ceil(4),
        }
    }

    /// The distribution of the unit-variance increments: Gaussian, or
    /// uniform √3(2u − 1) (one 32-bit word each; the same covariance, hence
    /// the same fluctuation–dissipation balance, at a third of the
    /// generator cost: Groot & Warren's choice for DPD).
    pub fn with_noise(mut self, kind: NoiseKind) -> Self {
        self.kind = kind;
        self.blocks = self.blocks_needed();
        self
    }

    /// The force on i from j (r < h) and the pair's density rates. Pure:
    /// swapping i and j negates every force part and swaps the rates.
    #[inline(always)]
    pub fn eval(&self, g: &PairGeom<D>, pi: &SphPoint, pj: &SphPoint, ctx: &StepContext) -> SphPairOut<D> {
        let fk = self.kernel.f(g.r);
        let mm = pi.mass * pj.mass;
        let conservative = g.rij * (mm * (pi.p_rho2 + pj.p_rho2) * fk);
        // (1/ρ_i)(1/ρ_j) first: the product is symmetric in i and j, bit for bit.
        let fp = fk * mm * (pi.inv_rho * pj.inv_rho);
        let rv = g.rij.dot(&g.vij);
        let e = g.rij * g.inv_r;
        let ev = rv * g.inv_r;
        let dissipative = match self.form {
            ViscousForm::General => -(g.vij * self.a + e * (self.b * ev)) * fp,
            ViscousForm::Morris => -(g.vij * (self.a * fp)),
            ViscousForm::Central => -(e * (self.b * ev * fp)),
        };
        let random = match self.noise {
            Noise::Off => Vector::<D>::zeros(),
            _ => self.random(g, fp, e, ctx),
        };
        SphPairOut {
            force: PairForce { conservative, dissipative, random, energy: 0.0 },
            drho_i: -pj.mass * fk * rv,
            drho_j: -pi.mass * fk * rv,
        }
    }

    #[inline(always)]
    fn random(&self, g: &PairGeom<D>, fp: f64, e: Vector<D>, ctx: &StepContext) -> Vector<D> {
        // The blocks a pair needs (a Gaussian takes two words, a uniform one;
        // a rare ziggurat rejection draws more blocks on demand).
        let key = ctx.key(self.stream);
        match self.blocks {
            1 => self.increments(&mut key.pair_blocks::<1>(g.tag_i, g.tag_j), fp, e, ctx),
            2 => self.increments(&mut key.pair_blocks::<2>(g.tag_i, g.tag_j), fp, e, ctx),
            3 => self.increments(&mut key.pair_blocks::<3>(g.tag_i, g.tag_j), fp, e, ctx),
            4 => self.increments(&mut key.pair_blocks::<4>(g.tag_i, g.tag_j), fp, e, ctx),
            _ => self.increments(&mut key.pair_blocks::<5>(g.tag_i, g.tag_j), fp, e, ctx),
        }
    }

    /// The random force from the pair's generator.
    #[inline(always)]
    fn increments<R: rand_core::Rng>(&self, rng: &mut R, fp: f64, e: Vector<D>, ctx: &StepContext) -> Vector<D> {
        let kind = self.kind;
        let mut normal = || -> f64 {
            match kind {
                NoiseKind::Gaussian => StandardNormal.sample(rng),
                NoiseKind::Uniform => 3f64.sqrt() * (2.0 * rand_philox::u32_to_unit_f64(rng.next_u32()) - 1.0),
            }
        };
        let scale = fp.sqrt() * ctx.inv_sqrt_dt;
        match self.noise {
            Noise::Off => Vector::<D>::zeros(),
            Noise::General { sa, sb_minus_sa } => {
                // dWˢ: diagonal first, then the upper triangle row by row.
                let mut w = nalgebra::SMatrix::<f64, D, D>::zeros();
                let mut tr = 0.0;
                for k in 0..D {
                    w[(k, k)] = normal();
                    tr += w[(k, k)];
                }
                for k in 0..D {
                    for l in k + 1..D {
                        let x = std::f64::consts::FRAC_1_SQRT_2 * normal();
                        w[(k, l)] = x;
                        w[(l, k)] = x;
                    }
                }
                (w * e * sa + e * (sb_minus_sa * tr / D as f64)) * scale
            }
            Noise::Full { s } => {
                let w = nalgebra::SMatrix::<f64, D, D>::from_fn(|_, _| normal());
                w * e * (s * scale)
            }
            Noise::Central { s } => e * (s * scale * normal()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::Lucy;

    /// A form prints (in `check` and messages) as the case spells it: its
    /// name reads back as the same form.
    #[test]
    fn viscous_forms_are_named_as_a_case_spells_them() {
        for f in [ViscousForm::General, ViscousForm::Morris, ViscousForm::Central] {
            let back: ViscousForm = serde_json::from_value(serde_json::Value::String(f.name().into())).unwrap();
            assert_eq!(back, f);
            assert_eq!(f.to_string(), f.name());
        }
    }

    /// The 3-D general form is the seed's eq. 41, and the incompressible
    /// forms are its eq. 42 (2η and 10η in 3-D).
    #[test]
    fn coefficients_match_the_seed_in_3d() {
        let (eta, zeta) = (1.3, 0.4);
        let (a, b) = ViscousForm::General.coefficients(3, eta, zeta);
        ::approx::assert_relative_eq!(a, 5.0 * eta / 3.0 - zeta, max_relative = 1e-15);
        ::approx::assert_relative_eq!(b, 5.0 * (zeta + eta / 3.0), max_relative = 1e-15);
        assert_eq!(ViscousForm::Morris.coefficients(3, eta, 0.0), (2.0 * eta, 0.0));
        assert_eq!(ViscousForm::Central.coefficients(3, eta, 0.0), (0.0, 10.0 * eta));
        // 2-D: a = 2η − ζ, b = 4ζ.
        let (a2, b2) = ViscousForm::General.coefficients(2, eta, zeta);
        ::approx::assert_relative_eq!(a2, 2.0 * eta - zeta, max_relative = 1e-15);
        ::approx::assert_relative_eq!(b2, 4.0 * zeta, max_relative = 1e-15);
    }

    /// At kT = 0 the random part is exactly zero and nothing is drawn.
    #[test]
    fn no_noise_at_zero_temperature() {
        let s = Sdpd::<Lucy, 3>::new(2.5, ViscousForm::General, 1.0, 0.0, 0.0);
        assert_eq!(s.noise, Noise::Off);
        let rij = Vector::<3>::new(0.7, -0.3, 1.1);
        let g = PairGeom::of(rij, Vector::<3>::new(0.1, 0.2, -0.4), 1, 2);
        let p = SphPoint::new(1.0, 0.3, 1.0);
        let ctx = StepContext::new(1, 1, 0.01);
        assert_eq!(s.eval(&g, &p, &p, &ctx).force.random, Vector::<3>::zeros());
    }
}
