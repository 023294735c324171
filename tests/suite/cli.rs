//! The binary's contract on bad input (exit code 2, one message naming the
//! file, the key and what is allowed) and on instability (exit code 3, summary
//! status "unstable", a checkpoint of the last good step).

use crate::common::*;
use std::path::Path;

const GOOD: &str = r#"
[system]
dimension = 3
box = [5.0, 5.0, 5.0]
kT = 1.0
seed = 11

[[particles]]
species = "fluid"
mass = 1.0
number_density = 3.0

[[pair]]
between = ["fluid", "fluid"]
model = "groot-warren"

[integrator]
kind = "vv"
dt = 0.04
steps = 20
"#;

/// (description, `--set` or text edit, key that must be named, words of what is allowed)
#[test]
fn bad_input_exits_2_naming_file_key_and_what_is_allowed() {
    let dir = temp_dir("cli-bad");
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        ("integrator.dtt=0.1", "integrator.dtt", &["unknown field", "expected one of", "`dt`"]),
        ("integrator.dt=\"fast\"", "integrator.dt", &["invalid type", "expected a number"]),
        ("pair.0.gamma=-4.5", "pair.0.gamma", &["must be ≥ 0", "-4.5"]),
        ("pair.0.cutoff=0", "pair.0.cutoff", &["must be > 0"]),
        ("pair.0.cutoff=-1", "pair.0.cutoff", &["must be > 0"]),
        ("system.box=[1.5,5,5]", "system.box", &["shorter than two cutoffs"]),
        ("system.kT=-1", "system.kT", &["must be ≥ 0"]),
        ("integrator.dt=0", "integrator.dt", &["must be > 0"]),
        ("integrator.dt=-0.01", "integrator.dt", &["must be > 0"]),
        (
            "pair.0.model=\"no-such-model\"",
            "pair.0.model",
            &["unknown model `no-such-model`", "dpd, dpd-tstat, dpd-ext, dpd-ext-tstat, lj, wca"],
        ),
        ("pair.0.alpha=3", "pair.0.alpha", &["unknown key", "allowed are", "gamma"]),
        ("system.dimension=4", "system.dimension", &["must be 2 or 3"]),
        (
            "integrator.kind=rk4",
            "integrator.kind",
            &["unknown integrator `rk4`: allowed are vv, gw-vv, shardlow, pair-ou, strang, baoab"],
        ),
        ("particles.0.lattice=\"fcc\"", "particles.0.lattice", &["unknown lattice `fcc`: allowed is sc"]),
        (
            "particles.0.initial_flow=\"couette\"",
            "particles.0.initial_flow",
            &["unknown initial flow `couette`: allowed is taylor-green"],
        ),
        ("particles.0.mass=0", "particles.0.mass", &["must be > 0"]),
        ("integrator.lambda=0.65", "integrator.lambda", &["only for kind = \"gw-vv\""]),
        ("system.seed=-3", "system.seed", &["invalid value"]),
        ("pair.5.a=1", "pair.5.a", &["out of range"]),
    ];
    for (set, key, words) in cases {
        for cmd in ["check", "run"] {
            let mut args = vec![cmd, "case.toml", "--set", set];
            if cmd == "run" {
                args.extend(["--out", "o"]);
            }
            let (code, _out, err) = fluctus(&args, &dir);
            assert_eq!(code, 2, "{cmd} --set {set}: exit {code}, stderr {err}");
            let line = err.trim();
            assert_eq!(line.lines().count(), 1, "one message expected for {set}: {line}");
            assert!(!line.contains("panicked"), "{line}");
            let named_file = if set.starts_with("pair.5") { "--set" } else { "case.toml" };
            assert!(line.contains(named_file), "{set}: file not named: {line}");
            assert!(line.contains(key), "{set}: key `{key}` not named: {line}");
            for w in *words {
                assert!(line.contains(w), "{set}: `{w}` missing from: {line}");
            }
        }
    }
}

