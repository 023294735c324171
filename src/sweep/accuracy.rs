//! The speed–accuracy sweep: every (integrator, Δt) of the grid runs the
//! case for the same simulated time (the case's `integrator.steps` ×
//! `integrator.dt`, equilibration likewise), with the observables the map
//! needs added when the case has none of their kind: configurational
//! temperature (every 0.2 time units, or a tenth of the production if that
//! is shorter), VACF (window min(5, 0.95 × a sixteenth of the production
//! time: half a segment of 8, less rounding), when that is at least 1) and
//! g(r) (every time unit, or a tenth of the production).
//!
//! Per point, `sweep.csv` has:
//! * `kt` — the kinetic temperature of the summary (`temperature`, read at
//!   the end of each step), `kt_after_thermostat` where the scheme reports
//!   one (`baoab`), and their errors relative to the case's kT;
//! * `kt_conf` — the configurational temperature ⟨|∇U|²⟩/⟨∇²U⟩ (Rugh 1997;
//!   docs/physics.md) and its relative error;
//! * `pressure`, `diffusion_vacf` (D from the VACF integral, first species);
//! * `rdf_l2` — the RMS difference [(1/r_max) ∫ (g − g_ref)² dr]^½ to the
//!   g(r) of the reference point: the smallest Δt of the grid, of the scheme
//!   whose larger temperature error is smallest there;
//! * `status` — "ok" or "unstable" with the step (the run's clean stop);
//! * `cost_Nt` — wall seconds per particle per unit of simulated time on N
//!   threads, 1 / (particle-steps per second × Δt), timed after the grid
//!   (observables off, the median of `--cost-repeats` timings of
//!   `--cost-steps` steps each, the points timed in turn so that a slow
//!   spell of the machine spreads over all of them).
//!
//! `sweep.md` adds, per scheme, the largest Δt at which both temperature
//! errors stay within 1 % and 0.5 % — between grid points interpolated on
//! log |error| against log Δt — and the cost per unit time there. A point
//! whose temperature error bar is wider than the target is flagged
//! "unresolved" rather than trusted; a point missing a temperature (an
//! observable it could not sample) counts as outside every target.

use super::{
    PointRun, SweepOptions, SweepProgress, estimate, load_point, num, point_name, pool, run_point, set_integrator, sig,
    steps_for, unstable_step, write_table,
};
use crate::case::{ObserveSpec, ResolvedCase};
use crate::error::{Error, Result};
use crate::integrate::Integrator;
use crate::io::outdir::OutputDir;
use std::time::Instant;

/// The grid and how its cost is timed.
pub struct AccuracyGrid {
    pub dts: Vec<f64>,
    /// Thread counts the cost is timed on.
    pub cost_threads: Vec<usize>,
    pub cost_steps: u64,
    pub cost_repeats: usize,
}

/// The sweep's files.
pub const FILES: [&str; 3] = ["sweep.csv", "sweep.md", "sweep.png"];

/// One point of the grid, as measured.
#[derive(Clone, Debug)]
pub struct Point {
    pub integrator: Integrator,
    pub dt: f64,
    pub name: String,
    pub status: String,
    pub unstable_step: Option<u64>,
    pub steps: u64,
    pub particles: u64,
    pub kt: (f64, f64),
    pub kt_after_thermostat: Option<(f64, f64)>,
    pub kt_conf: (f64, f64),
    pub pressure: (f64, f64),
    pub diffusion: (f64, f64),
    pub rdf_l2: f64,
    /// (threads, seconds per particle per unit time).
    pub cost: Vec<(usize, f64)>,
    pub dir: String,
    rdf: Option<(Vec<f64>, Vec<f64>)>,
}

