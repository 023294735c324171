//! The run loop: steps an [`Engine`], writes `thermo.csv`, the trajectory,
//! checkpoints and `summary.json`, and turns an instability into a clean stop
//! (status "unstable", a checkpoint of the last good step, readable outputs)
//! and a stop request (SIGINT/SIGTERM in the binary) into another: the step
//! under way is finished, then the checkpoint, `thermo.csv`, the trajectory
//! and a summary with status "interrupted" are written, and `--restart` from
//! that checkpoint continues bit for bit.
//!
//! The output folder is held by one run at a time and a fresh run moves an
//! earlier run's results aside ([`crate::io::outdir`]).

use crate::case::ResolvedCase;
use crate::checkpoint::Checkpoint;
use crate::error::{Error, Result};
use crate::io::dump::DumpWriter;
use crate::io::h5md::TrajectoryWriter;
use crate::io::outdir::OutputDir;
use crate::io::summary::{DecayRate, Observables, Summary};
use crate::io::thermo::ThermoWriter;
use crate::observe::samples::ThermoSamples;
use crate::observe::{Observers, Results};
use crate::setup::build_engine;
use crate::sim::{Engine, Thermo};
use crate::stats::block_average;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// What the caller sees while a run goes on.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub step: u64,
    pub steps: u64,
    /// Present on thermo steps.
    pub thermo: Option<Thermo>,
    pub particle_steps_per_second: f64,
}

pub struct RunOptions<'a> {
    pub out_dir: PathBuf,
    /// Recorded in the summary (the caller sets up the thread pool).
    pub threads: usize,
    pub restart: Option<PathBuf>,
    pub progress: &'a mut dyn FnMut(&Progress),
    /// A stop request: when it holds a signal number (≠ 0) the run ends after
    /// the step under way ([`Error::Interrupted`]).
    pub stop: Option<Arc<AtomicUsize>>,
}

/// File names inside the output folder.
pub const SUMMARY: &str = "summary.json";
pub const THERMO: &str = "thermo.csv";
pub const CHECKPOINT: &str = "checkpoint.bin";
pub const TRAJECTORY: &str = "trajectory.h5";
pub const DUMP: &str = "trajectory.lammpstrj";
/// The result files a run writes besides the observables' series.
pub const RESULTS: [&str; 5] = [SUMMARY, THERMO, CHECKPOINT, TRAJECTORY, DUMP];

/// The parts of the resolved case that determine the trajectory (a restart
/// warns when they differ from the checkpoint's).
fn physics_fingerprint(case: &ResolvedCase) -> String {
    let mut c = case.clone();
    c.case.integrator.steps = 0;
    c.case.integrator.equilibration = 0;
    c.case.output = Default::default();
    // Without the comments (they name the case file's path).
    c.to_toml().lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n")
}

/// Refuses a case whose memory estimate ([`crate::memory`]) exceeds the
/// memory this machine has available, before anything is allocated.
fn check_memory(case: &ResolvedCase) -> Result<()> {
    let est = crate::memory::estimate(case);
    match crate::memory::available() {
        Some(avail) if est.total() > avail => Err(Error::input(
            &case.file,
            "particles",
            format!(
                "the run needs {} but this machine has {:.1} MB available; make the box or the density smaller",
                est.describe(),
                avail / 1e6
            ),
        )),
        _ => Ok(()),
    }
}

