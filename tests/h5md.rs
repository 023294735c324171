//! H5MD trajectories end to end: small runs through the library API, checked
//! in Rust (through `hdf5-pure`'s reader) and by `tests/py/check_h5md.py`
//! (h5py, and MDAnalysis for 3-D files).
//!
//! The Python checks use the interpreter in `FLUCTUS_PYTHON` or, if that is
//! unset, `.venv/bin/python` in the crate root (which needs `h5py` and
//! `MDAnalysis`: `python3 -m venv .venv && .venv/bin/pip install h5py
//! MDAnalysis`). When neither exists, the Python half of each test is skipped
//! with a notice on stderr, unless the environment variable `CI` is set: then
//! the test fails, because CI must check the files with the real readers.
//!
//! `cargo test --test h5md -- --ignored --nocapture append_cost` times the
//! appends for N = 3000 and N = 24000.

mod common;
use common::temp_dir;
use fluctus::case::{ResolvedCase, load};
use fluctus::io::h5md::TrajectoryWriter;
use fluctus::run::{CHECKPOINT, RunOptions, TRAJECTORY, run};
use fluctus::sim::{Frame, build_engine};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Writes a small DPD case (Groot–Warren parameters, vv, dt 0.04, 40 steps,
/// a frame every 10 steps) with edge `l` in `dim` dimensions.
fn write_case(dir: &Path, dim: usize, l: f64) -> PathBuf {
    let edges = vec![format!("{l:?}"); dim].join(", ");
    let text = format!(
        r#"
[system]
dimension = {dim}
box = [{edges}]
kT = 1.0
seed = 1234

[[particles]]
species = "fluid"
number_density = 3.0

[[pair]]
between = ["fluid", "fluid"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[integrator]
kind = "vv"
dt = 0.04
steps = 40

[output]
thermo_every = 10
trajectory_every = 10
"#
    );
    let path = dir.join("case.toml");
    std::fs::write(&path, text).expect("write case");
    path
}

fn run_case(case: &ResolvedCase, out: &Path, restart: Option<PathBuf>) {
    run(case, RunOptions { out_dir: out.to_path_buf(), threads: 1, restart, progress: &mut |_| {} }).expect("run");
}

/// The frame at `steps`, from an engine advanced there (runs are deterministic).
fn frame_after(case: &ResolvedCase, steps: u64) -> Frame {
    let mut e = build_engine(case, None).expect("engine");
    while e.step() < steps {
        e.advance().expect("stable");
    }
    e.frame()
}

/// The frame in `check_h5md.py --last` format.
fn write_raw(f: &Frame, path: &Path) {
    let mut b = Vec::new();
    b.extend(f.positions.iter().flat_map(|x| x.to_le_bytes()));
    b.extend(f.velocities.iter().flat_map(|x| x.to_le_bytes()));
    b.extend(f.images.iter().flat_map(|x| x.to_le_bytes()));
    std::fs::write(path, b).expect("write raw frame");
}

/// What a trajectory holds, read back in Rust.
struct Stored {
    steps: Vec<i64>,
    times: Vec<f64>,
    /// (frames, N, D) as stored.
    shape: Vec<u64>,
    last_positions: Vec<f64>,
    last_velocities: Vec<f64>,
    last_images: Vec<i32>,
    dimension: i32,
}

fn read_back(path: &Path) -> Stored {
    let f = hdf5_pure::File::open(path).expect("open trajectory");
    let t = "particles/trajectory";
    let pos = f.dataset(&format!("{t}/position/value")).unwrap();
    let shape = pos.shape().unwrap();
    let steps = f.dataset(&format!("{t}/position/step")).unwrap().read_i64().unwrap();
    for el in ["velocity", "image", "box/edges"] {
        let s = f.dataset(&format!("{t}/{el}/step")).unwrap();
        assert_eq!(s.read_i64().unwrap(), steps, "{el}/step");
        let v = f.dataset(&format!("{t}/{el}/value")).unwrap();
        assert_eq!(v.shape().unwrap()[0], shape[0], "{el}/value frames");
    }
    let times = f.dataset(&format!("{t}/position/time")).unwrap().read_f64().unwrap();
    let last = shape[0].checked_sub(1).expect("at least one frame");
    let rows = |el: &str| f.dataset(&format!("{t}/{el}/value")).unwrap();
    let dimension = match f.group(&format!("{t}/box")).unwrap().attrs().unwrap()["dimension"] {
        hdf5_pure::AttrValue::I32(d) => d,
        ref other => panic!("box/dimension is {other:?}"),
    };
    Stored {
        steps,
        times,
        last_positions: rows("position").read_f64_rows(last, 1).unwrap(),
        last_velocities: rows("velocity").read_f64_rows(last, 1).unwrap(),
        last_images: rows("image").read_i32_rows(last, 1).unwrap(),
        shape,
        dimension,
    }
}

fn assert_last_frame_is(s: &Stored, f: &Frame) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(*s.steps.last().unwrap(), f.step as i64);
    assert_eq!(bits(&s.last_positions), bits(&f.positions), "positions");
    assert_eq!(bits(&s.last_velocities), bits(&f.velocities), "velocities");
    assert_eq!(s.last_images, f.images, "images");
}

fn persists_free_space(path: &Path) -> bool {
    hdf5_pure::File::open(path).unwrap().file_space_info().is_some_and(|i| i.persist)
}

/// The Python to check files with, or `None` (after a notice) to skip.
fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FLUCTUS_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but there is no Python for the H5MD checks: set FLUCTUS_PYTHON or create \
         {} with h5py and MDAnalysis",
        venv.display()
    );
    // Straight to the stderr stream (not eprintln!, which the test harness
    // captures), so that the skip is visible in a plain `cargo test`.
    let _ = writeln!(
        std::io::stderr(),
        "NOTICE: skipping the h5py/MDAnalysis checks: FLUCTUS_PYTHON is unset and {} does not \
         exist (python3 -m venv .venv && .venv/bin/pip install h5py MDAnalysis)",
        venv.display()
    );
    None
}

