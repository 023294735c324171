//! What each requested observable will do and hold, from the case alone
//! (no engine): the lines `fluctus check` prints and the buffer sizes the
//! memory estimate adds ([`crate::memory`]). The shared part of a line is
//! made here; each observable adds its own from its file
//! (`plan(spec, &PlanInput) -> (rest of the line, numbers held)`).

use crate::case::{ObserveSpec, ResolvedCase};

use super::central_forces;
use super::common::{TAU_M, TAU_P, multitau_levels, window_lags};

/// What an observable's plan line is made of.
pub(super) struct PlanInput {
    pub(super) n: u64,
    pub(super) d: usize,
    pub(super) production: u64,
    pub(super) every: u64,
    /// Samples per segment.
    pub(super) samples: u64,
    /// Multiple-tau levels and the longest lag they reach.
    pub(super) levels: usize,
    pub(super) reach: u64,
    pub(super) central: bool,
    /// Half the shortest box edge.
    pub(super) half_edge: f64,
    /// The box edges.
    pub(super) edges: Vec<f64>,
    /// The window in time units (0 for an observable without one).
    pub(super) window: f64,
    /// The fluid's shear viscosity and mass density as far as the case
    /// tells them ([`ShearScale`]).
    pub(super) shear: Option<ShearScale>,
}

/// The time scale of the box's slowest shear mode, for the plan's warnings.
///
/// Linearised hydrodynamics: a transverse momentum mode of wave number k
/// decays as e^{−νk²t}, ν = η/ρ (ρ the mass density; Hansen & McDonald,
/// *Theory of Simple Liquids*, §8.3). The slowest mode of a periodic box
/// has k = 2π/L, L its longest edge, and decays in τ_L = ρL²/(4π²η). Its
/// squared amplitude feeds the kinetic part of the stress autocorrelation
/// (the mode-coupling tail), so the Green–Kubo running integral keeps rising
/// until about τ_L: measured in the standard DPD fluid (README, "The box
/// sets where the Green–Kubo integral levels"), the kinetic part levels at
/// t ≈ 5 in L = 8 (τ_L ≈ 5) and at t ≈ 15 in L = 16 (τ_L ≈ 20).
pub(super) struct ShearScale {
    /// η the estimate uses and where it comes from.
    pub(super) eta: f64,
    pub(super) source: &'static str,
    /// Mass density Σm/V.
    pub(super) rho: f64,
}

impl ShearScale {
    /// η from the case, when it names one or its physics has a kinetic
    /// estimate: the SPH/SDPD input η when every pair has the same one;
    /// for 3-D Groot–Warren DPD with standard weights (s = 2) and one
    /// γ, r_c for every pair, their kinetic theory (Groot & Warren, J. Chem.
    /// Phys. 107, 4423 (1997), eqs. 40–41 with the number density n):
    /// D = 45 kT/(2πγ n r_c³), η = ρD/2 + 2πγn²r_c⁵/1575 (0.96 for the
    /// standard fluid, where Green–Kubo measures ≈ 0.8–0.9: a sanity scale,
    /// good to ≈ 20 %). None otherwise (LJ, thermostats on other forces,
    /// 2-D DPD, mixed parameters).
    fn of(case: &ResolvedCase) -> Option<ShearScale> {
        use crate::case::PairPhysics;
        let c = &case.case;
        let vol: f64 = c.system.box_.iter().product();
        let (n, rho) = case.densities();
        if !(rho > 0.0 && vol > 0.0) {
            return None;
        }
        if let Some(eta) = common(&case.pairs, |p| p.sph().map(|(s, _)| s.eta)) {
            return (eta > 0.0).then_some(ShearScale { eta, source: "the SPH/SDPD input eta", rho });
        }
        let dpd = common(&case.pairs, |p| match p {
            PairPhysics::Dpd(d) if d.s == 2.0 => Some((d.gamma, d.cutoff)),
            _ => None,
        });
        if let (Some((gamma, rc)), 3) = (dpd, c.system.dimension) {
            let kt = c.system.kt;
            let d = 45.0 * kt / (2.0 * std::f64::consts::PI * gamma * n * rc.powi(3));
            let eta = rho * d / 2.0 + 2.0 * std::f64::consts::PI * gamma * n * n * rc.powi(5) / 1575.0;
            return (eta.is_finite() && eta > 0.0).then_some(ShearScale {
                eta,
                source: "Groot-Warren kinetic theory, good to about 20 %",
                rho,
            });
        }
        None
    }
    /// The decay time 1/(νk²) of the shear mode k.
    pub(super) fn time(&self, k: f64) -> f64 {
        self.rho / (self.eta * k * k)
    }
}

