//! Property test of the two readers a user feeds (issue 11): random
//! mutations of the shipped cases and of a checkpoint. Each input must be
//! accepted or refused as bad input (exit code 2) — no panic, no hang — and an
//! accepted one must run a few steps to a clean end (ok, or exit 3 for an
//! unstable run).
//!
//! `FLUCTUS_FUZZ_INPUTS` sets the number of inputs of each reader (default
//! 1 200 + 1 200 = 2 400 in CI); the README gives the figures of a longer run
//! (`FLUCTUS_FUZZ_INPUTS=60000 cargo test --release --test suite -- fuzz:: --nocapture`).

use crate::common::*;
use fluctus::Error;
use fluctus::case::{self, ResolvedCase};
use fluctus::checkpoint::Checkpoint;
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn inputs() -> usize {
    std::env::var("FLUCTUS_FUZZ_INPUTS").ok().and_then(|s| s.parse().ok()).unwrap_or(1200)
}

/// Values a hostile user types.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "3",
    "0.5",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "1e20",
    "4294967296",
    "18446744073709551615",
    "99999999999999999999",
    "1.7976931348623157e308",
    "5e-324",
    "7",
    "0x10",
    "1_000",
    "\"3\"",
    "[]",
    "[1, 2]",
    "{}",
    "true",
];
const STRINGS: &[&str] = &[
    "\"\"",
    "\" \"",
    "\"../models/groot-warren\"",
    "\"/etc/passwd\"",
    "\"dpd\"",
    "\"lj\"",
    "\"sph\"",
    "\"sdpd\"",
    "\"wca\"",
    "\"dpd-tstat\"",
    "\"nonsense\"",
    "\"vv\"",
    "\"gw-vv\"",
    "\"sc\"",
    "\"summation\"",
    "\"continuity\"",
    "\"morris\"",
    "\"central\"",
    "\"ideal\"",
    "\"uniform\"",
    "\"taylor-green\"",
    "\"fluid\"",
    "\"\\u0000\"",
    "1",
];
const LINES: &[&str] = &[
    "steps = 1000000000",
    "[[observe]]\nkind = \"rdf\"",
    "[[observe]]\nkind = \"vacf\"\nwindow = 1.0",
    "[[observe]]\nkind = \"viscosity\"\nwindow = 0.1",
    "[[observe]]\nkind = \"velocity-distribution\"\nevery = 1",
    "[neighbour]\nskin = 5.0",
    "count = 4294967296",
    "[[particles]]\nspecies = \"other\"\ncount = 5",
    "[[pair]]\nbetween = [\"fluid\", \"fluid\"]\nmodel = \"dpd-tstat\"\ngamma = 1.0\ncutoff = 1.0",
    "[output]\ntrajectory_every = 1",
    "kind = \"dpd\"",
    "lambda = 2.0",
    "[system]",
    "x = ",
    "[[",
    "dimension = 2",
];

/// One to three random edits of `text`.
fn mutate_case(text: &str, rng: &mut impl Rng) -> Vec<u8> {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..rng.random_range(1..=3) {
        if lines.is_empty() {
            break;
        }
        let i = rng.random_range(0..lines.len());
        match rng.random_range(0..8) {
            // A value replaced.
            0..=2 => {
                if let Some((k, _)) = lines[i].split_once('=') {
                    let pool = if rng.random_range(0..2) == 0 { NUMBERS } else { STRINGS };
                    lines[i] = format!("{k}= {}", pool[rng.random_range(0..pool.len())]);
                }
            }
            3 => {
                lines.remove(i);
            }
            4 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            5 => {
                let j = rng.random_range(0..lines.len());
                lines.swap(i, j);
            }
            6 => lines.insert(i, LINES[rng.random_range(0..LINES.len())].to_string()),
            _ => {
                // A byte changed or the text cut short.
                let mut b = lines.join("\n").into_bytes();
                if !b.is_empty() {
                    let k = rng.random_range(0..b.len());
                    if rng.random_range(0..2) == 0 {
                        b[k] = rng.random();
                    } else {
                        b.truncate(k);
                    }
                }
                return b;
            }
        }
    }
    lines.join("\n").into_bytes()
}

/// What happened to one input.
#[derive(Debug, PartialEq)]
enum Outcome {
    Refused,
    Ran,
    Unstable,
    /// Anything else: a panic, or an error that is not bad input.
    Wrong(String),
}

/// Runs `f` on a worker thread; a panic or a run past `limit` is a failure
/// (a hung worker is left behind, and the test fails at once).
fn guarded(limit: Duration, f: impl FnOnce() -> Outcome + Send + 'static) -> Outcome {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(limit) {
        Ok(Ok(o)) => o,
        Ok(Err(p)) => {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            Outcome::Wrong(format!("panic: {}", msg.unwrap_or_default()))
        }
        Err(_) => Outcome::Wrong(format!("hang: no answer after {limit:?}")),
    }
}

