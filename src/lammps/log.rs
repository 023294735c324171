//! A LAMMPS log's thermo tables, and `fluctus compare`: LAMMPS's means
//! beside a fluctus run's, with their block-averaged errors and the
//! difference in combined σ.
//!
//! A thermo table is the block a `run` prints between its header line
//! (`Step …`, the `thermo_style custom` keywords, one-line style) and `Loop
//! time of …`; a log may hold several (one per `run`). The production part
//! is one table (`--run K`, default the last), without its first row (the
//! state the run started from) and the rows before `--from-step`. Means and
//! errors: Flyvbjerg–Petersen blocking over the rows ([`crate::stats`]), as
//! fluctus reports its own (over every step after equilibration).
//!
//! Units: LAMMPS prints T in temperature units and P in its pressure unit;
//! fluctus's kT is an energy. `compare` reads the `units` command the log
//! echoes and converts LAMMPS's columns with k_B and `nktv2p` of that unit
//! system (LAMMPS `update.cpp`): kT = k_B T, P_fluctus = P_LAMMPS / nktv2p.

use crate::error::{Error, Result};
use crate::stats::{MeanEstimate, block_average};
use serde::Serialize;
use std::path::Path;

/// One thermo table of a log.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermoTable {
    /// The header keywords as printed (`Step`, `Temp`, `Press`, …).
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// Line of the header in the log (1-based).
    pub line: usize,
}

/// What a log holds: its thermo tables and the unit system it used.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    pub tables: Vec<ThermoTable>,
    /// The last `units` command echoed (`lj` when none).
    pub units: String,
}

/// (k_B in energy per temperature, nktv2p) of a LAMMPS unit system.
pub fn unit_constants(units: &str) -> Option<(f64, f64)> {
    Some(match units {
        "lj" => (1.0, 1.0),
        "real" => (0.0019872067, 68568.415),
        "metal" => (8.617343e-5, 1.6021765e6),
        "si" => (1.3806504e-23, 1.0),
        "cgs" => (1.3806504e-16, 1.0),
        "electron" => (3.16681534e-6, 2.94210108e13),
        "micro" => (1.3806504e-8, 1.0),
        "nano" => (0.013806504, 1.0),
        _ => return None,
    })
}

impl Log {
    /// Reads the thermo tables of a LAMMPS log (one-line thermo style).
    pub fn read(path: &Path) -> Result<Self> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| Error::input(&file, "(file)", format!("cannot read: {e}")))?;
        Self::parse(&text, &file)
    }

    pub fn parse(text: &str, file: &str) -> Result<Self> {
        let mut tables = Vec::new();
        let mut units = "lj".to_string();
        let mut current: Option<ThermoTable> = None;
        for (k, line) in text.lines().enumerate() {
            let t = line.trim();
            let w: Vec<&str> = t.split_whitespace().collect();
            if let Some(tab) = current.as_mut() {
                if t.starts_with("Loop time of") || t.starts_with("ERROR") {
                    tables.push(current.take().unwrap_or_else(|| unreachable!()));
                    continue;
                }
                let nums: Option<Vec<f64>> = w.iter().map(|x| x.parse::<f64>().ok()).collect();
                match nums {
                    Some(v) if v.len() == tab.columns.len() => tab.rows.push(v),
                    // Warnings and other lines inside a run are skipped.
                    _ => {}
                }
                continue;
            }
            if w.first() == Some(&"units") && w.len() == 2 {
                units = w[1].to_string();
            } else if w.first() == Some(&"Step") && w.len() >= 2 && w.iter().all(|x| x.parse::<f64>().is_err()) {
                current =
                    Some(ThermoTable { columns: w.iter().map(|s| s.to_string()).collect(), rows: vec![], line: k + 1 });
            }
        }
        // A run the log ends inside (killed, still running).
        if let Some(tab) = current.take() {
            tables.push(tab);
        }
        tables.retain(|t| !t.rows.is_empty());
        if tables.is_empty() {
            return Err(Error::input(
                file,
                "(thermo)",
                "holds no thermo table (a `Step …` header and rows; thermo_style multi and yaml are not read)",
            ));
        }
        Ok(Log { tables, units })
    }
}

