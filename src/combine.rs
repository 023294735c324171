//! `fluctus combine`: the Green–Kubo viscosity, the VACF diffusion
//! coefficient and the free bodies' translational and rotational diffusion
//! (`body_vacf.csv`) over independent runs of one case (other seeds, or a
//! continuation from a well-relaxed checkpoint).
//!
//! One run's error is the standard error over its segments, which assumes
//! the segments independent. A fluid with a process slower than a segment
//! (the SDPD pressure-disorder stress at small kT; README "SDPD viscosity")
//! breaks that: neighbouring segments agree more than independent runs do,
//! and the runs scatter by more than their error bars. Independent runs are
//! independent by construction, so here each run is one sample: its
//! running integral Ī_r(t) (the segment mean it wrote to `stress_acf.csv` or
//! `vacf.csv`), and over R runs
//!
//!   Ī(t) = (1/R) Σ_r Ī_r(t),   σ(t) = sd_r(Ī_r(t)) / √R,
//!
//! read at the plateau t* of the same rule a run uses (b(t)² + σ(t)²
//! minimal; [`crate::observe`]), with the parts at the same t*. Runs must
//! share the lag grid (same Δt, window and sampling); runs of unequal length
//! count equally, so combine runs of one length.

use crate::error::{Error, Result};
use crate::io::series::read_csv;
use crate::observe::{Estimate, PART_NAMES, Series, msd_slope, plateau, rising, seg_stats};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A running integral over runs, read at its plateau.
#[derive(Clone, Debug, Serialize)]
pub struct CombinedEstimate {
    /// "viscosity", "diffusion" (VACF) with the species when they differ,
    /// or the free bodies' "body_diffusion" and "body_rotational_diffusion".
    pub quantity: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub species: Option<String>,
    pub value: f64,
    /// sd over runs / √R at t*.
    pub stderr: f64,
    pub plateau_time: f64,
    /// b(t*), the rise still to come (see [`crate::observe`]).
    pub tail: f64,
    /// Each run's Ī_r(t*), in the order given.
    pub run_values: Vec<f64>,
    /// `body_diffusion_msd` only: the start of the fit of the MSD slope
    /// (the fit ends at `plateau_time`, the window).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_from: Option<f64>,
    /// Viscosity only: each part at t*, error over runs.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub parts: BTreeMap<String, Estimate>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Combined {
    pub runs: Vec<String>,
    pub estimates: Vec<CombinedEstimate>,
    pub warnings: Vec<String>,
}

/// The series file of one run, or `None` when that run has none.
fn read_optional(dir: &Path, file: &str) -> Result<Option<Series>> {
    let p = dir.join(file);
    if p.is_file() { read_csv(&p).map(Some) } else { Ok(None) }
}

fn column<'a>(s: &'a Series, name: &str, file: &Path) -> Result<&'a [f64]> {
    s.column(name).ok_or_else(|| Error::input(file.display().to_string(), name, "column missing"))
}

/// How the columns of one series file are named.
#[derive(Clone, Copy)]
enum Naming {
    /// `stress_acf.csv`, `vacf.csv`: `diffusion_<species>` with its error in
    /// `diffusion_stderr_<species>`; the quantity is the part before `_`.
    Species,
    /// `body_vacf.csv`: `rotational_diffusion` with its error in
    /// `rotational_diffusion_stderr`; the quantity is `body_<column>`.
    Body,
}

/// One series file `combine` reads.
struct FileSpec {
    file: &'static str,
    /// The running integrals, read at their plateau.
    primaries: fn(&str) -> bool,
    /// The correlation functions, carried into the combined series.
    correlations: fn(&str) -> bool,
    /// Parts of a primary (`<primary>_<part>`), read at the same t*.
    parts: &'static [&'static str],
    naming: Naming,
}

impl FileSpec {
    fn stderr_name(&self, name: &str) -> String {
        match self.naming {
            Naming::Species => stderr_name(name),
            Naming::Body => format!("{name}_stderr"),
        }
    }

    fn label(&self, name: &str) -> (String, Option<String>) {
        match (self.naming, name.split_once('_')) {
            (Naming::Body, _) => (format!("body_{name}"), None),
            (Naming::Species, Some((q, sp))) => (q.to_string(), Some(sp.to_string())),
            (Naming::Species, None) => (name.to_string(), None),
        }
    }
}