impl Point {
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// The result of a sweep.
pub struct Accuracy {
    pub kt0: f64,
    pub points: Vec<Point>,
    pub reference: Option<String>,
}

/// Relative error of `x` against `x0` and its standard error.
fn rel(x: (f64, f64), x0: f64) -> (f64, f64) {
    ((x.0 - x0) / x0, x.1 / x0)
}

/// Runs the grid and writes `sweep.csv`, `sweep.md` and `sweep.png` in
/// `opts.out` (rewritten after every point).
pub fn sweep(opts: &mut SweepOptions<'_>, grid: &AccuracyGrid) -> Result<Accuracy> {
    super::check_dts(&grid.dts)?;
    if grid.cost_steps == 0 {
        return Err(Error::input("--cost-steps", "0", "must be ≥ 1"));
    }
    if grid.cost_repeats == 0 {
        return Err(Error::input("--cost-repeats", "0", "must be ≥ 1"));
    }
    let base = crate::case::load(&opts.case, &opts.sets)?;
    let bi = &base.case.integrator;
    let (t_total, t_eq) = (bi.steps as f64 * bi.dt, bi.equilibration as f64 * bi.dt);
    let thermo_time = base.case.output.thermo_every as f64 * bi.dt;
    // thermo_every = 0 (no thermo rows) stays 0.
    let thermo_every = |dt: f64| if thermo_time > 0.0 { steps_for(thermo_time, dt) } else { 0 };
    let kt0 = base.case.system.kt;
    if kt0.is_nan() || kt0 <= 0.0 {
        return Err(Error::input(&base.file, "system.kT", "the sweep measures temperature errors: kT must be > 0"));
    }
    let have = |k: &str| base.case.observe.iter().any(|o| o.kind() == k);
    // With the continuity density U is not a function of the positions: no
    // configurational temperature (the case would refuse it).
    let continuity = base
        .pairs
        .iter()
        .any(|p| p.physics.sph().is_some_and(|(s, _)| s.density != crate::sph::DensityMode::Summation));
    if continuity {
        log::warn!(
            "{}: continuity density: the sweep has no configurational temperature; its errors are the kinetic kT's alone",
            base.file
        );
    }
    let production = t_total - t_eq;
    // A sixteenth of the production is half a segment of 8, less the
    // rounding of the segments to whole steps.
    let vacf_window = (0.95 * production / 16.0).min(5.0);
    if !have("vacf") && vacf_window < 1.0 {
        log::warn!(
            "{}: {production} time units of production are too few for D from the VACF (the sweep needs ≥ 16.9): no D",
            base.file
        );
    }
    // Load (and so check) every point before the first run.
    let mut cases: Vec<(Integrator, f64, String, ResolvedCase)> = Vec::new();
    for i in &opts.integrators {
        for &dt in &grid.dts {
            let name = point_name(i, dt);
            let (steps, eq) = (steps_for(t_total, dt), (t_eq / dt).round() as u64);
            let every = |time: f64| Some(steps_for(time, dt));
            let mut add = Vec::new();
            if !have("configurational-temperature") && !continuity {
                add.push(ObserveSpec::ConfigurationalTemperature { every: every((production / 10.0).min(0.2)) });
            }
            if !have("vacf") && vacf_window >= 1.0 {
                add.push(ObserveSpec::Vacf { window: vacf_window, every: every(0.02), segments: None });
            }
            if !have("rdf") {
                add.push(ObserveSpec::Rdf { every: every((production / 10.0).min(1.0)), r_max: None, bins: None });
            }
            let user_observers = base.case.observe.len();
            // An added observable this point cannot sample (too few steps at
            // a large Δt) is left out of this point, with a warning; an error
            // in the case's own keys stops the sweep.
            let rc = loop {
                let file = base.file.clone();
                let added = add.clone();
                let res = load_point(opts, &name, |t| {
                    set_integrator(t, &file, i, dt, steps, eq, thermo_every(dt))?;
                    if !added.is_empty() {
                        let arr = t.entry("observe").or_insert_with(|| toml::Value::Array(Vec::new()));
                        let toml::Value::Array(arr) = arr else {
                            return Err(Error::input(&file, "observe", "must be an array of tables ([[observe]])"));
                        };
                        for o in added {
                            arr.push(toml::Value::try_from(o).map_err(|e| Error::Other(e.to_string()))?);
                        }
                    }
                    Ok(())
                });
                let bad_added = match &res {
                    Err(Error::Input { key, .. }) => key
                        .strip_prefix("observe.")
                        .and_then(|k| k.split('.').next()?.parse::<usize>().ok())
                        .filter(|k| *k >= user_observers && *k - user_observers < add.len()),
                    _ => None,
                };
                match (res, bad_added) {
                    (Err(e), Some(k)) => {
                        let o = add.remove(k - user_observers);
                        log::warn!("sweep point {name}: no {} ({e})", o.kind());
                    }
                    (res, _) => break res?,
                }
            };
            cases.push((*i, dt, name, rc));
        }
    }
    let (dir, moved) = OutputDir::acquire(&opts.out, &FILES, !opts.resume)?;
    if let Some(m) = moved {
        log::warn!("{}: an earlier sweep's tables were moved to {}", opts.out.display(), m.display());
    }
    let total: u64 = cases.iter().map(|c| c.3.case.integrator.steps).sum();
    let run_pool = pool(opts.threads)?;
    let mut acc = Accuracy { kt0, points: Vec::new(), reference: None };
    let mut done = 0;
    for (i, dt, name, rc) in &cases {
        let label = format!("{} dt={dt}", i.name());
        let pr = run_point(rc, &dir.path().join("runs").join(name), opts, &run_pool, &label, done, total)?;
        if pr.reused {
            log::info!("{label}: reusing {}", pr.dir.display());
        }
        done += rc.case.integrator.steps;
        acc.points.push(point_of(*i, *dt, name, &pr));
        finish(&mut acc);
        write_all(dir.path(), &acc, &base, grid)?;
    }
    // The cost: every ok point timed in turn on each thread count.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut timings: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); grid.cost_threads.len()]; cases.len()];
    let pools: Vec<rayon::ThreadPool> = grid.cost_threads.iter().map(|&t| pool(t)).collect::<Result<_>>()?;
    let timed = (0..cases.len()).filter(|&k| acc.points[k].ok()).count() as u64;
    let cost_total = timed * grid.cost_threads.len() as u64 * grid.cost_repeats as u64 * grid.cost_steps;
    let mut cost_done = 0;
    for _ in 0..grid.cost_repeats {
        for (k, (i, dt, _, rc)) in cases.iter().enumerate() {
            if !acc.points[k].ok() {
                continue;
            }
            for (ti, p) in pools.iter().enumerate() {
                let label = format!("cost of {} dt={dt} on {} thread(s)", i.name(), grid.cost_threads[ti]);
                (opts.progress)(&SweepProgress { label, done: cost_done, total: cost_total });
                if let Some(sig) = opts.stop.as_ref().map(|s| s.load(std::sync::atomic::Ordering::SeqCst))
                    && sig != 0
                {
                    return Err(Error::Interrupted { step: 0, signal: sig as i32 });
                }
                let pss = p.install(|| time_steps(rc, grid.cost_steps))?;
                timings[k][ti].push(pss);
                cost_done += grid.cost_steps;
            }
        }
    }
    for (k, pt) in acc.points.iter_mut().enumerate() {
        pt.cost = grid
            .cost_threads
            .iter()
            .enumerate()
            .map(|(ti, &t)| {
                let pss = median(&timings[k][ti]);
                (t, if pss > 0.0 { 1.0 / (pss * pt.dt) } else { f64::NAN })
            })
            .collect();
    }
    if grid.cost_threads.iter().any(|&t| t > cores) {
        log::warn!("this machine has {cores} cores: the cost on more threads than that is not a scaling measurement");
    }
    write_all(dir.path(), &acc, &base, grid)?;
    Ok(acc)
}

/// Particle-steps per second of `steps` steps of the case (observables off,
/// after 10 warm-up steps); 0 when the case goes unstable meanwhile.
fn time_steps(rc: &ResolvedCase, steps: u64) -> Result<f64> {
    let mut c = rc.clone();
    c.case.observe.clear();
    let mut e = crate::setup::build_engine(&c, None)?;
    for _ in 0..10 {
        if e.advance().is_err() {
            return Ok(0.0);
        }
    }
    let t0 = Instant::now();
    for _ in 0..steps {
        if e.advance().is_err() {
            return Ok(0.0);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    Ok(if wall > 0.0 { e.particles() as f64 * steps as f64 / wall } else { 0.0 })
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) }
}

fn point_of(i: Integrator, dt: f64, name: &str, pr: &PointRun) -> Point {
    let v = &pr.summary;
    let o = &v["observables"];
    let status = v["status"].as_str().unwrap_or("error").to_string();
    let diffusion = o["diffusion"]
        .as_array()
        .and_then(|a| a.iter().find(|d| d["method"] == "vacf"))
        .map_or((f64::NAN, f64::NAN), estimate);
    let rdf = (status == "ok")
        .then(|| crate::io::series::read_csv(&pr.dir.join("rdf.csv")).ok())
        .flatten()
        .and_then(|s| Some((s.column("r")?.to_vec(), s.column("g")?.to_vec())));
    Point {
        integrator: i,
        dt,
        name: name.to_string(),
        unstable_step: unstable_step(v),
        status,
        steps: v["steps"].as_u64().unwrap_or(0),
        particles: v["particles"].as_u64().unwrap_or(0),
        kt: estimate(&o["temperature"]),
        kt_after_thermostat: o.get("temperature_after_thermostat").map(estimate),
        kt_conf: estimate(&o["temperature_configurational"]),
        pressure: estimate(&o["pressure"]),
        diffusion,
        rdf_l2: f64::NAN,
        cost: Vec::new(),
        dir: pr.dir.display().to_string(),
        rdf,
    }
}

/// The larger of the two temperature errors, with its standard error; the
/// kinetic one alone when the sweep measures no configurational temperature
/// (`conf`: it does). A temperature missing at a point, or without an error
/// bar, is an infinite error there: such a point never counts as within a
/// target.
fn worst(p: &Point, kt0: f64, after_thermostat: bool, conf: bool) -> (f64, f64) {
    let kin = match (after_thermostat, p.kt_after_thermostat) {
        (true, Some(a)) => rel(a, kt0),
        _ => rel(p.kt, kt0),
    };
    let c = rel(p.kt_conf, kt0);
    let finite = |e: (f64, f64)| e.0.is_finite() && e.1.is_finite();
    if !finite(kin) || (conf && !finite(c)) {
        return (f64::INFINITY, f64::INFINITY);
    }
    if conf && c.0.abs() > kin.0.abs() { (c.0.abs(), c.1) } else { (kin.0.abs(), kin.1) }
}

/// Whether any point of the sweep has a configurational temperature.
fn measures_conf(points: &[&Point]) -> bool {
    points.iter().any(|p| p.kt_conf.0.is_finite())
}

/// Picks the g(r) reference and fills in each point's L2 distance to it.
fn finish(acc: &mut Accuracy) {
    let kt0 = acc.kt0;
    let with_rdf: Vec<&Point> = acc.points.iter().filter(|p| p.ok() && p.rdf.is_some()).collect();
    let dt_min = with_rdf.iter().map(|p| p.dt).fold(f64::INFINITY, f64::min);
    let reference = with_rdf
        .iter()
        .filter(|p| p.dt == dt_min)
        .min_by(|a, b| worst(a, kt0, false, true).0.total_cmp(&worst(b, kt0, false, true).0))
        .map(|p| (p.name.clone(), p.rdf.clone()));
    acc.reference = reference.as_ref().map(|r| r.0.clone());
    let Some((_, Some((r_ref, g_ref)))) = reference else { return };
    for p in &mut acc.points {
        p.rdf_l2 = match &p.rdf {
            Some((r, g)) if r.len() == r_ref.len() && r.len() > 1 => {
                let span = r_ref[r_ref.len() - 1] - r_ref[0] + (r_ref[1] - r_ref[0]);
                let dr = r_ref[1] - r_ref[0];
                let s: f64 = g.iter().zip(&g_ref).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() * dr;
                (s / span).sqrt()
            }
            _ => f64::NAN,
        };
    }
}

/// The largest Δt of one scheme's points (sorted by Δt) at which the
/// larger temperature error stays within `target`.
#[derive(Clone, Debug, PartialEq)]
pub enum Reach {
    /// Between two grid points, interpolated (log-log).
    Interpolated(f64),
    /// Every point of the grid is within the target: at least the largest Δt.
    AtLeast(f64),
    /// Not even the smallest Δt is.
    Below(f64),
    /// The errors are noisier than the target.
    Unresolved,
    None,
}

pub fn reach(points: &[&Point], kt0: f64, target: f64, after_thermostat: bool) -> Reach {
    let conf = measures_conf(points);
    let ok: Vec<(f64, (f64, f64))> =
        points.iter().filter(|p| p.ok()).map(|p| (p.dt, worst(p, kt0, after_thermostat, conf))).collect();
    if ok.is_empty() {
        return Reach::None;
    }
    // The first point (in Δt) that misses the target; the last that meets it before.
    let first_miss = ok.iter().position(|(_, e)| e.0 > target);
    let k = match first_miss {
        None => {
            let (dt, e) = ok[ok.len() - 1];
            return if e.1 > target { Reach::Unresolved } else { Reach::AtLeast(dt) };
        }
        Some(0) => return if ok[0].1.1 > target { Reach::Unresolved } else { Reach::Below(ok[0].0) },
        Some(k) => k,
    };
    let (dt_lo, e_lo) = ok[k - 1];
    let (dt_hi, e_hi) = ok[k];
    if e_lo.1 > target || e_hi.1 > target {
        return Reach::Unresolved;
    }
    // log e linear in log Δt between the two points.
    let (a, b) = (e_lo.0.max(1e-12), e_hi.0);
    let x = (target / a).ln() / (b / a).ln();
    Reach::Interpolated(dt_lo * (dt_hi / dt_lo).powf(x.clamp(0.0, 1.0)))
}

/// Cost per particle per unit time at Δt, on `threads`: the scheme's cost
/// per particle-step (median over its points) divided by Δt.
fn cost_at(points: &[&Point], threads: usize, dt: f64) -> f64 {
    let per_step: Vec<f64> = points
        .iter()
        .filter_map(|p| p.cost.iter().find(|c| c.0 == threads).map(|c| c.1 * p.dt))
        .filter(|c| c.is_finite())
        .collect();
    median(&per_step) / dt
}

fn write_all(dir: &std::path::Path, acc: &Accuracy, base: &ResolvedCase, grid: &AccuracyGrid) -> Result<()> {
    write_table(dir, "sweep.csv", &csv(acc, grid))?;
    write_table(dir, "sweep.md", &markdown(acc, base, grid))?;
    // The plot needs the costs, timed after the grid.
    if acc.points.iter().any(|p| !p.cost.is_empty())
        && let Err(e) = super::plot::error_against_cost(&dir.join("sweep.png"), acc, grid)
    {
        log::warn!("{}: plot not drawn: {e}", dir.join("sweep.png").display());
    }
    Ok(())
}

fn csv(acc: &Accuracy, grid: &AccuracyGrid) -> String {
    let mut cols = vec![
        "integrator",
        "dt",
        "status",
        "unstable_step",
        "steps",
        "kt",
        "kt_stderr",
        "kt_read",
        "kt_rel_error",
        "kt_after_thermostat",
        "kt_after_thermostat_stderr",
        "kt_after_thermostat_rel_error",
        "kt_conf",
        "kt_conf_stderr",
        "kt_conf_rel_error",
        "pressure",
        "pressure_stderr",
        "diffusion_vacf",
        "diffusion_vacf_stderr",
        "rdf_l2",
    ]
    .into_iter()
    .map(String::from)
    .collect::<Vec<_>>();
    for t in &grid.cost_threads {
        cols.push(format!("cost_{t}t"));
    }
    cols.push("dir".into());
    let mut s = cols.join(",") + "\n";
    for p in &acc.points {
        let kin = rel(p.kt, acc.kt0);
        let after = p.kt_after_thermostat.unwrap_or((f64::NAN, f64::NAN));
        let mut row = vec![
            p.integrator.name().to_string(),
            num(p.dt),
            p.status.clone(),
            p.unstable_step.map_or(String::new(), |s| s.to_string()),
            p.steps.to_string(),
            num(p.kt.0),
            num(p.kt.1),
            "end of step".into(),
            num(kin.0),
            num(after.0),
            num(after.1),
            num(rel(after, acc.kt0).0),
            num(p.kt_conf.0),
            num(p.kt_conf.1),
            num(rel(p.kt_conf, acc.kt0).0),
            num(p.pressure.0),
            num(p.pressure.1),
            num(p.diffusion.0),
            num(p.diffusion.1),
            num(p.rdf_l2),
        ];
        for t in &grid.cost_threads {
            row.push(num(p.cost.iter().find(|c| c.0 == *t).map_or(f64::NAN, |c| c.1)));
        }
        row.push(p.dir.clone());
        s += &(row.join(",") + "\n");
    }
    s
}

fn pct(e: (f64, f64)) -> String {
    if e.0.is_finite() { format!("{:+.2} ± {:.2}", 100.0 * e.0, 100.0 * e.1) } else { "–".into() }
}

fn pm(x: (f64, f64), d: usize) -> String {
    if x.0.is_finite() { format!("{} ± {}", sig(x.0, d), sig(x.1, 2)) } else { "–".into() }
}

fn markdown(acc: &Accuracy, base: &ResolvedCase, grid: &AccuracyGrid) -> String {
    let c = &base.case;
    let n = acc.points.first().map_or(0, |p| p.particles);
    let mut s = format!(
        "# Speed–accuracy sweep of {}\n\n{} particles, {}-D, kT = {}, {} time units per point ({} of equilibration). \
         Temperature errors are relative to kT; `kT` is read at the end of each step{}. \
         Cost: wall seconds per particle per unit of simulated time (observables off, median of {} timings of {} steps). \
         g(r) reference: {}.\n\n",
        base.file,
        n,
        c.system.dimension,
        acc.kt0,
        sig(c.integrator.steps as f64 * c.integrator.dt, 4),
        sig(c.integrator.equilibration as f64 * c.integrator.dt, 4),
        if acc.points.iter().any(|p| p.kt_after_thermostat.is_some()) {
            "; baoab's kT after its thermostat sweep is the `after O` column"
        } else {
            ""
        },
        grid.cost_repeats,
        grid.cost_steps,
        acc.reference.as_deref().unwrap_or("none yet"),
    );
    let mut head = "| integrator | Δt | status | kT | kT error % | after O error % | kT_conf | kT_conf error % | P | D (VACF) | g(r) L2 |"
        .to_string();
    let mut rule = "|---|---|---|---|---|---|---|---|---|---|---|".to_string();
    for t in &grid.cost_threads {
        head += &format!(" cost {t}t |");
        rule += "---|";
    }
    s += &format!("{head}\n{rule}\n");
    for p in &acc.points {
        let status = match p.unstable_step {
            Some(st) => format!("unstable at step {st}"),
            None => p.status.clone(),
        };
        let after = p.kt_after_thermostat.map_or("–".into(), |a| pct(rel(a, acc.kt0)));
        s += &format!(
            "| {} | {} | {status} | {} | {} | {after} | {} | {} | {} | {} | {} |",
            p.integrator.name(),
            p.dt,
            pm(p.kt, 5),
            pct(rel(p.kt, acc.kt0)),
            pm(p.kt_conf, 5),
            pct(rel(p.kt_conf, acc.kt0)),
            pm(p.pressure, 5),
            pm(p.diffusion, 3),
            sig(p.rdf_l2, 2)
        );
        for t in &grid.cost_threads {
            s += &format!(" {} |", sig(p.cost.iter().find(|c| c.0 == *t).map_or(f64::NAN, |c| c.1), 3));
        }
        s += "\n";
    }
    // The reach of each scheme.
    let threads = grid.cost_threads.iter().copied().max().unwrap_or(1);
    s += &format!(
        "\n## Largest Δt within a temperature error\n\nBoth kinetic and configurational kT within the target \
         (interpolated between grid points on log |error| against log Δt); cost per particle per unit time there on \
         {threads} thread(s), and vv's cost over it.\n\n| scheme | Δt for 1 % | cost | vv / it | Δt for 0.5 % | cost | vv / it |\n|---|---|---|---|---|---|---|\n"
    );
    let mut schemes: Vec<(String, Integrator, bool)> = Vec::new();
    for p in &acc.points {
        if !schemes.iter().any(|x| x.1.name() == p.integrator.name()) {
            schemes.push((p.integrator.name().to_string(), p.integrator, false));
        }
    }
    if acc.points.iter().any(|p| p.kt_after_thermostat.is_some()) {
        let after: Vec<_> = schemes
            .iter()
            .filter(|x| acc.points.iter().any(|p| p.integrator.name() == x.0 && p.kt_after_thermostat.is_some()))
            .map(|x| (format!("{} (kT after O)", x.0), x.1, true))
            .collect();
        schemes.extend(after);
    }
    let of = |i: &Integrator| -> Vec<&Point> {
        let mut v: Vec<&Point> = acc.points.iter().filter(|p| p.integrator.name() == i.name()).collect();
        v.sort_by(|a, b| a.dt.total_cmp(&b.dt));
        v
    };
    let vv_cost = |target: f64| -> f64 {
        let pts = of(&Integrator::Vv);
        match reach(&pts, acc.kt0, target, false) {
            Reach::Interpolated(dt) | Reach::AtLeast(dt) => cost_at(&pts, threads, dt),
            _ => f64::NAN,
        }
    };
    for (label, i, after) in &schemes {
        let pts = of(i);
        s += &format!("| {label} |");
        for target in [0.01, 0.005] {
            let r = reach(&pts, acc.kt0, target, *after);
            let (text, cost) = match r {
                Reach::Interpolated(dt) => (sig(dt, 3), cost_at(&pts, threads, dt)),
                Reach::AtLeast(dt) => (format!("≥ {dt}"), cost_at(&pts, threads, dt)),
                Reach::Below(dt) => (format!("< {dt}"), f64::NAN),
                Reach::Unresolved => ("unresolved (error bars wider than the target)".into(), f64::NAN),
                Reach::None => ("no stable point".into(), f64::NAN),
            };
            let ratio = vv_cost(target) / cost;
            s += &format!(
                " {text} | {} | {} |",
                sig(cost, 3),
                if ratio.is_finite() { format!("{ratio:.2}×") } else { "–".into() }
            );
        }
        s += "\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(dt: f64, kt: f64, conf: f64) -> Point {
        Point {
            integrator: Integrator::Vv,
            dt,
            name: String::new(),
            status: "ok".into(),
            unstable_step: None,
            steps: 1,
            particles: 1,
            kt: (kt, 1e-4),
            kt_after_thermostat: None,
            kt_conf: (conf, 1e-4),
            pressure: (0.0, 0.0),
            diffusion: (0.0, 0.0),
            rdf_l2: 0.0,
            cost: vec![(1, 1.0 / dt)],
            dir: String::new(),
            rdf: None,
        }
    }

    /// errors ∝ Δt²: 0.4 % at 0.02, 1.6 % at 0.04 → 1 % at 0.02·√2.5.
    #[test]
    fn reach_interpolates_log_log_and_bounds() {
        let p = [pt(0.01, 1.001, 0.999), pt(0.02, 1.004, 0.998), pt(0.04, 1.010, 1.016)];
        let r: Vec<&Point> = p.iter().collect();
        let Reach::Interpolated(dt) = reach(&r, 1.0, 0.01, false) else { panic!() };
        assert!((dt - 0.02 * 2.5f64.sqrt()).abs() < 1e-9, "{dt}");
        assert_eq!(reach(&r, 1.0, 0.1, false), Reach::AtLeast(0.04));
        assert_eq!(reach(&r, 1.0, 0.0005, false), Reach::Below(0.01));
        // cost per step is 1 at every point: per unit time 1/Δt.
        assert!((cost_at(&r, 1, 0.05) - 20.0).abs() < 1e-9);
        let noisy = [pt(0.01, 1.001, 1.0)].map(|mut p| {
            p.kt.1 = 0.02;
            p
        });
        assert_eq!(reach(&noisy.iter().collect::<Vec<_>>(), 1.0, 0.01, false), Reach::Unresolved);
    }
}