/// Runs `check_h5md.py` on `file`, failing the test if it fails.
fn py_check(file: &Path, frames: usize, n: usize, extra: &[String]) {
    let Some(py) = python() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/check_h5md.py");
    let out = Command::new(&py)
        .arg(&script)
        .arg(file)
        .arg(frames.to_string())
        .arg(n.to_string())
        .args(extra)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "check_h5md.py failed:\n{text}");
    eprint!("{text}");
}

#[test]
fn trajectory_3d_reads_in_h5py_and_mdanalysis() {
    let dir = temp_dir("3d");
    let case = load(&write_case(&dir, 3, 6.0), &[]).unwrap();
    let out = dir.join("out");
    run_case(&case, &out, None);
    let file = out.join(TRAJECTORY);

    let last = frame_after(&case, 40);
    let n = last.positions.len() / 3;
    assert_eq!(n, 648);
    let s = read_back(&file);
    assert_eq!(s.shape, [5, n as u64, 3]);
    assert_eq!(s.steps, [0, 10, 20, 30, 40]);
    assert_eq!(s.times, s.steps.iter().map(|&k| k as f64 * 0.04).collect::<Vec<_>>());
    assert_eq!(s.dimension, 3);
    assert_last_frame_is(&s, &last);

    let raw = dir.join("last.bin");
    write_raw(&last, &raw);
    let extra = ["--dim=3".into(), "--box=6,6,6".into(), "--last".into(), raw.display().to_string()];
    py_check(&file, 5, n, &extra);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn restart_continues_the_trajectory_bitwise() {
    let dir = temp_dir("restart");
    let case_path = write_case(&dir, 3, 6.0);
    let full = load(&case_path, &[]).unwrap();
    let short = load(&case_path, &["integrator.steps=20".into()]).unwrap();

    // The uninterrupted run.
    let whole = dir.join("whole");
    run_case(&full, &whole, None);
    let reference = read_back(&whole.join(TRAJECTORY));

    // 20 steps, then a restart from its checkpoint to 40.
    let out = dir.join("out");
    run_case(&short, &out, None);
    assert_eq!(read_back(&out.join(TRAJECTORY)).steps, [0, 10, 20]);
    let ck20 = dir.join("ck20.bin");
    std::fs::copy(out.join(CHECKPOINT), &ck20).unwrap();
    run_case(&full, &out, Some(out.join(CHECKPOINT)));
    let s = read_back(&out.join(TRAJECTORY));
    assert_eq!(s.steps, [0, 10, 20, 30, 40]);
    assert_eq!(s.times, reference.times);
    assert_eq!(s.shape, reference.shape);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&s.last_positions), bits(&reference.last_positions));
    assert_eq!(bits(&s.last_velocities), bits(&reference.last_velocities));
    assert_eq!(s.last_images, reference.last_images);

    // The file is now ahead of the step-20 checkpoint: restarting from it
    // again drops the frames at 30 and 40 and writes them anew.
    run_case(&full, &out, Some(ck20));
    let again = read_back(&out.join(TRAJECTORY));
    assert_eq!(again.steps, [0, 10, 20, 30, 40]);
    assert_eq!(bits(&again.last_positions), bits(&reference.last_positions));
    assert_eq!(bits(&again.last_velocities), bits(&reference.last_velocities));

    let raw = dir.join("last.bin");
    write_raw(&frame_after(&full, 40), &raw);
    let n = reference.shape[1] as usize;
    let extra = ["--box=6,6,6".into(), "--last".into(), raw.display().to_string()];
    py_check(&out.join(TRAJECTORY), 5, n, &extra);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn open_append_drops_later_frames_and_keeps_steps_increasing() {
    let dir = temp_dir("append");
    let case = load(&write_case(&dir, 3, 6.0), &[]).unwrap();
    let mut e = build_engine(&case, None).unwrap();
    let path = dir.join("t.h5");
    let mut w = TrajectoryWriter::create(&path, e.as_ref()).unwrap();
    for _ in 0..4 {
        w.append(&e.frame()).unwrap();
        // The same step again is already stored: skipped.
        w.append(&e.frame()).unwrap();
        for _ in 0..10 {
            e.advance().unwrap();
        }
    }
    assert_eq!(w.frames(), 4);
    assert_eq!(read_back(&path).steps, [0, 10, 20, 30]);
    drop(w);

    // A restart at step 15 keeps the frames at 0 and 10.
    let mut w = TrajectoryWriter::open_append(&path, e.as_ref(), 15).unwrap();
    assert_eq!(w.frames(), 2);
    assert_eq!(read_back(&path).steps, [0, 10]);
    assert!(w.append(&Frame { step: 5, ..e.frame() }).is_err());
    w.append(&e.frame()).unwrap();
    let s = read_back(&path);
    assert_eq!(s.steps, [0, 10, 40]);
    assert_last_frame_is(&s, &e.frame());
    // Compaction keeps the contents and the file's record of free space, and
    // appending continues after it.
    let before = std::fs::metadata(&path).unwrap().len();
    w.compact(&[]).unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() < before);
    assert_eq!(read_back(&path).steps, [0, 10, 40]);
    assert!(persists_free_space(&path));
    for _ in 0..10 {
        e.advance().unwrap();
    }
    w.append(&e.frame()).unwrap();
    let s = read_back(&path);
    assert_eq!(s.steps, [0, 10, 40, 50]);
    assert_last_frame_is(&s, &e.frame());
    drop(w);

    // A file that does not record its free space (as `h5repack` leaves it)
    // is rebuilt to one that does when a run continues it.
    let packed = dir.join("packed.h5");
    hdf5_pure::repack(&path, &packed, &hdf5_pure::RepackOptions::new()).unwrap();
    assert!(!persists_free_space(&packed));
    let w = TrajectoryWriter::open_append(&packed, e.as_ref(), 50).unwrap();
    assert_eq!(w.frames(), 4);
    assert!(persists_free_space(&packed));
    assert_eq!(read_back(&packed).steps, [0, 10, 40, 50]);

    // Restarting before the first frame leaves none; a missing file is created.
    let w = TrajectoryWriter::open_append(&path, e.as_ref(), 0).unwrap();
    assert_eq!(w.frames(), 1);
    let w = TrajectoryWriter::open_append(&dir.join("new.h5"), e.as_ref(), 50).unwrap();
    assert_eq!(w.frames(), 0);
    // A file of another size is refused.
    let other = load(&write_case(&dir, 3, 6.0), &["particles.0.number_density=2.0".into()]).unwrap();
    let e2 = build_engine(&other, None).unwrap();
    assert!(TrajectoryWriter::open_append(&path, e2.as_ref(), 50).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn trajectory_2d_reads_in_h5py() {
    let dir = temp_dir("2d");
    let case = load(&write_case(&dir, 2, 6.0), &[]).unwrap();
    let out = dir.join("out");
    run_case(&case, &out, None);
    let file = out.join(TRAJECTORY);
    let last = frame_after(&case, 40);
    let n = last.positions.len() / 2;
    assert_eq!(n, 108);
    let s = read_back(&file);
    assert_eq!(s.dimension, 2);
    assert_eq!(s.shape, [5, n as u64, 2]);
    assert_eq!(s.steps, [0, 10, 20, 30, 40]);
    assert_last_frame_is(&s, &last);
    let raw = dir.join("last.bin");
    write_raw(&last, &raw);
    let extra = ["--dim=2".into(), "--box=6,6".into(), "--last".into(), raw.display().to_string()];
    py_check(&file, 5, n, &extra);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Time per appended frame at N = 3000 and N = 24000 (not a correctness test).
#[test]
#[ignore]
fn append_cost() {
    let dir = temp_dir("bench");
    for l in [10.0, 20.0] {
        let case = load(&write_case(&dir, 3, l), &[]).unwrap();
        let e = build_engine(&case, None).unwrap();
        let path = dir.join(format!("bench-{l}.h5"));
        let mut w = TrajectoryWriter::create(&path, e.as_ref()).unwrap();
        let mut f = e.frame();
        let mut ms = Vec::new();
        for k in 0..50u64 {
            f.step = k * 10;
            let t = Instant::now();
            w.append(&f).unwrap();
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let size = std::fs::metadata(&path).unwrap().len() as f64 / 1048576.0;
        let t = Instant::now();
        w.compact(&[]).unwrap();
        let compact_ms = t.elapsed().as_secs_f64() * 1e3;
        let packed = std::fs::metadata(&path).unwrap().len() as f64 / 1048576.0;
        eprintln!(
            "N = {}: frame 1 {:.1} ms, frame 10 {:.1} ms, frame 50 {:.1} ms, total {:.0} ms; \
             file {size:.1} MiB, compacted in {compact_ms:.0} ms to {packed:.1} MiB",
            e.particles(),
            ms[0],
            ms[9],
            ms[49],
            ms.iter().sum::<f64>()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
