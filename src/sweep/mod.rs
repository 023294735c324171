//! `fluctus sweep`: the speed–accuracy map of the integrators on one case
//! ([`accuracy`]: `sweep.csv`, `sweep.md`, `sweep.png`) and their stability
//! map at the extremes of γ and a ([`stability`]: `stability.csv`,
//! `stability.md`, `stability.png`).
//!
//! Every grid point is an ordinary run ([`crate::run::run`]) of the case with
//! `integrator.kind`, `integrator.dt` and the step counts set, in a folder of
//! its own under the sweep's `--out` (`runs/…` or `stability/…`), with its
//! own `summary.json`, so each point can be inspected or continued like any
//! run. A blow-up is that run's clean stop (status "unstable", its step and
//! cause) and is recorded, not fatal. Every point's case is loaded and
//! checked before the first run starts, so a grid with a refused point fails
//! at once, naming the point.
//!
//! **Interrupted sweeps lose nothing.** Each point's folder holds the case it
//! ran (`sweep-case.toml`); `--resume` reuses a finished point whose case is
//! the same, continues an interrupted one from its checkpoint, and reruns
//! the rest. The sweep's own tables are rewritten after every point from the
//! points done so far.

pub mod accuracy;
mod plot;
pub mod stability;

use crate::case::{self, ResolvedCase};
use crate::error::{Error, Result};
use crate::integrate::Integrator;
use crate::run::{self, RunOptions};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;

/// What the caller sees while a sweep goes on.
#[derive(Clone, Debug)]
pub struct SweepProgress {
    /// The point under way, e.g. `shardlow dt=0.04`.
    pub label: String,
    /// Steps done over the whole grid, and the grid's total.
    pub done: u64,
    pub total: u64,
}

/// What both sweeps take.
pub struct SweepOptions<'a> {
    pub case: PathBuf,
    pub sets: Vec<String>,
    pub integrators: Vec<Integrator>,
    pub out: PathBuf,
    /// Threads of the grid's runs (results do not depend on it).
    pub threads: usize,
    pub resume: bool,
    pub progress: &'a mut (dyn FnMut(&SweepProgress) + Send),
    pub stop: Option<Arc<AtomicUsize>>,
}

/// The name of the resolved case kept in each point's folder.
pub const POINT_CASE: &str = "sweep-case.toml";

/// Parses `--integrators` (comma-separated `integrator.kind` names, `gw-vv:λ`).
pub fn parse_integrators(list: &[String]) -> Result<Vec<Integrator>> {
    let names: Vec<&str> = Integrator::ALL.iter().map(|i| i.name()).collect();
    let mut out: Vec<Integrator> = Vec::new();
    for s in list.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let i = Integrator::parse(s).ok_or_else(|| {
            Error::input(
                "--integrators",
                s,
                format!("unknown integrator; allowed: {} (gw-vv:λ with λ in [0, 1])", names.join(", ")),
            )
        })?;
        if out.iter().any(|o| o.name() == i.name()) {
            return Err(Error::input("--integrators", s, "listed twice"));
        }
        out.push(i);
    }
    if out.is_empty() {
        return Err(Error::input("--integrators", "(empty)", format!("give at least one of {}", names.join(", "))));
    }
    Ok(out)
}

/// Checks a list of time steps (`--dt`): positive, finite, no repeats.
pub fn check_dts(dts: &[f64]) -> Result<()> {
    if dts.is_empty() {
        return Err(Error::input("--dt", "(empty)", "give at least one time step, e.g. --dt 0.01,0.02,0.04"));
    }
    for (k, &dt) in dts.iter().enumerate() {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::input("--dt", dt.to_string(), "a time step must be a positive number"));
        }
        if dts[..k].contains(&dt) {
            return Err(Error::input("--dt", dt.to_string(), "listed twice"));
        }
    }
    Ok(())
}

/// A grid point's label, also its folder name: `shardlow-dt0.04`.
fn point_name(i: &Integrator, dt: f64) -> String {
    format!("{}-dt{dt}", scheme_stem(i))
}

/// The scheme's part of a folder name (`gw-vv0.65` carries its λ).
fn scheme_stem(i: &Integrator) -> String {
    match i {
        Integrator::GwVv { lambda } => format!("gw-vv{lambda}"),
        _ => i.name().to_string(),
    }
}

