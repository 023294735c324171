//! Absolute transport of the standard DPD fluid against LAMMPS
//! (`bench/lammps/dpd-transport-reference.md`; the figures are read from
//! `tests/data/lammps-dpd-transport.json`, written by
//! `bench/lammps/dpd-transport-table.py` from the LAMMPS runs): Green–Kubo
//! η(t) at fixed integration times, D from the VACF integral at fixed
//! times and from the MSD slope on [1, 4], kT and P; L = 8 (N = 1536),
//! Δt = 0.01, velocity-Verlet (LAMMPS `fix nve`).
//!
//! The estimators are the same on both sides: the running integrals at the
//! same t on the same lag grid (LAMMPS's exact lag-by-lag correlation is
//! integrated on fluctus's multiple-tau grid by the script), the MSD fit on
//! the same interval and spacing, errors over segments of 50 time units.
//! The one systematic difference is the multiple-tau smoothing of
//! fluctus's correlator, computed by the script from LAMMPS's mean
//! correlations (≤ 0.24 %) and allowed for as the bias bound: each check is
//! |fluctus − LAMMPS| < 3 σ_combined + |bias|. Nothing else differs (same
//! equations, same scheme), so no further allowance. LAMMPS's error is the
//! larger of its weighted mean's and its seed scatter's. η is compared at
//! t = 0.24 and 0.96, not later: at t = 1.92 the segment errors no longer
//! cover the seed scatter (χ²/dof 19.7/7 over LAMMPS's 8 seeds), so a
//! one-run error there is not a σ to test against (issue 17).

use crate::common::*;
use serde_json::Value;
use std::path::Path;

fn reference() -> Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lammps-dpd-transport.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

/// The value and error of column `col` at the row whose time is `t`.
fn series_at(path: &Path, col: &str, t: f64) -> (f64, f64) {
    let (_, cols) = csv(path);
    (at_time(&cols, col, t), at_time(&cols, &format!("{col}_stderr"), t))
}

struct Check {
    what: String,
    ours: (f64, f64),
    lammps: (f64, f64),
    bias: f64,
}

impl Check {
    fn z(&self) -> f64 {
        (self.ours.0 - self.lammps.0) / (self.ours.1.powi(2) + self.lammps.1.powi(2)).sqrt()
    }
    fn ok(&self) -> bool {
        let s = (self.ours.1.powi(2) + self.lammps.1.powi(2)).sqrt();
        (self.ours.0 - self.lammps.0).abs() < 3.0 * s + self.bias.abs()
    }
}

/// One fluctus run of 1000 time units (20 segments of 50), every check
/// against LAMMPS's combined figure over its seeds.
#[test]
fn standard_fluid_transport_matches_lammps() {
    let r = reference();
    let comb = &r["combined"];
    let bias = &r["multitau_bias"];
    let dir = temp_dir("transport");
    let case = standard_fluid(8.0, 0.01, 102_000, 2000, 2027)
        .replace("thermo_every = 0", "thermo_every = 0\ncheckpoint_every = 0")
        + r#"
[[observe]]
kind = "viscosity"
window = 3.0
segments = 20

[[observe]]
kind = "vacf"
window = 8.0
every = 2
segments = 20

[[observe]]
kind = "msd"
window = 4.0
every = 10
fit_from = 1.0
segments = 20
"#;
    std::fs::write(dir.join("case.toml"), case).unwrap();
    let (code, _, err) = fluctus(&["run", "case.toml", "--out", "o", "--threads", "2"], &dir);
    assert_eq!(code, 0, "{err}");
    let o = dir.join("o");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(o.join("summary.json")).unwrap()).unwrap();
    // LAMMPS's error: the larger of the weighted mean's and the seed scatter's.
    let lam = |k: &str| {
        let c = &comb[k];
        (c["value"].as_f64().unwrap(), c["stderr"].as_f64().unwrap().max(c["scatter_stderr"].as_f64().unwrap()))
    };
    let b = |k: &str| bias.get(k).and_then(|v| v.as_f64()).unwrap_or(0.0);
    let mut checks = Vec::new();
    let est = |q: &str| {
        let e = &s["observables"][q];
        (e["mean"].as_f64().unwrap(), e["stderr"].as_f64().unwrap())
    };
    checks.push(Check { what: "kT".into(), ours: est("temperature"), lammps: lam("kT"), bias: 0.0 });
    checks.push(Check { what: "P".into(), ours: est("pressure"), lammps: lam("P"), bias: 0.0 });
    for t in [0.24, 0.96] {
        let k = format!("eta({t})");
        checks.push(Check {
            what: k.clone(),
            ours: series_at(&o.join("stress_acf.csv"), "viscosity", t),
            lammps: lam(&k),
            bias: b(&k),
        });
    }
    for t in [0.48, 1.92, 3.84] {
        let k = format!("D_vacf({t})");
        checks.push(Check {
            what: k.clone(),
            ours: series_at(&o.join("vacf.csv"), "diffusion", t),
            lammps: lam(&k),
            bias: b(&k),
        });
    }
    let msd = s["observables"]["diffusion"].as_array().unwrap().iter().find(|d| d["method"] == "msd").unwrap();
    checks.push(Check {
        what: "D_msd(1..4)".into(),
        ours: (msd["value"].as_f64().unwrap(), msd["stderr"].as_f64().unwrap()),
        lammps: lam("D_msd(1..4)/0.1"),
        bias: 0.0,
    });
    for c in &checks {
        eprintln!(
            "{:>12}: fluctus {:.5} ± {:.5}, LAMMPS {:.5} ± {:.5}, z = {:+.2} (bias bound {:.5})",
            c.what,
            c.ours.0,
            c.ours.1,
            c.lammps.0,
            c.lammps.1,
            c.z(),
            c.bias
        );
    }
    let bad: Vec<&str> = checks.iter().filter(|c| !c.ok()).map(|c| c.what.as_str()).collect();
    assert!(bad.is_empty(), "outside 3 σ + bias: {bad:?}");
    // The errors must be small enough to mean something: η to 4 % at
    // t = 0.96 and D to 0.6 % (1000 time units reach 3.0 % and 0.18 %).
    let eta = checks.iter().find(|c| c.what == "eta(0.96)").unwrap();
    assert!(eta.ours.1 < 0.04 * eta.ours.0, "η error {} too wide", eta.ours.1);
    let d = checks.iter().find(|c| c.what == "D_vacf(1.92)").unwrap();
    assert!(d.ours.1 < 0.006 * d.ours.0, "D error {} too wide", d.ours.1);
}
