//! `fluctus sweep` on tiny grids: the tables' columns (a contract), every
//! point's numbers equal to its run's summary, a blow-up recorded as a
//! point's status and not fatal, `--resume` reusing finished points, refused
//! grids failing before any run, and the stability map halving below an
//! explicit-friction limit.

use crate::common::*;
use std::path::Path;

/// L = 4 standard fluid (192 particles), 20 time units of which 2 equilibration.
const CASE: &str = r#"
[system]
dimension = 3
box = [4.0, 4.0, 4.0]
kT = 1.0
seed = 5

[[particles]]
species = "fluid"
mass = 1.0
number_density = 3.0

[[pair]]
between = ["fluid", "fluid"]
model = "groot-warren"

[integrator]
kind = "gw-vv"
lambda = 0.65
dt = 0.04
steps = 500
equilibration = 50
"#;

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    (head, rows)
}

fn field<'a>(head: &[String], row: &'a [String], name: &str) -> &'a str {
    let k = head.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {head:?}"));
    &row[k]
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn sweep_tables_match_the_runs_and_a_blow_up_is_a_status() {
    let dir = temp_dir("sweep-grid");
    std::fs::write(dir.join("case.toml"), CASE).unwrap();
    // γ = 60: explicit friction (vv) blows up at Δt = 0.04 (γΔt = 2.4 beyond
    // its limit near 2; stable at 0.02, γΔt = 1.2), the pair sweeps
    // (shardlow) are stable at any γΔt.
    let args = [
        "sweep",
        "case.toml",
        "--integrators",
        "vv,shardlow",
        "--dt",
        "0.02,0.04",
        "--set",
        "pair.0.gamma=60",
        "--out",
        "sw",
        "--cost-steps",
        "20",
        "--cost-repeats",
        "1",
    ];
    let (code, out, err) = fluctus(&args, &dir);
    assert_eq!(code, 0, "{out}\n{err}");
    let sw = dir.join("sw");
    let (head, rows) = read_csv(&sw.join("sweep.csv"));
    for col in [
        "integrator",
        "dt",
        "status",
        "unstable_step",
        "kt",
        "kt_stderr",
        "kt_read",
        "kt_rel_error",
        "kt_conf",
        "kt_conf_rel_error",
        "pressure",
        "diffusion_vacf",
        "rdf_l2",
        "cost_1t",
        "cost_2t",
    ] {
        assert!(head.iter().any(|h| h == col), "sweep.csv lacks `{col}`: {head:?}");
    }
    assert_eq!(rows.len(), 4);
    let mut unstable = 0;
    let mut zero_l2 = 0;
    for r in &rows {
        let name = format!("{}-dt{}", field(&head, r, "integrator"), field(&head, r, "dt").parse::<f64>().unwrap());
        let s = json(&sw.join("runs").join(&name).join("summary.json"));
        assert_eq!(field(&head, r, "status"), s["status"].as_str().unwrap(), "{name}");
        if s["status"] == "unstable" {
            unstable += 1;
            assert_eq!(name, "vv-dt0.04", "only explicit friction at γΔt = 2.4 may blow up");
            let step: u64 = field(&head, r, "unstable_step").parse().unwrap();
            assert!(s["message"].as_str().unwrap().starts_with(&format!("unstable at step {step}:")));
            assert!(field(&head, r, "cost_1t").is_empty(), "an unstable point has no cost");
            continue;
        }
        let kt: f64 = field(&head, r, "kt").parse().unwrap();
        assert_eq!(kt, s["observables"]["temperature"]["mean"].as_f64().unwrap(), "{name}");
        let conf: f64 = field(&head, r, "kt_conf").parse().unwrap();
        assert_eq!(conf, s["observables"]["temperature_configurational"]["mean"].as_f64().unwrap());
        let p: f64 = field(&head, r, "pressure").parse().unwrap();
        assert_eq!(p, s["observables"]["pressure"]["mean"].as_f64().unwrap());
        let d: f64 = field(&head, r, "diffusion_vacf").parse().unwrap();
        assert!(d > 0.0 && d < 1.0, "{name}: D = {d}");
        let rel: f64 = field(&head, r, "kt_rel_error").parse().unwrap();
        assert!((rel - (kt - 1.0)).abs() < 1e-12);
        let l2: f64 = field(&head, r, "rdf_l2").parse().unwrap();
        assert!((0.0..0.2).contains(&l2), "{name}: g(r) L2 {l2}");
        if l2 == 0.0 {
            zero_l2 += 1;
            assert!(name.ends_with("dt0.02"), "the g(r) reference is a smallest-Δt point, not {name}");
        }
        for t in ["cost_1t", "cost_2t"] {
            let c: f64 = field(&head, r, t).parse().unwrap();
            assert!(c > 0.0 && c < 1.0, "{name}: {t} = {c}");
        }
    }
    assert_eq!(unstable, 1);
    assert_eq!(zero_l2, 1, "exactly one reference point");
    let md = std::fs::read_to_string(sw.join("sweep.md")).unwrap();
    assert!(md.contains("unstable at step") && md.contains("Δt for 1 %"), "{md}");
    let png = std::fs::read(sw.join("sweep.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");

    // --resume reuses every point: the runs' summaries are not rewritten.
    let before = json(&sw.join("runs/shardlow-dt0.02/summary.json"));
    let mtime = |p: &Path| std::fs::metadata(p).unwrap().modified().unwrap();
    let t0 = mtime(&sw.join("runs/shardlow-dt0.02/summary.json"));
    let mut resumed = args.to_vec();
    resumed.push("--resume");
    let (code, out, err) = fluctus(&resumed, &dir);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(err.contains("reusing"), "{err}");
    assert_eq!(t0, mtime(&sw.join("runs/shardlow-dt0.02/summary.json")));
    assert_eq!(before, json(&sw.join("runs/shardlow-dt0.02/summary.json")));
    let (_, rows2) = read_csv(&sw.join("sweep.csv"));
    assert_eq!(rows.len(), rows2.len());
    for (a, b) in rows.iter().zip(&rows2) {
        assert_eq!(field(&head, a, "kt"), field(&head, b, "kt"));
    }
    // A changed case is not reused: every point runs again.
    let mut changed = resumed.clone();
    changed.extend(["--set", "system.seed=6"]);
    let (code, _, err) = fluctus(&changed, &dir);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("reusing"), "{err}");
    assert_ne!(before, json(&sw.join("runs/shardlow-dt0.02/summary.json")));
    // A fresh sweep into the same folder moves the earlier tables aside.
    let (code, _, err) = fluctus(&args, &dir);
    assert_eq!(code, 0, "{err}");
    assert!(sw.join("previous-1/sweep.csv").is_file(), "{err}");
}

