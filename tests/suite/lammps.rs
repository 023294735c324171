//! Working beside LAMMPS: a data file as the initial state, the LAMMPS text
//! dump (bit for bit its positions and velocities, truncated and continued
//! on a restart, read by MDAnalysis), and the refusals of bad data files.

use crate::common;

use crate::common::{case_from, frames, run_on, temp_dir};
use fluctus::lammps::data::DataFile;
use std::fmt::Write as _;
use std::path::Path;

/// A two-type data file, box [0, L)³ (or from `lo`): ids 7 + 3k written in a
/// scrambled order, some image flags, velocities, masses 1 and 2.
fn data_text(l: f64, lo: f64, n: usize) -> String {
    let mut s = format!("test data\n\n{n} atoms\n2 atom types\n\n");
    for a in ["x", "y", "z"] {
        let _ = writeln!(s, "{lo} {} {a}lo {a}hi", lo + l);
    }
    s += "\nMasses\n\n1 1.0\n2 2.0\n\nAtoms # atomic\n\n";
    let order: Vec<usize> = (0..n).map(|k| (k * 37) % n).collect();
    // A hash of (k, d) to [0, 1) (SplitMix64's finaliser).
    let u = |k: usize, d: usize| {
        let mut z = (k as u64 * 8 + d as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    for &k in &order {
        let x: Vec<f64> = (0..3).map(|d| lo + l * u(k, d)).collect();
        let img = [(k % 3) as i32 - 1, 0, (k % 2) as i32];
        let _ = writeln!(
            s,
            "{} {} {:?} {:?} {:?} {} {} {}",
            7 + 3 * k,
            1 + k % 2,
            x[0],
            x[1],
            x[2],
            img[0],
            img[1],
            img[2]
        );
    }
    s += "\nVelocities\n\n";
    for &k in &order {
        let _ = writeln!(s, "{} {:?} {:?} {:?}", 7 + 3 * k, u(k, 3) - 0.5, u(k, 4) - 0.5, 0.25 * (u(k, 5) - 0.5));
    }
    s
}

const CASE: &str = r#"
[system]
dimension = 3
kT = 1.0
seed = 3

[[particles]]
species = "light"
from = "start.data"
type = 1

[[particles]]
species = "heavy"
from = "start.data"
type = 2

[[pair]]
between = ["light", "light"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["light", "heavy"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[[pair]]
between = ["heavy", "heavy"]
model = "dpd"
a = 25.0
gamma = 4.5
cutoff = 1.0

[integrator]
kind = "vv"
dt = 0.02
steps = STEPS

[output]
thermo_every = 0
dump_every = 2
checkpoint_every = 0
"#;

/// Data file → run → dump: frame 0 holds the file's ids, types, positions,
/// velocities and image flags bit for bit (the shortest exact decimal form),
/// in id order; masses and box came from the file; the run goes on.
#[test]
fn data_file_to_dump_round_trip_is_exact() {
    let dir = temp_dir("lammps-round-trip");
    let n = 500;
    std::fs::write(dir.join("start.data"), data_text(5.0, 0.0, n)).unwrap();
    let case = case_from(&dir, &CASE.replace("STEPS", "6"), &[]);
    assert_eq!(case.case.system.box_, vec![5.0, 5.0, 5.0]);
    assert_eq!((case.case.particles[0].mass, case.case.particles[1].mass), (1.0, 2.0));
    let out = dir.join("out");
    run_on(&case, &out, 1, None).expect("run");
    let f = frames(&out.join("trajectory.lammpstrj"));
    assert_eq!(f.iter().map(|x| x.0).collect::<Vec<_>>(), vec![0, 2, 4, 6]);
    let data = DataFile::read(&dir.join("start.data"), None).unwrap();
    for (row, a) in f[0].1.iter().zip(&data.atoms) {
        assert_eq!(row[0].parse::<u64>().unwrap(), a.id);
        assert_eq!(row[1].parse::<u32>().unwrap(), a.kind);
        for k in 0..3 {
            assert_eq!(row[2 + k].parse::<f64>().unwrap().to_bits(), a.x[k].to_bits(), "x of {}", a.id);
            assert_eq!(row[5 + k].parse::<f64>().unwrap().to_bits(), a.v.unwrap()[k].to_bits(), "v of {}", a.id);
            assert_eq!(row[8 + k].parse::<i32>().unwrap(), a.image[k]);
        }
    }
    // Later frames moved, ids stay in the same order.
    assert_ne!(f[3].1[0][2], f[0].1[0][2]);
    assert!(f[3].1.iter().zip(&f[0].1).all(|(a, b)| a[0] == b[0] && a[1] == b[1]));
    // A box from lo = −2.5 is shifted to [0, L): x − lo.
    let dir2 = temp_dir("lammps-shifted");
    std::fs::write(dir2.join("start.data"), data_text(5.0, -2.5, n)).unwrap();
    let c2 = case_from(&dir2, &CASE.replace("STEPS", "0"), &[]);
    run_on(&c2, &dir2.join("out"), 1, None).expect("run");
    let g = frames(&dir2.join("out/trajectory.lammpstrj"));
    let shifted = DataFile::read(&dir2.join("start.data"), None).unwrap();
    for (row, a) in g[0].1.iter().zip(&shifted.atoms) {
        for k in 0..3 {
            let x: f64 = row[2 + k].parse().unwrap();
            assert!((x - (a.x[k] + 2.5)).abs() < 1e-12 && (0.0..5.0).contains(&x));
        }
    }
    // MDAnalysis reads the dump (positions to its float32).
    py_check(&out.join("trajectory.lammpstrj"), 4, n, 5.0, &f[0].1[0]);
}

/// A restart drops the frames after its checkpoint's step (and a frame a
/// crash left half-written) and continues: the file is then byte for byte
/// the straight run's.
#[test]
fn restart_truncates_and_continues_the_dump() {
    let dir = temp_dir("lammps-dump-restart");
    std::fs::write(dir.join("start.data"), data_text(5.0, 0.0, 400)).unwrap();
    let straight = dir.join("straight");
    run_on(&case_from(&dir, &CASE.replace("STEPS", "12"), &[]), &straight, 1, None).expect("run");
    let part = dir.join("part");
    run_on(&case_from(&dir, &CASE.replace("STEPS", "8"), &[]), &part, 1, None).expect("run");
    let ck8 = dir.join("ck8.bin");
    std::fs::copy(part.join("checkpoint.bin"), &ck8).unwrap();
    let long = case_from(&dir, &CASE.replace("STEPS", "12"), &[]);
    run_on(&long, &part, 1, Some(part.join("checkpoint.bin"))).expect("restart");
    // A torn frame at the end, then a restart from step 8: frames 10, 12 and
    // the torn one go, 10 and 12 come back.
    let dump = part.join("trajectory.lammpstrj");
    let mut text = std::fs::read_to_string(&dump).unwrap();
    text += "ITEM: TIMESTEP\n14\nITEM: NUMBER OF ATOMS\n400\nITEM: BOX BOUNDS pp pp pp\n0 5.0\n";
    std::fs::write(&dump, text).unwrap();
    run_on(&long, &part, 1, Some(ck8)).expect("restart from 8");
    assert_eq!(std::fs::read(&dump).unwrap(), std::fs::read(straight.join("trajectory.lammpstrj")).unwrap());
}

/// Bad data files and `from` entries are refused naming the file, the line
/// or key, and why.
#[test]
fn bad_data_and_from_entries_are_refused_by_name() {
    let dir = temp_dir("lammps-data-refusals");
    let good = data_text(5.0, 0.0, 50);
    let case_text = CASE.replace("STEPS", "2");
    let p = dir.join("case.toml");
    std::fs::write(&p, &case_text).unwrap();
    let load = |data: &str, sets: &[&str]| {
        std::fs::write(dir.join("start.data"), data).unwrap();
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        fluctus::case::load(&p, &sets).err().map(|e| (e.to_string(), e.exit_code()))
    };
    for (data, sets, want) in [
        (good.replace("zlo zhi\n", "zlo zhi\n0.0 0.0 0.0 xy xz yz\n"), vec![], "triclinic"),
        (good.clone(), vec!["system.box=[5,5,6]"], "system.box"),
        (good.clone(), vec!["particles.1.mass=3.0"], "particles.1.mass"),
        (good.clone(), vec!["particles.1.type=3"], "particles.1.type"),
        (good.clone(), vec!["particles.1.type=1"], "two species take type 1"),
        (good.replace("2 2.0\n", ""), vec![], "particles.1.mass"),
        (good.clone(), vec!["particles.0.count=5"], "particles.0.number_density"),
        (good.replace("Atoms # atomic", "Atoms # full"), vec![], "full"),
        (good.clone(), vec!["particles.0.from=\"missing.data\""], "particles.0.from"),
    ] {
        let (msg, code) = load(&data, &sets).unwrap_or_else(|| panic!("accepted: {sets:?}"));
        assert!(msg.contains(want), "{sets:?}: {msg}");
        assert_eq!(code, 2, "{msg}");
    }
    assert!(load(&good, &[]).is_none());
}

fn py_check(file: &Path, frames: usize, n: usize, l: f64, first: &[String]) {
    let Some(py) = crate::common::python("the MDAnalysis dump check") else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/check_dump.py");
    let out = std::process::Command::new(&py)
        .arg(&script)
        .arg(file)
        .args([frames.to_string(), n.to_string(), l.to_string()])
        .args(&first[0..1])
        .args(&first[2..5])
        .output()
        .expect("python");
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
}

/// The LAMMPS binary: `FLUCTUS_LMP`, else the venv that `.ci/run` installs
/// (`~/.cache/lammps-venv/bin/lmp`). None (with a notice) when
/// neither exists, unless `CI` is set: CI must run LAMMPS.
fn lammps() -> Option<(std::path::PathBuf, std::path::PathBuf)> {
    let lmp = std::env::var_os("FLUCTUS_LMP")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| Path::new(&std::env::var_os("HOME").unwrap_or_default()).join(".cache/lammps-venv/bin/lmp"));
    if !lmp.exists() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but there is no LAMMPS at {} (FLUCTUS_LMP)",
            lmp.display()
        );
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "NOTICE: skipping the LAMMPS run: {} does not exist", lmp.display());
        return None;
    }
    // The venv's lib holds the MPI library lmp links.
    let lib = lmp.parent().and_then(|b| b.parent()).map(|v| v.join("lib")).unwrap_or_default();
    Some((lmp, lib))
}

