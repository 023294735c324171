//! Observables a case asks for (`[[observe]]`): sampled after every step of
//! the production run, finished into `summary.json` fields and time series.
//! Nothing here runs, and nothing is tallied, unless a case names it: the
//! pressure tensor by part is only summed in the force sweep while the
//! `viscosity` observable is on ([`Engine::observe`]).
//!
//! # Segments and errors
//! The correlation observables (`viscosity`, `vacf`, `msd`) split the
//! production steps into K equal segments (`segments`, default 8). Each
//! segment is correlated on its own (its own correlator, its own time
//! origins), so the K estimates are independent up to the correlation across
//! a segment boundary, which is negligible when a segment is much longer than
//! the correlation time (`window` ≤ half a segment is enforced). Every
//! reported error is the standard error over segments, sd/√K.
//!
//! # The plateau
//! A Green–Kubo integral I(t) = ∫₀^t C is read on its plateau: the value
//! is R, the mean of the segment-mean Ī(t) over the lags of the window's
//! second half, t* = window/2 … window (`plateau_time` is t*), each lag
//! weighted by 1/σ(t)² with σ(t) the error of Ī(t) over segments (so the
//! noisier late lags count less). Each segment's own integral read with the
//! same weights gives its own R_s (`segment_values`); `stderr` is their
//! sd/√K. `tail` is R − Ī(t*), the rise across the range: noise about 0 on a
//! plateau, and a warning when it exceeds twice its own error over segments
//! (the window ends before the plateau, and R is low by about the rise still
//! to come).
//! Why not the lag t* that balances the rise still to come against σ(t),
//! the rule before issue 17: in one run both are noisy, and the lag that
//! minimises them is where that run's integral happens to level, often
//! early, with a small σ; over 16 seeds of the standard fluid those values
//! scattered with χ²/dof 43.8/15 about their mean against their own errors,
//! and sat 3 % below the integral's level. The segments' error of a read at
//! a fixed lag does cover the seeds' scatter (χ² in its band from t ≈ 1.4 on,
//! README), and so does this fixed range.
//! The whole running integral is written out for inspection.
//!
//! # Adding an observable
//! Three files:
//! * `src/case/schema.rs`: its `ObserveSpec` variant (its keys), its arms in
//!   `ObserveSpec::{kind, every, segments, window}` and the checks of its
//!   keys in `ObserveSpec::check_kind` (the sampling that fits the run is
//!   checked for every kind alike).
//! * `src/observe/<name>.rs`, its own file: its state (`Serialize` and
//!   `Deserialize`: it goes into checkpoints), built by `new` from its spec
//!   and the `ObserveContext` (never from the case), `due(step)`, `sample`,
//!   `finish` — which adds its series to [`Results::series`] (written as
//!   `<series>.csv` and into the H5MD file), its warnings, and its summary
//!   entry to [`Results::extra`] (a key of `summary.json`'s `observables`)
//!   — and `plan`, its line for `fluctus check` and the numbers its largest
//!   buffers hold (the memory estimate).
//! * `src/observe/mod.rs`: `mod <name>;`, a variant of `Observer` and its
//!   arm in each of `Observer`'s `match`es (`new` is the registration; `rank`
//!   fixes where it samples and reports), its arm in `plan_of`, and its
//!   state in a new layout struct (and its `…Ref`) written after the last
//!   one: the layouts `Saved`, `SavedMore` (`body`, `profile`) and
//!   `SavedNewer` (`transverse-current`) are each written after the one
//!   before only when one of its observables (or a later one) is present,
//!   and are never changed once released, so every earlier checkpoint
//!   reads as it did; a checkpoint written before an observable existed
//!   restarts the observables empty, with a warning. What it needs from the case or the engine that
//!   the context lacks becomes a field of `ObserveContext`; a tally in the
//!   force sweep, an argument of [`Engine::observe`].

mod body;
mod common;
mod configurational;
mod msd;
mod plan;
mod profile;
mod rdf;
pub mod samples;
mod transverse_current;
mod vacf;
mod velocity_distribution;
mod viscosity;

