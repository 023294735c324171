//! What a hostile user tries (issue 11): a table of bad inputs and faults,
//! each with the exit code it must give and the words its message must
//! hold (the file, the key, what is allowed); every run under a timeout, so a
//! hang fails the test instead of stalling it, and no panic anywhere. Then
//! the faults that need more than one command: two runs into one folder,
//! stale results, SIGINT/SIGTERM and the restart after them, runs without
//! samples, `combine` of one run twice, `check --emit-case`.

use crate::common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Exit code, stdout, stderr and wall time of `fluctus ARGS` in `cwd`; a run
/// still going after `limit` is killed and reported as a hang (code -9).
fn fluctus_t(args: &[&str], cwd: &Path, limit: Duration) -> (i32, String, String, Duration) {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_fluctus"))
        .args(args)
        .current_dir(cwd)
        .env("FLUCTUS_MODELS", Path::new(env!("CARGO_MANIFEST_DIR")).join("models"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn fluctus");
    // Read the pipes on threads so that a chatty child cannot block.
    let mut so = child.stdout.take().expect("stdout");
    let mut se = child.stderr.take().expect("stderr");
    let ho = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut so, &mut s);
        s
    });
    let he = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut se, &mut s);
        s
    });
    let code = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st.code().unwrap_or(-1);
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break -9;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (code, ho.join().unwrap_or_default(), he.join().unwrap_or_default(), t0.elapsed())
}

fn fluctus(args: &[&str], cwd: &Path) -> (i32, String, String) {
    let (c, o, e, _) = fluctus_t(args, cwd, Duration::from_secs(60));
    (c, o, e)
}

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

[output]
thermo_every = 5
"#;

const LJ_RANDOM: &str = r#"
[system]
dimension = 3
box = [6.0, 6.0, 6.0]
kT = 1.0
seed = 3

[[particles]]
species = "a"
number_density = 3.0

[[pair]]
between = ["a", "a"]
model = "lj"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5

[integrator]
kind = "vv"
dt = 0.005
steps = 100
"#;

/// WCA with a DPD thermostat reaching further (r_c 2.5 against WCA's
/// 1.12): the thermostat's cutoff is the case's.
const WCA_WIDE_TSTAT: &str = r#"
[system]
dimension = 3
box = [6.0, 6.0, 6.0]
kT = 1.0
seed = 3

[[particles]]
species = "a"
number_density = 0.8

[[pair]]
between = ["a", "a"]
model = "wca"
epsilon = 1.0
sigma = 1.0

[[pair]]
between = ["a", "a"]
model = "dpd-tstat"
gamma = 4.5
cutoff = 2.5

[integrator]
kind = "vv"
dt = 0.005
steps = 100
"#;

/// One hostile input: the case text (None: GOOD), `--set`s, further
/// arguments, the command, the exit code, words the message must hold, and
/// words it must not (Rust type names, the other key spelling).
struct Hostile {
    what: &'static str,
    text: Option<&'static str>,
    sets: &'static [&'static str],
    args: &'static [&'static str],
    cmd: &'static str,
    code: i32,
    words: &'static [&'static str],
    not: &'static [&'static str],
}

const H: Hostile = Hostile { what: "", text: None, sets: &[], args: &[], cmd: "run", code: 2, words: &[], not: &[] };

/// Rust type names that must not reach a user.
const RUSTY: &[&str] = &["f64", "u64", "usize", "i64", "struct ", "Spec", "panicked"];