/// LAMMPS and fluctus run the standard DPD fluid (ρ 3, a 25, γ 4.5, kT 1,
/// L = 5, Δt 0.02, 1000 steps after 200) and `fluctus compare` puts
/// LAMMPS's log beside the fluctus run: a row for kT and one for P with
/// finite z-scores, the same in `--json`; a log without a thermo table and
/// a missing run folder are refused (exit 2) naming the file.
#[test]
fn compare_a_lammps_log_with_a_fluctus_run() {
    let dir = temp_dir("lammps-compare");
    let Some((lmp, lib)) = lammps() else { return };
    let deck = "units lj\natom_style atomic\ncomm_modify vel yes\nlattice none 1.0\nregion box block 0 5 0 5 0 5\n\
                create_box 1 box\ncreate_atoms 1 random 375 4711 NULL\nmass 1 1.0\nvelocity all create 1.0 4712 loop geom\n\
                pair_style dpd 1.0 1.0 4713\npair_coeff 1 1 25.0 4.5 1.0\nneighbor 0.5 bin\nneigh_modify every 1 delay 0 check yes\n\
                timestep 0.02\nfix 1 all nve\nthermo_style custom step time temp press\nthermo 100\nrun 200\nthermo 5\nrun 1000\n";
    std::fs::write(dir.join("in.dpd"), deck).unwrap();
    let out = std::process::Command::new(&lmp)
        .args(["-in", "in.dpd", "-log", "log.lammps", "-screen", "none"])
        .current_dir(&dir)
        .env("LD_LIBRARY_PATH", &lib)
        .output()
        .expect("run lmp");
    assert!(out.status.success(), "lmp: {}", String::from_utf8_lossy(&out.stderr));
    let case = common::standard_fluid(5.0, 0.02, 1200, 200, 9);
    std::fs::write(dir.join("fluid.toml"), case).unwrap();
    let (code, _, err) = common::fluctus(&["run", "fluid.toml", "--out", "run", "--threads", "1"], &dir);
    assert_eq!(code, 0, "{err}");
    let (code, table, err) = common::fluctus(&["compare", "log.lammps", "run"], &dir);
    assert_eq!(code, 0, "{err}");
    for (name, lo, hi) in [("kT", 0.9, 1.1), ("P", 22.0, 25.0)] {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("{name} ")))
            .unwrap_or_else(|| panic!("no {name} row:\n{table}"));
        let cells: Vec<&str> = row.split_whitespace().collect();
        // name, LAMMPS m ± e (n=…), fluctus m ± e (n=…), difference ± σ, z.
        let lm: f64 = cells[1].parse().unwrap();
        let fm: f64 = cells[5].parse().unwrap();
        let z: f64 = cells.last().unwrap().parse().unwrap();
        assert!((lo..hi).contains(&lm) && (lo..hi).contains(&fm) && z.is_finite(), "{row}");
        assert!(row.contains("(n=200") && row.contains("(n=1000)"), "{row}");
    }
    let (code, json, err) = common::fluctus(&["compare", "log.lammps", "run", "--json"], &dir);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["lammps_run"], 2);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r["z"].as_f64().is_some_and(f64::is_finite)));
    let (code, _, err) = common::fluctus(&["compare", "fluid.toml", "run"], &dir);
    assert!(code == 2 && err.contains("fluid.toml") && err.contains("thermo table"), "{code} {err}");
    let (code, _, err) = common::fluctus(&["compare", "log.lammps", "nowhere"], &dir);
    assert!(code == 2 && err.contains("summary.json"), "{code} {err}");
}