pub use body::BodyResult;
pub use common::{DiffusionResult, Estimate, Results, Series};
pub(crate) use common::{msd_slope, plateau, rising, seg_stats};
pub use configurational::ConfigurationalResult;
pub use plan::{buffer_bytes, plan};
pub use profile::{ProfileResult, ReversePoiseuilleResult};
pub use transverse_current::{ModeResult, TransverseCurrentResult};
pub use velocity_distribution::{KsResult, VelocityDistributionResult, ks_pvalue, ks_statistic_normal};
pub(crate) use viscosity::PART_NAMES;
pub use viscosity::ViscosityResult;

use crate::case::{ObserveSpec, ResolvedCase};
use crate::sim::{Engine, Frame};
use crate::stats::block_average;
use body::BodyObserver;
use common::{Segments, component_temperatures, species_members};
use configurational::Configurational;
use msd::Msd;
use profile::Profile;
use rdf::RadialDistribution;
use serde::{Deserialize, Serialize};
use transverse_current::TransverseCurrent;
use vacf::Vacf;
use velocity_distribution::VelocityDistribution;
use viscosity::Viscosity;

/// What the observables need from the case and the engine, gathered once in
/// [`Observers::new`]: no observable reads the case itself.
struct ObserveContext {
    dim: usize,
    dt: f64,
    /// The production window: steps `start + 1 ..= start + production`,
    /// `start` being `integrator.equilibration`.
    start: u64,
    production: u64,
    /// Species names, in the case's order.
    names: Vec<String>,
    /// Masses in tag order.
    mass: Vec<f64>,
    edges: Vec<f64>,
    /// The case's kT (`system.kT`).
    kt: f64,
    /// Whether every pair force is central ([`central_forces`]).
    central: bool,
    /// The case's reverse-Poiseuille forcing or walled channel flow, if any.
    forcing: Option<profile::Forcing>,
    /// The longest pair cutoff.
    cutoff: f64,
    /// Tag-order indices of each species' mobile particles (body sites,
    /// which move with their body, are left out: `body` observes them).
    members: Vec<Vec<usize>>,
}

impl ObserveContext {
    fn new(case: &ResolvedCase, e: &dyn Engine) -> Self {
        let c = &case.case;
        let start = c.integrator.equilibration;
        ObserveContext {
            dim: c.system.dimension,
            dt: c.integrator.dt,
            start,
            production: c.integrator.steps.saturating_sub(start),
            names: c.particles.iter().map(|p| p.species.clone()).collect(),
            mass: e.masses_by_tag(),
            edges: e.box_edges(),
            kt: c.system.kt,
            central: central_forces(case),
            members: species_members(e),
            forcing: profile::forcing_of(case),
            cutoff: case.pairs.iter().map(|p| p.physics.cutoff()).fold(0.0, f64::max),
        }
    }

    /// The production window in `k` equal segments.
    fn segments(&self, k: u64) -> Segments {
        Segments { start: self.start, len: self.production / k, count: k }
    }
}

/// Whether every pair force of the case is central (a symmetric pressure
/// tensor): all but the `general` and `morris` SDPD viscous forms.
fn central_forces(case: &ResolvedCase) -> bool {
    case.pairs.iter().all(|p| p.physics.sph().is_none_or(|(s, _)| s.viscous_form == crate::sph::ViscousForm::Central))
}

/// The rest of an observable's `fluctus check` line and the numbers (8
/// bytes each) its largest buffers hold ([`plan`]).
fn plan_of(spec: &ObserveSpec, p: &plan::PlanInput) -> (String, f64) {
    match spec {
        ObserveSpec::Viscosity { .. } => viscosity::plan(p),
        ObserveSpec::Vacf { .. } => vacf::plan(p),
        ObserveSpec::TransverseCurrent { modes, .. } => transverse_current::plan(modes.unwrap_or(2), p),
        ObserveSpec::Msd { window, fit_from, .. } => msd::plan(*window, fit_from.unwrap_or(0.25 * window), p),
        ObserveSpec::Rdf { r_max, bins, .. } => rdf::plan(*r_max, *bins, p),
        ObserveSpec::VelocityDistribution { bins, .. } => velocity_distribution::plan(*bins, p),
        ObserveSpec::ConfigurationalTemperature { .. } => configurational::plan(p),
        ObserveSpec::Body { .. } => body::plan(p),
        ObserveSpec::Profile { bins, segments, .. } => {
            profile::plan(bins.unwrap_or(50) as usize, segments.unwrap_or(8) as usize, p)
        }
    }
}

