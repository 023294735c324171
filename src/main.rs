//! The `fluctus` command line: `run`, `check`, `combine`, `sweep`,
//! `import-lammps`, `export-lammps`, `compare`.

use clap::{Parser, Subcommand};
use fluctus::case::{self, PairPhysics, ResolvedCase};
use fluctus::run::{self, Progress, RunOptions};
use fluctus::{Error, Result};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "fluctus",
    version,
    about = "Stochastic particle hydrodynamics: DPD and SDPD on reproducible counter-based noise"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a case to its `integrator.steps`.
    Run {
        /// The case file (TOML).
        case: PathBuf,
        /// Override a key: PATH=VALUE, e.g. integrator.dt=0.02, pair.0.a=18.75, system.box=[8,8,8].
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Output folder (default out/<case-file-stem>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue from a checkpoint to the case's `integrator.steps`.
        #[arg(long, value_name = "CHECKPOINT")]
        restart: Option<PathBuf>,
    },
    /// Combine the Green–Kubo viscosity and VACF diffusion of independent
    /// runs of one case (other seeds): each run counts as one sample, the
    /// error is the spread over runs.
    Combine {
        /// Output folders of the runs (each with stress_acf.csv and/or vacf.csv);
        /// at least two (fewer is refused by fluctus with its reason).
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// Where to write combined.json and the combined series (default: print only).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Map speed against accuracy: run the case for every integrator and
    /// time step (same simulated time each), then write sweep.csv, sweep.md
    /// and sweep.png (temperature errors, pressure, D, g(r), stability and
    /// cost). With --stability: the largest stable time step per integrator
    /// over a grid of γ and a (stability.csv/.md/.png).
    Sweep {
        case: PathBuf,
        /// Integrators (integrator.kind names; gw-vv:λ for Groot–Warren's λ).
        #[arg(long, value_delimiter = ',', default_value = "vv,gw-vv,shardlow,pair-ou,strang,baoab")]
        integrators: Vec<String>,
        /// Time steps (with --stability: the one to start doubling from; default 0.01).
        #[arg(long, value_delimiter = ',')]
        dt: Vec<f64>,
        /// Override a key of the case for every point: PATH=VALUE.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Output folder (default out/sweep-<case> or out/stability-<case>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Threads of the runs (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Thread counts the cost is timed on.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        cost_threads: Vec<usize>,
        /// Steps per cost timing.
        #[arg(long, default_value_t = 200)]
        cost_steps: u64,
        /// Timings per point and thread count (the median is kept).
        #[arg(long, default_value_t = 3)]
        cost_repeats: usize,
        /// Reuse the points an earlier sweep into the same folder finished
        /// with the same case; continue interrupted ones from their checkpoint.
        #[arg(long)]
        resume: bool,
        /// The stability map instead of the accuracy sweep.
        #[arg(long)]
        stability: bool,
        /// --stability: the friction coefficients γ of the map.
        #[arg(long, value_delimiter = ',', default_value = "0.1,4.5,45,450", allow_negative_numbers = true)]
        gamma: Vec<f64>,
        /// --stability: the repulsion parameters a of the map.
        #[arg(long = "a", value_delimiter = ',', default_value = "0,25,100", allow_negative_numbers = true)]
        a: Vec<f64>,
        /// --stability: simulated time of each try.
        #[arg(long, default_value_t = 20.0)]
        stability_time: f64,
    },
    /// Translate a LAMMPS input deck into a case (and a data file when the
    /// deck places atoms on a lattice or by regions); refuses what it
    /// cannot translate, naming the line and the command.
    ImportLammps {
        /// The LAMMPS input deck.
        deck: PathBuf,
        /// The case file to write (default: the deck's file name + .toml, here).
        #[arg(long)]
        out: Option<PathBuf>,
        /// A deck variable, as `lmp -var NAME VALUE` (repeatable).
        #[arg(long = "var", num_args = 2, value_names = ["NAME", "VALUE"])]
        var: Vec<String>,
        /// Overwrite an existing case (and data) file.
        #[arg(long)]
        force: bool,
    },
    /// Write a LAMMPS deck (and data file) that runs a case's physics in
    /// LAMMPS; refuses what LAMMPS cannot run, naming the case key.
    ExportLammps {
        /// The case file (TOML).
        case: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Output folder (default: <case-file-stem>-lammps).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing deck (and data file).
        #[arg(long)]
        force: bool,
    },
    /// Compare a LAMMPS log's thermo table with a fluctus run: means with
    /// block-averaged errors, the difference in combined σ.
    Compare {
        /// The LAMMPS log (`log.lammps`).
        lammps_log: PathBuf,
        /// The fluctus run's output folder (with summary.json).
        run_dir: PathBuf,
        /// Which thermo table of the log (1 = the first run; default: the last).
        #[arg(long)]
        run: Option<usize>,
        /// Use only the rows from this step on (besides dropping the first row).
        #[arg(long)]
        from_step: Option<f64>,
        /// Print the comparison as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Validate a case; print it resolved, with derived quantities.
    Check {
        case: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Print only the resolved case, as a case file that `check` and `run` accept.
        #[arg(long)]
        emit_case: bool,
    },
}

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn,fluctus=info"))
        .format_timestamp(None)
        .init();
    let cli = Cli::parse();
    let code = match dispatch(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    };
    std::process::exit(code);
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Check { case, set, emit_case } => {
            let rc = case::load(&case, &set)?;
            print!("{}", rc.to_toml());
            if !emit_case {
                // As comments, so that the whole output is a case file too.
                println!();
                for line in derived(&rc).lines() {
                    if line.starts_with('#') { println!("{line}") } else { println!("#   {line}") }
                }
            }
            Ok(())
        }
        Cmd::ImportLammps { deck, out, var, force } => import_lammps(&deck, out, &var, force),
        Cmd::ExportLammps { case, set, out, force } => export_lammps(&case, &set, out, force),
        Cmd::Compare { lammps_log, run_dir, run, from_step, json } => {
            let c = fluctus::lammps::log::compare(&lammps_log, &run_dir, run, from_step)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&c).map_err(|e| Error::Other(e.to_string()))?);
            } else {
                print!("{}", c.table());
            }
            Ok(())
        }
        Cmd::Combine { runs, out } => {
            if let Some(o) = &out {
                fluctus::combine::check_out_dir(&runs, o)?;
            }
            let (c, series) = fluctus::combine::combine(&runs)?;
            // Small values (a colloid's D ~ 1e-4) in exponent form, so that
            // value and error keep their digits.
            let fmt = |v: &f64| if v.abs() >= 0.1 { format!("{v:.4}") } else { format!("{v:.4e}") };
            for e in &c.estimates {
                let sp = e.species.as_deref().map_or(String::new(), |s| format!(" ({s})"));
                let (value, stderr) = if e.value.abs() >= 0.01 {
                    (format!("{:.5}", e.value), format!("{:.5}", e.stderr))
                } else {
                    (format!("{:.4e}", e.value), format!("{:.2e}", e.stderr))
                };
                let at = match e.fit_from {
                    Some(lo) => format!("slope fitted on [{lo}, {}]", e.plateau_time),
                    None => format!("at t* = {} (tail {:+.2e})", e.plateau_time, e.tail),
                };
                println!("{}{sp}: {value} ± {stderr} over {} runs {at}", e.quantity, e.run_values.len());
                let runs: Vec<String> = e.run_values.iter().map(fmt).collect();
                println!("  runs: {}", runs.join(" "));
                for (p, x) in &e.parts {
                    println!("  {p}: {:.5} ± {:.5}", x.value, x.stderr);
                }
            }
            for w in &c.warnings {
                log::warn!("{w}");
            }
            if let Some(dir) = out {
                std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
                let path = dir.join("combined.json");
                let text = serde_json::to_string_pretty(&c).map_err(|e| Error::Other(e.to_string()))?;
                std::fs::write(&path, text + "\n").map_err(|e| Error::io(&path, e))?;
                fluctus::io::series::write_all(&dir, &series)?;
                println!("written: {}", path.display());
            }
            Ok(())
        }
        Cmd::Sweep {
            case,
            integrators,
            dt,
            set,
            out,
            threads,
            cost_threads,
            cost_steps,
            cost_repeats,
            resume,
            stability,
            gamma,
            a,
            stability_time,
        } => {
            let integrators = fluctus::sweep::parse_integrators(&integrators)?;
            let threads = thread_count(threads)?;
            let stem = case.file_stem().map_or("case".into(), |s| s.to_string_lossy().into_owned());
            let kind = if stability { "stability" } else { "sweep" };
            let out = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{kind}-{stem}")));
            if let Some(t) = cost_threads.iter().find(|t| **t == 0) {
                return Err(Error::input("--cost-threads", t.to_string(), "thread counts must be ≥ 1"));
            }
            let tty = std::io::stderr().is_terminal();
            let bar = tty.then(|| {
                let b = indicatif::ProgressBar::new(1);
                b.set_style(
                    indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}%  ETA {eta}  {msg}")
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                b
            });
            let mut last_label = String::new();
            let mut progress = |p: &fluctus::sweep::SweepProgress| {
                if let Some(b) = &bar {
                    b.set_length(p.total.max(1));
                    b.set_position(p.done);
                    b.set_message(p.label.clone());
                } else if p.label != last_label {
                    eprintln!("{}", p.label);
                }
                last_label.clone_from(&p.label);
            };
            let mut opts = fluctus::sweep::SweepOptions {
                case: case.clone(),
                sets: set,
                integrators,
                out: out.clone(),
                threads,
                resume,
                progress: &mut progress,
                stop: Some(stop_on_signals()?),
            };
            let res = if stability {
                let dt_start = match dt.as_slice() {
                    [] => 0.01,
                    [d] => *d,
                    _ => {
                        return Err(Error::input(
                            "--dt",
                            format!("{dt:?}"),
                            "the stability map starts from one time step and doubles it; give one value",
                        ));
                    }
                };
                let grid = fluctus::sweep::stability::StabilityGrid {
                    gammas: gamma,
                    a_values: a,
                    dt_start,
                    time: stability_time,
                    max_doublings: 12,
                };
                fluctus::sweep::stability::sweep(&mut opts, &grid).map(|_| ())
            } else {
                let dts = if dt.is_empty() { vec![0.01, 0.02, 0.04, 0.08] } else { dt };
                let grid = fluctus::sweep::accuracy::AccuracyGrid { dts, cost_threads, cost_steps, cost_repeats };
                fluctus::sweep::accuracy::sweep(&mut opts, &grid).map(|_| ())
            };
            if let Some(b) = bar {
                b.finish_and_clear();
            }
            match res {
                Ok(()) => {
                    println!("{}: tables and plot in {}", case.display(), out.display());
                    Ok(())
                }
                Err(e @ Error::Interrupted { .. }) => {
                    eprintln!(
                        "sweep stopped: the points done so far are in {}; continue with the same command and --resume",
                        out.display()
                    );
                    Err(e)
                }
                Err(e) => Err(e),
            }
        }
        Cmd::Run { case, set, threads, out, restart } => {
            let rc = case::load(&case, &set)?;
            let threads = thread_count(threads)?;
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| Error::Other(format!("cannot start {threads} threads: {e}")))?;
            let out_dir = out.unwrap_or_else(|| run::default_out_dir(&case));
            pool.install(|| run_with_progress(&rc, out_dir, threads, restart))
        }
    }
}