fn classify(r: fluctus::Result<fluctus::io::summary::Summary>) -> Outcome {
    match r {
        Ok(_) => Outcome::Ran,
        Err(Error::Unstable { .. }) => Outcome::Unstable,
        Err(e) if e.exit_code() == 2 => Outcome::Refused,
        Err(e) => Outcome::Wrong(format!("exit {}: {e}", e.exit_code())),
    }
}

/// An accepted case, run for a few steps (its own length would be too long
/// for thousands of inputs), if it is small enough for a test.
fn run_briefly(path: &Path, out: &Path) -> Outcome {
    let sets: Vec<String> =
        ["integrator.steps=3", "integrator.equilibration=0", "observe=[]"].iter().map(|s| s.to_string()).collect();
    let rc: ResolvedCase = match case::load(path, &sets) {
        Ok(rc) => rc,
        Err(e) if e.exit_code() == 2 => return Outcome::Refused,
        Err(e) => return Outcome::Wrong(format!("load: exit {}: {e}", e.exit_code())),
    };
    if rc.particle_count() > 6000 {
        return Outcome::Ran;
    }
    classify(run_on(&rc, out, 1, None))
}

#[derive(Default, Debug)]
struct Tally {
    refused: usize,
    ran: usize,
    unstable: usize,
    wrong: Vec<String>,
}

impl Tally {
    fn add(&mut self, o: Outcome, what: impl FnOnce() -> String) {
        match o {
            Outcome::Refused => self.refused += 1,
            Outcome::Ran => self.ran += 1,
            Outcome::Unstable => self.unstable += 1,
            Outcome::Wrong(w) => self.wrong.push(format!("{}: {w}", what())),
        }
    }
    fn total(&self) -> usize {
        self.refused + self.ran + self.unstable + self.wrong.len()
    }
}