/// The sub-table `key` of `t`, created if absent.
fn sub_table<'a>(t: &'a mut toml::Table, key: &str, file: &str) -> Result<&'a mut toml::Table> {
    match t.entry(key.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())) {
        toml::Value::Table(s) => Ok(s),
        _ => Err(Error::input(file, key, "must be a table")),
    }
}

/// Sets the integrator of a case table: kind (and λ for gw-vv), Δt, steps
/// and equilibration; turns the trajectory and periodic checkpoints off
/// (a point's final checkpoint is still written) and sets the thermo
/// interval to `thermo_every` steps (0: no thermo rows).
fn set_integrator(
    t: &mut toml::Table,
    file: &str,
    i: &Integrator,
    dt: f64,
    steps: u64,
    equilibration: u64,
    thermo_every: u64,
) -> Result<()> {
    let it = sub_table(t, "integrator", file)?;
    it.insert("kind".into(), i.name().into());
    it.remove("lambda");
    if let Integrator::GwVv { lambda } = i {
        it.insert("lambda".into(), (*lambda).into());
    }
    it.insert("dt".into(), dt.into());
    it.insert("steps".into(), (steps as i64).into());
    it.insert("equilibration".into(), (equilibration as i64).into());
    let o = sub_table(t, "output", file)?;
    o.insert("trajectory_every".into(), 0.into());
    o.insert("checkpoint_every".into(), 0.into());
    o.insert("thermo_every".into(), (thermo_every as i64).into());
    Ok(())
}

/// Steps of length `dt` covering `time` (at least one).
fn steps_for(time: f64, dt: f64) -> u64 {
    ((time / dt).round() as u64).max(1)
}

/// One run of the grid, done now or earlier: its summary (as JSON) and
/// folder.
pub(crate) struct PointRun {
    pub dir: PathBuf,
    pub summary: serde_json::Value,
    pub reused: bool,
}