/// A DPD deck as the LAMMPS dpd-basic examples write it (variables, an fcc
/// lattice in lj units, a region in lattice units, random atoms, dpd/ext
/// coefficients with per-pair cutoffs and a trailing comment, two runs):
/// translated into counts, the lattice-scaled box, the coefficients in
/// LAMMPS's order, kT, the runs as equilibration + production; the case
/// runs; `--var` overrides an index variable; an existing case is kept.
#[test]
fn import_a_dpd_deck() {
    let dir = temp_dir("lammps-import-dpd");
    let deck = "# two species\nvariable T equal 1.0\nvariable L index 5\nvariable rc equal 1.0\nunits lj\nboundary p p p\n\
                atom_style atomic\ndimension 3\nnewton on\ncomm_modify vel yes\nlattice fcc 3.0\n\
                region box block 0 ${L} 0 ${L} 0 $(v_L*1) \ncreate_box 2 box\ncreate_atoms 1 random 100 12456 box\n\
                create_atoms 2 random 100 13245 NULL\nmass 1 1.0\nmass 2 2.0\npair_style dpd/ext ${T} ${rc} 3854262\n\
                pair_coeff 1 1 25.0 4.5 4.53 0.5 0.53 1.2 #${undefined}\npair_coeff 1 2 25.1 4.51 4.54 0.51 0.54 &\n  1.21\n\
                pair_coeff 2 2 25.2 4.52 4.55 0.52 0.55\ntimestep 0.01\nvelocity all create ${T} 68768932\n\
                thermo_style custom step temp press\nthermo 10\nfix 1 all nve\nrun 100\nrun 300\n";
    std::fs::write(dir.join("in.dpd"), deck).unwrap();
    let (code, out, err) = common::fluctus(&["import-lammps", "in.dpd", "--out", "dpd.toml"], &dir);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("written: dpd.toml") && out.contains("line 14") && out.contains("random positions"), "{out}");
    let case = fluctus::case::load(&dir.join("dpd.toml"), &[]).expect("the case loads");
    let c = &case.case;
    let a = (4.0f64 / 3.0).powf(1.0 / 3.0);
    assert!(c.system.box_.iter().all(|&l| (l - 5.0 * a).abs() < 1e-12), "{:?}", c.system.box_);
    assert_eq!((c.system.kt, c.system.seed), (1.0, 3854262));
    assert_eq!(
        c.particles.iter().map(|p| (p.count, p.mass)).collect::<Vec<_>>(),
        vec![(Some(100), 1.0), (Some(100), 2.0)]
    );
    assert_eq!((c.integrator.steps, c.integrator.equilibration, c.integrator.dt), (400, 100, 0.01));
    assert_eq!(c.output.thermo_every, 10);
    let want =
        [(25.0, 4.5, 4.53, 0.5, 0.53, 1.2), (25.1, 4.51, 4.54, 0.51, 0.54, 1.21), (25.2, 4.52, 4.55, 0.52, 0.55, 1.0)];
    for (p, w) in case.pairs.iter().zip(want) {
        let fluctus::case::PairPhysics::DpdExt(e) = &p.physics else { panic!("{:?}", p.physics) };
        assert_eq!((e.a, e.gamma_parallel, e.gamma_perpendicular, e.s_parallel, e.s_perpendicular, e.cutoff), w);
    }
    let (code, _, err) = common::fluctus(&["run", "dpd.toml", "--out", "run", "--threads", "1"], &dir);
    assert_eq!(code, 0, "{err}");
    // --var as lmp -var: the index variable L = 6.
    let (code, _, err) = common::fluctus(&["import-lammps", "in.dpd", "--out", "dpd6.toml", "--var", "L", "6"], &dir);
    assert_eq!(code, 0, "{err}");
    let c6 = fluctus::case::load(&dir.join("dpd6.toml"), &[]).unwrap();
    assert!((c6.case.system.box_[0] - 6.0 * a).abs() < 1e-12);
    // An existing case is not overwritten.
    let before = std::fs::read(dir.join("dpd.toml")).unwrap();
    let (code, _, err) = common::fluctus(&["import-lammps", "in.dpd", "--out", "dpd.toml", "--var", "L", "7"], &dir);
    assert!(code == 2 && err.contains("dpd.toml") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(dir.join("dpd.toml")).unwrap(), before);
}