/// Δt = 5: 4 steps of the 20 time units. The observables the sweep adds
/// that cannot sample so few steps are left out of that point (a warning),
/// and the point blows up in its first steps: recorded, not fatal.
#[test]
fn a_huge_time_step_is_a_recorded_blow_up() {
    let dir = temp_dir("sweep-huge");
    std::fs::write(dir.join("case.toml"), CASE).unwrap();
    let args = ["sweep", "case.toml", "--integrators", "shardlow", "--dt", "5", "--out", "big", "--cost-steps", "5"];
    let (code, out, err) = fluctus(&args, &dir);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(err.contains("sweep point shardlow-dt5: no vacf"), "{err}");
    let (head, rows) = read_csv(&dir.join("big/sweep.csv"));
    assert_eq!(rows.len(), 1);
    assert_eq!(field(&head, &rows[0], "status"), "unstable");
    let md = std::fs::read_to_string(dir.join("big/sweep.md")).unwrap();
    assert!(md.contains("no stable point"), "{md}");
}

#[test]
fn refused_grids_fail_before_any_run() {
    let dir = temp_dir("sweep-refused");
    std::fs::write(dir.join("case.toml"), CASE).unwrap();
    let sdpd = sdpd_fluid(3, 6, "", 20);
    std::fs::write(dir.join("sdpd.toml"), sdpd).unwrap();
    let cases: &[(&[&str], &[&str])] = &[
        (&["sweep", "case.toml", "--integrators", "verlet"], &["--integrators", "allowed: vv, gw-vv"]),
        (&["sweep", "case.toml", "--integrators", "vv,vv"], &["listed twice"]),
        (&["sweep", "case.toml", "--dt", "0.01,-0.02"], &["--dt", "positive"]),
        (&["sweep", "case.toml", "--dt", "0.01,0.01"], &["--dt", "listed twice"]),
        (&["sweep", "case.toml", "--cost-threads", "0"], &["--cost-threads"]),
        (&["sweep", "case.toml", "--stability", "--dt", "0.01,0.02"], &["--dt", "one value"]),
        (&["sweep", "case.toml", "--stability", "--gamma", "-1"], &["--gamma", "≥ 0"]),
        (&["sweep", "sdpd.toml", "--integrators", "vv,shardlow"], &["integrator.kind", "shardlow-dt0.01"]),
        (&["sweep", "sdpd.toml", "--stability"], &["`dpd` pairs"]),
    ];
    for (args, words) in cases {
        let mut a = args.to_vec();
        a.extend(["--out", "refused"]);
        let (code, out, err) = fluctus(&a, &dir);
        assert_eq!(code, 2, "{args:?}: {out}\n{err}");
        for w in *words {
            assert!(err.contains(w), "{args:?}: `{w}` not in: {err}");
        }
        assert!(!dir.join("refused/runs").exists() && !dir.join("refused/stability").exists(), "{args:?} ran");
    }
}

