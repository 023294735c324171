//! Helpers shared by the integration tests.
#![allow(dead_code)]

use fluctus::case::{self, ResolvedCase};
use std::path::PathBuf;

/// A fresh temporary folder for one test: unique to this process and this
/// call (all tests share one binary, so a name may come twice). Removed
/// when the test passes; kept (for a look) when it fails, i.e. when the
/// guard drops during a panic.
pub fn temp_dir(name: &str) -> TempDir {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("fluctus-test-{}-{k}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    TempDir(d)
}

/// A test's folder (see [`temp_dir`]); derefs to its path.
pub struct TempDir(PathBuf);

impl std::ops::Deref for TempDir {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for TempDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Writes `text` as a case file in `dir` and resolves it with `sets`.
pub fn case_from(dir: &std::path::Path, text: &str, sets: &[&str]) -> ResolvedCase {
    let p = dir.join("case.toml");
    std::fs::write(&p, text).expect("write case");
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    case::load(&p, &sets).unwrap_or_else(|e| panic!("case: {e}"))
}

/// The standard Groot–Warren fluid, box L, with the shipped model file.
pub fn standard_fluid(l: f64, dt: f64, steps: u64, equilibration: u64, seed: u64) -> String {
    format!(
        r#"
[system]
dimension = 3
box = [{l}, {l}, {l}]
kT = 1.0
seed = {seed}

[[particles]]
species = "fluid"
mass = 1.0
number_density = 3.0

[[pair]]
between = ["fluid", "fluid"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[integrator]
kind = "vv"
dt = {dt}
steps = {steps}
equilibration = {equilibration}

[output]
thermo_every = 0
"#
    )
}

/// The `state_digest` and neighbour-list builds after the case's steps,
/// advanced by the engine alone on `threads` threads.
pub fn digest_after(case: &ResolvedCase, threads: usize) -> (String, u64) {
    with_threads(threads, || {
        let mut e = fluctus::setup::build_engine(case, None).expect("engine");
        for _ in 0..case.case.integrator.steps {
            e.advance().expect("stable");
        }
        (e.state_digest(), e.neighbour_builds())
    })
}

/// Threads for the long statistical runs. The harness already runs two
/// tests at once on these 2-core machines, so a long run on a pool of its
/// own 2 threads puts four busy threads on two cores and every parallel
/// region of a step waits for a descheduled worker. A trajectory is
/// bitwise the same for any thread count (the determinism tests), so the
/// figures these runs print do not depend on this choice, only the time.
pub const LONG_RUN_THREADS: usize = 1;

/// Runs `f` inside a rayon pool of `n` threads.
pub fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("pool").install(f)
}

/// Runs a case into `out` on `threads` threads, optionally from a checkpoint.
pub fn run_on(
    case: &ResolvedCase,
    out: &std::path::Path,
    threads: usize,
    restart: Option<PathBuf>,
) -> fluctus::Result<fluctus::io::summary::Summary> {
    with_threads(threads, || {
        fluctus::run::run(
            case,
            fluctus::run::RunOptions {
                out_dir: out.to_path_buf(),
                threads,
                restart,
                progress: &mut |_| {},
                stop: None,
            },
        )
    })
}

/// An SDPD fluid on a lattice (the LAMMPS parameters: Lucy, Tait γ = 7,
/// ρ0 = 1, c0 = 10, η = 1, h = 2.5), box L^D.
pub fn sdpd_fluid(dim: usize, l: u32, extra: &str, steps: u64) -> String {
    let edges = vec![format!("{l}.0"); dim].join(", ");
    format!(
        r#"
[system]
dimension = {dim}
box = [{edges}]
kT = 1.0
seed = 91

[[particles]]
species = "fluid"
mass = 1.0
lattice = "sc"
spacing = 1.0

[[pair]]
between = ["fluid", "fluid"]
model = "sdpd-water"
{extra}

[integrator]
kind = "gw-vv"
lambda = 1.0
dt = 0.01
steps = {steps}

[output]
thermo_every = 0
"#
    )
}

/// Runs the `fluctus` binary in `cwd` with the shipped models: (exit code,
/// stdout, stderr).
pub fn fluctus(args: &[&str], cwd: &std::path::Path) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fluctus"))
        .args(args)
        .current_dir(cwd)
        .env("FLUCTUS_MODELS", std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models"))
        .output()
        .expect("run fluctus");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The Python that checks files with the real readers (h5py, MDAnalysis):
/// `FLUCTUS_PYTHON`, else the repository's `.venv` (what `.ci/run`
/// installs). `None`, after a notice on stderr naming `what` is skipped,
/// when neither exists, unless the environment variable `CI` is set: then
/// the test fails, because CI must check the files with those readers.
pub fn python(what: &str) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FLUCTUS_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but there is no Python for {what}: set FLUCTUS_PYTHON or create {} with h5py and MDAnalysis",
        venv.display()
    );
    // Straight to the stderr stream (not eprintln!, which the test harness
    // captures), so that the skip is visible in a plain `cargo test`.
    use std::io::Write as _;
    let _ = writeln!(
        std::io::stderr(),
        "NOTICE: skipping {what}: FLUCTUS_PYTHON is unset and {} does not exist \
         (python3 -m venv .venv && .venv/bin/pip install h5py MDAnalysis)",
        venv.display()
    );
    None
}

/// A CSV file as a script reads it: the header's names, then the columns.
pub fn csv(path: &std::path::Path) -> (Vec<String>, std::collections::HashMap<String, Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: std::collections::HashMap<String, Vec<f64>> = header.iter().map(|h| (h.clone(), vec![])).collect();
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        assert_eq!(
            v.len(),
            header.len(),
            "{}: a row of {} fields under {} names",
            path.display(),
            v.len(),
            header.len()
        );
        for (h, x) in header.iter().zip(v) {
            cols.get_mut(h).unwrap().push(x.parse().unwrap_or_else(|_| panic!("{}: `{x}` under {h}", path.display())));
        }
    }
    (header, cols)
}