fn table() -> Vec<Hostile> {
    vec![
        // 1. Runaway particles stop with exit 3 at once (they hung).
        Hostile { what: "tiny mass", sets: &["particles.0.mass=1e-300"], code: 3, words: &["unstable at step 1"], ..H },
        Hostile { what: "a = 1e300", sets: &["pair.0.a=1e300"], code: 3, words: &["unstable at step 1"], ..H },
        Hostile { what: "kT = 1e300", sets: &["system.kT=1e300"], code: 3, words: &["unstable at step 1"], ..H },
        Hostile { what: "a = 1e10", sets: &["pair.0.a=1e10"], code: 3, words: &["unstable at step"], ..H },
        Hostile { what: "LJ filled at random", text: Some(LJ_RANDOM), code: 3, words: &["unstable at step"], ..H },
        Hostile { what: "dt 100", sets: &["integrator.dt=100"], code: 3, words: &["unstable at step 1"], ..H },
        // Each model's own cutoff reaches the box check (LJ names it as a key, WCA derives
        // it, a thermostat on WCA may reach further than the force).
        Hostile {
            what: "LJ box under two cutoffs",
            text: Some(LJ_RANDOM),
            sets: &["system.box=[4.9,6,6]"],
            words: &["`system.box`", "edge 0 is 4.9", "2 × 2.5"],
            ..H
        },
        Hostile {
            what: "thermostat box under two cutoffs",
            text: Some(WCA_WIDE_TSTAT),
            sets: &["system.box=[4.9,6,6]"],
            words: &["`system.box`", "edge 0 is 4.9", "2 × 2.5"],
            ..H
        },
        Hostile {
            what: "transverse thermostat box under two cutoffs",
            text: Some(WCA_WIDE_TSTAT),
            sets: &[
                "system.box=[4.9,6,6]",
                "pair=[{between=[\"a\",\"a\"], model=\"wca\", epsilon=1.0, sigma=1.0}, {between=[\"a\",\"a\"], model=\"dpd-ext-tstat\", gamma_parallel=4.5, gamma_perpendicular=1.0, cutoff=2.5}]",
            ],
            words: &["`system.box`", "edge 0 is 4.9", "2 × 2.5"],
            ..H
        },
        // WCA alone: its derived cutoff 2^(1/6) σ (3.37 at σ = 3) is the case's.
        Hostile {
            what: "WCA box under two cutoffs",
            text: Some(WCA_WIDE_TSTAT),
            sets: &["pair=[{between=[\"a\",\"a\"], model=\"wca\", epsilon=1.0, sigma=3.0}]"],
            words: &["`system.box`", "edge 0 is 6", "2 × 3.367"],
            ..H
        },
        // WCA's own parameters are checked (its cutoff 2^(1/6) σ is derived from them).
        Hostile {
            what: "WCA sigma 0",
            text: Some(WCA_WIDE_TSTAT),
            sets: &["pair.0.sigma=0"],
            words: &["pair.0.sigma", "must be > 0"],
            ..H
        },
        Hostile {
            what: "WCA epsilon < 0",
            text: Some(WCA_WIDE_TSTAT),
            sets: &["pair.0.epsilon=-1"],
            words: &["pair.0.epsilon", "must be ≥ 0"],
            ..H
        },
        // A huge cutoff is shown as 1e300, not as three hundred digits.
        Hostile {
            what: "cutoff 1e300",
            sets: &["pair.0.cutoff=1e300"],
            words: &["`system.box`", "2 × 1e300"],
            not: &["000000000000"],
            ..H
        },
        // 9. TOML errors with line and column, duplicate keys named.
        Hostile {
            what: "syntax error",
            text: Some("[system]\ndimension = 3\nbox = [5.0, 5.0\nkT = 1.0\n"),
            code: 2,
            words: &["case.toml", "line 4", "column"],
            ..H
        },
        Hostile {
            what: "duplicate key",
            text: Some("[system]\ndimension = 3\ndimension = 2\n"),
            words: &["case.toml", "line 3", "duplicate key", "dimension"],
            ..H
        },
        Hostile {
            what: "duplicate table",
            text: Some("[system]\ndimension = 3\n[system]\nkT = 1.0\n"),
            words: &["case.toml", "line 3", "system"],
            ..H
        },
        Hostile {
            what: "string for a float",
            sets: &["integrator.dt=\"fast\""],
            words: &["case.toml", "`integrator.dt`", "a number"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "negative seed",
            sets: &["system.seed=-3"],
            words: &["`system.seed`", "whole number"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "fractional count",
            sets: &["particles.0.count=1.5", "particles.0.number_density=false"],
            words: &["particles.0"],
            not: &["particles[0]", "f64", "u64", "panicked"],
            ..H
        },
        Hostile { what: "system not a table", sets: &["system=3"], words: &["`system`", "a table"], not: RUSTY, ..H },
        Hostile {
            what: "unknown integrator",
            sets: &["integrator.kind=rk4"],
            words: &[
                "integrator.kind",
                "unknown integrator `rk4`: allowed are vv, gw-vv, shardlow, pair-ou, strang, baoab",
            ],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "unknown key",
            sets: &["integrator.dtt=0.1"],
            words: &["integrator.dtt", "expected one of"],
            not: RUSTY,
            ..H
        },
        // 10. Nonsense that was accepted.
        Hostile { what: "dt 1e-300", sets: &["integrator.dt=1e-300"], words: &["`integrator.dt`", "below"], ..H },
        Hostile { what: "empty species", sets: &["particles.0.species=\"\""], words: &["particles.0.species"], ..H },
        Hostile {
            what: "blank species",
            sets: &["particles.0.species=\"  \""],
            words: &["particles.0.species", "must be a name"],
            ..H
        },
        Hostile {
            what: "model path upwards",
            sets: &["pair.0.model=\"../models/groot-warren\""],
            words: &["`pair.0.model`", "not a model name"],
            ..H
        },
        Hostile {
            what: "model absolute path",
            sets: &["pair.0.model=\"/etc/passwd\""],
            words: &["`pair.0.model`", "not a model name"],
            ..H
        },
        Hostile {
            what: "kind and model disagree",
            sets: &["pair.0.kind=\"lj\""],
            words: &["pair.0.kind", "another name of `model`"],
            ..H
        },
        Hostile { what: "threads 0", args: &["--threads", "0"], words: &["--threads", "≥ 1"], ..H },
        Hostile {
            what: "threads 100000",
            args: &["--threads", "100000"],
            code: 0,
            words: &["--threads 100000", "running with"],
            ..H
        },
        // Further values out of range.
        Hostile { what: "kT nan", sets: &["system.kT=nan"], words: &["`system.kT`"], ..H },
        Hostile { what: "infinite edge", sets: &["system.box=[inf,5,5]"], words: &["`system.box`"], ..H },
        Hostile { what: "two edges in 3-D", sets: &["system.box=[5,5]"], words: &["`system.box`", "3 edge"], ..H },
        Hostile {
            what: "negative steps",
            sets: &["integrator.steps=-1"],
            words: &["`integrator.steps`"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "equilibration past steps",
            sets: &["integrator.equilibration=30"],
            words: &["`integrator.equilibration`", "≤ steps"],
            ..H
        },
        Hostile {
            what: "one particle",
            sets: &["particles.0.count=1", "particles.0.number_density=false"],
            words: &["particles.0"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "unknown species in a pair",
            sets: &["pair.0.between=[\"fluid\",\"water\"]"],
            words: &["`pair.0.between`", "unknown species `water`"],
            ..H
        },
        Hostile { what: "negative skin", sets: &["neighbour.skin=-1"], words: &["`neighbour.skin`"], ..H },
        Hostile {
            what: "a species defined twice",
            sets: &[
                "particles=[{species=\"fluid\", mass=1.0, number_density=3.0}, {species=\"fluid\", mass=2.0, count=10}]",
            ],
            words: &["`particles.1.species`", "species `fluid` is defined twice"],
            ..H
        },
        Hostile {
            what: "the same force part twice for one species pair",
            sets: &[
                "pair=[{between=[\"fluid\",\"fluid\"], model=\"groot-warren\"}, {between=[\"fluid\",\"fluid\"], model=\"dpd-tstat\", gamma=1.0, cutoff=1.0}]",
            ],
            words: &["`pair.1.model`", "already has this force part from pair.0"],
            ..H
        },
        Hostile {
            what: "count and number_density",
            sets: &["particles.0.count=100"],
            words: &["`particles.0.number_density`", "exactly one of number_density, count, lattice"],
            ..H
        },
        Hostile {
            what: "thermo_every a word",
            sets: &["output.thermo_every=\"often\""],
            words: &["`output.thermo_every`", "whole number"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "unknown observable",
            sets: &["observe=[{kind=\"entropy\"}]"],
            words: &["observe.0", "unknown observable `entropy`", "viscosity"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "window longer than a segment",
            sets: &["observe=[{kind=\"vacf\", window=50.0}]"],
            words: &["`observe.0.window`", "more than half a segment"],
            ..H
        },
        Hostile { what: "--set without =", args: &["--set", "nonsense"], words: &["--set", "PATH=VALUE"], ..H },
        Hostile { what: "--set index out of range", sets: &["pair.9.a=1"], words: &["out of range"], ..H },
        Hostile {
            what: "empty file",
            text: Some(""),
            words: &["case.toml", "missing field `system`"],
            not: RUSTY,
            ..H
        },
        Hostile {
            what: "binary garbage",
            text: Some("\u{0}\u{1}\u{2}\u{fffd}\u{7f}[[[\u{0}"),
            words: &["case.toml", "(syntax)"],
            ..H
        },
        Hostile {
            what: "kind as the pair key",
            text: Some(
                "[system]\ndimension = 3\nbox = [5.0, 5.0, 5.0]\nkT = 1.0\nseed = 1\n[[particles]]\nspecies = \"f\"\nnumber_density = 3.0\n\
                 [[pair]]\nbetween = [\"f\", \"f\"]\nkind = \"dpd\"\na = 25.0\ngamma = 4.5\ncutoff = 1.0\n\
                 [integrator]\nkind = \"vv\"\ndt = 0.04\nsteps = 5\n",
            ),
            cmd: "check",
            code: 0,
            ..H
        },
        Hostile { what: "check a bad case", cmd: "check", sets: &["pair.0.gamma=-1"], words: &["`pair.0.gamma`"], ..H },
        // 12. A case far larger than the machine is refused before it allocates.
        Hostile {
            what: "a billion particles",
            sets: &["system.box=[1000,1000,1000]", "particles.0.number_density=1.0"],
            words: &["case.toml", "`particles`", "the run needs", "MB available"],
            ..H
        },
        Hostile {
            what: "check prints the memory",
            cmd: "check",
            code: 0,
            words: &["memory: ≈", "MB peak", "particles", "neighbour list", "available"],
            ..H
        },
    ]
}

#[test]
fn hostile_inputs_exit_with_their_code_and_name_the_key_without_hanging() {
    let dir = temp_dir("hostile-table");
    let mut failures = Vec::new();
    let mut slowest = (Duration::ZERO, "");
    let cases = table();
    for h in &cases {
        std::fs::write(dir.join("case.toml"), h.text.unwrap_or(GOOD)).unwrap();
        let mut args = vec![h.cmd, "case.toml"];
        for s in h.sets {
            args.extend(["--set", s]);
        }
        args.extend(h.args);
        if h.cmd == "run" {
            args.extend(["--out", "o"]);
        }
        let (code, out, err, t) = fluctus_t(&args, &dir, Duration::from_secs(30));
        let text = format!("{out}{err}");
        let mut why = Vec::new();
        if code == -9 {
            why.push("hung (killed after 30 s)".to_string());
        } else if code != h.code {
            why.push(format!("exit {code}, expected {}", h.code));
        }
        for w in h.words {
            if !text.contains(w) {
                why.push(format!("message lacks {w:?}"));
            }
        }
        for w in h.not.iter().chain(&["panicked"]) {
            if text.contains(w) {
                why.push(format!("message holds {w:?}"));
            }
        }
        if !why.is_empty() {
            failures.push(format!("{}: {} — {}", h.what, why.join("; "), text.trim()));
        }
        if t > slowest.0 {
            slowest = (t, h.what);
        }
    }
    eprintln!("{} hostile inputs; slowest {:?} ({})", cases.len(), slowest.0, slowest.1);
    assert!(failures.is_empty(), "{} of {} failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// A finished run of GOOD into `dir/name` (returns the folder).
fn good_run(dir: &Path, name: &str, sets: &[&str]) -> PathBuf {
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    let mut args = vec!["run", "case.toml", "--out", name];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (code, _, err) = fluctus(&args, dir);
    assert_eq!(code, 0, "{err}");
    dir.join(name)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn bad_checkpoints_are_refused_by_name() {
    let dir = temp_dir("hostile-checkpoints");
    let o = good_run(&dir, "o", &[]);
    let ck = std::fs::read(o.join("checkpoint.bin")).unwrap();
    let write = |name: &str, b: &[u8]| {
        std::fs::write(dir.join(name), b).unwrap();
        name.to_string()
    };
    let mut flipped = ck.clone();
    flipped[ck.len() / 2] ^= 0x10;
    let mut flipped_header = ck.clone();
    flipped_header[20] ^= 0x01;
    let two_species = GOOD.replace(
        "[[pair]]",
        "[[particles]]\nspecies = \"other\"\ncount = 10\n\n[[pair]]\nbetween = [\"other\", \"fluid\"]\nmodel = \"groot-warren\"\n\n[[pair]]",
    );
    std::fs::write(dir.join("two.toml"), two_species).unwrap();
    std::fs::create_dir_all(dir.join("adir")).unwrap();
    let rows: Vec<(String, &str, Vec<&str>, Vec<&str>)> = vec![
        (write("flipped.bin", &flipped), "case.toml", vec!["integrator.steps=40"], vec!["checksum mismatch"]),
        (write("flipped-header.bin", &flipped_header), "case.toml", vec!["integrator.steps=40"], vec!["checksum"]),
        (write("truncated.bin", &ck[..ck.len() - 7]), "case.toml", vec!["integrator.steps=40"], vec!["checksum"]),
        (write("empty.bin", b""), "case.toml", vec!["integrator.steps=40"], vec!["too short"]),
        (
            write("garbage.bin", format!("FLUCTCK2{}", "and then nonsense ".repeat(4)).as_bytes()),
            "case.toml",
            vec!["integrator.steps=40"],
            vec!["checksum"],
        ),
        (write("short.bin", b"FLUCTCK2 and then"), "case.toml", vec!["integrator.steps=40"], vec!["too short"]),
        ("missing.bin".into(), "case.toml", vec!["integrator.steps=40"], vec!["cannot read"]),
        ("adir".into(), "case.toml", vec!["integrator.steps=40"], vec!["cannot read"]),
        // 6. Fewer steps than the checkpoint holds, or as many: nothing to run.
        ("o/checkpoint.bin".into(), "case.toml", vec!["integrator.steps=10"], vec!["at step 20", "nothing to run"]),
        ("o/checkpoint.bin".into(), "case.toml", vec![], vec!["at step 20", "nothing to run"]),
        // 10. A checkpoint of one species does not restart a two-species case.
        ("o/checkpoint.bin".into(), "two.toml", vec!["integrator.steps=40"], vec!["particles"]),
        ("o/checkpoint.bin".into(), "case.toml", vec!["integrator.steps=40", "system.box=[6,6,6]"], vec!["particles"]),
        (
            "o/checkpoint.bin".into(),
            "case.toml",
            vec!["integrator.steps=40", "particles.0.species=\"water\"", "pair.0.between=[\"water\",\"water\"]"],
            vec!["species", "fluid", "water"],
        ),
        ("o/checkpoint.bin".into(), "case.toml", vec!["integrator.steps=40", "particles.0.mass=2"], vec!["mass"]),
    ];
    for (ck, case, sets, words) in rows {
        let mut args = vec!["run", case, "--restart", &ck, "--out", "r"];
        for s in &sets {
            args.extend(["--set", s]);
        }
        let (code, _, err) = fluctus(&args, &dir);
        assert_eq!(code, 2, "{ck} {sets:?}: {err}");
        assert!(err.contains(ck.as_str()), "{ck}: message does not name the file: {err}");
        for w in words {
            assert!(err.contains(w), "{ck} {sets:?}: no {w:?} in {err}");
        }
    }
    // The refusals wrote nothing into the folder of the run they refused.
    assert_eq!(summary(&o)["status"], "ok");
}

#[test]
fn one_run_per_folder_and_stale_results_moved_aside() {
    let dir = temp_dir("hostile-folder");
    std::fs::write(dir.join("case.toml"), GOOD).unwrap();
    // A long run holds the folder; a second run into it is refused.
    let mut long = Command::new(env!("CARGO_BIN_EXE_fluctus"))
        .args(["run", "case.toml", "--out", "o", "--threads", "1", "--set", "integrator.steps=200000"])
        .current_dir(&dir)
        .env("FLUCTUS_MODELS", Path::new(env!("CARGO_MANIFEST_DIR")).join("models"))
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !dir.join("o/thermo.csv").exists() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let (code, _, err) = fluctus(&["run", "case.toml", "--out", "o"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("in use by another fluctus run") && err.contains(&format!("pid {}", long.id())), "{err}");
    // kill -9 of the owner releases the folder: the next run takes it over.
    long.kill().unwrap();
    long.wait().unwrap();
    let first = good_run(&dir, "o", &["system.seed=5"]);
    assert!(first.join("previous-1/thermo.csv").is_file(), "the killed run's thermo.csv was not kept");
    let digest5 = summary(&first)["state_digest"].clone();
    // A fresh run under another seed moves the finished run aside, whole.
    good_run(&dir, "o", &["system.seed=6"]);
    let prev = dir.join("o/previous-2");
    for f in ["summary.json", "thermo.csv", "checkpoint.bin"] {
        assert!(prev.join(f).is_file(), "previous-2/{f} missing");
    }
    assert_eq!(summary(&prev)["state_digest"], digest5);
    let now = summary(&dir.join("o"));
    assert_eq!(now["seed"], 6);
    assert_ne!(now["state_digest"], digest5);
    // No temporary file is left behind.
    let tmp: Vec<_> = std::fs::read_dir(dir.join("o"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(tmp.is_empty(), "{tmp:?}");
    // --out naming a file is bad input.
    std::fs::write(dir.join("afile"), "x").unwrap();
    let (code, _, err) = fluctus(&["run", "case.toml", "--out", "afile"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("afile") && err.contains("--out"), "{err}");
}

/// Sends `sig` to a run at a random moment, then restarts it: the
/// continuation ends on the uninterrupted run's digest.
fn interrupt_and_restart(sig: &str, expect: i32, seed: u64) {
    let dir = temp_dir(&format!("hostile-{sig}"));
    let full = good_run(&dir, "full", &["integrator.steps=20000", "output.trajectory_every=1000"]);
    let want = summary(&full)["state_digest"].clone();
    // A pseudo-random delay from the seed (fixed, so a failure reproduces).
    let delay = Duration::from_millis(150 + (seed * 2654435761 % 900));
    let child = Command::new(env!("CARGO_BIN_EXE_fluctus"))
        .args([
            "run",
            "case.toml",
            "--out",
            "cut",
            "--threads",
            "1",
            "--set",
            "integrator.steps=20000",
            "--set",
            "output.trajectory_every=1000",
        ])
        .current_dir(&dir)
        .env("FLUCTUS_MODELS", Path::new(env!("CARGO_MANIFEST_DIR")).join("models"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The handlers are installed before the run creates thermo.csv.
    let t0 = Instant::now();
    while !dir.join("cut/thermo.csv").exists() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(delay);
    let pid = child.id().to_string();
    Command::new("kill").args([&format!("-{sig}"), &pid]).status().unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code().unwrap_or(-1);
    let s = summary(&dir.join("cut"));
    if code == 0 {
        // The signal came after the last step: nothing to interrupt.
        assert_eq!(s["state_digest"], want);
        return;
    }
    assert_eq!(code, expect, "{err}");
    assert_eq!(s["status"], "interrupted", "{s}");
    let step = s["steps"].as_u64().unwrap();
    assert!(s["message"].as_str().unwrap().contains(&format!("after step {step}")), "{s}");
    assert!(dir.join("cut/checkpoint.bin").is_file() && dir.join("cut/trajectory.h5").is_file());
    let (code, _, err) = fluctus(
        &[
            "run",
            "case.toml",
            "--out",
            "cut",
            "--restart",
            "cut/checkpoint.bin",
            "--set",
            "integrator.steps=20000",
            "--set",
            "output.trajectory_every=1000",
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains(&format!("restarting from step {step}")), "the restart step is not logged: {err}");
    let s = summary(&dir.join("cut"));
    assert_eq!(s["state_digest"], want, "interrupted at step {step} and restarted");
    assert_eq!(s["restarted_from_step"], step);
    // thermo.csv holds the uninterrupted run's rows.
    assert_eq!(
        std::fs::read_to_string(dir.join("cut/thermo.csv")).unwrap(),
        std::fs::read_to_string(full.join("thermo.csv")).unwrap()
    );
}

#[test]
fn sigint_then_restart_gives_the_uninterrupted_digest() {
    interrupt_and_restart("INT", 130, 1);
}

#[test]
fn sigterm_then_restart_gives_the_uninterrupted_digest() {
    interrupt_and_restart("TERM", 143, 2);
}

#[test]
fn no_samples_give_null_means_not_zero() {
    let dir = temp_dir("hostile-nosamples");
    for (name, sets) in [
        ("zero-steps", vec!["integrator.steps=0"]),
        ("all-equilibration", vec!["integrator.equilibration=20"]),
        ("blow-up", vec!["pair.0.a=1e300"]),
    ] {
        std::fs::write(dir.join("case.toml"), GOOD).unwrap();
        let mut args = vec!["run", "case.toml", "--out", name];
        for s in &sets {
            args.extend(["--set", s]);
        }
        let (code, out, err) = fluctus(&args, &dir);
        assert!(code == 0 || code == 3, "{name}: {err}");
        let s = summary(&dir.join(name));
        for q in ["temperature", "pressure"] {
            let e = &s["observables"][q];
            assert_eq!(e["samples"], 0, "{name}: {e}");
            assert!(e["mean"].is_null() && e["stderr"].is_null(), "{name}: {q} = {e}");
        }
        if code == 0 {
            assert!(out.contains("(no samples)"), "{out}");
        }
    }
}

#[test]
fn combine_refuses_one_run_twice_and_names_a_missing_folder() {
    let dir = temp_dir("hostile-combine");
    let text =
        GOOD.replace("steps = 20", "steps = 400") + "\n[[observe]]\nkind = \"vacf\"\nwindow = 0.8\nsegments = 4\n";
    std::fs::write(dir.join("v.toml"), text).unwrap();
    for (o, seed) in [("a", "1"), ("b", "2")] {
        let (code, _, err) = fluctus(&["run", "v.toml", "--out", o, "--set", &format!("system.seed={seed}")], &dir);
        assert_eq!(code, 0, "{err}");
    }
    copy_dir(&dir.join("a"), &dir.join("a-copy"));
    let (code, _, err) = fluctus(&["combine", "a", "b", "--out", "c"], &dir);
    assert_eq!(code, 0, "{err}");
    for (args, words) in [
        (vec!["combine", "a", "a"], vec!["`RUN_DIR`", "same folder"]),
        (vec!["combine", "a", "./a/"], vec!["same folder"]),
        (vec!["combine", "a", "a-copy"], vec!["a-copy", "same state_digest"]),
        (vec!["combine", "a", "nowhere"], vec!["nowhere", "no such folder"]),
        (vec!["combine", "a", "b", "c"], vec!["c", "output of `fluctus combine`"]),
        (vec!["combine", "a", "b", "--out", "b"], vec!["--out", "run folder"]),
    ] {
        let (code, _, err) = fluctus(&args, &dir);
        assert_eq!(code, 2, "{args:?}: {err}");
        for w in words {
            assert!(err.contains(w), "{args:?}: no {w:?} in {err}");
        }
    }
    // Without the summary, a copy is still found by its series.
    std::fs::remove_file(dir.join("a-copy/summary.json")).unwrap();
    let (code, _, err) = fluctus(&["combine", "a", "a-copy"], &dir);
    assert!(code == 2 && err.contains("same vacf.csv"), "{err}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Defect 8: `check --emit-case` prints a case that `check` accepts and that runs
/// the same trajectory: for every shipped case, the digests after a few
/// steps agree bit for bit.
#[test]
fn emitted_cases_check_again_and_run_the_same_bits() {
    let dir = temp_dir("hostile-emit");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    for e in std::fs::read_dir(root.join("cases")).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let p = p.to_string_lossy().into_owned();
        let (code, emitted, err) = fluctus(&["check", &p, "--emit-case"], &dir);
        assert_eq!(code, 0, "{p}: {err}");
        assert!(!emitted.contains("kind = \"dpd\"") && !emitted.contains("# derived"), "{emitted}");
        let again = dir.join(format!("emitted-{n}.toml"));
        std::fs::write(&again, &emitted).unwrap();
        let (code, twice, err) = fluctus(&["check", again.to_str().unwrap(), "--emit-case"], &dir);
        assert_eq!(code, 0, "{p} emitted: {err}\n{emitted}");
        let body = |t: &str| t.lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n");
        assert_eq!(body(&twice), body(&emitted), "{p}: emitting the emitted case changed it");
        // The whole `check` output is a case file too (derived lines are comments).
        let (_, full, _) = fluctus(&["check", &p], &dir);
        assert!(toml::from_str::<toml::Table>(&full).is_ok(), "{p}: check output is not TOML:\n{full}");
        let sets =
            ["integrator.steps=3".to_string(), "integrator.equilibration=0".to_string(), "observe=[]".to_string()];
        let digest = |path: &Path| {
            let rc = fluctus::case::load(path, &sets).unwrap();
            let mut e = fluctus::setup::build_engine(&rc, None).unwrap();
            for _ in 0..3 {
                e.advance().unwrap();
            }
            e.state_digest()
        };
        assert_eq!(digest(Path::new(&p)), digest(&again), "{p}: the emitted case runs other bits");
        n += 1;
    }
    assert!(n >= 6, "{n} shipped cases");
}

/// The step guard: a particle that would move farther than the cutoff in
/// one step stops the step with its tag, the distance and the limit, and
/// the state stays at the last good step; just inside the limit the step
/// is taken. Three atoms far apart at kT = 0 (no force), one at
/// v_x = 1.5/Δt (a 1.5 step against the cutoff 1), then 0.99/Δt.
#[test]
fn a_step_longer_than_the_cutoff_is_refused_naming_the_particle() {
    use fluctus::integrate::Instability;
    let dir = temp_dir("step-guard");
    let data = |vx: f64| {
        format!(
            "guard\n\n3 atoms\n1 atom types\n\n0 6 xlo xhi\n0 6 ylo yhi\n0 6 zlo zhi\n\nMasses\n\n1 1.0\n\n\
             Atoms # atomic\n\n1 1 0.5 0.5 0.5\n2 1 2.5 2.5 2.5\n3 1 4.5 4.5 4.5\n\n\
             Velocities\n\n1 0 0 0\n2 {vx:?} 0 0\n3 0 0 0\n"
        )
    };
    let text = standard_fluid(6.0, 0.01, 1, 0, 1)
        .replace("kT = 1.0", "kT = 0.0")
        .replace("mass = 1.0\nnumber_density = 3.0", "from = \"start.data\"");
    for (vx, refused) in [(150.0, true), (99.0, false)] {
        std::fs::write(dir.join("start.data"), data(vx)).unwrap();
        let case = case_from(&dir, &text, &[]);
        let mut e = fluctus::setup::build_engine(&case, None).expect("engine");
        let fast = (0..3).find(|&t| e.frame().velocities[3 * t] != 0.0).expect("the fast atom");
        match (e.advance(), refused) {
            (Err(Instability::Displacement { tag, distance, limit }), true) => {
                assert_eq!(tag as usize, fast);
                assert!((distance - 1.5).abs() < 1e-12 && limit == 1.0, "{distance} {limit}");
                assert_eq!(e.step(), 0, "the state left the last good step");
                assert_eq!(e.frame().positions[3 * fast], 2.5);
            }
            (Ok(()), false) => assert!((e.frame().positions[3 * fast] - 3.49).abs() < 1e-12),
            (r, _) => panic!("v_x = {vx}: {r:?}"),
        }
    }
}