/// Refuses a checkpoint that does not belong to this case: dimension,
/// particle number, box, cutoffs, species (count, names, by particle) and
/// masses must be the case's; a checkpoint at or past `integrator.steps`
/// leaves nothing to run.
fn check_restart(case: &ResolvedCase, ck: &Checkpoint, name: &str) -> Result<()> {
    let c = &case.case;
    let n = case.particle_count() as usize;
    let refuse = |key: &str, m: String| Err(Error::input(name, key, m));
    if ck.dimension != c.system.dimension {
        return refuse("dimension", format!("checkpoint is {}-D, the case is {}-D", ck.dimension, c.system.dimension));
    }
    if ck.tag.len() != n {
        return refuse("particles", format!("checkpoint holds {} particles, the case creates {n}", ck.tag.len()));
    }
    // What the storage order and the list depend on must not change.
    let case_box = &c.system.box_;
    if ck.box_edges.iter().zip(case_box).any(|(a, b)| a.to_bits() != b.to_bits()) {
        return refuse(
            "system.box",
            format!(
                "checkpoint box {:?} differs from the case's {:?}; a restart keeps the box",
                ck.box_edges, case_box
            ),
        );
    }
    if ck.cutoff.to_bits() != case.max_cutoff().to_bits() {
        return refuse(
            "pair.cutoff",
            format!(
                "checkpoint was built for a largest cutoff of {}, the case has {}; a restart keeps the cutoffs",
                ck.cutoff,
                case.max_cutoff()
            ),
        );
    }
    check_species(case, ck, name)?;
    check_state(case, ck, name)?;
    let steps = c.integrator.steps;
    if ck.step >= steps {
        return refuse(
            "integrator.steps",
            format!(
                "the checkpoint is at step {}, the case asks for {steps} steps in all: nothing to run; raise integrator.steps (e.g. --set integrator.steps={}) to continue",
                ck.step,
                ck.step.max(steps) * 2
            ),
        );
    }
    Ok(())
}

/// The species of the checkpoint's particles (names, per tag, masses) are
/// the case's.
fn check_species(case: &ResolvedCase, ck: &Checkpoint, name: &str) -> Result<()> {
    let c = &case.case;
    let refuse = |key: &str, m: String| Err(Error::input(name, key, m));
    let n = case.particle_count() as usize;
    let names: Vec<&str> = c.particles.iter().map(|p| p.species.as_str()).collect();
    if !ck.species_names.is_empty() && ck.species_names != names {
        return refuse(
            "particles",
            format!(
                "checkpoint species are [{}], the case's are [{}]; a restart keeps the species",
                ck.species_names.join(", "),
                names.join(", ")
            ),
        );
    }
    // Particles of each species, in tag order, as the case creates them.
    let expected = case.species_by_tag();
    debug_assert_eq!(expected.len(), n);
    for (i, (&sp, &m)) in ck.species.iter().zip(&ck.mass).enumerate() {
        let t = ck.tag[i] as usize;
        match c.particles.get(sp as usize) {
            Some(p) if p.mass.to_bits() == m.to_bits() && expected.get(t) == Some(&sp) => {}
            Some(p) if p.mass.to_bits() != m.to_bits() => {
                return refuse(
                    &format!("particles.{sp}.mass"),
                    format!("checkpoint mass {m} differs from the case's {}", p.mass),
                );
            }
            Some(_) => {
                return refuse(
                    "particles",
                    format!(
                        "checkpoint particle tag {t} is of species {sp}, the case makes it species {}; a restart keeps the species and their counts",
                        expected.get(t).copied().unwrap_or(0)
                    ),
                );
            }
            None => {
                return refuse(
                    "particles",
                    format!("checkpoint particle {i} has species {sp}, the case defines {}", c.particles.len()),
                );
            }
        }
    }
    Ok(())
}