#[test]
fn missing_seed_and_broken_files_are_input_errors() {
    let dir = temp_dir("cli-files");
    std::fs::write(dir.join("noseed.toml"), GOOD.replace("seed = 11\n", "")).unwrap();
    let (code, _, err) = fluctus(&["run", "noseed.toml"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("noseed.toml") && err.contains("system") && err.contains("missing field `seed`"), "{err}");
    assert!(err.contains("no hidden default seed"), "{err}");

    std::fs::write(dir.join("syntax.toml"), "[system\ndimension = 3").unwrap();
    let (code, _, err) = fluctus(&["check", "syntax.toml"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("syntax.toml") && err.contains("not valid TOML"), "{err}");

    let (code, _, err) = fluctus(&["check", "absent.toml"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("absent.toml") && err.contains("cannot read"), "{err}");

    // A broken model file is named as such.
    std::fs::create_dir_all(dir.join("models")).unwrap();
    std::fs::write(dir.join("models/mine.toml"), "kind = \"dpd\"\na = 25.0\ngama = 4.5\ncutoff = 1.0\n").unwrap();
    std::fs::write(dir.join("m.toml"), GOOD.replace("groot-warren", "mine")).unwrap();
    let (code, _, err) = fluctus(&["check", "m.toml"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("mine.toml") && err.contains("gama") && err.contains("allowed are"), "{err}");

    // A restart from something that is not a checkpoint.
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    std::fs::write(dir.join("junk.bin"), "not a checkpoint").unwrap();
    let (code, _, err) = fluctus(&["run", "case.toml", "--restart", "junk.bin", "--out", "o"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("junk.bin") && err.contains("not a fluctus checkpoint"), "{err}");
}

#[test]
fn check_prints_resolved_case_and_derived_quantities() {
    let dir = temp_dir("cli-check");
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    let (code, out, err) = fluctus(&["check", "case.toml"], &dir);
    assert_eq!(code, 0, "{err}");
    for w in [
        "gamma = 4.5",
        "a = 25.0",
        "particles = 375",
        "sigma = sqrt(2 gamma kT) = 3.000000",
        "expected neighbours",
        "time-step advice",
    ] {
        assert!(out.contains(w), "`{w}` missing from check output:\n{out}");
    }
}

/// `check` and `run` warn from the measured stability map: a·Δt²/m beyond
/// the largest every scheme held (0.16), γΔt ≥ 1 with explicit friction; a
/// splitting scheme at the same γΔt gets no friction warning.
#[test]
fn check_warns_from_the_measured_stability_limits() {
    let dir = temp_dir("cli-limits");
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    let (code, out, err) = fluctus(&["check", "case.toml", "--set", "integrator.dt=0.1"], &dir);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("a * dt^2 / m = 0.2500") && out.contains("all by 2.56  <- exceeded"), "{out}");
    assert!(err.contains("a dt² / m = 0.250 is beyond 0.16"), "{err}");
    let (_, out, _) = fluctus(&["check", "case.toml"], &dir);
    assert!(out.contains("a * dt^2 / m = 0.0400") && !out.contains("<- exceeded"), "{out}");
    let (_, _, err) = fluctus(&["check", "case.toml", "--set", "pair.0.gamma=30"], &dir);
    assert!(err.contains("gamma dt / m = 1.200 ≥ 1") && err.contains("vv blew up from gamma dt = 1.8–2.25"), "{err}");
    let (_, _, err) =
        fluctus(&["check", "case.toml", "--set", "pair.0.gamma=30", "--set", "integrator.kind=\"shardlow\""], &dir);
    assert!(!err.contains("gamma dt / m"), "{err}");
}

/// `check` warns when one step at the fastest speed crosses the cutoff. The
/// speed is the largest of the thermal √(kT/m) and each conservative
/// force's own scale: √(a/m) for `dpd` and `dpd-ext`, √(ε/m) for `lj` and
/// `wca` (`crossing_time`). Here kT = m = r_c = 1, so the thermal speed
/// alone crosses in 1.0; a = 100 or ε = 100 crosses in 0.1 (Groot–Warren's
/// a = 25 in 0.2). Δt = 0.3 must warn for every force; Δt = 0.05 for none.
#[test]
fn check_warns_when_one_step_crosses_the_cutoff() {
    let dir = temp_dir("cli-crossing");
    let sigma = 2f64.powf(-1.0 / 6.0);
    let pairs = [
        ("groot-warren", String::new(), "2.0000e-1"),
        (
            "dpd-ext",
            "a = 100.0\ngamma_parallel = 4.5\ngamma_perpendicular = 1.0\ns_parallel = 1.0\ns_perpendicular = 1.0\ncutoff = 1.0\n".into(),
            "1.0000e-1",
        ),
        ("lj", "epsilon = 100.0\nsigma = 0.4\ncutoff = 1.0\n".into(), "1.0000e-1"),
        ("wca", format!("epsilon = 100.0\nsigma = {sigma}\n"), "1.0000e-1"),
    ];
    for (model, keys, tau) in &pairs {
        let case = GOOD.replace("model = \"groot-warren\"\n", &format!("model = \"{model}\"\n{keys}"));
        std::fs::write(dir.join("case.toml"), &case).unwrap();
        let (code, _, err) = fluctus(&["check", "case.toml", "--set", "integrator.dt=0.3"], &dir);
        assert_eq!(code, 0, "{model}: {err}");
        assert!(
            err.contains("lets the fastest particles cross the cutoff in one step")
                && err.contains(&format!("(crossing time {tau})")),
            "{model}: {err}"
        );
        let (code, _, err) = fluctus(&["check", "case.toml", "--set", "integrator.dt=0.05"], &dir);
        assert_eq!(code, 0, "{model}: {err}");
        assert!(!err.contains("cross the cutoff in one step"), "{model}: {err}");
    }
}

/// `check` gives the box's slowest shear-mode time τ_L = ρL²/(4π²η) with
/// the viscosity plan and warns when the window is shorter than 2τ_L (the
/// plateau read, the window's second half, would start while the
/// Green–Kubo integral still rises). η: Groot–Warren kinetic theory for
/// the standard fluid, computed here from its eqs. 40–41 (ρ = 3, γ = 4.5,
/// kT = r_c = 1: D = 45/(2π·4.5·3), η = ρD/2 + 2π·4.5·9/1575 = 0.95735, so
/// τ_L = 3·25/(4π²η) = 1.984 at L = 5); the SDPD input η otherwise. The
/// transverse-current plan names the modes whose decay the window cannot
/// reach (ln 5 · ρ/(ηk²) past it).
#[test]
fn check_warns_when_the_window_ends_before_the_slowest_shear_mode() {
    let dir = temp_dir("cli-tau-l");
    let eta =
        3.0 * 45.0 / (2.0 * std::f64::consts::PI * 4.5 * 3.0) / 2.0 + 2.0 * std::f64::consts::PI * 4.5 * 9.0 / 1575.0;
    let tau = 3.0 * 25.0 / (4.0 * std::f64::consts::PI.powi(2) * eta);
    assert!((tau - 1.984).abs() < 5e-4, "{tau}");
    let case = |w: f64| {
        format!(
            "{}
[[observe]]
kind = \"viscosity\"
window = {w}

[[observe]]
kind = \"transverse-current\"
window = {w}
",
            GOOD.replace("steps = 20", "steps = 2000")
        )
    };
    let line = |out: &str, kind: &str| -> String {
        out.lines()
            .find(|l| l.contains(&format!(" {kind}: sampled")))
            .unwrap_or_else(|| panic!("no {kind} line:\n{out}"))
            .to_string()
    };
    std::fs::write(dir.join("long.toml"), case(4.5)).unwrap();
    let (code, out, err) = fluctus(&["check", "long.toml"], &dir);
    assert_eq!(code, 0, "{err}");
    let v = line(&out, "viscosity");
    assert!(
        v.contains(&format!("tau_L = rho L^2 / (4 pi^2 eta) = {tau:.3}")) && v.contains(&format!("eta ≈ {eta:.4}")),
        "{v}"
    );
    assert!(!v.contains("<- window"), "{v}");
    // k = 2π/5 decays in 1.98, k = 4π/5 in 0.50: both within ln 5 · τ of a window of 4.5.
    let t = line(&out, "transverse-current");
    assert!(t.contains(&format!("{tau:.2}, {:.2}", tau / 4.0)) && !t.contains("<- window"), "{t}");
    std::fs::write(dir.join("short.toml"), case(1.5)).unwrap();
    let (code, out, err) = fluctus(&["check", "short.toml"], &dir);
    assert_eq!(code, 0, "{err}");
    let v = line(&out, "viscosity");
    assert!(v.contains("<- window 1.5 < 2 tau_L") && v.contains("use a window of at least 4.0"), "{v}");
    let t = line(&out, "transverse-current");
    assert!(t.contains("<- window 1.5 too short for k = 1.257: not fitted"), "{t}");
    // SDPD: its input η; LJ has no estimate and says so.
    let short = GOOD.replace("steps = 20", "steps = 2000") + "\n[[observe]]\nkind = \"viscosity\"\nwindow = 0.1\n";
    std::fs::write(dir.join("other.toml"), &short).unwrap();
    let sdpd =
        ["pair.0.model=\"sdpd-water\"", "pair.0.eta=2.5", "pair.0.h=1.5", "pair.0.rho0=3.0", "integrator.dt=0.001"];
    let args: Vec<&str> = ["check", "other.toml"].into_iter().chain(sdpd.iter().flat_map(|s| ["--set", s])).collect();
    let (code, out, err) = fluctus(&args, &dir);
    assert_eq!(code, 0, "{err}");
    let v = line(&out, "viscosity");
    let tau = 3.0 * 25.0 / (4.0 * std::f64::consts::PI.powi(2) * 2.5);
    assert!(
        v.contains(&format!("= {tau:.3} time units")) && v.contains("eta ≈ 2.5000 from the SPH/SDPD input eta"),
        "{v}"
    );
    assert!(v.contains("<- window 0.1 < 2 tau_L") && v.contains("at least 2.0"), "{v}");
    let lj =
        ["pair.0.model=\"lj\"", "pair.0.epsilon=1.0", "pair.0.sigma=0.5", "pair.0.cutoff=1.0", "integrator.dt=0.001"];
    let args: Vec<&str> = ["check", "other.toml"].into_iter().chain(lj.iter().flat_map(|s| ["--set", s])).collect();
    let (code, out, err) = fluctus(&args, &dir);
    assert_eq!(code, 0, "{err}");
    assert!(line(&out, "viscosity").contains("no estimate of eta for this physics"), "{out}");
}

/// Every shipped case passes `fluctus check`, and the ones with observables
/// print their sampling plan.
#[test]
fn every_shipped_case_checks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for entry in std::fs::read_dir(root.join("cases")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let (code, out, err) = fluctus(&["check", path.to_str().unwrap()], root);
        assert_eq!(code, 0, "{}: {err}", path.display());
        let text = std::fs::read_to_string(&path).unwrap();
        if text.contains("[[observe]]") {
            assert!(out.contains("# observables"), "{}: no observables plan:\n{out}", path.display());
        }
        n += 1;
    }
    assert!(n >= 6, "only {n} cases found");
}

/// `combine` of two seeds: each run is one sample, the value is their mean
/// at one t*, the error sd/√2 = |a − b|/2; the combined series and
/// combined.json are written; a lone run or a folder without series is an
/// input error.
#[test]
fn combine_takes_runs_as_samples() {
    let dir = temp_dir("cli-combine");
    let case = format!(
        "{}\n[[observe]]\nkind = \"viscosity\"\nwindow = 0.4\nsegments = 2\n\n[[observe]]\nkind = \"vacf\"\nwindow = 0.4\nsegments = 2\n",
        GOOD.replace("steps = 20", "steps = 120\nequilibration = 20")
    );
    std::fs::write(dir.join("case.toml"), case).unwrap();
    for s in ["11", "12"] {
        let (code, _, err) =
            fluctus(&["run", "case.toml", "--set", &format!("system.seed={s}"), "--out", &format!("s{s}")], &dir);
        assert_eq!(code, 0, "{err}");
    }
    let (code, out, err) = fluctus(&["combine", "s11", "s12", "--out", "both"], &dir);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("viscosity:") && out.contains("over 2 runs"), "{out}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("both/combined.json")).unwrap()).unwrap();
    let est = j["estimates"].as_array().unwrap();
    let quantities: Vec<&str> = est.iter().map(|e| e["quantity"].as_str().unwrap()).collect();
    assert_eq!(quantities, ["viscosity", "diffusion"]);
    for e in est {
        let r: Vec<f64> = e["run_values"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let (v, se) = (e["value"].as_f64().unwrap(), e["stderr"].as_f64().unwrap());
        assert!((v - 0.5 * (r[0] + r[1])).abs() < 1e-12 * v.abs().max(1e-300), "{e}");
        assert!((se - 0.5 * (r[0] - r[1]).abs()).abs() < 1e-9 * se.max(1e-300), "{e}");
    }
    let parts: f64 = ["kinetic", "conservative", "dissipative", "random"]
        .iter()
        .map(|p| est[0]["parts"][p]["value"].as_f64().unwrap())
        .sum();
    let eta = est[0]["value"].as_f64().unwrap();
    assert!((parts - eta).abs() < 1e-6 * eta.abs(), "parts {parts} against {eta}");
    for f in ["stress_acf.csv", "stress_acf.png", "vacf.csv", "vacf.png"] {
        assert!(dir.join("both").join(f).is_file(), "{f} missing");
    }
    // One run: fluctus's own one-line refusal (not the argument parser's usage).
    let (code, _, err) = fluctus(&["combine", "s11"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("s11") && err.contains("at least 2 runs") && !err.contains("Usage"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let (code, _, err) = fluctus(&["combine", "s11", "empty"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("empty") && err.contains("stress_acf.csv"), "{err}");
}

#[test]
fn a_run_that_blows_up_stops_with_exit_3_and_keeps_its_outputs() {
    let dir = temp_dir("cli-unstable");
    // Δt = 0.5 with a = 25 and the dissipative force: hopeless.
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    let (code, _out, err) = fluctus(
        &[
            "run",
            "case.toml",
            "--set",
            "integrator.dt=0.5",
            "--set",
            "integrator.steps=200",
            "--set",
            "output.trajectory_every=1",
            "--out",
            "o",
        ],
        &dir,
    );
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("unstable at step"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "unstable");
    let msg = summary["message"].as_str().unwrap();
    assert!(msg.contains("step") && (msg.contains("more than the cutoff") || msg.contains("non-finite")), "{msg}");
    let last_good = summary["steps"].as_u64().unwrap();
    assert!(last_good < 200);
    assert!(err.contains(&format!("unstable at step {}", last_good + 1)), "{err}");
    // The checkpoint holds the last good step and restarts cleanly at a sane Δt.
    let ck = fluctus::checkpoint::Checkpoint::read(&dir.join("o/checkpoint.bin")).unwrap();
    assert_eq!(ck.step, last_good);
    assert!(ck.x.iter().chain(&ck.v).all(|x| x.is_finite()));
    let thermo = std::fs::read_to_string(dir.join("o/thermo.csv")).unwrap();
    assert!(thermo.starts_with("step,time,temperature"));
    // The trajectory was written up to the last good step and is readable:
    // one frame per step 0 … last good, finite, its last frame the
    // checkpoint's state bit for bit.
    let traj = dir.join("o/trajectory.h5");
    {
        let f = rust_hdf5::H5File::open(&traj).expect("the trajectory after a blow-up opens");
        let t = "particles/trajectory";
        let steps = f.dataset(&format!("{t}/position/step")).unwrap().read_raw::<i64>().unwrap();
        assert_eq!(steps, (0..=last_good as i64).collect::<Vec<_>>());
        let pos = f.dataset(&format!("{t}/position/value")).unwrap();
        let (nf, n, d) = (pos.shape()[0], pos.shape()[1], pos.shape()[2]);
        assert_eq!(nf, steps.len());
        let last_x = pos.read_slice::<f64>(&[nf - 1, 0, 0], &[1, n, d]).unwrap();
        let last_v =
            f.dataset(&format!("{t}/velocity/value")).unwrap().read_slice::<f64>(&[nf - 1, 0, 0], &[1, n, d]).unwrap();
        let all = pos.read_raw::<f64>().unwrap();
        assert!(all.iter().all(|x| x.is_finite()));
        // The checkpoint is in storage order; the trajectory in tag order.
        let mut by_tag: Vec<usize> = (0..n).collect();
        by_tag.sort_by_key(|&i| ck.tag[i]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let ck_x: Vec<f64> = by_tag.iter().flat_map(|&i| ck.x[i * d..(i + 1) * d].to_vec()).collect();
        let ck_v: Vec<f64> = by_tag.iter().flat_map(|&i| ck.v[i * d..(i + 1) * d].to_vec()).collect();
        assert_eq!(bits(&last_x), bits(&ck_x), "last frame positions against the checkpoint");
        assert_eq!(bits(&last_v), bits(&ck_v), "last frame velocities against the checkpoint");
    }
    // The checkpoint restarts at a sane Δt and runs to the end.
    let (code, _out, err) = fluctus(
        &[
            "run",
            "case.toml",
            "--set",
            "integrator.dt=0.01",
            "--set",
            "integrator.steps=60",
            "--set",
            "output.trajectory_every=5",
            "--out",
            "o",
            "--restart",
            "o/checkpoint.bin",
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    assert_eq!(summary["steps"], 60);
}

/// An I/O failure (not bad input) exits 1 with one line naming the file,
/// and the summary says status "error" with the message, keeping the
/// summary it replaced under `previous`: here a restart whose `thermo.csv`
/// has become a folder.
#[test]
fn an_io_failure_exits_1_and_the_summary_says_error() {
    let dir = temp_dir("cli-io");
    std::fs::write(
        dir.join("case.toml"),
        GOOD.replace("steps = 20", "steps = 20\n\n[output]\nthermo_every = 5\ncheckpoint_every = 10"),
    )
    .unwrap();
    let (code, _, err) = fluctus(&["run", "case.toml", "--out", "o"], &dir);
    assert_eq!(code, 0, "{err}");
    let before: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    std::fs::remove_file(dir.join("o/thermo.csv")).unwrap();
    std::fs::create_dir(dir.join("o/thermo.csv")).unwrap();
    let (code, _, err) = fluctus(
        &["run", "case.toml", "--set", "integrator.steps=30", "--out", "o", "--restart", "o/checkpoint.bin"],
        &dir,
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("thermo.csv"), "{err}");
    assert_eq!(err.trim().lines().filter(|l| l.starts_with("error")).count(), 1, "{err}");
    let after: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(after["status"], "error");
    assert!(after["message"].as_str().unwrap().contains("thermo.csv"), "{after}");
    assert_eq!(after["previous"], before);
}

#[test]
fn restart_refuses_a_changed_box_cutoff_or_mass() {
    let dir = temp_dir("cli-restart-bad");
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    let (code, _, err) = fluctus(&["run", "case.toml", "--out", "o"], &dir);
    assert_eq!(code, 0, "{err}");
    for (set, key) in [
        ("pair.0.cutoff=1.2", "pair.cutoff"),
        ("particles.0.mass=2.0", "particles.0.mass"),
        ("particles.0.count=375", "system.box"),
    ] {
        let mut args = vec!["run", "case.toml", "--set", set, "--out", "o", "--restart", "o/checkpoint.bin"];
        if set.starts_with("particles.0.count") {
            // Same particle count, other box.
            args = vec![
                "run",
                "case.toml",
                "--set",
                "particles.0.number_density=2.4",
                "--set",
                "system.box=[5.0,5.0,6.25]",
                "--out",
                "o",
                "--restart",
                "o/checkpoint.bin",
            ];
        }
        let (code, _, err) = fluctus(&args, &dir);
        assert_eq!(code, 2, "{set}: {err}");
        assert!(err.contains("checkpoint.bin") && err.contains(key), "{set}: {err}");
    }
}

#[test]
fn lattice_spacing_must_fit_the_box() {
    let dir = temp_dir("cli-lattice");
    let lattice = GOOD.replace("number_density = 3.0", "lattice = \"sc\"\nspacing = 0.7");
    std::fs::write(dir.join("case.toml"), &lattice).unwrap();
    let (code, _, err) = fluctus(&["check", "case.toml"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("particles.0.spacing") && err.contains("must divide every box edge"), "{err}");
    let two = lattice.replace("spacing = 0.7", "spacing = 0.5")
        + "\n[[particles]]\nspecies = \"b\"\nlattice = \"sc\"\nspacing = 0.5\n";
    std::fs::write(dir.join("two.toml"), two).unwrap();
    let (code, _, err) = fluctus(&["check", "two.toml"], &dir);
    assert_eq!(code, 2);
    assert!(err.contains("particles.1.lattice") && err.contains("already on a lattice"), "{err}");
}

/// SPH/SDPD keys: each bad value exits 2 naming the key and what is allowed.
#[test]
fn bad_sph_input_exits_2_naming_the_key() {
    let dir = temp_dir("cli-sph-bad");
    std::fs::write(dir.join("case.toml"), sdpd_fluid(3, 6, "", 20)).unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "pair.0.kernel=\"spline\"",
            "pair.0.kernel",
            &[
                "unknown kernel `spline`: allowed are cubic, lucy, quintic, wendland-c2, wendland-c4, cubic-spline, gaussian",
            ],
        ),
        ("pair.0.eos=\"vdw\"", "pair.0.eos", &["unknown equation of state `vdw`: allowed are ideal, tait"]),
        ("pair.0.tait_gamma=1", "pair.0.tait_gamma", &["must be > 1"]),
        (
            "pair.0.viscous_form=\"stokes\"",
            "pair.0.viscous_form",
            &["unknown viscous form `stokes`: allowed are general, morris, central"],
        ),
        (
            "pair.0.density=\"sph\"",
            "pair.0.density",
            &["unknown density mode `sph`: allowed are summation, continuity"],
        ),
        ("pair.0.h=0", "pair.0.h", &["must be > 0"]),
        (
            "integrator.kind=\"shardlow\"",
            "integrator.kind",
            &["\"shardlow\" applies a pairwise DPD thermostat", "pair.0 is SPH/SDPD", "use \"vv\" or \"gw-vv\""],
        ),
        ("pair.0.c0=-10", "pair.0.c0", &["must be > 0"]),
        ("pair.0.eta=-1", "pair.0.eta", &["must be ≥ 0"]),
        ("pair.0.zeta=3", "pair.0.zeta", &["≤ (D+2)η/D"]),
        ("pair.0.noise=\"pink\"", "pair.0.noise", &["unknown noise `pink`: allowed are gaussian, uniform"]),
        ("pair.0.kernel=3", "pair.0.kernel", &["must be a string naming the kernel: one of cubic, lucy"]),
        ("pair.0.density=[1]", "pair.0.density", &["must be a string naming the density mode", "continuity"]),
        ("pair.0.gamma=4.5", "pair.0.gamma", &["unknown key", "kernel", "viscous_form"]),
        ("integrator.dt=0.2", "integrator.dt", &["acoustic (CFL)", "viscous", "allow_large_dt"]),
    ];
    for (set, key, words) in cases {
        let (code, _out, err) = fluctus(&["run", "case.toml", "--set", set, "--out", "o"], &dir);
        assert_eq!(code, 2, "--set {set}: exit {code}, stderr {err}");
        let line = err.trim();
        assert_eq!(line.lines().count(), 1, "one message expected for {set}: {line}");
        assert!(line.contains("case.toml") && line.contains(key), "{set}: {line}");
        for w in *words {
            assert!(line.contains(w), "{set}: `{w}` missing from: {line}");
        }
    }
    // ζ needs the general form; SPH is one fluid.
    let (code, _, err) =
        fluctus(&["check", "case.toml", "--set", "pair.0.zeta=0.5", "--set", "pair.0.viscous_form=\"morris\""], &dir);
    assert!(code == 2 && err.contains("pair.0.zeta") && err.contains("needs viscous_form = \"general\""), "{err}");
    std::fs::write(
        dir.join("two.toml"),
        sdpd_fluid(3, 6, "", 20).replace("[[pair]]", "[[particles]]\nspecies = \"b\"\ncount = 3\n\n[[pair]]"),
    )
    .unwrap();
    // A mixture needs summation density, and each species its pair with itself.
    let (code, _, err) = fluctus(&["check", "two.toml"], &dir);
    assert!(code == 2 && err.contains("pair.0.density") && err.contains("mixture"), "{err}");
    let (code, _, err) = fluctus(&["check", "two.toml", "--set", "pair.0.density=\"summation\""], &dir);
    assert!(code == 2 && err.contains("species `b` has no SPH/SDPD pair with itself"), "{err}");
    // SPH/SDPD is one force field: no DPD pair beside it.
    let dpd_too =
        "[[pair]]\nbetween = [\"b\", \"b\"]\nmodel = \"dpd\"\na = 25.0\ngamma = 4.5\ncutoff = 1.0\n\n[integrator]";
    std::fs::write(
        dir.join("three.toml"),
        std::fs::read_to_string(dir.join("two.toml")).unwrap().replace("[integrator]", dpd_too),
    )
    .unwrap();
    let (code, _, err) = fluctus(&["check", "three.toml", "--set", "pair.0.density=\"summation\""], &dir);
    assert!(code == 2 && err.contains("pair.1.model") && err.contains("cannot be combined"), "{err}");
}

/// `check` lists the time-step limits; `run` above them only warns, and far
/// above them refuses unless `allow_large_dt`; a run that then blows up
/// stops with exit 3 and a checkpoint.
#[test]
fn sph_time_step_limits_warn_refuse_and_can_be_overridden() {
    let dir = temp_dir("cli-sph-dt");
    std::fs::write(dir.join("case.toml"), sdpd_fluid(3, 6, "", 20)).unwrap();
    let (code, out, _) = fluctus(&["check", "case.toml"], &dir);
    assert_eq!(code, 0);
    for w in ["acoustic (CFL): 0.25 h_s / c0", "viscous: 0.125 h_s² / ν", "force: 0.25 √(h_s / |a|max)"] {
        assert!(out.contains(w), "`{w}` missing from check:\n{out}");
    }
    let (code, _, err) = fluctus(&["run", "case.toml", "--set", "integrator.dt=0.05", "--out", "w"], &dir);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("above the acoustic (CFL) limit"), "no warning: {err}");
    let (code, _, err) = fluctus(
        &["run", "case.toml", "--set", "integrator.dt=2.0", "--set", "pair.0.allow_large_dt=true", "--out", "u"],
        &dir,
    );
    assert_eq!(code, 3, "{err}");
    assert!(dir.join("u/checkpoint.bin").is_file());
    let summary = std::fs::read_to_string(dir.join("u/summary.json")).unwrap();
    assert!(summary.contains("\"unstable\"") && summary.contains("unstable at step"), "{summary}");
}