/// 2-D decks in micro units as the dpd-smooth examples write them: a
/// square lattice in box units (its sites on the cell corners, so the atoms
/// go to a data file), `mass *`, kT = k_B T of micro units. With SDPD (one
/// type): the coefficients (ρ0 c0 h, μ) as the LAMMPS pair reads them, and
/// the run starts at the file's positions. A disc region `set` to type 2
/// (81 of 900 atoms, as LAMMPS's log of 2d-diffusion counts) with an
/// lj/cut + dpd/tstat hybrid; the same with SDPD is refused (fluctus's
/// continuity density is one species').
#[test]
fn import_2d_micro_decks_with_a_data_file() {
    let dir = temp_dir("lammps-import-sdpd");
    let head = "dimension 2\nunits micro\natom_style sph\nvariable R equal 0.5\nvariable a equal $R/5\nvariable L equal $R*3\n\
                variable T equal 300.\nvariable h equal $a*4.5\nvariable mass equal $a*$a*$a*1.0\n\
                region box block -$L $L -$L $L -0.5 0.5 units box\ncreate_box 2 box\nlattice sq $a\ncreate_atoms 1 box\n";
    let sdpd = "mass * ${mass}\nset group all sph/rho 1.0\npair_style sdpd/taitwater/isothermal $T 1.0 76787\n\
                pair_coeff * * 1.0 100.0 ${h}\nfix 1 all sph\nfix 2d all enforce2d\ntimestep 1e-3\nthermo 100\nrun 20\n";
    std::fs::write(dir.join("in.sdpd"), format!("{head}{sdpd}")).unwrap();
    let (code, out, err) = common::fluctus(&["import-lammps", "in.sdpd", "--out", "sdpd.toml"], &dir);
    assert_eq!(code, 0, "{out}{err}");
    let data = DataFile::read(&dir.join("sdpd.data"), None).unwrap();
    assert_eq!(data.atoms.len(), 900);
    // ${mass} substitutes as LAMMPS prints it (%.15g): 0.001, not 0.1³ = 0.0010000000000000002.
    assert_eq!(data.masses[&1], 0.001);
    let case = fluctus::case::load(&dir.join("sdpd.toml"), &[]).expect("loads");
    let c = &case.case;
    assert_eq!(c.system.box_, vec![3.0, 3.0]);
    assert!((c.system.kt - 1.3806504e-8 * 300.0).abs() < 1e-20);
    let (s, _) = case.pairs[0].physics.sph().unwrap();
    assert_eq!((s.rho0, s.c0, s.h, s.eta), (1.0, 100.0, 0.45, 1.0));
    assert_eq!(c.integrator.lambda, Some(1.0));
    // Atom 1 sits at the box's lower corner (-1.5, -1.5), shifted to 0.
    let (code, _, err) =
        common::fluctus(&["run", "sdpd.toml", "--out", "run", "--threads", "1", "--set", "output.dump_every=20"], &dir);
    assert_eq!(code, 0, "{err}");
    let f = frames(&dir.join("run/trajectory.lammpstrj"));
    assert_eq!(&f[0].1[0][..5], &["1", "1", "0.0", "0.0", "0"]);
    // A disc of type 2.
    let disc = "region disc sphere 0 0 0 $R units box\nset region disc type 2\n";
    std::fs::write(dir.join("in.two"), format!("{head}{disc}{sdpd}")).unwrap();
    let (code, _, err) = common::fluctus(&["import-lammps", "in.two", "--out", "two.toml"], &dir);
    assert!(
        code == 2
            && err.contains("in.two: `line 18`")
            && err.contains("pair_style sdpd")
            && err.contains("one species"),
        "{err}"
    );
    let lj = "mass * ${mass}\npair_style hybrid/overlay lj/cut 0.2 dpd/tstat $T $T 0.3 5\npair_coeff * * lj/cut 1e-5 0.08\n\
              pair_coeff * * dpd/tstat 1e-3\nfix 1 all nve\ntimestep 1e-3\nthermo 10\nrun 20\n";
    std::fs::write(dir.join("in.lj"), format!("{head}{disc}{lj}")).unwrap();
    let (code, out, err) = common::fluctus(&["import-lammps", "in.lj", "--out", "lj.toml"], &dir);
    assert_eq!(code, 0, "{out}{err}");
    let data = DataFile::read(&dir.join("lj.data"), None).unwrap();
    assert_eq!((data.atoms.len(), data.count_of(2)), (900, 81));
    let case = fluctus::case::load(&dir.join("lj.toml"), &[]).unwrap();
    assert_eq!(case.pairs.len(), 6);
    assert_eq!(case.pairs.iter().filter(|p| p.physics.kind() == "dpd-tstat").count(), 3);
}