/// One quantity both sides have.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// fluctus's name (`temperature`, `pressure`).
    pub quantity: String,
    /// The LAMMPS column it came from.
    pub lammps_column: String,
    pub lammps: MeanEstimate,
    pub fluctus: MeanEstimate,
    /// fluctus − LAMMPS, and its combined σ = √(σ_f² + σ_L²).
    pub difference: f64,
    pub sigma: f64,
    /// difference / σ.
    pub z: f64,
}

/// The comparison `fluctus compare` prints.
#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub lammps_log: String,
    /// Which table (1-based) of how many, its header line, the steps used.
    pub lammps_run: usize,
    pub lammps_runs: usize,
    pub lammps_first_step: f64,
    pub lammps_last_step: f64,
    pub units: String,
    pub fluctus_run: String,
    pub rows: Vec<Row>,
    pub note: String,
}

/// Compares table `run` (1-based; None = the last) of `log` from step
/// `from_step` on with the fluctus run in `run_dir` (its `summary.json`).
pub fn compare(log_path: &Path, run_dir: &Path, run: Option<usize>, from_step: Option<f64>) -> Result<Comparison> {
    let lf = log_path.display().to_string();
    let log = Log::read(log_path)?;
    let n = log.tables.len();
    let k = run.unwrap_or(n);
    if k == 0 || k > n {
        return Err(Error::input("--run", k.to_string(), format!("{lf} holds {n} thermo table(s): give 1..{n}")));
    }
    let tab = &log.tables[k - 1];
    let (kb, nktv2p) = unit_constants(&log.units).ok_or_else(|| {
        Error::input(
            &lf,
            "units",
            format!("unknown unit system `{}` (lj, real, metal, si, cgs, electron, micro, nano)", log.units),
        )
    })?;
    let step_col = 0;
    let rows: Vec<&Vec<f64>> = tab.rows.iter().skip(1).filter(|r| from_step.is_none_or(|s| r[step_col] >= s)).collect();
    if rows.len() < 2 {
        return Err(Error::input(
            &lf,
            format!("line {}", tab.line),
            format!(
                "thermo table {k} has {} row(s) after its first (and --from-step): too few for a mean with an error",
                rows.len()
            ),
        ));
    }
    // (LAMMPS column, fluctus quantity, LAMMPS value → fluctus value).
    let pairs: [(&str, &str, f64); 2] = [("Temp", "temperature", kb), ("Press", "pressure", 1.0 / nktv2p)];
    // The log is checked whole before the summary is read: its series, column by column.
    let mut series = Vec::new();
    for (col, q, scale) in pairs {
        let Some(c) = tab.columns.iter().position(|x| x == col) else { continue };
        let values: Vec<f64> = rows.iter().map(|r| r[c] * scale).collect();
        if let Some(bad) = values.iter().position(|x| !x.is_finite()) {
            return Err(Error::input(
                &lf,
                format!("line {}", tab.line),
                format!("thermo table {k} has a non-finite {col} ({}) at step {}", rows[bad][c], rows[bad][step_col]),
            ));
        }
        series.push((col, q, values));
    }
    if series.is_empty() {
        return Err(Error::input(
            &lf,
            format!("line {}", tab.line),
            format!("thermo table {k} has neither Temp nor Press (columns: {})", tab.columns.join(" ")),
        ));
    }
    let summary_path = run_dir.join(crate::run::SUMMARY);
    let sf = summary_path.display().to_string();
    let text = std::fs::read_to_string(&summary_path)
        .map_err(|e| Error::input(&sf, "(file)", format!("cannot read the fluctus run's summary: {e}")))?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::input(&sf, "(file)", format!("not JSON: {e}")))?;
    let estimate = |key: &str| -> Option<MeanEstimate> {
        let o = summary.get("observables")?.get(key)?;
        Some(MeanEstimate {
            mean: o.get("mean")?.as_f64()?,
            stderr: o.get("stderr")?.as_f64().unwrap_or(f64::NAN),
            samples: o.get("samples")?.as_u64()? as usize,
            block_level: o.get("block_level").and_then(|v| v.as_u64()).unwrap_or(0) as u32,
            converged: o.get("converged").and_then(|v| v.as_bool()).unwrap_or(false),
        })
    };
    let mut out = Vec::new();
    for (col, q, values) in series {
        let Some(f) = estimate(q) else {
            return Err(Error::input(
                &sf,
                format!("observables.{q}"),
                format!(
                    "has no mean (status \"{}\"): the fluctus run has no samples to compare",
                    summary.get("status").and_then(|v| v.as_str()).unwrap_or("?")
                ),
            ));
        };
        let l = block_average(&values);
        let sigma = (l.stderr.powi(2) + f.stderr.powi(2)).sqrt();
        let difference = f.mean - l.mean;
        out.push(Row {
            quantity: q.into(),
            lammps_column: col.into(),
            lammps: l,
            fluctus: f,
            difference,
            sigma,
            z: difference / sigma,
        });
    }
    Ok(Comparison {
        lammps_log: lf,
        lammps_run: k,
        lammps_runs: n,
        lammps_first_step: rows[0][step_col],
        lammps_last_step: rows[rows.len() - 1][step_col],
        units: log.units.clone(),
        fluctus_run: run_dir.display().to_string(),
        rows: out,
        note: "LAMMPS's noise cannot be reproduced (one stateful generator per rank): the statistics are comparable, the trajectories are not".into(),
    })
}