/// The checkpoint's state is usable: finite, inside the box, a skin that fits.
fn check_state(case: &ResolvedCase, ck: &Checkpoint, name: &str) -> Result<()> {
    let c = &case.case;
    let refuse = |key: &str, m: String| Err(Error::input(name, key, m));
    let case_box = &c.system.box_;
    // The state itself: finite, and positions inside the box (the list and
    // the minimum image assume both).
    let d = c.system.dimension;
    let inside = |x: &[f64]| x.chunks_exact(d).all(|p| p.iter().zip(case_box).all(|(x, l)| (0.0..*l).contains(x)));
    let entries = crate::case::scene::body_entries(case);
    if entries.len() != ck.bodies.len() {
        return refuse(
            "body",
            format!("the case has {} rigid bodies, the checkpoint {}", entries.len(), ck.bodies.len()),
        );
    }
    for (b, (&e, r)) in entries.iter().zip(&ck.bodies).enumerate() {
        if c.body[e].motion(d) != r.motion {
            return refuse(
                &format!("body.{e}.motion"),
                format!(
                    "body {b} moves as {:?} in the checkpoint, as {:?} in the case; a restart keeps the motion",
                    r.motion,
                    c.body[e].motion(d)
                ),
            );
        }
    }
    if !inside(&ck.x) || !inside(&ck.x_ref) {
        return refuse("(checkpoint)", "holds positions outside the box or not finite".into());
    }
    if !ck.v.iter().chain(&ck.f).all(|x| x.is_finite()) {
        return refuse("(checkpoint)", "holds velocities or forces that are not finite".into());
    }
    if !(ck.skin.is_finite() && ck.skin >= 0.0 && ck.skin + ck.cutoff <= crate::geom::half_shortest_edge(case_box)) {
        return refuse("(checkpoint)", format!("holds a neighbour skin of {} that does not fit the box", ck.skin));
    }
    if !ck.field_state.iter().all(|x| x.is_finite()) {
        return refuse("(checkpoint)", "holds a field state (SPH density) that is not finite".into());
    }
    Ok(())
}

/// Runs a case to its `integrator.steps`. Returns the summary that was
/// written; an instability is written as status "unstable" and returned as
/// [`Error::Unstable`] after all outputs are safe on disk.
pub fn run(case: &ResolvedCase, opts: RunOptions<'_>) -> Result<Summary> {
    let c = &case.case;
    check_memory(case)?;
    let fingerprint = physics_fingerprint(case);
    let restart = match &opts.restart {
        Some(p) => {
            let ck = Checkpoint::read(p)?;
            let name = p.display().to_string();
            check_restart(case, &ck, &name)?;
            if ck.case_text != fingerprint {
                log::warn!(
                    "{name}: the case's physics differs from the checkpoint's; the continuation will not equal the uninterrupted run"
                );
            }
            log::info!("{}: restarting from step {} of {name} (to step {})", case.file, ck.step, c.integrator.steps);
            Some(ck)
        }
        None => None,
    };
    // A fresh run moves an earlier run's results aside; a restart continues
    // the folder's files (thermo rows and frames up to the checkpoint).
    let (dir, moved) = OutputDir::acquire(&opts.out_dir, &RESULTS, restart.is_none())?;
    if let Some(m) = moved {
        log::warn!("{}: an earlier run's results were moved to {}", opts.out_dir.display(), m.display());
    }
    let restarting = restart.is_some();
    let res = run_in(case, opts, dir.path(), restart, fingerprint);
    if let Err(e) = &res
        && !matches!(e, Error::Unstable { .. } | Error::Interrupted { .. })
    {
        // Only the folder's owner writes here (we hold its lock). A failed
        // restart keeps the summary it replaces inside the new one.
        let path = dir.path().join(SUMMARY);
        let previous = if restarting { std::fs::read_to_string(&path).ok() } else { None };
        let _ = crate::io::summary::write_error(&path, &case.file, &e.to_string(), previous.as_deref());
    }
    res
}