/// `--threads`: at least 1, at most the cores (default all of them).
fn thread_count(threads: Option<usize>) -> Result<usize> {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    Ok(match threads {
        Some(0) => return Err(Error::input("--threads", "--threads", "must be ≥ 1")),
        Some(t) if t > cores => {
            log::warn!("--threads {t}: this machine has {cores} cores; running with {cores}");
            cores
        }
        Some(t) => t,
        None => cores,
    })
}

fn run_with_progress(rc: &ResolvedCase, out_dir: PathBuf, threads: usize, restart: Option<PathBuf>) -> Result<()> {
    let steps = rc.case.integrator.steps;
    let tty = std::io::stderr().is_terminal();
    let bar = if tty {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  ETA {eta}  {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let n = rc.particle_count();
    let mut last_line = std::time::Instant::now();
    let mut last_thermo: Option<fluctus::sim::Thermo> = None;
    let mut progress = |p: &Progress| {
        if p.thermo.is_some() {
            last_thermo = p.thermo;
        }
        let thermo = last_thermo.map(|t| format!("kT {:.4}  P {:.3}  ", t.temperature, t.pressure)).unwrap_or_default();
        if let Some(b) = &bar {
            b.set_position(p.step);
            if p.thermo.is_some() || p.step.is_multiple_of(64) {
                b.set_message(format!("{thermo}{:.3e} particle-steps/s", p.particle_steps_per_second));
            }
        } else if last_line.elapsed().as_secs_f64() > 2.0 || p.step == p.steps {
            last_line = std::time::Instant::now();
            eprintln!("step {}/{}  {thermo}{:.3e} particle-steps/s", p.step, p.steps, p.particle_steps_per_second);
        }
    };
    let stop = stop_on_signals()?;
    let res = run::run(
        rc,
        RunOptions { out_dir: out_dir.clone(), threads, restart, progress: &mut progress, stop: Some(stop) },
    );
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    match res {
        Ok(s) => {
            let t = &s.observables.temperature;
            let p = &s.observables.pressure;
            println!(
                "{}: {} particles, {} steps: kT = {}, P = {}, {:.3e} particle-steps/s ({} threads); outputs in {}",
                rc.file,
                n,
                s.steps,
                t.display(5),
                p.display(4),
                s.particle_steps_per_second,
                threads,
                out_dir.display()
            );
            Ok(())
        }
        Err(e) => {
            match e {
                Error::Unstable { .. } => eprintln!(
                    "the last good step is saved in {} (checkpoint, summary.json, thermo.csv)",
                    out_dir.display()
                ),
                Error::Interrupted { step, .. } => eprintln!(
                    "stopped after step {step}: its checkpoint and outputs are in {}; continue with --restart {}",
                    out_dir.display(),
                    out_dir.join(run::CHECKPOINT).display()
                ),
                _ => {}
            }
            Err(e)
        }
    }
}

/// SIGINT and SIGTERM ask the run to stop after the step under way (the
/// returned flag holds the signal); a second one ends the process at once.
fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicUsize};
    let asked = Arc::new(AtomicBool::new(false));
    let which = Arc::new(AtomicUsize::new(0));
    let fail = |e: std::io::Error| Error::Other(format!("cannot install the signal handlers: {e}"));
    for sig in [SIGINT, SIGTERM] {
        // The shutdown first: it fires only once the flag is already set.
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&asked)).map_err(fail)?;
        signal_hook::flag::register(sig, Arc::clone(&asked)).map_err(fail)?;
        signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize).map_err(fail)?;
    }
    Ok(which)
}