/// The files `combine` reads: the Green–Kubo viscosity, the fluid's VACF
/// diffusion (per species) and the free bodies' translational and
/// rotational diffusion.
const FILES: [FileSpec; 3] = [
    FileSpec {
        file: "stress_acf.csv",
        primaries: |n| n == "viscosity",
        correlations: |n| n == "acf",
        parts: &PART_NAMES,
        naming: Naming::Species,
    },
    FileSpec {
        file: "vacf.csv",
        primaries: |n| n == "diffusion" || (n.starts_with("diffusion_") && !n.starts_with("diffusion_stderr")),
        correlations: |n| (n == "vacf" || n.starts_with("vacf_")) && !n.contains("stderr"),
        parts: &[],
        naming: Naming::Species,
    },
    FileSpec {
        file: "body_vacf.csv",
        primaries: |n| n == "diffusion" || n == "rotational_diffusion",
        correlations: |n| n == "vacf" || n == "rotational_vacf",
        parts: &[],
        naming: Naming::Body,
    },
];

/// `file` of every run with its path, and the lag grid they share; `None`
/// when no run has the file. Refused: the file in some runs only, in one
/// run only (no error to estimate), or on other lag grids.
#[allow(clippy::type_complexity)]
fn read_runs(dirs: &[PathBuf], file: &str) -> Result<Option<(Vec<(PathBuf, Series)>, Vec<f64>)>> {
    let mut runs = Vec::new();
    for d in dirs {
        if let Some(s) = read_optional(d, file)? {
            runs.push((d.join(file), s));
        }
    }
    if runs.is_empty() {
        return Ok(None);
    }
    if runs.len() < dirs.len() {
        let missing: Vec<String> =
            dirs.iter().filter(|d| !d.join(file).is_file()).map(|d| d.display().to_string()).collect();
        return Err(Error::input(
            missing.join(", "),
            file,
            "missing here but present in other runs; combine runs of one case",
        ));
    }
    if runs.len() < 2 {
        return Err(Error::input(runs[0].0.display().to_string(), file, "needs at least 2 runs to estimate an error"));
    }
    let (p0, s0) = &runs[0];
    let t = column(s0, "time", p0)?.to_vec();
    for (p, s) in &runs[1..] {
        let ti = column(s, "time", p)?;
        if ti.len() != t.len() || ti.iter().zip(&t).any(|(a, b)| (a - b).abs() > 1e-9 * b.abs().max(1e-12)) {
            return Err(Error::input(
                p.display().to_string(),
                "time",
                format!(
                    "lag grid differs from {} ({} lags against {}); combine runs with the same dt, window and sampling",
                    p0.display(),
                    ti.len(),
                    t.len()
                ),
            ));
        }
    }
    Ok(Some((runs, t)))
}

/// Combines `spec.file` (e.g. `stress_acf.csv`) of every run: for each
/// primary column (a running integral) the plateau estimate, with the
/// columns `<primary>_<part>` of `parts` read at the same t*.
fn combine_file(dirs: &[PathBuf], spec: &FileSpec, out: &mut Combined, series: &mut Vec<Series>) -> Result<()> {
    let file = spec.file;
    let Some((runs, t)) = read_runs(dirs, file)? else { return Ok(()) };
    let s0 = &runs[0].1;
    let names: Vec<String> = s0.columns.iter().map(|c| c.0.clone()).filter(|n| (spec.primaries)(n)).collect();
    let mut cols = vec![("time".to_string(), t.clone())];
    let r = runs.len();
    let rows_of =
        |name: &str| runs.iter().map(|(p, s)| column(s, name, p).map(|c| c.to_vec())).collect::<Result<Vec<_>>>();
    // The correlation functions themselves (C(t), the VACF), for the plots.
    for name in s0.columns.iter().map(|c| c.0.as_str()).filter(|n| (spec.correlations)(n)) {
        let (mean, se) = seg_stats(&rows_of(name)?);
        cols.push((name.to_string(), mean));
        cols.push((spec.stderr_name(name), se));
    }
    for name in names {
        let rows = rows_of(&name)?;
        let (mean, se) = seg_stats(&rows);
        let Some(pl) = plateau(&t, &rows) else { continue };
        if let Some(w) = rising(&format!("{file} {name} over {r} runs"), &t, &pl, "longer windows would move it") {
            out.warnings.push(w);
        }
        let mut part_estimates = BTreeMap::new();
        cols.push((name.clone(), mean.clone()));
        cols.push((spec.stderr_name(&name), se.clone()));
        for &part in spec.parts {
            let pname = format!("{name}_{part}");
            let prows = rows_of(&pname)?;
            let (m, _) = seg_stats(&prows);
            part_estimates.insert(part.to_string(), pl.over(&prows));
            cols.push((pname, m));
        }
        let (quantity, species) = spec.label(&name);
        out.estimates.push(CombinedEstimate {
            quantity,
            species,
            value: pl.value,
            stderr: pl.stderr,
            plateau_time: t[pl.from],
            tail: pl.tail,
            run_values: pl.row_values.clone(),
            fit_from: None,
            parts: part_estimates,
        });
    }
    series.push(Series { name: file.trim_end_matches(".csv").to_string(), columns: cols });
    Ok(())
}