/// What the translator cannot express is refused with exit 2, naming the
/// deck, the line and the command, and why.
#[test]
fn import_refusals_name_the_deck_line_and_command() {
    let dir = temp_dir("lammps-import-refusals");
    let base = "units lj\natom_style atomic\nregion box block 0 5 0 5 0 5 units box\ncreate_box 1 box\n\
                create_atoms 1 random 100 1 NULL\nmass 1 1.0\npair_style dpd 1.0 1.0 1\npair_coeff 1 1 25 4.5\n\
                fix 1 all nve\nrun 10\n";
    let tri = "x\n\n1 atoms\n1 atom types\n0 5 xlo xhi\n0 5 ylo yhi\n0 5 zlo zhi\n0.5 0 0 xy xz yz\n\nAtoms # atomic\n\n1 1 1 1 1\n";
    std::fs::write(dir.join("tri.data"), tri).unwrap();
    for (k, (from, to, line, why)) in [
        ("units lj", "units fortnight", 1, "unknown unit system"),
        ("units lj", "units lj\nboundary p f p", 2, "periodic"),
        ("atom_style atomic", "atom_style full", 2, "atom style `full`"),
        ("pair_style dpd 1.0 1.0 1", "pair_style table linear 100", 7, "pair style `table`"),
        ("fix 1 all nve", "fix 1 all langevin 1 1 1 1", 9, "fix style `langevin`"),
        ("fix 1 all nve", "fix 1 all nve\nkspace_style pppm 1e-4", 10, "long-range"),
        ("fix 1 all nve", "fix 1 all nve\nfrobnicate 3", 10, "command `frobnicate`"),
        ("pair_style dpd 1.0 1.0 1", "pair_style dpd/tstat 1.0 2.0 1.0 1", 7, "ramp"),
        ("mass 1 1.0", "mass 1 1.0\nfix 2 all rigid/meso single", 7, "rigid"),
        (
            "region box block 0 5 0 5 0 5 units box\ncreate_box 1 box\ncreate_atoms 1 random 100 1 NULL",
            "read_data tri.data",
            3,
            "triclinic",
        ),
        ("run 10", "run 10 upto", 10, "run options"),
        ("pair_coeff 1 1 25 4.5", "pair_coeff 1 1 25 ${nothing}", 8, "nothing"),
    ]
    .into_iter()
    .enumerate()
    {
        let name = format!("in.bad{k}");
        std::fs::write(dir.join(&name), base.replace(from, to)).unwrap();
        let (code, _, err) = common::fluctus(&["import-lammps", &name, "--out", &format!("bad{k}.toml")], &dir);
        let line_ok = err.contains(&format!("{name}: `line {line}`"));
        assert!(
            code == 2 && line_ok && err.contains(why) && err.contains(to.lines().last().unwrap()),
            "{to}: {code} {err}"
        );
        assert!(!dir.join(format!("bad{k}.toml")).exists());
    }
}