/// The value of `col` at the row whose `time` is `t`.
pub fn at_time(cols: &std::collections::HashMap<String, Vec<f64>>, col: &str, t: f64) -> f64 {
    let k = cols["time"].iter().position(|&x| (x - t).abs() < 1e-9).unwrap_or_else(|| panic!("no row at t = {t}"));
    cols[col][k]
}

/// A running integral's plateau read as the README gives it, from a CSV's
/// columns: the mean of `col` over the rows with t ≥ `from`, each weighted
/// by 1/`col`_stderr².
pub fn plateau_read(cols: &std::collections::HashMap<String, Vec<f64>>, col: &str, from: f64) -> f64 {
    let se = &cols[&format!("{col}_stderr")];
    let (mut sw, mut swx) = (0.0, 0.0);
    for (k, &t) in cols["time"].iter().enumerate() {
        if t >= from - 1e-9 {
            let w = 1.0 / (se[k] * se[k]);
            sw += w;
            swx += w * cols[col][k];
        }
    }
    swx / sw
}

/// The frames of a dump: (step, rows of `id type x y z vx vy vz ix iy iz`).
pub fn frames(path: &std::path::Path) -> Vec<(u64, Vec<Vec<String>>)> {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        assert_eq!(lines[k], "ITEM: TIMESTEP");
        let step = lines[k + 1].parse().unwrap();
        assert_eq!(lines[k + 2], "ITEM: NUMBER OF ATOMS");
        let n: usize = lines[k + 3].parse().unwrap();
        assert_eq!(lines[k + 4], "ITEM: BOX BOUNDS pp pp pp");
        assert_eq!(lines[k + 8], "ITEM: ATOMS id type x y z vx vy vz ix iy iz");
        let rows = lines[k + 9..k + 9 + n].iter().map(|l| l.split(' ').map(String::from).collect()).collect();
        out.push((step, rows));
        k += 9 + n;
    }
    out
}