#[test]
fn mutated_cases_are_run_or_refused_as_bad_input() {
    let dir = temp_dir("fuzz-cases");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut shipped: Vec<(String, String)> = std::fs::read_dir(root.join("cases"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| (p.display().to_string(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    shipped.sort();
    // The model files are mutated too, read through a case that names them.
    let models = std::fs::read_to_string(root.join("models/groot-warren.toml")).unwrap();
    let t0 = Instant::now();
    let mut tally = Tally::default();
    let mut slowest = Duration::ZERO;
    for k in 0..inputs() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xC45E_0000 + k as u64);
        let sub = dir.join(format!("{}", k % 64));
        std::fs::create_dir_all(sub.join("models")).unwrap();
        let (name, text) = &shipped[k % shipped.len()];
        let case_path: PathBuf = sub.join("case.toml");
        if k % 10 == 9 {
            // A mutated model file under a good case.
            std::fs::write(sub.join("models/mutant.toml"), mutate_case(&models, &mut rng)).unwrap();
            let good = std::fs::read_to_string(root.join("cases/dpd-equilibrium.toml")).unwrap();
            std::fs::write(&case_path, good.replace("\"groot-warren\"", "\"mutant\"")).unwrap();
        } else {
            let _ = std::fs::remove_file(sub.join("models/mutant.toml"));
            std::fs::write(&case_path, mutate_case(text, &mut rng)).unwrap();
        }
        let t = Instant::now();
        let (p, out) = (case_path.clone(), sub.join("out"));
        let _ = std::fs::remove_dir_all(&out);
        let o = guarded(Duration::from_secs(60), move || match case::load(&p, &[]) {
            Ok(_) => run_briefly(&p, &out),
            Err(e) if e.exit_code() == 2 => Outcome::Refused,
            Err(e) => Outcome::Wrong(format!("exit {}: {e}", e.exit_code())),
        });
        slowest = slowest.max(t.elapsed());
        let hung = matches!(&o, Outcome::Wrong(w) if w.starts_with("hang"));
        tally.add(o, || {
            format!("input {k} (from {name}): {}", String::from_utf8_lossy(&std::fs::read(&case_path).unwrap()))
        });
        if hung {
            break;
        }
    }
    eprintln!(
        "case reader: {} inputs in {:.1} s (slowest {:?}): {} refused (exit 2), {} ran, {} unstable, {} wrong",
        tally.total(),
        t0.elapsed().as_secs_f64(),
        slowest,
        tally.refused,
        tally.ran,
        tally.unstable,
        tally.wrong.len()
    );
    assert!(
        tally.wrong.is_empty(),
        "{} wrong:\n{}",
        tally.wrong.len(),
        tally.wrong[..tally.wrong.len().min(5)].join("\n---\n")
    );
    assert!(tally.refused > 0 && tally.ran > 0, "the mutations never refuse or never pass: {tally:?}");
}

/// Re-seals a mutated checkpoint body with a valid checksum, so that the
/// parser behind the checksum is exercised too.
fn reseal(b: &mut [u8]) {
    use sha2::{Digest, Sha256};
    if b.len() < 40 {
        return;
    }
    let n = b.len() - 32;
    let sum = Sha256::digest(&b[..n]);
    b[n..].copy_from_slice(&sum);
}

#[test]
fn mutated_checkpoints_are_restarted_or_refused_as_bad_input() {
    let dir = temp_dir("fuzz-checkpoints");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // A small DPD fluid and a small SDPD fluid (with field state), each with
    // observables, checkpointed after a few steps.
    let dpd = standard_fluid(4.0, 0.02, 10, 0, 5)
        .replace("[output]", "[[observe]]\nkind = \"vacf\"\nwindow = 0.04\nsegments = 1\nevery = 1\n\n[output]");
    let sdpd = sdpd_fluid(2, 12, "", 10);
    let mut sources = Vec::new();
    for (name, text) in [("dpd", dpd), ("sdpd", sdpd)] {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::copy(root.join("models/sdpd-water.toml"), d.join("sdpd-water.toml")).unwrap();
        let p = d.join("case.toml");
        std::fs::write(&p, &text).unwrap();
        let sets = vec!["integrator.steps=5".to_string(), "integrator.equilibration=0".to_string()];
        let rc = case::load(&p, &sets).unwrap_or_else(|e| panic!("{name}: {e}"));
        run_on(&rc, &d.join("first"), 1, None).unwrap();
        let bytes = std::fs::read(d.join("first/checkpoint.bin")).unwrap();
        let longer =
            case::load(&p, &["integrator.steps=8".to_string(), "integrator.equilibration=0".to_string()]).unwrap();
        sources.push((name, bytes, longer));
    }
    let t0 = Instant::now();
    let mut tally = Tally::default();
    let (mut sealed, mut parsed) = (0, 0);
    for k in 0..inputs() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xC4EC_0000 + k as u64);
        let (name, good, rc) = &sources[k % sources.len()];
        let mut b = good.clone();
        for _ in 0..rng.random_range(1..=4) {
            let i = rng.random_range(0..b.len());
            match rng.random_range(0..10) {
                0..=4 => b[i] ^= 1 << rng.random_range(0..8),
                5 => b[i] = rng.random(),
                6 => b.truncate(i),
                7 => b.splice(i..i, (0..rng.random_range(1..16)).map(|_| rng.random::<u8>())).for_each(drop),
                // An 8-byte word (a count, an f64) set to an extreme.
                _ => {
                    let w = [0u64, u64::MAX, 1 << 62, f64::NAN.to_bits(), f64::INFINITY.to_bits(), 1e300f64.to_bits()]
                        [rng.random_range(0..6)];
                    let i = i.min(b.len().saturating_sub(8));
                    if b.len() >= 8 {
                        b[i..i + 8].copy_from_slice(&w.to_le_bytes());
                    }
                }
            }
            if b.is_empty() {
                break;
            }
        }
        // Two in three are re-sealed, so that they reach the parser.
        if k % 3 != 0 {
            reseal(&mut b);
            sealed += 1;
        }
        let path = dir.join(format!("ck-{}.bin", k % 16));
        std::fs::write(&path, &b).unwrap();
        if Checkpoint::read(&path).is_ok() {
            parsed += 1;
        }
        let out = dir.join(format!("run-{}", k % 16));
        let _ = std::fs::remove_dir_all(&out);
        let (rc, p) = (rc.clone(), path.clone());
        let o = guarded(Duration::from_secs(60), move || classify(run_on(&rc, &out, 1, Some(p))));
        let hung = matches!(&o, Outcome::Wrong(w) if w.starts_with("hang"));
        tally.add(o, || format!("checkpoint input {k} (of {name})"));
        if hung {
            break;
        }
    }
    eprintln!(
        "checkpoint reader: {} inputs in {:.1} s ({sealed} re-sealed, {parsed} parsed): {} refused (exit 2), {} restarted, {} unstable, {} wrong",
        tally.total(),
        t0.elapsed().as_secs_f64(),
        tally.refused,
        tally.ran,
        tally.unstable,
        tally.wrong.len()
    );
    assert!(
        tally.wrong.is_empty(),
        "{} wrong:\n{}",
        tally.wrong.len(),
        tally.wrong[..tally.wrong.len().min(5)].join("\n")
    );
    assert!(tally.refused > 0, "{tally:?}");
}