/// Derived quantities and time-step advice for `fluctus check`.
fn derived(rc: &ResolvedCase) -> String {
    let c = &rc.case;
    let d = c.system.dimension;
    let vol: f64 = c.system.box_.iter().product();
    let n = rc.particle_count();
    let rho = n as f64 / vol;
    let mut s = String::from("# derived\n");
    s += &format!("particles = {n}\nnumber_density = {rho:.6}\nvolume = {vol}\n");
    let ball = |r: f64| {
        if d == 3 { 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) } else { std::f64::consts::PI * r * r }
    };
    for (k, p) in rc.pairs.iter().enumerate() {
        let rc_ = p.physics.cutoff();
        s += &format!(
            "pair.{k} ({}, {}): kind = {}, cutoff = {rc_}, expected neighbours within cutoff ≈ {:.2} per particle",
            p.between[0],
            p.between[1],
            p.physics.kind(),
            rho * ball(rc_)
        );
        match p.physics.thermostat_gamma() {
            Some(g) => s += &format!(", sigma = sqrt(2 gamma kT) = {:.6}\n", (2.0 * g * c.system.kt).sqrt()),
            None => s += "\n",
        }
    }
    if let Some(bc) = c.body_contact.as_ref().map(|b| b.contact()) {
        let kt = c.system.kt;
        let gap_at_kt = if kt > 0.0 { format!(", U = kT at a gap of {:.4}", bc.gap_at(kt)) } else { String::new() };
        s += &format!("body_contact: WCA of the surface gap, range 2^(1/6) sigma = {:.4}{gap_at_kt}\n", bc.range());
    }
    let mem = fluctus::memory::estimate(rc);
    s += &format!("memory: {}", mem.describe());
    match fluctus::memory::available() {
        Some(a) => {
            s += &format!("; available {:.1} MB{}\n", a / 1e6, if mem.total() > a { " <- run refuses" } else { "" })
        }
        None => s += "\n",
    }
    let plan = fluctus::observe::plan(rc);
    if !plan.is_empty() {
        s += "# observables (each [[observe]] entry, as the run will sample it)\n";
        for (k, line) in plan.iter().enumerate() {
            s += &format!("observe.{k} {line}\n");
        }
    }
    let dt = c.integrator.dt;
    let m_min = c.particles.iter().map(|q| q.mass).fold(f64::INFINITY, f64::min);
    s += &format!("# time-step advice (dt = {dt})\n");
    // Each piece of advice once: several pairs of one model give the same.
    let mut seen: Vec<String> = Vec::new();
    let mut accel: Option<Option<f64>> = None;
    for p in &rc.pairs {
        let mut a = String::new();
        let kind = p.physics.kind();
        let split = c.integrator.integrator().sweeps_pairs();
        if let PairPhysics::Dpd(x) = &p.physics
            && !split
        {
            a += &format!(
                "dpd (a = {}, gamma = {}): Groot & Warren (1997) use dt = 0.04–0.06 for a = 25, rho = 3; the kinetic temperature \
                 then runs high by O(dt^2) (LAMMPS and fluctus, lambda = 1/2: +0.43 % at dt = 0.01, +2.8 % at dt = 0.04).\n",
                x.a, x.gamma
            );
        }
        if let PairPhysics::Dpd(x) = &p.physics {
            let v = x.a.abs() * dt * dt / m_min;
            let held = fluctus::case::validate::A_DT2_HELD;
            a += &format!(
                "dpd (a = {}): a * dt^2 / m = {v:.4}; every integrator held up to {held} in the measured stability map \
                 (README, \"Stability map\"); at 0.64 vv and gw-vv always blew up, and all by 2.56{}\n",
                x.a,
                if v > held * (1.0 + 1e-9) { "  <- exceeded" } else { "" }
            );
        }
        match p.physics.thermostat_gamma() {
            Some(g) if split => {
                a += &format!(
                    "{kind}: the thermostat is applied in pair sweeps, stable for any gamma * dt (here {:.3}); the conservative force still limits dt\n",
                    g * dt
                )
            }
            Some(g) => {
                a += &format!(
                    "{kind}: keep gamma * dt / m well below 1 (here {:.3}); measured: vv blew up from gamma * dt = 1.8–2.25, gw-vv (lambda = 0.65) from 1.1–1.8{}\n",
                    g * dt / m_min,
                    if g * dt / m_min >= 1.0 { "  <- exceeded" } else { "" }
                )
            }
            None => {}
        }
        if let Some((spec, noisy)) = p.physics.sph() {
            // One engine (the placement) for all the SPH pairs.
            let accel =
                *accel.get_or_insert_with(|| fluctus::setup::build_engine(rc, None).ok().map(|e| e.max_acceleration()));
            a += &format!(
                "{kind} ({} kernel, h = {}, {} viscous form, {} density{}): time-step limits (Morris, Fox & Zhu 1997, h_s = h/2; run refuses dt > {}× the smallest):\n",
                spec.kernel,
                spec.h,
                spec.viscous_form,
                spec.density,
                if noisy { ", thermal noise" } else { "" },
                fluctus::case::DT_REFUSE_FACTOR
            );
            for l in spec.time_step_limits(accel) {
                let flag = if dt > l.value { "  <- exceeded" } else { "" };
                a += &format!("  {}: {} = {:.4e}{flag}\n", l.name, l.formula, l.value);
            }
        }
        if let Some((eps, sigma)) = p.physics.lj_scales() {
            a += &format!(
                "{kind}: dt ≤ 0.005 sigma sqrt(m/epsilon) ≈ {:.4} for m = 1\n",
                0.005 * sigma / eps.max(1e-300).sqrt()
            );
        }
        if !seen.contains(&a) {
            s += &a;
            seen.push(a);
        }
    }
    s
}