/// A run's name for the error column of `name`: `acf_stderr`,
/// `diffusion_stderr`, and `vacf_stderr_<species>` for per-species columns.
fn stderr_name(name: &str) -> String {
    match name.split_once('_') {
        Some((q, sp)) => format!("{q}_stderr_{sp}"),
        None => format!("{name}_stderr"),
    }
}

/// Reads `stress_acf.csv`, `vacf.csv` and `body_vacf.csv` of each run directory and combines
/// them over runs (module doc). Returns the estimates and the combined
/// series (same file names and columns as one run's).
pub fn combine(dirs: &[PathBuf]) -> Result<(Combined, Vec<Series>)> {
    if dirs.len() < 2 {
        return Err(Error::input(
            dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", "),
            "(run folders)",
            format!(
                "combine needs at least 2 runs (other seeds of one case) to estimate an error from their spread; got {}",
                dirs.len()
            ),
        ));
    }
    check_distinct(dirs)?;
    check_same_system(dirs)?;
    let mut out =
        Combined { runs: dirs.iter().map(|d| d.display().to_string()).collect(), estimates: vec![], warnings: vec![] };
    let mut series = Vec::new();
    for spec in &FILES {
        combine_file(dirs, spec, &mut out, &mut series)?;
    }
    combine_body_msd(dirs, &mut out, &mut series)?;
    if out.estimates.is_empty() {
        return Err(Error::input(
            out.runs.join(", "),
            "stress_acf.csv / vacf.csv / body_vacf.csv",
            "none of the runs has a viscosity, vacf or body diffusion series to combine",
        ));
    }
    Ok((out, series))
}

/// The free bodies' D from their MSD (`body_msd.csv`) over runs: each run's
/// slope/(2D) fitted on [window/4, window] (the fit a run reports in
/// `observables.body.diffusion`, method "msd"), mean and sd/√R. Where the
/// VACF integral has no flat top (a solvent with a slow structural stress:
/// the integral peaks and then falls), this long-lag slope is the D to read.
fn combine_body_msd(dirs: &[PathBuf], out: &mut Combined, series: &mut Vec<Series>) -> Result<()> {
    const FILE: &str = "body_msd.csv";
    let Some((runs, t)) = read_runs(dirs, FILE)? else { return Ok(()) };
    let rows: Vec<Vec<f64>> =
        runs.iter().map(|(p, s)| column(s, "msd", p).map(|c| c.to_vec())).collect::<Result<_>>()?;
    // Every run needs its summary's dimension; `check_same_system` has
    // already refused runs whose dimensions differ.
    let dims: Vec<usize> = dirs.iter().map(|d| run_dimension(d)).collect::<Result<_>>()?;
    let (Some(&t_hi), true) = (t.last(), t.len() > 2) else {
        return Err(Error::input(runs[0].0.display().to_string(), "time", "fewer than 3 lags: nothing to fit"));
    };
    let t_lo = 0.25 * t_hi;
    let per_run: Vec<Vec<f64>> = rows.iter().map(|r| vec![msd_slope(&t, r, t_lo, 1e-12 * t_hi, dims[0])]).collect();
    let (v, se) = seg_stats(&per_run);
    out.estimates.push(CombinedEstimate {
        quantity: "body_diffusion_msd".into(),
        species: None,
        value: v[0],
        stderr: se[0],
        plateau_time: t_hi,
        tail: 0.0,
        run_values: per_run.iter().map(|x| x[0]).collect(),
        fit_from: Some(t_lo),
        parts: BTreeMap::new(),
    });
    let (m, m_se) = seg_stats(&rows);
    series.push(Series {
        name: "body_msd".into(),
        columns: vec![("time".into(), t), ("msd".into(), m), ("msd_stderr".into(), m_se)],
    });
    Ok(())
}