/// Runs (or, with `resume`, reuses or continues) one grid point in `dir`.
/// An unstable run is a result; an interrupted one, or any other error, is
/// returned.
fn run_point(
    rc: &ResolvedCase,
    dir: &Path,
    opts: &mut SweepOptions<'_>,
    pool: &rayon::ThreadPool,
    label: &str,
    done_before: u64,
    total: u64,
) -> Result<PointRun> {
    let text = rc.to_toml();
    let case_file = dir.join(POINT_CASE);
    let summary_file = dir.join(run::SUMMARY);
    let mut restart = None;
    // The case's own text, without the header comments (they name the case
    // file's path and the fluctus version).
    let body = |t: &str| t.lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n");
    if opts.resume
        && std::fs::read_to_string(&case_file).ok().map(|t| body(&t)) == Some(body(&text))
        && let Some(v) = read_summary(&summary_file)
    {
        match v["status"].as_str() {
            Some("ok" | "unstable") => {
                return Ok(PointRun { dir: dir.to_path_buf(), summary: v, reused: true });
            }
            Some("interrupted") if dir.join(run::CHECKPOINT).is_file() => {
                restart = Some(dir.join(run::CHECKPOINT));
            }
            _ => {}
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    if restart.is_none() {
        std::fs::write(&case_file, &text).map_err(|e| Error::io(&case_file, e))?;
    }
    let progress = &mut *opts.progress;
    let mut cb = |p: &run::Progress| {
        progress(&SweepProgress { label: label.to_string(), done: done_before + p.step, total });
    };
    let res = pool.install(|| {
        run::run(
            rc,
            RunOptions {
                out_dir: dir.to_path_buf(),
                threads: opts.threads,
                restart,
                progress: &mut cb,
                stop: opts.stop.clone(),
            },
        )
    });
    match res {
        Ok(_) | Err(Error::Unstable { .. }) => {}
        Err(e) => return Err(e),
    }
    let summary = read_summary(&summary_file)
        .ok_or_else(|| Error::Other(format!("{}: the run left no readable summary", summary_file.display())))?;
    Ok(PointRun { dir: dir.to_path_buf(), summary, reused: false })
}

fn read_summary(path: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Mean and standard error of a summary's `MeanEstimate`-like object
/// (`mean`/`value` and `stderr`); NaN where absent or null.
fn estimate(v: &serde_json::Value) -> (f64, f64) {
    let m = v.get("mean").or_else(|| v.get("value")).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    let s = v.get("stderr").and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
    (m, s)
}

/// The step a summary with status "unstable" names ("unstable at step S: …").
fn unstable_step(v: &serde_json::Value) -> Option<u64> {
    let m = v["message"].as_str()?;
    let rest = m.strip_prefix("unstable at step ")?;
    rest.split(':').next()?.trim().parse().ok()
}

/// A rayon pool of `n` threads.
fn pool(n: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| Error::Other(format!("cannot start {n} threads: {e}")))
}

/// Writes `text` to `dir/name` atomically (a reader sees the old table or
/// the new one), as the summary is written.
fn write_table(dir: &Path, name: &str, text: &str) -> Result<()> {
    crate::io::summary::write_atomic(&dir.join(name), text)
}

/// The integrator names of `names` in first-seen order, each once.
fn scheme_names(names: impl Iterator<Item = &'static str>) -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for n in names {
        if !out.contains(&n) {
            out.push(n);
        }
    }
    out
}

/// Loads the case of one grid point (the user's `--set` first, then the
/// sweep's edits) and checks its time step as `run` will at its start (the
/// SPH/SDPD limits), naming the point in any error: a point `run` would
/// refuse is refused here, before any point runs.
fn load_point(
    opts: &SweepOptions<'_>,
    label: &str,
    edit: impl FnOnce(&mut toml::Table) -> Result<()>,
) -> Result<ResolvedCase> {
    let at_point = |e: Error| match e {
        Error::Input { file, key, message } => {
            Error::Input { file, key, message: format!("{message} (sweep point {label})") }
        }
        e => e,
    };
    let rc = case::load_edited(&opts.case, &opts.sets, edit).map_err(at_point)?;
    case::validate::check_time_step(&rc, None).map_err(at_point)?;
    Ok(rc)
}

/// `x` to `digits` significant digits, for tables.
fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..5).contains(&mag) {
        let dec = (digits as i32 - 1 - mag).max(0) as usize;
        format!("{x:.dec$}")
    } else {
        format!("{x:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// A CSV field: numbers in full precision, empty for NaN.
fn num(x: f64) -> String {
    if x.is_finite() { format!("{x:e}") } else { String::new() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrator_lists_parse_and_refuse() {
        let l = |s: &str| s.split(',').map(String::from).collect::<Vec<_>>();
        let v = parse_integrators(&l("vv,shardlow,gw-vv:0.5")).unwrap();
        assert_eq!(v, vec![Integrator::Vv, Integrator::Shardlow, Integrator::GwVv { lambda: 0.5 }]);
        assert_eq!(parse_integrators(&l("gw-vv")).unwrap(), vec![Integrator::GwVv { lambda: 0.65 }]);
        for bad in ["verlet", "vv,vv", "gw-vv:2", "shardlow:1", ""] {
            let e = parse_integrators(&l(bad)).unwrap_err().to_string();
            assert!(e.contains("--integrators"), "{bad}: {e}");
        }
        for name in Integrator::ALL.iter().map(|i| i.name()) {
            assert_eq!(Integrator::parse(name).unwrap().name(), name);
        }
        assert!(check_dts(&[0.01, 0.02]).is_ok());
        for bad in [vec![], vec![0.0], vec![-1.0], vec![f64::NAN], vec![0.01, 0.01]] {
            assert!(check_dts(&bad).unwrap_err().to_string().contains("--dt"));
        }
    }

    #[test]
    fn unstable_steps_are_read_from_the_message() {
        let v = serde_json::json!({"status": "unstable", "message": "unstable at step 17: a particle moved"});
        assert_eq!(unstable_step(&v), Some(17));
        assert_eq!(unstable_step(&serde_json::json!({"status": "ok"})), None);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(1.00965, 4), "1.010");
        assert_eq!(sig(23.6723, 4), "23.67");
        assert_eq!(sig(0.0012345, 3), "0.00123");
        assert_eq!(sig(2.5e-7, 3), "2.50e-7");
        assert_eq!(sig(f64::NAN, 3), "–");
    }
}