/// `fluctus import-lammps`: translate, write the case (and data file)
/// without overwriting unless `force`, then load it as `run` would; a case
/// that does not load is removed again and its error returned.
fn import_lammps(deck: &std::path::Path, out: Option<PathBuf>, var: &[String], force: bool) -> Result<()> {
    let out = out.unwrap_or_else(|| {
        let name = deck.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "deck".into());
        PathBuf::from(format!("{name}.toml"))
    });
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into());
    let data_name = format!("{stem}.data");
    let vars: Vec<(String, String)> =
        var.chunks(2).map(|c| (c[0].clone(), c.get(1).cloned().unwrap_or_default())).collect();
    let t = fluctus::lammps::deck::translate(deck, &vars, &data_name)?;
    let data_path = out.with_file_name(&data_name);
    let mut targets = vec![out.clone()];
    if t.data.is_some() {
        targets.push(data_path.clone());
    }
    for p in &targets {
        if p.exists() && !force {
            return Err(Error::input(
                p.display().to_string(),
                "(file)",
                "exists; give another --out or --force to overwrite it",
            ));
        }
    }
    if let Some((_, text)) = &t.data {
        std::fs::write(&data_path, text).map_err(|e| Error::io(&data_path, e))?;
    }
    std::fs::write(&out, &t.case).map_err(|e| Error::io(&out, e))?;
    if let Err(e) = case::load(&out, &[]) {
        for p in &targets {
            let _ = std::fs::remove_file(p);
        }
        return Err(Error::input(
            deck.display().to_string(),
            "(translated case)",
            format!("the case it translates into does not load ({e}); nothing written"),
        ));
    }
    println!("written: {}", out.display());
    if t.data.is_some() {
        println!("written: {}", data_path.display());
    }
    for n in &t.notes {
        println!("note: {n}");
    }
    Ok(())
}