/// Case → export-lammps → import-lammps → the same case, for every shipped
/// case LAMMPS can express: system, species (names by `labelmap`, masses,
/// counts, lattice), every pair's resolved physics, integrator and outputs;
/// LAMMPS runs each exported deck (20 steps). The others are refused
/// naming the key LAMMPS lacks.
#[test]
fn shipped_cases_round_trip_through_lammps_decks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = temp_dir("lammps-round-trip-cases");
    let lmp = lammps();
    let mut exported = Vec::new();
    let mut names: Vec<_> = std::fs::read_dir(root.join("cases")).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    for path in names {
        let rc = fluctus::case::load(&path, &[]).expect("shipped case loads");
        let stem = rc.name.clone();
        let e = match fluctus::lammps::export::export(&rc, &format!("{stem}.data")) {
            Ok(e) => e,
            Err(err) => {
                let m = err.to_string();
                assert!(m.contains("LAMMPS cannot run") && err.exit_code() == 2, "{stem}: {m}");
                continue;
            }
        };
        let sub = dir.join(&stem);
        std::fs::create_dir_all(&sub).unwrap();
        let deck = sub.join(format!("in.{stem}"));
        std::fs::write(&deck, &e.deck).unwrap();
        if let Some(d) = &e.data {
            std::fs::write(sub.join(format!("{stem}.data")), d).unwrap();
        }
        let t = fluctus::lammps::deck::translate(&deck, &[], "back.data").unwrap_or_else(|e| panic!("{stem}: {e}"));
        if let Some((n, text)) = &t.data {
            std::fs::write(sub.join(n), text).unwrap();
        }
        std::fs::write(sub.join("back.toml"), &t.case).unwrap();
        let back = fluctus::case::load(&sub.join("back.toml"), &[]).unwrap_or_else(|e| panic!("{stem}: {e}"));
        let (a, b) = (&rc.case, &back.case);
        assert_eq!(
            (a.system.dimension, &a.system.box_, a.system.kt, a.system.seed),
            (b.system.dimension, &b.system.box_, b.system.kt, b.system.seed),
            "{stem}"
        );
        let species = |r: &fluctus::case::ResolvedCase| -> Vec<(String, f64, u64, Option<f64>)> {
            r.case
                .particles
                .iter()
                .enumerate()
                .map(|(s, p)| (p.species.clone(), p.mass, r.species_count(s), p.spacing))
                .collect()
        };
        assert_eq!(species(&rc), species(&back), "{stem}");
        let pairs = |r: &fluctus::case::ResolvedCase| -> Vec<(Vec<String>, fluctus::case::PairPhysics)> {
            let mut v: Vec<_> = r
                .pairs
                .iter()
                .map(|p| {
                    let mut b = p.between.to_vec();
                    b.sort();
                    (b, p.physics.clone())
                })
                .collect();
            v.sort_by(|x, y| x.0.cmp(&y.0));
            v
        };
        assert_eq!(pairs(&rc), pairs(&back), "{stem}");
        let int = |c: &fluctus::case::Case| {
            (
                format!("{:?}", c.integrator.kind),
                c.integrator.lambda,
                c.integrator.dt,
                c.integrator.steps,
                c.integrator.equilibration,
                c.output.thermo_every,
                c.output.dump_every,
            )
        };
        assert_eq!(int(a), int(b), "{stem}");
        if let Some((lmp, lib)) = &lmp {
            let short =
                e.deck.lines().map(|l| if l.starts_with("run ") { "run 20" } else { l }).collect::<Vec<_>>().join("\n");
            std::fs::write(sub.join("in.short"), short).unwrap();
            let out = std::process::Command::new(lmp)
                .args(["-in", "in.short", "-log", "log.short", "-screen", "none"])
                .current_dir(&sub)
                .env("LD_LIBRARY_PATH", lib)
                .output()
                .expect("lmp");
            assert!(
                out.status.success(),
                "{stem}: LAMMPS: {}",
                std::fs::read_to_string(sub.join("log.short")).unwrap_or_default()
            );
        }
        exported.push(stem);
    }
    assert_eq!(exported, ["dpd-equilibrium", "dpd-ext-two-species", "dpd-viscosity", "sdpd-equilibrium"]);
}