impl Comparison {
    /// The side-by-side table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "# LAMMPS {} (thermo table {} of {}, steps {}..{}, units {}) vs fluctus {}\n",
            self.lammps_log,
            self.lammps_run,
            self.lammps_runs,
            self.lammps_first_step,
            self.lammps_last_step,
            self.units,
            self.fluctus_run
        );
        s += &format!("{:<12} {:>30} {:>30} {:>24} {:>8}\n", "quantity", "LAMMPS", "fluctus", "fluctus - LAMMPS", "z");
        let mut flagged = false;
        let mut est = |e: &MeanEstimate| {
            let star = if e.converged { "" } else { "*" };
            flagged |= !e.converged;
            format!("{}{star} (n={})", pm(e.mean, e.stderr), e.samples)
        };
        for r in &self.rows {
            let name = match r.quantity.as_str() {
                "temperature" => "kT",
                "pressure" => "P",
                q => q,
            };
            let (l, f) = (est(&r.lammps), est(&r.fluctus));
            s += &format!("{:<12} {:>30} {:>30} {:>24} {:>8.2}\n", name, l, f, pm(r.difference, r.sigma), r.z);
        }
        if flagged {
            s += "# * the blocking analysis reached no plateau (too few or too correlated samples): that error is likely an underestimate\n";
        }
        s += &format!("# {}\n", self.note);
        s
    }
}

/// `m ± e`, the error to two significant digits and the mean to the same
/// decimal place.
fn pm(m: f64, e: f64) -> String {
    if !(e.is_finite() && e > 0.0) {
        return format!("{m} ± {e}");
    }
    if e < 1e-4 || m.abs() >= 1e7 {
        // Small units (kT in micro units ≈ 4e-6): the same exponent for both.
        let p = m.abs().max(e).log10().floor() as i32;
        let scale = 10f64.powi(p);
        let d = (1 + p - e.log10().floor() as i32).clamp(0, 15) as usize;
        return format!("({:.d$} ± {:.d$})e{p}", m / scale, e / scale);
    }
    let d = (1 - e.log10().floor() as i32).clamp(0, 15) as usize;
    format!("{m:.d$} ± {e:.d$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    const LOG: &str = "LAMMPS (22 Jul 2025)\nunits lj\nrun 10\n   Step          Temp          Press     \n         0   1.5            7.1          \n        10   1.1            7.0          \nLoop time of 0.1 on 1 procs\nWARNING: x\nrun 100\n   Step          Time           Temp          Press     \n       10   0.1  1.0  7.7\n       20   0.2  0.99  7.8\nWARNING: Dangerous builds\n       30   0.3  1.01  7.75\nLoop time of 0.2 on 1 procs\n";

    #[test]
    fn reads_every_thermo_table_and_the_units() {
        let l = Log::parse(LOG, "log.lammps").unwrap();
        assert_eq!(l.tables.len(), 2);
        assert_eq!(l.tables[1].columns, vec!["Step", "Time", "Temp", "Press"]);
        assert_eq!(l.tables[1].rows.len(), 3);
        assert_eq!(l.tables[1].line, 10);
        assert_eq!(l.units, "lj");
        let e = Log::parse("units lj\nrun 0\n", "log.x").unwrap_err().to_string();
        assert!(e.contains("log.x") && e.contains("no thermo table"), "{e}");
        // A log cut off inside a run keeps the rows it has.
        let cut = Log::parse(&LOG[..LOG.find("WARNING: Dangerous").unwrap()], "log").unwrap();
        assert_eq!(cut.tables[1].rows.len(), 2);
    }
}