/// `fluctus export-lammps`: the deck `in.<stem>` (and `<stem>.data`) in
/// the output folder, not overwriting unless `force`.
fn export_lammps(case_path: &std::path::Path, set: &[String], out: Option<PathBuf>, force: bool) -> Result<()> {
    let rc = case::load(case_path, set)?;
    let stem = rc.name.clone();
    let dir = out.unwrap_or_else(|| PathBuf::from(format!("{stem}-lammps")));
    let data_name = format!("{stem}.data");
    let e = fluctus::lammps::export::export(&rc, &data_name)?;
    let deck = dir.join(format!("in.{stem}"));
    let data = dir.join(&data_name);
    for p in std::iter::once(&deck).chain(e.data.as_ref().map(|_| &data)) {
        if p.exists() && !force {
            return Err(Error::input(
                p.display().to_string(),
                "(file)",
                "exists; give another --out or --force to overwrite it",
            ));
        }
    }
    std::fs::create_dir_all(&dir).map_err(|err| Error::io(&dir, err))?;
    if let Some(text) = &e.data {
        std::fs::write(&data, text).map_err(|err| Error::io(&data, err))?;
        println!("written: {}", data.display());
    }
    std::fs::write(&deck, &e.deck).map_err(|err| Error::io(&deck, err))?;
    println!("written: {}", deck.display());
    for n in &e.notes {
        println!("note: {n}");
    }
    Ok(())
}
