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
    // One thread: the suite's longest test starts first (main.rs), and the
    // rest of the suite keeps the other core busy meanwhile.
    let (code, _, err) = fluctus(&["run", "case.toml", "--out", "o", "--threads", "1"], &dir);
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

/// The band holding `q` of Q = Σ (x_k − x̄_w)²/s_k² over `runs` runs when
/// each run's error s_k is its sd/√S over `segments` independent Gaussian
/// segments (x̄_w the 1/s²-weighted mean): Monte Carlo, fixed seed. Its
/// pulls are Student-t with S − 1 degrees of freedom, not Gaussian, so the
/// band is wider than χ²'s (for 16 runs of 8 segments, 99 %: [5.2, 58.1]
/// here, [5.3, 59.0] by 200 000 replicas, against χ²₁₅'s [4.6, 32.8]).
fn pull_band(runs: usize, segments: usize, q: f64) -> (f64, f64) {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(17);
    let mut qs: Vec<f64> = (0..40_000)
        .map(|_| {
            let (x, s2): (Vec<f64>, Vec<f64>) = (0..runs)
                .map(|_| {
                    let v: Vec<f64> = (0..segments).map(|_| StandardNormal.sample(&mut rng)).collect();
                    let m = v.iter().sum::<f64>() / segments as f64;
                    let var = v.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (segments - 1) as f64;
                    (m, var / segments as f64)
                })
                .unzip();
            let w: f64 = s2.iter().map(|s| 1.0 / s).sum();
            let mean = x.iter().zip(&s2).map(|(x, s)| x / s).sum::<f64>() / w;
            x.iter().zip(&s2).map(|(x, s)| (x - mean).powi(2) / s).sum()
        })
        .collect();
    qs.sort_by(f64::total_cmp);
    let at = |p: f64| qs[((qs.len() - 1) as f64 * p).round() as usize];
    (at((1.0 - q) / 2.0), at((1.0 + q) / 2.0))
}

/// Issue 17: one run's Green–Kubo error must cover the scatter between
/// independent runs. 16 seeds of a small standard fluid (L = 5, N = 375,
/// 200 time units in 8 segments, window 4): Q = Σ pull² of the runs'
/// values about their weighted mean, each with its own quoted error, must
/// lie in the 99 % band of honest 8-segment errors ([`pull_band`]). The
/// plateau rule before issue 17 (one lag t*, where one run's integral
/// happened to level) gave Q = 72.0 on these runs (sd of the values 1.54 ×
/// the rms quoted error) and fails; the shipped read, 17.5 (0.99 ×).
#[test]
fn viscosity_errors_cover_the_seed_scatter() {
    const SEEDS: u64 = 16;
    let dir = temp_dir("gk-seeds");
    let case = standard_fluid(5.0, 0.01, 21_000, 1000, 1)
        .replace("thermo_every = 0", "thermo_every = 0\ncheckpoint_every = 0")
        + "\n[[observe]]\nkind = \"viscosity\"\nwindow = 4.0\n";
    std::fs::write(dir.join("case.toml"), case).unwrap();
    let run = |seed: u64| {
        let (out, set) = (format!("s{seed}"), format!("system.seed={seed}"));
        let (code, _, err) = fluctus(&["run", "case.toml", "--set", &set, "--out", &out, "--threads", "1"], &dir);
        assert_eq!(code, 0, "seed {seed}: {err}");
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(&out).join("summary.json")).unwrap()).unwrap();
        let v = &s["observables"]["viscosity"];
        (v["value"].as_f64().unwrap(), v["stderr"].as_f64().unwrap(), v["segments"].as_u64().unwrap())
    };
    // Two runs at a time (one thread each; the results do not depend on it).
    let runs: Vec<(f64, f64, u64)> = std::thread::scope(|sc| {
        let odd = sc.spawn(|| (1..=SEEDS).step_by(2).map(run).collect::<Vec<_>>());
        let even: Vec<_> = (2..=SEEDS).step_by(2).map(run).collect();
        let odd = odd.join().unwrap();
        odd.into_iter().zip(even).flat_map(|(a, b)| [a, b]).collect()
    });
    assert!(runs.iter().all(|r| r.2 == 8 && r.1 > 0.0), "{runs:?}");
    let w: f64 = runs.iter().map(|r| r.1.powi(-2)).sum();
    let mean = runs.iter().map(|r| r.0 * r.1.powi(-2)).sum::<f64>() / w;
    let q: f64 = runs.iter().map(|r| ((r.0 - mean) / r.1).powi(2)).sum();
    let n = runs.len() as f64;
    let avg = runs.iter().map(|r| r.0).sum::<f64>() / n;
    let sd = (runs.iter().map(|r| (r.0 - avg).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let rms = (runs.iter().map(|r| r.1 * r.1).sum::<f64>() / n).sqrt();
    let (lo, hi) = pull_band(runs.len(), 8, 0.99);
    eprintln!(
        "η over {SEEDS} seeds: weighted mean {mean:.4}, sd {sd:.4}, rms quoted error {rms:.4} (ratio {:.2}); Q = {q:.1}, 99 % band [{lo:.1}, {hi:.1}]",
        sd / rms
    );
    assert!(q > lo && q < hi, "Q = {q:.1} outside [{lo:.1}, {hi:.1}]: the quoted errors do not match the seed scatter");
}
