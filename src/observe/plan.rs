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