/// `f` of the first pair's physics when every pair gives the same (and
/// `Some`); `None` for no pairs, a `None` or a disagreement.
fn common<T: PartialEq>(
    pairs: &[crate::case::ResolvedPair],
    f: impl Fn(&crate::case::PairPhysics) -> Option<T>,
) -> Option<T> {
    let v = f(&pairs.first()?.physics)?;
    pairs.iter().all(|p| f(&p.physics).as_ref() == Some(&v)).then_some(v)
}

impl PlanInput {
    fn new(case: &ResolvedCase, spec: &ObserveSpec) -> Self {
        let c = &case.case;
        let production = c.integrator.steps.saturating_sub(c.integrator.equilibration);
        let every = spec.every().max(1);
        let levels = multitau_levels(window_lags(spec, c.integrator.dt));
        PlanInput {
            n: case.particle_count(),
            d: c.system.dimension,
            production,
            every,
            samples: production / spec.segments().max(1) / every,
            levels,
            reach: ((TAU_P - 1) as u64) * (TAU_M as u64).pow(levels as u32 - 1),
            central: central_forces(case),
            half_edge: crate::geom::half_shortest_edge(&c.system.box_),
            edges: c.system.box_.clone(),
            window: spec.window().unwrap_or(0.0),
            shear: ShearScale::of(case),
        }
    }
    /// The numbers of N × D values each.
    pub(super) fn per_particle(&self, times: u64) -> f64 {
        (self.n as usize * self.d) as f64 * times as f64
    }
}

/// The bytes the observables' largest buffers hold ([`crate::memory`]).
pub fn buffer_bytes(case: &ResolvedCase) -> f64 {
    case.case.observe.iter().map(|o| 8.0 * super::plan_of(o, &PlanInput::new(case, o)).1).sum()
}

/// Megabytes of `numbers` 8-byte numbers.
pub(super) fn mb(numbers: f64) -> f64 {
    numbers * 8.0 / 1e6
}

/// What each requested observable will do, for `fluctus check`: its
/// sampling, segments and window in steps and time units, what it makes the
/// force sweep tally, and the memory it holds (the largest buffers; 8-byte
/// numbers). One line per `[[observe]]` entry, in the case's order.
pub fn plan(case: &ResolvedCase) -> Vec<String> {
    let c = &case.case;
    let dt = c.integrator.dt;
    let start = c.integrator.equilibration;
    let production = c.integrator.steps.saturating_sub(start);
    let mut out = Vec::new();
    for spec in &c.observe {
        let every = spec.every();
        let mut s = format!(
            "{}: sampled every {every} step{} ({} time units) after step {start}",
            spec.kind(),
            if every == 1 { "" } else { "s" },
            every as f64 * dt
        );
        if let Some(w) = spec.window() {
            let k = spec.segments();
            let seg_steps = production / k;
            s += &format!(
                "; {k} segment(s) of {seg_steps} steps ({} time units, {} samples); window {w} = {} lags",
                seg_steps as f64 * dt,
                seg_steps / every,
                window_lags(spec, dt)
            );
        }
        s += &super::plan_of(spec, &PlanInput::new(case, spec)).0;
        out.push(s);
    }
    out
}