/// The run proper, in a folder this run holds.
fn run_in(
    case: &ResolvedCase,
    opts: RunOptions<'_>,
    out: &Path,
    restart: Option<Checkpoint>,
    fingerprint: String,
) -> Result<Summary> {
    let c = &case.case;
    let start_step = restart.as_ref().map_or(0, |ck| ck.step);
    let mut engine = build_engine(case, restart.as_ref())?;
    for w in crate::case::check_time_step(case, Some(engine.max_acceleration()))? {
        log::warn!("{}: {w}", case.file);
    }
    let mut observers = Observers::new(case, engine.as_mut());
    if let Some(ck) = restart.as_ref() {
        resume_observers(case, ck, &mut observers);
    }
    let mut samples = ThermoSamples::new(
        c.integrator.equilibration,
        restart.as_ref().map_or(Vec::new(), |ck| ck.samples.clone()),
        restart.as_ref().map_or(Vec::new(), |ck| ck.samples_after_thermostat.clone()),
    );
    let mut w = Writers::open(case, out, engine.as_ref(), restart.as_ref(), fingerprint)?;
    let steps = c.integrator.steps;
    let t0 = Instant::now();
    let mut unstable: Option<(u64, String)> = None;
    let stop_signal = || opts.stop.as_ref().map_or(0, |s| s.load(Ordering::SeqCst));
    let mut interrupted: Option<usize> = None;
    while engine.step() < steps {
        if let sig @ 1.. = stop_signal() {
            interrupted = Some(sig);
            break;
        }
        if let Err(cause) = engine.advance() {
            unstable = Some((engine.step() + 1, cause.to_string()));
            break;
        }
        samples.sample(engine.as_ref());
        observers.sample(engine.as_mut());
        let s = engine.step();
        let rate = engine.particles() as f64 * (s - start_step) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
        match w.after_step(case, engine.as_ref(), &observers, &samples) {
            Ok(th) => (opts.progress)(&Progress { step: s, steps, thermo: th, particle_steps_per_second: rate }),
            Err(e) => {
                // An output failed (full disk, a trajectory locked by a
                // reader): keep the state, then report.
                w.checkpoint(engine.as_ref(), &observers, &samples)?;
                return Err(Error::Other(format!("step {s}: {e}")));
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    // Everything below runs on the last good state.
    w.checkpoint(engine.as_ref(), &observers, &samples)?;
    w.thermo.flush()?;
    if let Some(t) = w.traj.as_mut()
        && unstable.is_some()
        && w.last_traj != Some(engine.step())
    {
        t.append(&engine.frame())?;
    }
    if let Some(d) = w.dump.as_mut() {
        if unstable.is_some() {
            d.append(&engine.frame())?;
        }
        d.sync()?;
    }
    let done = engine.step() - start_step;
    let mut summary = make_summary(case, engine.as_ref(), &samples, opts.threads, wall, done, unstable.as_ref());
    summary.restarted_from_step = restart.as_ref().map(|ck| ck.step);
    if let Some(sig) = interrupted {
        summary.status = "interrupted".into();
        summary.message = Some(format!(
            "interrupted by {} after step {}; continue with --restart {}",
            crate::error::signal_name(sig as i32),
            engine.step(),
            out.join(CHECKPOINT).display()
        ));
    }
    finish_outputs(case, out, engine.as_ref(), &mut observers, w.traj.take(), &mut summary)?;
    match (unstable, interrupted) {
        (Some((step, cause)), _) => Err(Error::Unstable { step, cause }),
        (None, Some(sig)) => Err(Error::Interrupted { step: engine.step(), signal: sig as i32 }),
        (None, None) => Ok(summary),
    }
}

/// Continues the observables from a checkpoint taken after equilibration;
/// when it holds none, or other ones, they restart empty (with a warning).
fn resume_observers(case: &ResolvedCase, ck: &Checkpoint, observers: &mut Observers) {
    if observers.is_empty() || ck.step <= case.case.integrator.equilibration {
        return;
    }
    let why = if ck.observers.is_empty() {
        Err("the checkpoint holds no observables state".to_string())
    } else {
        observers.restore(&ck.observers)
    };
    if let Err(why) = why {
        log::warn!(
            "{}: the observables restart empty at step {}: {why}; their samples before the restart are lost",
            case.file,
            ck.step
        );
    }
}

/// The observables' results into the summary, their series into files
/// (and the trajectory, which is then closed), and `summary.json`.
fn finish_outputs(
    case: &ResolvedCase,
    out: &Path,
    engine: &dyn Engine,
    observers: &mut Observers,
    traj: Option<TrajectoryWriter>,
    summary: &mut Summary,
) -> Result<()> {
    let results = observers.finish(summary.observables.temperature.mean, engine.volume());
    for w in &results.warnings {
        log::warn!("{}: {w}", case.file);
    }
    summary.files = crate::io::series::write_all(out, &results.series)?;
    if let Some(t) = traj {
        // Add the observables' series and sync the file.
        t.finish(&results.series)?;
    }
    apply_results(summary, results);
    summary.write(&out.join(SUMMARY))
}

/// The files a run writes as it goes: thermo rows, trajectory frames,
/// checkpoints.
struct Writers<'a> {
    out: &'a Path,
    thermo: ThermoWriter,
    traj: Option<TrajectoryWriter>,
    /// The step of the last frame written (none yet after a restart).
    last_traj: Option<u64>,
    /// The LAMMPS dump (`output.dump_every`).
    dump: Option<DumpWriter>,
    fingerprint: String,
    species_names: Vec<String>,
}

impl<'a> Writers<'a> {
    /// Opens (or, on a restart, continues) the thermo and trajectory files;
    /// a fresh run writes its step-0 row and frame.
    fn open(
        case: &ResolvedCase,
        out: &'a Path,
        engine: &dyn Engine,
        restart: Option<&Checkpoint>,
        fingerprint: String,
    ) -> Result<Self> {
        let c = &case.case;
        let mut thermo = ThermoWriter::open(&out.join(THERMO), restart.map(|ck| ck.step))?;
        let mut traj = match (c.output.trajectory_every > 0, restart) {
            (false, _) => None,
            (true, Some(ck)) => Some(TrajectoryWriter::open_append(&out.join(TRAJECTORY), engine, ck.step)?),
            (true, None) => Some(TrajectoryWriter::create(&out.join(TRAJECTORY), engine)?),
        };
        let mut dump = match (c.output.dump_every > 0, restart) {
            (false, _) => None,
            (true, Some(ck)) => Some(DumpWriter::open_append(&out.join(DUMP), engine, case, ck.step)?),
            (true, None) => Some(DumpWriter::create(&out.join(DUMP), engine, case)?),
        };
        if restart.is_none() {
            thermo.write(&engine.thermo())?;
            if let Some(t) = traj.as_mut() {
                t.append(&engine.frame())?;
            }
            if let Some(d) = dump.as_mut() {
                d.append(&engine.frame())?;
            }
        }
        Ok(Writers {
            out,
            thermo,
            traj,
            last_traj: restart.is_none().then_some(0),
            dump,
            fingerprint,
            species_names: c.particles.iter().map(|p| p.species.clone()).collect(),
        })
    }

    /// The state, the summary's samples and the observables' state, as the
    /// run's checkpoint.
    fn checkpoint(&self, e: &dyn Engine, o: &Observers, samples: &ThermoSamples) -> Result<()> {
        let mut ck = e.checkpoint();
        ck.samples = samples.samples.clone();
        ck.samples_after_thermostat = samples.after_thermostat.clone();
        ck.case_text = self.fingerprint.clone();
        ck.species_names = self.species_names.clone();
        ck.observers = o.save();
        ck.write(&self.out.join(CHECKPOINT))
    }

    /// The outputs due after a good step; the thermo row if one was written.
    fn after_step(
        &mut self,
        case: &ResolvedCase,
        e: &dyn Engine,
        o: &Observers,
        samples: &ThermoSamples,
    ) -> Result<Option<Thermo>> {
        let (out, s) = (&case.case.output, e.step());
        let every = |k: u64| k > 0 && s % k == 0;
        let th = if every(out.thermo_every) || s == case.case.integrator.steps {
            let t = e.thermo();
            self.thermo.write(&t)?;
            Some(t)
        } else {
            None
        };
        if let Some(t) = self.traj.as_mut()
            && every(out.trajectory_every)
        {
            t.append(&e.frame())?;
            self.last_traj = Some(s);
        }
        if let Some(d) = self.dump.as_mut()
            && every(out.dump_every)
        {
            d.append(&e.frame())?;
        }
        if every(out.checkpoint_every) {
            self.checkpoint(e, o, samples)?;
            // As durable as the checkpoint: frames are not synced one by one.
            if let Some(t) = self.traj.as_ref() {
                t.sync()?;
            }
            if let Some(d) = self.dump.as_ref() {
                d.sync()?;
            }
        }
        Ok(th)
    }
}

fn make_summary(
    case: &ResolvedCase,
    e: &dyn Engine,
    samples: &ThermoSamples,
    threads: usize,
    wall: f64,
    steps_done: u64,
    unstable: Option<&(u64, String)>,
) -> Summary {
    let s = &samples.samples;
    let temps: Vec<f64> = s.iter().map(|x| x.1).collect();
    let press: Vec<f64> = s.iter().map(|x| x.2).collect();
    let c = &case.case;
    Summary {
        fluctus_version: env!("CARGO_PKG_VERSION").to_string(),
        case: case.file.clone(),
        status: if unstable.is_some() { "unstable" } else { "ok" }.to_string(),
        message: unstable.map(|(step, cause)| format!("unstable at step {step}: {cause}")),
        dimension: e.dimension(),
        particles: e.particles(),
        steps: e.step(),
        steps_requested: c.integrator.steps,
        dt: c.integrator.dt,
        threads,
        seed: c.system.seed,
        wall_seconds: wall,
        particle_steps_per_second: if wall > 0.0 { e.particles() as f64 * steps_done as f64 / wall } else { 0.0 },
        state_digest: e.state_digest(),
        neighbour_builds: e.neighbour_builds(),
        observables: Observables {
            temperature: block_average(&temps),
            temperature_after_thermostat: (!samples.after_thermostat.is_empty())
                .then(|| block_average(&samples.after_thermostat)),
            pressure: block_average(&press),
            momentum: e.momentum(),
            kinetic_energy_decay_rate: decay_rate(case, s, c.integrator.dt),
            density: e.mean_density(),
            viscosity: None,
            diffusion: Vec::new(),
            temperature_configurational: None,
            temperature_components: None,
            velocity_distribution: None,
            extra: Default::default(),
        },
        files: Vec::new(),
        warnings: Vec::new(),
        restarted_from_step: None,
    }
}

fn apply_results(summary: &mut Summary, r: Results) {
    let o = &mut summary.observables;
    o.viscosity = r.viscosity;
    o.diffusion = r.diffusion;
    o.temperature_configurational = r.temperature_configurational;
    o.temperature_components = r.temperature_components;
    o.velocity_distribution = r.velocity_distribution;
    o.extra = r.extra;
    summary.warnings.extend(r.warnings);
}

/// For a case started with a Taylor–Green flow: the kinetic-energy decay
/// rate, −d ln KE/dt by least squares over the post-equilibration samples
/// (KE ∝ kT), beside the analytic 4 ν k² (ν = η/ρ0, k = 2π/L).
fn decay_rate(case: &ResolvedCase, s: &[(u64, f64, f64)], dt: f64) -> Option<DecayRate> {
    let c = &case.case;
    c.particles.iter().find(|p| matches!(p.initial_flow, Some(crate::case::InitialFlow::TaylorGreen)))?;
    let (spec, _) = case.pairs.iter().find_map(|p| p.physics.sph())?;
    let k = 2.0 * std::f64::consts::PI / c.system.box_[0];
    let analytic = 4.0 * spec.eta / spec.rho0 * k * k;
    let pts: Vec<(f64, f64)> = s.iter().filter(|x| x.1 > 0.0).map(|&(step, t, _)| (step as f64 * dt, t.ln())).collect();
    Some(DecayRate { value: -crate::stats::ls_slope(&pts), analytic })
}

/// The default output folder of a case: `out/<case-file-stem>`.
pub fn default_out_dir(case_path: &Path) -> PathBuf {
    let stem = case_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into());
    PathBuf::from("out").join(stem)
}
