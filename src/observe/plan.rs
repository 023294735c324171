//! What each requested observable will do and hold, from the case alone
//! (no engine): the lines `fluctus check` prints and the buffer sizes the
//! memory estimate adds ([`crate::memory`]).

use crate::case::{ObserveSpec, ResolvedCase};

use super::central_forces;
use super::common::{TAU_M, TAU_P, multitau_levels, window_lags};
use super::viscosity::shear_components;

/// The numbers (8 bytes each) the largest buffers of one `[[observe]]`
/// entry hold: the VACF's multiple-tau channels, the MSD's unwrapped
/// positions of a segment, the velocity components the KS test keeps.
fn buffer_numbers(case: &ResolvedCase, spec: &ObserveSpec) -> f64 {
    let c = &case.case;
    let d = c.system.dimension;
    let n = case.particle_count() as usize;
    let production = c.integrator.steps.saturating_sub(c.integrator.equilibration);
    let every = spec.every().max(1);
    let samples = production / spec.segments().max(1) / every;
    match spec {
        ObserveSpec::Vacf { .. } => {
            let levels = multitau_levels(window_lags(spec, c.integrator.dt));
            (n * d) as f64 * levels as f64 * (TAU_P + 3) as f64
        }
        ObserveSpec::Msd { .. } => (n * d) as f64 * samples as f64,
        ObserveSpec::VelocityDistribution { .. } => (n * d) as f64 * (production / every) as f64,
        _ => 0.0,
    }
}

/// The bytes the observables' largest buffers hold ([`crate::memory`]).
pub fn buffer_bytes(case: &ResolvedCase) -> f64 {
    case.case.observe.iter().map(|o| 8.0 * buffer_numbers(case, o)).sum()
}

/// Megabytes of `numbers` 8-byte numbers.
fn mb(numbers: f64) -> f64 {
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
            s += &windowed(case, spec, w, production);
        } else {
            s += &whole_run(case, spec, production);
        }
        out.push(s);
    }
    out
}

/// The rest of the plan line of a correlation observable (segments and a
/// window).
fn windowed(case: &ResolvedCase, spec: &ObserveSpec, w: f64, production: u64) -> String {
    let c = &case.case;
    let dt = c.integrator.dt;
    let d = c.system.dimension;
    let n = case.particle_count();
    let k = spec.segments();
    let seg_steps = production / k;
    let samples = seg_steps / spec.every();
    let lags = window_lags(spec, dt);
    let mut s = format!(
        "; {k} segment(s) of {seg_steps} steps ({} time units, {samples} samples); window {w} = {lags} lags",
        seg_steps as f64 * dt
    );
    let levels = multitau_levels(lags);
    let reach = ((TAU_P - 1) as u64) * (TAU_M as u64).pow(levels as u32 - 1);
    match spec {
        ObserveSpec::Viscosity { .. } => {
            let central = central_forces(case);
            let mut comps = Vec::new();
            shear_components(&[0.0; 9], d, central, &mut comps);
            let comps = if central {
                format!("the {} symmetric traceless components (central forces)", comps.len())
            } else {
                format!("the {} off-diagonal components, unsymmetrised (non-central SDPD viscous form)", comps.len())
            };
            s += &format!(
                " (multiple-tau, {levels} levels of {TAU_P}, lags to {reach}); the force sweep tallies the pressure tensor by part (kinetic, conservative, dissipative, random) every step; correlates {comps}"
            );
        }
        ObserveSpec::Vacf { .. } => {
            let ch = (n as usize * d) as f64;
            s += &format!(
                " (multiple-tau, {levels} levels of {TAU_P}, lags to {reach}); {ch} velocity channels, ≈ {:.1} MB",
                mb(buffer_numbers(case, spec))
            );
        }
        ObserveSpec::Msd { window, fit_from, .. } => {
            s += &format!(
                "; slope fitted on {} … {window}; keeps a segment's unwrapped positions, {n} × {d} × {samples} numbers ≈ {:.1} MB",
                fit_from.unwrap_or(0.25 * window),
                mb(buffer_numbers(case, spec))
            );
        }
        _ => {}
    }
    s
}

/// The rest of the plan line of an observable over the whole production
/// run.
fn whole_run(case: &ResolvedCase, spec: &ObserveSpec, production: u64) -> String {
    let c = &case.case;
    let n = case.particle_count();
    let samples = production / spec.every();
    match spec {
        ObserveSpec::Rdf { r_max, bins, .. } => {
            let half = 0.5 * c.system.box_.iter().copied().fold(f64::INFINITY, f64::min);
            format!(
                "; {samples} frames, all pairs up to r_max = {} in {} bins (one O(N²) pass per frame over {n} particles)",
                r_max.unwrap_or(half),
                bins.unwrap_or(100)
            )
        }
        ObserveSpec::VelocityDistribution { bins, .. } => {
            let numbers = buffer_numbers(case, spec);
            format!(
                "; {samples} frames, {} bins; keeps every velocity component for the KS test, {numbers} numbers ≈ {:.1} MB",
                bins.unwrap_or(100),
                mb(numbers)
            )
        }
        ObserveSpec::ConfigurationalTemperature { .. } => {
            format!("; {samples} samples, each one extra force sweep for Σ|∇U|² and Σ∇²U")
        }
        _ => String::new(),
    }
}