/// vv's explicit friction has a per-pair limit near γΔt ≈ 2 (the dissipative
/// kick of a pair overshoots); at γ = 450 the map must halve Δt below 0.01
/// (γΔt = 4.5), record the blow-ups as tries, and find a stable Δt with a
/// sane temperature; shardlow is stable at the starting Δt and above.
#[test]
fn stability_map_halves_below_the_explicit_friction_limit() {
    let dir = temp_dir("sweep-stability");
    std::fs::write(dir.join("case.toml"), CASE).unwrap();
    let args = [
        "sweep",
        "case.toml",
        "--stability",
        "--integrators",
        "vv,shardlow",
        "--gamma",
        "450",
        "--a",
        "25",
        "--dt",
        "0.01",
        "--stability-time",
        "2",
        "--out",
        "st",
    ];
    let (code, out, err) = fluctus(&args, &dir);
    assert_eq!(code, 0, "{out}\n{err}");
    let (head, rows) = read_csv(&dir.join("st/stability.csv"));
    let of = |n: &str| -> Vec<(f64, String, f64)> {
        rows.iter()
            .filter(|r| field(&head, r, "integrator") == n)
            .map(|r| {
                (
                    field(&head, r, "dt").parse().unwrap(),
                    field(&head, r, "status").to_string(),
                    field(&head, r, "kt").parse().unwrap_or(f64::NAN),
                )
            })
            .collect()
    };
    let vv = of("vv");
    assert_eq!((vv[0].0, vv[0].1.as_str()), (0.01, "unstable"), "{vv:?}");
    let stable: Vec<_> = vv.iter().filter(|t| t.1 == "ok").collect();
    assert_eq!(stable.len(), 1, "halving stops at the first stable Δt: {vv:?}");
    assert!(stable[0].0 < 0.01 && stable[0].0 * 450.0 <= 2.0 + 1e-9, "{vv:?}");
    let sh = of("shardlow");
    assert_eq!((sh[0].0, sh[0].1.as_str()), (0.01, "ok"), "{sh:?}");
    assert!(sh.len() >= 2 && sh.last().unwrap().1 == "unstable", "doubling ends at a blow-up: {sh:?}");
    for t in vv.iter().chain(&sh).filter(|t| t.1 == "ok" && t.0 <= 0.02) {
        assert!((t.2 - 1.0).abs() < 0.1, "kT {} at Δt {}", t.2, t.0);
    }
    let md = std::fs::read_to_string(dir.join("st/stability.md")).unwrap();
    assert!(md.contains("## vv") && md.contains("## shardlow"), "{md}");
    let png = std::fs::read(dir.join("st/stability.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// SIGINT during a point: exit 130, the point's summary says "interrupted";
/// `--resume` continues that point from its checkpoint (the summary names
/// the step) and it ends on the digest of an uninterrupted sweep's point.
#[test]
fn an_interrupted_sweep_resumes_bit_for_bit() {
    let dir = temp_dir("sweep-sigint");
    std::fs::write(dir.join("case.toml"), CASE).unwrap();
    let args = |out: &'static str| -> Vec<&'static str> {
        vec![
            "sweep",
            "case.toml",
            "--integrators",
            "vv,shardlow",
            "--dt",
            "0.01",
            "--set",
            "integrator.steps=3000",
            "--out",
            out,
            "--cost-steps",
            "5",
            "--cost-repeats",
            "1",
        ]
    };
    let (code, _, err) = fluctus(&args("whole"), &dir);
    assert_eq!(code, 0, "{err}");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_fluctus"))
        .args(args("cut"))
        .current_dir(&dir)
        .env("FLUCTUS_MODELS", Path::new(env!("CARGO_MANIFEST_DIR")).join("models"))
        .stderr(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("spawn");
    // Interrupt once the second point has written its first thermo rows.
    let second = dir.join("cut/runs/shardlow-dt0.01/thermo.csv");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&second).map_or(0, |t| t.lines().count()) < 3 {
        assert!(t0.elapsed().as_secs() < 60, "the second point never started");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let status = child.wait().unwrap();
    let point = |out: &str| json(&dir.join(out).join("runs/shardlow-dt0.01/summary.json"));
    if status.code() != Some(130) {
        // The point finished before the signal landed: nothing to resume.
        assert_eq!(status.code(), Some(0), "{status:?}");
        eprintln!("the sweep finished before SIGINT; the resume path was not exercised");
        return;
    }
    assert_eq!(point("cut")["status"], "interrupted");
    let mut resumed = args("cut");
    resumed.push("--resume");
    let (code, _, err) = fluctus(&resumed, &dir);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("reusing cut/runs/vv-dt0.01"), "{err}");
    let s = point("cut");
    assert_eq!(s["status"], "ok");
    assert!(s["restarted_from_step"].as_u64().unwrap() > 0, "{s}");
    assert_eq!(s["state_digest"], point("whole")["state_digest"]);
    assert_eq!(s["observables"]["temperature"], point("whole")["observables"]["temperature"]);
}