/// One `[[observe]]` entry's state, by kind.
enum Observer {
    Viscosity(Viscosity),
    Vacf(Vacf),
    Msd(Msd),
    Rdf(RadialDistribution),
    VelocityDistribution(VelocityDistribution),
    Configurational(Configurational),
    Body(BodyObserver),
    Profile(Profile),
    TransverseCurrent(TransverseCurrent),
}

impl Observer {
    /// The observer of a spec (the registration of each kind).
    fn new(spec: &ObserveSpec, ctx: &ObserveContext) -> Self {
        let every = spec.every();
        match spec {
            ObserveSpec::Viscosity { .. } => Observer::Viscosity(Viscosity::new(spec, ctx)),
            ObserveSpec::Vacf { .. } => Observer::Vacf(Vacf::new(spec, ctx)),
            ObserveSpec::TransverseCurrent { modes, .. } => {
                Observer::TransverseCurrent(TransverseCurrent::new(spec, modes.unwrap_or(2), ctx))
            }
            ObserveSpec::Msd { window, fit_from, .. } => {
                Observer::Msd(Msd::new(spec, fit_from.unwrap_or(0.25 * window), ctx))
            }
            ObserveSpec::Rdf { r_max, bins, .. } => Observer::Rdf(RadialDistribution::new(every, *r_max, *bins, ctx)),
            ObserveSpec::VelocityDistribution { bins, .. } => {
                Observer::VelocityDistribution(VelocityDistribution::new(every, *bins, ctx))
            }
            ObserveSpec::ConfigurationalTemperature { .. } => {
                Observer::Configurational(Configurational::new(every, ctx))
            }
            ObserveSpec::Body { .. } => Observer::Body(BodyObserver::new(spec, ctx)),
            ObserveSpec::Profile { axis, bins, species, wall_layer, .. } => {
                let on = (0..ctx.names.len()).map(|s| species.is_empty() || species.contains(&ctx.names[s])).collect();
                let mut forcing = ctx.forcing.clone();
                if let Some(f) = forcing.as_mut() {
                    f.layer = wall_layer.unwrap_or(ctx.cutoff);
                }
                Observer::Profile(Profile::new(
                    every,
                    spec.segments(),
                    axis.index(),
                    bins.unwrap_or(50) as usize,
                    on,
                    forcing,
                    ctx,
                ))
            }
        }
    }

    /// Where it samples and reports among the others, whatever the case's
    /// order (the order of the summary's `diffusion`, of the series and of
    /// the warnings).
    fn rank(&self) -> usize {
        match self {
            Observer::Viscosity(_) => 0,
            Observer::Vacf(_) => 1,
            Observer::Msd(_) => 2,
            Observer::Rdf(_) => 3,
            Observer::VelocityDistribution(_) => 4,
            Observer::Configurational(_) => 5,
            Observer::Body(_) => 6,
            Observer::Profile(_) => 7,
            Observer::TransverseCurrent(_) => 8,
        }
    }

    /// Whether it samples after `step`.
    fn due(&self, step: u64) -> bool {
        match self {
            Observer::Viscosity(v) => v.due(step),
            Observer::Vacf(v) => v.due(step),
            Observer::Msd(v) => v.due(step),
            Observer::Rdf(r) => r.due(step),
            Observer::VelocityDistribution(v) => v.due(step),
            Observer::Configurational(c) => c.due(step),
            Observer::Body(b) => b.due(step),
            Observer::Profile(p) => p.due(step),
            Observer::TransverseCurrent(t) => t.due(step),
        }
    }

    /// Whether its samples need the frame (the configurational temperature's
    /// for the component temperatures it adds).
    fn needs_frame(&self) -> bool {
        !matches!(self, Observer::Viscosity(_) | Observer::Body(_))
    }