/// A restart refuses a dump whose frames are damaged (a frame header that is
/// not `ITEM: TIMESTEP`) instead of truncating it, and keeps the file as it
/// was; `compare` refuses a NaN in LAMMPS's table and a fluctus run with no
/// samples, naming the file.
#[test]
fn damaged_dumps_and_empty_comparisons_are_refused() {
    let dir = temp_dir("lammps-damage");
    std::fs::write(dir.join("start.data"), data_text(5.0, 0.0, 300)).unwrap();
    let case = case_from(&dir, &CASE.replace("STEPS", "8"), &[]);
    let out = dir.join("out");
    run_on(&case, &out, 1, None).expect("run");
    let before: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(before["status"], "ok");
    let dump = out.join("trajectory.lammpstrj");
    let text = std::fs::read_to_string(&dump).unwrap();
    let damaged = text.replacen("ITEM: TIMESTEP\n4\n", "ITEM: TIMESTEQ\n4\n", 1);
    assert_ne!(damaged, text);
    std::fs::write(&dump, &damaged).unwrap();
    let longer = case_from(&dir, &CASE.replace("STEPS", "12"), &[]);
    let e = run_on(&longer, &out, 1, Some(out.join("checkpoint.bin"))).expect_err("a damaged dump is refused");
    assert!(e.to_string().contains("damaged"), "{e}");
    assert_eq!(std::fs::read_to_string(&dump).unwrap(), damaged);
    // The failed restart's summary says "error" and keeps the one it replaced.
    let after: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(after["status"], "error");
    assert!(after["message"].as_str().unwrap().contains("damaged"), "{after}");
    assert_eq!(after["previous"], before);
    // compare: a NaN row, and a run without samples.
    let log = "units lj\n   Step Temp Press\n 0 1 2\n 10 1.0 7.0\n 20 nan 7.1\n 30 1.0 7.2\nLoop time of 1\n";
    std::fs::write(dir.join("log.nan"), log).unwrap();
    let (code, _, err) = common::fluctus(&["compare", "log.nan", "out"], &dir);
    assert!(code == 2 && err.contains("log.nan") && err.contains("non-finite Temp"), "{err}");
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["observables"]["temperature"]["mean"] = serde_json::Value::Null;
    std::fs::write(out.join("summary.json"), s.to_string()).unwrap();
    std::fs::write(dir.join("log.ok"), log.replace("nan", "1.1")).unwrap();
    let (code, _, err) = common::fluctus(&["compare", "log.ok", "out"], &dir);
    assert!(code == 2 && err.contains("summary.json") && err.contains("no mean"), "{err}");
}