/// A run's dimension, from its summary.
fn run_dimension(dir: &Path) -> Result<usize> {
    let path = dir.join(crate::run::SUMMARY);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::input(path.display().to_string(), "summary", e.to_string()))?;
    match v.get("dimension").and_then(|x| x.as_u64()) {
        Some(d @ (2 | 3)) => Ok(d as usize),
        _ => Err(Error::input(path.display().to_string(), "dimension", "missing or not 2 or 3")),
    }
}

/// Refuses an output folder that is one of the runs (writing there would
/// replace that run's series).
pub fn check_out_dir(dirs: &[PathBuf], out: &Path) -> Result<()> {
    let Ok(o) = out.canonicalize() else { return Ok(()) };
    match dirs.iter().find(|d| d.canonicalize().is_ok_and(|c| c == o)) {
        Some(d) => Err(Error::input(
            out.display().to_string(),
            "--out",
            format!(
                "is the run folder {}: the combined series would replace its own; choose another folder",
                d.display()
            ),
        )),
        None => Ok(()),
    }
}

/// The runs must be runs of one system: where their summaries say, the same
/// dimension, particle count and time step (a cell of another size, or
/// another Δt with the same sampling interval, has the same lag grid but
/// another answer: averaging them would be silently wrong).
fn check_same_system(dirs: &[PathBuf]) -> Result<()> {
    let mut first: Option<(String, serde_json::Value)> = None;
    for d in dirs {
        let Ok(text) = std::fs::read_to_string(d.join(crate::run::SUMMARY)) else { continue };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { continue };
        let name = d.display().to_string();
        match &first {
            None => first = Some((name, v)),
            Some((n0, v0)) => {
                for key in ["dimension", "particles", "dt"] {
                    if let (Some(a), Some(b)) = (v0.get(key), v.get(key))
                        && a != b
                    {
                        return Err(Error::input(
                            name,
                            key,
                            format!(
                                "is {b} here but {a} in {n0}: combine runs of one case (other seeds), not of several"
                            ),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Every run folder must exist, and each must be a run of its own: the same
/// folder twice (by path), or two folders with the same final state (the
/// summaries' `state_digest`) or the same series files (a copy), would count
/// one run twice and shrink the error.
fn check_distinct(dirs: &[PathBuf]) -> Result<()> {
    use sha2::{Digest, Sha256};
    let mut seen: Vec<(PathBuf, Vec<String>)> = Vec::new();
    for d in dirs {
        let name = d.display().to_string();
        if !d.is_dir() {
            let what = if d.exists() { "is not a folder" } else { "no such folder" };
            return Err(Error::input(name, "RUN_DIR", format!("{what}: give the output folders of the runs")));
        }
        if d.join("combined.json").is_file() {
            return Err(Error::input(
                name,
                "RUN_DIR",
                "holds combined.json: it is the output of `fluctus combine`, not a run; give the runs themselves",
            ));
        }
        let canon = d.canonicalize().map_err(|e| Error::io(d, e))?;
        let mut keys = Vec::new();
        if let Ok(text) = std::fs::read_to_string(d.join(crate::run::SUMMARY))
            && let Ok(v) = serde_json::from_str::<serde_json::Value>(&text)
            && let Some(digest) = v.get("state_digest").and_then(|x| x.as_str())
        {
            keys.push(format!("state_digest {digest}"));
        }
        for f in FILES.iter().map(|f| f.file).chain(["body_msd.csv"]) {
            if let Ok(bytes) = std::fs::read(d.join(f)) {
                let h: String = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
                keys.push(format!("{f} {h}"));
            }
        }
        for (other, other_keys) in &seen {
            let why = if *other == canon {
                Some("is the same folder".to_string())
            } else {
                keys.iter()
                    .find(|k| other_keys.contains(k))
                    .map(|k| format!("has the same {}", k.split(' ').next().unwrap_or(k)))
            };
            if let Some(why) = why {
                return Err(Error::input(
                    name,
                    "RUN_DIR",
                    format!(
                        "{why} as {}: each run may be given once (a copy of a run is not an independent sample)",
                        other.display()
                    ),
                ));
            }
        }
        seen.push((canon, keys));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, file: &str, text: &str) {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join(file), text).unwrap();
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("fluctus-combine-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// The plateau read of g(t) = 1 − e^{−t} on the lags t ≥ 10 of `t`, each
    /// weighted by 1/g² (the error over runs of a_r g(t) is ∝ g).
    fn read_of_g(t: &[f64]) -> f64 {
        let g: Vec<f64> = t.iter().filter(|&&x| x >= 10.0).map(|&x| 1.0 - (-x).exp()).collect();
        g.iter().map(|g| 1.0 / g).sum::<f64>() / g.iter().map(|g| 1.0 / (g * g)).sum::<f64>()
    }

    /// Three runs whose running integrals are I_r(t) = a_r (1 − e^{−t}):
    /// the mean and the sd/√R over runs of the plateau read, on the
    /// window's second half (t* = 10).
    #[test]
    fn means_and_errors_over_runs() {
        let root = tmp("known");
        let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.1).collect();
        let amps = [1.0, 1.1, 0.9];
        let mut dirs = Vec::new();
        for (r, a) in amps.iter().enumerate() {
            let mut text = String::from(
                "time,acf,viscosity,viscosity_stderr,viscosity_kinetic,viscosity_conservative,viscosity_dissipative,viscosity_random\n",
            );
            for &x in &t {
                let i = a * (1.0 - (-x).exp());
                text += &format!("{x:.10e},0,{i:.10e},0.01,{:.10e},0,0,{:.10e}\n", 0.1 * i, 0.9 * i);
            }
            let d = root.join(format!("run{r}"));
            write(&d, "stress_acf.csv", &text);
            dirs.push(d);
        }
        let (c, series) = combine(&dirs).unwrap();
        assert_eq!(c.estimates.len(), 1);
        let e = &c.estimates[0];
        assert_eq!(e.quantity, "viscosity");
        assert_eq!(e.plateau_time, 10.0);
        assert!(e.tail.abs() < e.stderr, "tail {}", e.tail);
        let f = read_of_g(&t);
        assert!((e.value - f).abs() < 1e-9, "{} against {f}", e.value);
        // sd of (1, 1.1, 0.9) is 0.1; over √3.
        assert!((e.stderr - 0.1 * f / 3f64.sqrt()).abs() < 1e-9, "{}", e.stderr);
        assert_eq!(e.run_values.len(), 3);
        assert!((e.parts["kinetic"].value - 0.1 * f).abs() < 1e-9);
        assert!((e.parts["random"].value - 0.9 * f).abs() < 1e-9);
        let s = &series[0];
        assert_eq!(s.name, "stress_acf");
        assert!(s.column("viscosity_stderr").is_some() && s.column("acf_stderr").is_some());
    }

    /// The free bodies' `body_vacf.csv`: D and D_r of three runs, each with
    /// I_r(t) = a_r (1 − e^{−t}), combined under their own names with the
    /// errors over runs; the correlation columns carried with `<name>_stderr`.
    #[test]
    fn body_diffusion_over_runs() {
        let root = tmp("body");
        let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.1).collect();
        let mut dirs = Vec::new();
        for (r, a) in [1.0, 1.2, 0.8].iter().enumerate() {
            let mut text = String::from(
                "time,vacf,vacf_stderr,diffusion,diffusion_stderr,rotational_vacf,rotational_vacf_stderr,rotational_diffusion,rotational_diffusion_stderr\n",
            );
            for &x in &t {
                let (c, i) = (a * (-x).exp(), a * (1.0 - (-x).exp()));
                text += &format!("{x:.10e},{c:.10e},0.01,{i:.10e},0.01,{:.10e},0.01,{:.10e},0.01\n", 0.5 * c, 0.5 * i);
            }
            let d = root.join(format!("run{r}"));
            write(&d, "body_vacf.csv", &text);
            // MSD = 6 D_r t with D_r = 2 a_r before t = 1 (not fitted) and
            // an offset after it: the slope on [window/4, window] is 6 a_r.
            let mut msd = String::from("time,msd,msd_stderr\n");
            for &x in &t {
                let m = if x < 1.0 { 12.0 * a * x } else { 6.0 * a * x + 3.0 };
                msd += &format!("{x:.10e},{m:.10e},0.1\n");
            }
            write(&d, "body_msd.csv", &msd);
            write(&d, "summary.json", &format!("{{\"dimension\": 3, \"state_digest\": \"{r}\"}}"));
            dirs.push(d);
        }
        let (c, series) = combine(&dirs).unwrap();
        let names: Vec<&str> = c.estimates.iter().map(|e| e.quantity.as_str()).collect();
        assert_eq!(names, ["body_diffusion", "body_rotational_diffusion", "body_diffusion_msd"]);
        let msd = &c.estimates[2];
        assert!((msd.value - 1.0).abs() < 1e-9 && (msd.stderr - 0.2 / 3f64.sqrt()).abs() < 1e-9, "{msd:?}");
        assert_eq!((msd.fit_from, msd.plateau_time), (Some(5.0), 20.0));
        assert!(series.iter().any(|s| s.name == "body_msd" && s.column("msd_stderr").is_some()));
        for (e, scale) in c.estimates.iter().zip([1.0, 0.5]) {
            assert!(e.species.is_none());
            assert_eq!(e.plateau_time, 10.0);
            let f = scale * read_of_g(&t);
            assert!((e.value - f).abs() < 1e-9, "{} against {f}", e.value);
            // sd of (1, 1.2, 0.8) is 0.2; over √3.
            assert!((e.stderr - 0.2 * f / 3f64.sqrt()).abs() < 1e-9, "{}", e.stderr);
        }
        let s = &series[0];
        assert_eq!(s.name, "body_vacf");
        for col in ["vacf_stderr", "rotational_vacf_stderr", "diffusion_stderr", "rotational_diffusion_stderr"] {
            assert!(s.column(col).is_some(), "{col} missing");
        }
        // Another cell (particle count) or time step is refused by name.
        let other = root.join("other");
        // (the same lag grid, other values: not a copy)
        for f in ["body_vacf.csv", "body_msd.csv"] {
            let text = std::fs::read_to_string(dirs[0].join(f)).unwrap();
            write(&other, f, &text.replace(",0.01", ",0.02").replace(",0.1\n", ",0.2\n"));
        }
        for (summary, key) in [
            ("{\"dimension\": 3, \"particles\": 99, \"dt\": 0.02, \"state_digest\": \"x\"}", "particles"),
            ("{\"dimension\": 3, \"particles\": 100, \"dt\": 0.01, \"state_digest\": \"x\"}", "dt"),
        ] {
            for d in &dirs {
                let r = d.file_name().unwrap().to_string_lossy().to_string();
                write(
                    d,
                    "summary.json",
                    &format!("{{\"dimension\": 3, \"particles\": 100, \"dt\": 0.02, \"state_digest\": \"{r}\"}}"),
                );
            }
            write(&other, "summary.json", summary);
            let e = combine(&[dirs[0].clone(), other.clone()]).unwrap_err().to_string();
            assert!(e.contains("other") && e.contains(key) && e.contains("one case"), "{e}");
        }
        // A body run and a fluid-only run are not runs of one case.
        write(&root.join("fluid"), "vacf.csv", "time,vacf,diffusion\n0,1,0\n0.1,0.5,0.07\n");
        let e = combine(&[dirs[0].clone(), root.join("fluid")]).unwrap_err().to_string();
        assert!(e.contains("run0") && e.contains("vacf.csv") && e.contains("missing here"), "{e}");
    }

    #[test]
    fn refuses_other_lag_grids_and_lone_runs_naming_the_file() {
        let root = tmp("grid");
        let (a, b) = (root.join("a"), root.join("b"));
        write(&a, "vacf.csv", "time,vacf,diffusion\n0,1,0\n0.1,0.5,0.07\n0.2,0.2,0.1\n");
        write(&b, "vacf.csv", "time,vacf,diffusion\n0,1,0\n0.2,0.5,0.07\n0.4,0.2,0.1\n");
        let e = combine(&[a.clone(), b.clone()]).unwrap_err().to_string();
        assert!(e.contains("b/vacf.csv") && e.contains("lag grid differs"), "{e}");
        let e = combine(std::slice::from_ref(&a)).unwrap_err().to_string();
        assert!(e.contains("at least 2 runs"), "{e}");
        write(&b, "vacf.csv", "time,vacf,diffusion\n0,1,0\n0.1,x,0.07\n");
        let e = combine(&[a, b]).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("`x` is not a number"), "{e}");
    }
}