    /// One sample at a due step, with the frame if [`Observer::needs_frame`].
    /// `Ok(true)`: the step also counts for the component temperatures;
    /// `Err`: the observable cannot be computed (it is then dropped).
    fn sample(
        &mut self,
        step: u64,
        frame: Option<&Frame>,
        e: &mut dyn Engine,
        ctx: &ObserveContext,
    ) -> Result<bool, String> {
        match (self, frame) {
            (Observer::Viscosity(v), _) => {
                if let Some(p) = e.pressure_tensor() {
                    v.sample(step, &p);
                }
            }
            (Observer::Vacf(v), Some(f)) => v.sample(step, f),
            (Observer::Msd(v), Some(f)) => v.sample(step, f),
            (Observer::Rdf(r), Some(f)) => r.sample(f, ctx),
            (Observer::VelocityDistribution(v), Some(f)) => {
                v.sample(step, f);
                return Ok(true);
            }
            (Observer::Configurational(c), _) => {
                return c.sample(e).map(|()| true).map_err(|why| format!("configurational-temperature: {why}"));
            }
            (Observer::Body(b), _) => b.sample(step, &e.bodies()),
            (Observer::Profile(p), Some(f)) => p.sample(step, f, ctx),
            (Observer::TransverseCurrent(t), Some(f)) => t.sample(step, f),
            // Not reached: a frame is made for every observer that needs one.
            (_, None) => {}
        }
        Ok(false)
    }

    /// Adds its results; `kt` is the mean kinetic temperature of the
    /// production run, `volume` the box's.
    fn finish(&mut self, ctx: &ObserveContext, kt: f64, volume: f64, res: &mut Results) {
        match self {
            Observer::Viscosity(v) => v.finish(ctx, volume, kt, res),
            Observer::Vacf(v) => v.finish(ctx, res),
            Observer::Msd(v) => v.finish(ctx, res),
            Observer::Rdf(r) => r.finish(ctx, res),
            Observer::VelocityDistribution(v) => v.finish(ctx, res),
            Observer::Configurational(c) => c.finish(res),
            Observer::Body(b) => b.finish(ctx, res),
            Observer::Profile(p) => p.finish(res),
            Observer::TransverseCurrent(t) => t.finish(ctx, res),
        }
    }
}

/// The observables of one run.
pub struct Observers {
    ctx: ObserveContext,
    /// One per `[[observe]]` entry, in the order of [`Observer::rank`].
    list: Vec<Observer>,
    /// Per-component kinetic temperatures at the velocity-distribution or
    /// configurational samples.
    components: Vec<Vec<f64>>,
    error: Option<String>,
    /// What the state's layout depends on (the `[[observe]]` entries, Δt,
    /// equilibration and steps); a restart resumes the state only if equal.
    layout: String,
}

/// The observables' state in a checkpoint (postcard), a contract: these
/// fields, of these types and in this order, are the checkpoints of fluctus
/// from before the observables had a file each (a struct is written as the
/// tuple of its fields, so `rdf` is (segments, every, g(r), frames), `veldist`
/// (every, the rest), `conf` (segments, every, Σ|∇U|², Σ∇²U)). Reorder
/// nothing; [`SavedRef`] writes it.
#[derive(Deserialize)]
struct Saved {
    dim: usize,
    dt: f64,
    names: Vec<String>,
    mass: Vec<f64>,
    edges: Vec<f64>,
    viscosity: Option<Viscosity>,
    vacf: Option<Vacf>,
    msd: Option<Msd>,
    rdf: Option<RadialDistribution>,
    veldist: Option<VelocityDistribution>,
    conf: Option<Configurational>,
    components: Vec<Vec<f64>>,
    error: Option<String>,
    layout: String,
}

/// The states of observables newer than [`Saved`]'s layout, written after
/// it only when one is present (so a checkpoint without them keeps the
/// earlier bytes exactly).
#[derive(Deserialize)]
struct SavedMore {
    body: Option<BodyObserver>,
    profile: Option<Profile>,
}

#[derive(Serialize)]
struct SavedMoreRef<'a> {
    body: Option<&'a BodyObserver>,
    profile: Option<&'a Profile>,
}

