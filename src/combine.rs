//! `fluctus combine`: the Green–Kubo viscosity and the VACF diffusion
//! coefficient over independent runs of one case (other seeds, or a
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
use crate::observe::{Estimate, PART_NAMES, Series, plateau, seg_stats};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A running integral over runs, read at its plateau.
#[derive(Clone, Debug, Serialize)]
pub struct CombinedEstimate {
    /// "viscosity", or "diffusion" (VACF) with the species when they differ.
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

/// Combines `file` (e.g. `stress_acf.csv`) of every run: for each primary
/// column (a running integral) the plateau estimate, with the columns
/// `<primary>_<part>` of `parts` read at the same t*.
fn combine_file(
    dirs: &[PathBuf],
    file: &str,
    primaries: &dyn Fn(&str) -> bool,
    parts: &[&str],
    out: &mut Combined,
    series: &mut Vec<Series>,
) -> Result<()> {
    let mut runs = Vec::new();
    for d in dirs {
        if let Some(s) = read_optional(d, file)? {
            runs.push((d.join(file), s));
        }
    }
    if runs.is_empty() {
        return Ok(());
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
    let names: Vec<String> = s0.columns.iter().map(|c| c.0.clone()).filter(|n| primaries(n)).collect();
    let mut cols = vec![("time".to_string(), t.clone())];
    let r = runs.len();
    let rows_of =
        |name: &str| runs.iter().map(|(p, s)| column(s, name, p).map(|c| c.to_vec())).collect::<Result<Vec<_>>>();
    // The correlation functions themselves (C(t), the VACF), for the plots.
    for name in
        s0.columns.iter().map(|c| c.0.as_str()).filter(|n| *n == "acf" || *n == "vacf" || n.starts_with("vacf_"))
    {
        if name.contains("stderr") {
            continue;
        }
        let (mean, se) = seg_stats(&rows_of(name)?);
        cols.push((name.to_string(), mean));
        cols.push((stderr_name(name), se));
    }
    for name in names {
        let rows = rows_of(&name)?;
        let (mean, se) = seg_stats(&rows);
        let Some((j, tail)) = plateau(&t, &rows) else { continue };
        if tail.abs() > se[j] {
            out.warnings.push(format!(
                "{file} {name}: the running integral still changes by {tail:+.3e} after t* = {} (more than its error {:.3e} over {r} runs)",
                t[j], se[j]
            ));
        }
        let mut part_estimates = BTreeMap::new();
        cols.push((name.clone(), mean.clone()));
        cols.push((stderr_name(&name), se.clone()));
        for &part in parts {
            let pname = format!("{name}_{part}");
            let (m, s) = seg_stats(&rows_of(&pname)?);
            part_estimates.insert(part.to_string(), Estimate { value: m[j], stderr: s[j] });
            cols.push((pname, m));
        }
        let (quantity, species) = match name.split_once('_') {
            Some((q, sp)) => (q.to_string(), Some(sp.to_string())),
            None => (name.clone(), None),
        };
        out.estimates.push(CombinedEstimate {
            quantity,
            species,
            value: mean[j],
            stderr: se[j],
            plateau_time: t[j],
            tail,
            run_values: rows.iter().map(|x| x[j]).collect(),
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

/// Reads `stress_acf.csv` and `vacf.csv` of each run directory and combines
/// them over runs (module doc). Returns the estimates and the combined
/// series (same file names and columns as one run's).
pub fn combine(dirs: &[PathBuf]) -> Result<(Combined, Vec<Series>)> {
    check_distinct(dirs)?;
    let mut out =
        Combined { runs: dirs.iter().map(|d| d.display().to_string()).collect(), estimates: vec![], warnings: vec![] };
    let mut series = Vec::new();
    combine_file(dirs, "stress_acf.csv", &|n| n == "viscosity", &PART_NAMES, &mut out, &mut series)?;
    combine_file(
        dirs,
        "vacf.csv",
        &|n| n == "diffusion" || (n.starts_with("diffusion_") && !n.starts_with("diffusion_stderr")),
        &[],
        &mut out,
        &mut series,
    )?;
    if out.estimates.is_empty() {
        return Err(Error::input(
            out.runs.join(", "),
            "stress_acf.csv / vacf.csv",
            "none of the runs has a viscosity or vacf series to combine",
        ));
    }
    Ok((out, series))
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
        for f in ["stress_acf.csv", "vacf.csv"] {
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

    /// Three runs whose running integrals are I_r(t) = a_r (1 − e^{−t}):
    /// the mean and the sd/√R over runs, at a t* on the plateau.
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
        // The rule balances the rise still to come against σ(t*), which
        // here grows with I itself: t* sits where e^{−t*} < σ.
        assert!(e.tail.abs() < e.stderr && e.plateau_time > 3.0, "t* = {}, tail {}", e.plateau_time, e.tail);
        let f = 1.0 - (-e.plateau_time).exp();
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
