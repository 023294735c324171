//! Splitting schemes: the thermostat applied pair by pair in sweeps of a
//! fixed order ([`super::pairs`]), the conservative force by
//! velocity-Verlet. The force evaluation of these schemes holds no
//! thermostat part ([`crate::pair::FrictionOnly`]), so the forces, the
//! virial and the pressure they report are conservative (plus kinetic):
//! the dissipative and random virials are zero, as with LAMMPS
//! `fix shardlow` + `pair dpd/fdt`. Equations and sources:
//! docs/physics.md, "Integrators".
//!
//! With O the pair sweep (S1 or the exact OU map), B a half kick
//! v += ½Δt f/m and A a half drift x += ½Δt v:
//! * `shardlow` — S1(Δt) · B A A B (Shardlow, SIAM J. Sci. Comput. 24, 1267
//!   (2003), the form of LAMMPS DPD-REACT `fix shardlow`);
//! * `pair-ou` — O(Δt) · B A A B;
//! * `strang` — O(Δt/2) · B A A B · O(Δt/2), the second sweep in reverse
//!   order (sub-steps 1 and 2 of the noise);
//! * `baoab` — B A O(Δt) A B (Leimkuhler & Matthews's BAOAB with the pair
//!   OU sweep as O), the sweep at the mid-step positions. Its kinetic
//!   temperature depends on where in the step it is read: the summary's
//!   `temperature` is read at the end of the step, as for every scheme, and
//!   `temperature_after_thermostat` right after the O sweep
//!   ([`Core::kinetic_after_thermostat`]).
//!
//! The noise of a sweep is keyed by the step and its sub-step (1, and 2 for
//! Strang's second sweep); the force evaluation (sub-step 0) draws none.
//! Field state with a rate is not supported by these schemes (the case
//! validation refuses SPH/SDPD with them: SDPD's friction is not a pair
//! friction along e).

use super::vv::Step;
use super::{Core, Order, PairMap, Positions, Trial, Velocities};
use crate::field::ForceField;
use crate::geom::Vector;
use crate::pair::StepContext;
use crate::reduce::ordered_sum_by;

/// One `shardlow` step.
pub fn shardlow<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext) -> Step {
    sweep_then_vv(core, ctx, PairMap::ShardlowS1)
}

/// One `pair-ou` step.
pub fn pair_ou<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext) -> Step {
    sweep_then_vv(core, ctx, PairMap::ExactOu)
}

/// One `strang` step.
pub fn strang<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext) -> Step {
    let hdt = 0.5 * ctx.dt;
    start_sweep(core, ctx, hdt, PairMap::ExactOu);
    let tally = conservative_vv(core, ctx)?;
    core.sweep_pairs(Positions::Trial, &ctx.with_substep(2), hdt, PairMap::ExactOu, Order::Reverse);
    core.commit();
    Ok(tally)
}

/// One `baoab` step.
pub fn baoab<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext) -> Step {
    let hdt = 0.5 * ctx.dt;
    // B A: v½ = v + ½Δt f/m, x½ = x + ½Δt v½.
    core.drift(|v: &Vector<D>, a: Vector<D>| {
        let half = v + a * hdt;
        (half, half * hdt)
    })?;
    // O at x½, on v½.
    let from_half_kick = |t: &mut Trial<D>| t.v.copy_from_slice(&t.v_force);
    core.sweep_at_trial(from_half_kick, &ctx.with_substep(1), ctx.dt, PairMap::ExactOu);
    let (v, m) = (&core.trial.v, &core.p.mass);
    core.kinetic_after_thermostat = Some(ordered_sum_by(v.len(), |i| m[i] * v[i].norm_squared()));
    // A: x' = x½ + ½Δt v½'; then B with the new force.
    core.drift_trial(hdt)?;
    let tally = core.evaluate(ctx, hdt)?;
    core.finish(|k| k.v_force + k.f_new * (k.inv_mass * hdt))?;
    Ok(tally)
}

/// The sweep over Δt at the start of the step, then conservative
/// velocity-Verlet.
fn sweep_then_vv<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext, map: PairMap) -> Step {
    start_sweep(core, ctx, ctx.dt, map);
    let tally = conservative_vv(core, ctx)?;
    core.commit();
    Ok(tally)
}

/// The trial velocities set to the state's, then swept over `h` at the
/// start positions (sub-step 1).
fn start_sweep<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext, h: f64, map: PairMap) {
    core.trial.v.copy_from_slice(&core.p.v);
    core.sweep_pairs(Positions::Start, &ctx.with_substep(1), h, map, Order::Forward);
}

/// B A A B from the trial velocities into the trial velocities (not yet
/// committed): v½ = v + ½Δt f/m, x' = x + Δt v½, f' = F(x'), v' = v½ + ½Δt f'/m.
fn conservative_vv<const D: usize, F: ForceField<D>>(core: &mut Core<D, F>, ctx: &StepContext) -> Step {
    let (dt, hdt) = (ctx.dt, 0.5 * ctx.dt);
    core.drift_from(Velocities::Trial, |v: &Vector<D>, a: Vector<D>| {
        let half = v + a * hdt;
        (half, half * dt)
    })?;
    let tally = core.evaluate(ctx, hdt)?;
    core.kick(|k| k.v_force + k.f_new * (k.inv_mass * hdt))?;
    Ok(tally)
}