/// The states of observables newer than [`SavedMore`]'s layout, written
/// last (after the profile's kinetic sums) and only when one is present;
/// [`SavedMore`] is then written too, even with neither of its fields.
#[derive(Deserialize)]
struct SavedNewer {
    transverse_current: Option<TransverseCurrent>,
}

#[derive(Serialize)]
struct SavedNewerRef<'a> {
    transverse_current: Option<&'a TransverseCurrent>,
}

/// [`Saved`] borrowed from the live state (no copy of its buffers): the
/// same fields, written the same way.
#[derive(Serialize)]
struct SavedRef<'a> {
    dim: usize,
    dt: f64,
    names: &'a [String],
    mass: &'a [f64],
    edges: &'a [f64],
    viscosity: Option<&'a Viscosity>,
    vacf: Option<&'a Vacf>,
    msd: Option<&'a Msd>,
    rdf: Option<&'a RadialDistribution>,
    veldist: Option<&'a VelocityDistribution>,
    conf: Option<&'a Configurational>,
    components: &'a [Vec<f64>],
    error: &'a Option<String>,
    layout: &'a str,
}

impl Observers {
    /// The case's observables for `e`; tells the engine what to tally.
    pub fn new(case: &ResolvedCase, e: &mut dyn Engine) -> Self {
        let c = &case.case;
        let ctx = ObserveContext::new(case, e);
        let mut list: Vec<Observer> = c.observe.iter().map(|spec| Observer::new(spec, &ctx)).collect();
        list.sort_by_key(Observer::rank);
        let o = Observers {
            components: vec![Vec::new(); ctx.dim],
            error: None,
            layout: serde_json::to_string(&(&c.observe, ctx.dt.to_bits(), ctx.start, c.integrator.steps))
                .unwrap_or_default(),
            ctx,
            list,
        };
        let stress = o.list.iter().any(|x| matches!(x, Observer::Viscosity(_)));
        let sweeps = o.list.iter().any(|x| matches!(x, Observer::Configurational(_)));
        e.observe(stress, sweeps);
        o
    }

    /// The whole state (open and finished segments, correlators, buffers)
    /// for a checkpoint: postcard, numbers bit for bit (the layout of `Saved`). Empty
    /// without observables.
    pub fn save(&self) -> Vec<u8> {
        if self.is_empty() {
            return Vec::new();
        }
        let x = &self.ctx;
        let mut s = SavedRef {
            dim: x.dim,
            dt: x.dt,
            names: &x.names,
            mass: &x.mass,
            edges: &x.edges,
            viscosity: None,
            vacf: None,
            msd: None,
            rdf: None,
            veldist: None,
            conf: None,
            components: &self.components,
            error: &self.error,
            layout: &self.layout,
        };
        let mut more = SavedMoreRef { body: None, profile: None };
        let mut newer = SavedNewerRef { transverse_current: None };
        for o in &self.list {
            match o {
                Observer::Viscosity(v) => s.viscosity = Some(v),
                Observer::Vacf(v) => s.vacf = Some(v),
                Observer::Msd(v) => s.msd = Some(v),
                Observer::Rdf(r) => s.rdf = Some(r),
                Observer::VelocityDistribution(v) => s.veldist = Some(v),
                Observer::Configurational(c) => s.conf = Some(c),
                Observer::Body(b) => more.body = Some(b),
                Observer::Profile(p) => more.profile = Some(p),
                Observer::TransverseCurrent(t) => newer.transverse_current = Some(t),
            }
        }
        let mut bytes = postcard::to_allocvec(&s).unwrap_or_default();
        let has_newer = newer.transverse_current.is_some();
        if more.body.is_some() || more.profile.is_some() || has_newer {
            bytes.extend(postcard::to_allocvec(&more).unwrap_or_default());
        }
        // The profile's kinetic sums, newer than its state: after it.
        if let Some(p) = more.profile {
            bytes.extend(postcard::to_allocvec(&p.kinetic).unwrap_or_default());
        }
        if has_newer {
            bytes.extend(postcard::to_allocvec(&newer).unwrap_or_default());
        }
        bytes
    }

    /// Continues from a checkpoint's [`Observers::save`], so that a run
    /// restarted from it reports the same observables, bit for bit, as the
    /// uninterrupted run. Refused (and `self` left as it is) when the saved
    /// state is unreadable or was laid out for other `[[observe]]` entries,
    /// Δt, equilibration or steps.
    pub fn restore(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let (s, rest): (Saved, &[u8]) =
            postcard::take_from_bytes(bytes).map_err(|e| format!("unreadable observables state: {e}"))?;
        let (mut more, rest): (SavedMore, &[u8]) = if rest.is_empty() {
            (SavedMore { body: None, profile: None }, rest)
        } else {
            postcard::take_from_bytes(rest).map_err(|e| format!("unreadable observables state: {e}"))?
        };
        let mut rest = rest;
        if let Some(p) = &mut more.profile {
            // A checkpoint from before the kinetic sums: the segments already
            // begun go without the profile's kT, the later ones have it.
            p.kinetic = if rest.is_empty() {
                p.fresh_kinetic()
            } else {
                let (k, r) =
                    postcard::take_from_bytes(rest).map_err(|e| format!("unreadable observables state: {e}"))?;
                rest = r;
                k
            };
            if !p.kinetic_fits() {
                return Err("unreadable observables state: the profile's kinetic sums do not fit its bins".into());
            }
        }
        let newer: SavedNewer = if rest.is_empty() {
            SavedNewer { transverse_current: None }
        } else {
            let (n, r) = postcard::take_from_bytes(rest).map_err(|e| format!("unreadable observables state: {e}"))?;
            if !r.is_empty() {
                return Err("unreadable observables state: trailing bytes".into());
            }
            n
        };
        if s.layout != self.layout {
            return Err("the checkpoint's observables were laid out for other [[observe]] entries, dt, \
                        equilibration or steps"
                .into());
        }
        let x = &mut self.ctx;
        (x.dim, x.dt, x.names, x.mass, x.edges) = (s.dim, s.dt, s.names, s.mass, s.edges);
        // In the order of `Observer::rank`.
        self.list = [
            s.viscosity.map(Observer::Viscosity),
            s.vacf.map(Observer::Vacf),
            s.msd.map(Observer::Msd),
            s.rdf.map(Observer::Rdf),
            s.veldist.map(Observer::VelocityDistribution),
            s.conf.map(Observer::Configurational),
            more.body.map(Observer::Body),
            more.profile.map(Observer::Profile),
            newer.transverse_current.map(Observer::TransverseCurrent),
        ]
        .into_iter()
        .flatten()
        .collect();
        (self.components, self.error, self.layout) = (s.components, s.error, s.layout);
        Ok(())
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// After a good step. An observable that cannot be computed (a physics
    /// without configurational temperature) is reported once and dropped.
    pub fn sample(&mut self, e: &mut dyn Engine) {
        let step = e.step();
        let mut frame: Option<Frame> = None;
        let mut components = false;
        let mut dropped = None;
        for (k, o) in self.list.iter_mut().enumerate() {
            if !o.due(step) {
                continue;
            }
            if o.needs_frame() && frame.is_none() {
                frame = Some(e.frame());
            }
            match o.sample(step, frame.as_ref(), e, &self.ctx) {
                Ok(c) => components |= c,
                Err(why) => {
                    self.error = Some(why);
                    dropped = Some(k);
                }
            }
        }
        if let Some(k) = dropped {
            self.list.remove(k);
        }
        if components && let Some(f) = &frame {
            for (a, t) in
                component_temperatures(f, &self.ctx.mass, &self.ctx.members, self.ctx.dim).into_iter().enumerate()
            {
                self.components[a].push(t);
            }
        }
    }

    /// The results; `kt` is the mean kinetic temperature of the production
    /// run (Green–Kubo's kT).
    pub fn finish(&mut self, kt: f64, volume: f64) -> Results {
        let mut res = Results::default();
        if let Some(e) = self.error.take() {
            res.warnings.push(e);
        }
        for o in &mut self.list {
            o.finish(&self.ctx, kt, volume, &mut res);
        }
        if !self.components[0].is_empty() {
            res.temperature_components = Some(self.components.iter().map(|c| block_average(c)).collect());
        }
        res
    }
}
