//! `fluctus import-lammps DECK`: a LAMMPS input deck translated into a
//! case (and a data file when the deck places atoms a case cannot express).
//!
//! The subset a DPD/SDPD user writes (the LAMMPS doc of each command):
//! `units` (kT = k_B T of that unit system), `dimension`, `boundary p p p`,
//! `atom_style` atomic / sph / meso, `variable` (equal, index, string; `-var`
//! overrides as `--var`), `lattice` (sc bcc fcc sq sq2 hex none; the
//! density-to-spacing rule of `units lj`), `region` block / sphere /
//! cylinder (`units box|lattice`), `create_box`, `create_atoms` (box, region,
//! random), `set … type`, `set … sph/rho`, `group` (type, region), `mass`,
//! `read_data`, `pair_style` dpd, dpd/tstat, dpd/ext, dpd/ext/tstat,
//! sdpd/taitwater/isothermal, lj/cut, hybrid/overlay of these, `pair_coeff`
//! (`*`, ranges), `pair_modify shift`, `velocity … create`, `fix` nve,
//! mvv/dpd, sph/meso, enforce2d, `timestep`, `thermo`, `dump`, `run`.
//! Commands that only tune LAMMPS (`neighbor`, `newton`, `comm_modify`, …)
//! or shape its screen output (`thermo_style`, `compute`, atom variables)
//! are listed as notes in the case. Anything else is refused with the line,
//! the command and why: never a silent approximation.
//!
//! What cannot match: LAMMPS's noise (one stateful generator per rank) and
//! its random positions; the case says that the statistics, not the
//! trajectory, are comparable. fluctus starts from Maxwell–Boltzmann
//! velocities at the thermostat's kT whatever the deck's `velocity` (noted).

use super::data::{AtomStyle, DataFile};
use super::expr::Vars;
use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Most atoms a deck may create at random (the case's particle limit,
/// half of u32), and on lattices or in regions, whose positions the
/// translator holds and writes to a data file (≈ 60 B each in memory, ≈ 80 B
/// of text).
const MAX_ATOMS: u64 = (u32::MAX / 2) as u64;
const MAX_PLACED: u64 = 50_000_000;

/// The result of a translation.
#[derive(Clone, Debug)]
pub struct Translation {
    /// The case file's text.
    pub case: String,
    /// A data file to write beside it: (file name, text).
    pub data: Option<(String, String)>,
    /// What was noted (not translated, or translated with a caveat).
    pub notes: Vec<String>,
}

#[derive(Clone, Debug)]
enum Region {
    Block { lo: [f64; 3], hi: [f64; 3] },
    Sphere { c: [f64; 3], r: f64 },
    Cylinder { axis: usize, c: [f64; 2], r: f64, lo: f64, hi: f64 },
}

impl Region {
    fn contains(&self, x: &[f64; 3]) -> bool {
        match self {
            Region::Block { lo, hi } => (0..3).all(|k| x[k] >= lo[k] && x[k] <= hi[k]),
            // As LAMMPS's RegSphere/RegCylinder::inside: √(Σ δ²) ≤ r (the
            // square root rounds a site at r·(1 + ε) onto r).
            Region::Sphere { c, r } => (0..3).map(|k| (x[k] - c[k]) * (x[k] - c[k])).sum::<f64>().sqrt() <= *r,
            Region::Cylinder { axis, c, r, lo, hi } => {
                let o: Vec<usize> = (0..3).filter(|k| k != axis).collect();
                let (d0, d1) = (x[o[0]] - c[0], x[o[1]] - c[1]);
                (d0 * d0 + d1 * d1).sqrt() <= *r && x[*axis] >= *lo && x[*axis] <= *hi
            }
        }
    }
}

#[derive(Clone, Debug)]
struct Lattice {
    /// Basis points in unit-cell fractions, the spacings, the origin (in
    /// unit-cell fractions), and whether it is sc / sq.
    basis: Vec<[f64; 3]>,
    spacing: [f64; 3],
    origin: [f64; 3],
    simple: bool,
}

#[derive(Clone, Debug, PartialEq)]
enum PairKind {
    Dpd,
    DpdTstat,
    DpdExt,
    DpdExtTstat,
    Sdpd,
    LjCut,
}

impl PairKind {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "dpd" | "dpd/omp" | "dpd/fdt" => PairKind::Dpd,
            "dpd/tstat" | "dpd/tstat/omp" => PairKind::DpdTstat,
            "dpd/ext" | "dpd/ext/omp" => PairKind::DpdExt,
            "dpd/ext/tstat" | "dpd/ext/tstat/omp" => PairKind::DpdExtTstat,
            "sdpd/taitwater/isothermal" => PairKind::Sdpd,
            "lj/cut" | "lj/cut/omp" => PairKind::LjCut,
            _ => return None,
        })
    }
}

/// One pair sub-style: its global arguments and its coefficients by (i, j), i ≤ j.
#[derive(Clone, Debug)]
struct PairStyle {
    name: String,
    kind: PairKind,
    /// T (or Tstart), the global cutoff, μ (sdpd).
    temperature: Option<f64>,
    cutoff: Option<f64>,
    mu: f64,
    coeffs: BTreeMap<(u32, u32), Vec<f64>>,
    /// The `pair_style` line (for refusals found at the end).
    line: String,
}

/// An atom the deck placed: (type, x in LAMMPS coordinates, velocity if
/// read, image flags).
type PlacedAtom = (u32, [f64; 3], Option<[f64; 3]>, [i32; 3]);

#[derive(Default)]
struct Deck {
    file: String,
    dir: PathBuf,
    vars: Vars,
    units: Option<String>,
    kb: f64,
    dim: usize,
    atom_style: Option<AtomStyle>,
    style_name: Option<String>,
    lattice: Option<Lattice>,
    regions: BTreeMap<String, Region>,
    groups: BTreeMap<String, Vec<u32>>,
    lo: [f64; 3],
    hi: [f64; 3],
    types: u32,
    has_box: bool,
    /// Placed atoms (type, x in LAMMPS coordinates), velocities if read.
    atoms: Vec<PlacedAtom>,
    /// `create_atoms T random N` over the whole box: (type, N) (positions
    /// are fluctus's, LAMMPS's cannot be reproduced).
    random: Vec<(u32, u64, u64)>,
    /// `create_atoms K box` on a whole-box sc/sq lattice centred in its
    /// cells: (K, a), fluctus's `lattice = "sc"`, `spacing = a`.
    lattice_fill: Option<(u32, f64)>,
    /// `labelmap atom` names of types.
    labels: BTreeMap<u32, String>,
    masses: BTreeMap<u32, f64>,
    pairs: Vec<PairStyle>,
    lj_shift: bool,
    seed: Option<u64>,
    integrator: Option<(String, Option<f64>)>,
    dt: Option<f64>,
    runs: Vec<u64>,
    thermo: u64,
    dump: u64,
    velocity_t: Option<f64>,
    rho_set: Option<f64>,
    /// Integration fixes on a group that is not every atom.
    partial: Vec<String>,
    notes: Vec<String>,
    line: usize,
    command: String,
}

impl Deck {
    fn err(&self, why: impl Into<String>) -> Error {
        Error::input(&self.file, format!("line {}", self.line), format!("`{}`: {}", self.command, why.into()))
    }
    fn note(&mut self, why: &str) {
        self.notes.push(format!("line {}: `{}`: {why}", self.line, self.command));
    }
    fn num(&self, w: &str) -> Result<f64> {
        w.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| self.err(format!("`{w}` is not a number")))
    }
    fn int(&self, w: &str) -> Result<u64> {
        w.parse::<u64>().map_err(|_| self.err(format!("`{w}` is not a non-negative integer")))
    }
    fn arg<'a>(&self, w: &'a [String], k: usize, what: &str) -> Result<&'a str> {
        w.get(k).map(|s| s.as_str()).ok_or_else(|| self.err(format!("missing {what}")))
    }
    /// `*`, `n`, `n*`, `*n`, `m*n` over 1..=types.
    fn range(&self, w: &str) -> Result<(u32, u32)> {
        let n = self.types.max(1);
        let p = |s: &str| -> Result<u32> {
            s.parse::<u32>().map_err(|_| self.err(format!("`{w}` is not a type or type range")))
        };
        let (a, b) = match w.split_once('*') {
            None => (p(w)?, p(w)?),
            Some(("", "")) => (1, n),
            Some((a, "")) => (p(a)?, n),
            Some(("", b)) => (1, p(b)?),
            Some((a, b)) => (p(a)?, p(b)?),
        };
        if a < 1 || b > n || a > b {
            return Err(self.err(format!("type range `{w}` is outside 1..{n}")));
        }
        Ok((a, b))
    }
    fn coord(&self, w: &str, axis: usize, lattice_units: bool, inf: f64) -> Result<f64> {
        if w == "INF" || w == "EDGE" {
            return Ok(if w == "EDGE" && self.has_box {
                if inf < 0.0 { self.lo[axis] } else { self.hi[axis] }
            } else {
                inf
            });
        }
        let x = self.num(w)?;
        Ok(if lattice_units { x * self.scale(axis)? } else { x })
    }
    fn scale(&self, axis: usize) -> Result<f64> {
        self.lattice.as_ref().map(|l| l.spacing[axis]).ok_or_else(|| {
            self.err(
                "lattice units with no lattice defined (LAMMPS refuses this too): add `units box` or a lattice command",
            )
        })
    }
    /// Refuses materialising the fills when they hold more atoms than a
    /// data file takes.
    fn check_placed(&self) -> Result<()> {
        let fill = self
            .lattice_fill
            .map_or(0.0, |(_, a)| (0..self.dim).map(|k| ((self.hi[k] - self.lo[k]) / a).round()).product::<f64>());
        let n = self.atoms.len() as f64 + fill + self.random.iter().map(|r| r.1 as f64).sum::<f64>();
        if n > MAX_PLACED as f64 {
            return Err(self.err(format!(
                "this needs every atom's position ({n:.3e} atoms): the translator writes at most {MAX_PLACED} placed atoms to a data file"
            )));
        }
        Ok(())
    }
    /// The sites of a `lattice_fill` as atoms ((i + ½) a, i over the box).
    fn place_lattice_fill(&mut self) {
        let Some((t, a)) = self.lattice_fill.take() else { return };
        let n: Vec<usize> =
            (0..3).map(|k| if k < self.dim { ((self.hi[k] - self.lo[k]) / a).round() as usize } else { 1 }).collect();
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    let ijk = [i, j, k];
                    let x: [f64; 3] =
                        std::array::from_fn(|m| if m < self.dim { (ijk[m] as f64 + 0.5) * a } else { 0.0 });
                    self.atoms.push((t, x, None, [0; 3]));
                }
            }
        }
    }
    /// Materialises the random fills (for a command that needs every atom's position).
    fn place_random(&mut self, rng_seed: u64) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(rng_seed);
        for (t, n, _) in std::mem::take(&mut self.random) {
            for _ in 0..n {
                let x: [f64; 3] = std::array::from_fn(|k| {
                    if k < self.dim { self.lo[k] + rng.random::<f64>() * (self.hi[k] - self.lo[k]) } else { 0.0 }
                });
                self.atoms.push((t, x, None, [0; 3]));
            }
        }
    }
}

/// The line without a `#` comment (outside quotes), which LAMMPS drops
/// before it substitutes variables.
fn strip_comment(line: &str) -> String {
    let mut quote: Option<char> = None;
    for (k, ch) in line.char_indices() {
        match quote {
            Some(q) if ch == q => quote = None,
            Some(_) => {}
            None if ch == '"' || ch == '\'' => quote = Some(ch),
            None if ch == '#' => return line[..k].to_string(),
            None => {}
        }
    }
    line.to_string()
}

/// Splits a line into words (quotes keep spaces; `#` outside quotes ends it).
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quote: Option<char> = None;
    let mut any = false;
    for ch in line.chars() {
        match quote {
            Some(q) if ch == q => quote = None,
            Some(_) => cur.push(ch),
            None if ch == '"' || ch == '\'' => {
                quote = Some(ch);
                any = true;
            }
            None if ch == '#' => break,
            None if ch.is_whitespace() => {
                if !cur.is_empty() || any {
                    out.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            None => cur.push(ch),
        }
    }
    if !cur.is_empty() || any {
        out.push(cur);
    }
    out
}

/// Translates the deck at `path`; `vars` are `-var NAME VALUE` overrides;
/// `data_name` is the file name the data file (if any) will have.
pub fn translate(path: &Path, vars: &[(String, String)], data_name: &str) -> Result<Translation> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(&file, "(file)", format!("cannot read: {e}")))?;
    let mut d = Deck {
        file: file.clone(),
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        kb: 1.0,
        dim: 3,
        thermo: 0,
        ..Default::default()
    };
    for (n, v) in vars {
        d.vars.map.insert(n.clone(), ("index".into(), v.clone()));
    }
    // Joined continuation lines (`&` at the end), with their first line number.
    let mut lines: Vec<(usize, String)> = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for (k, raw) in text.lines().enumerate() {
        let (start, mut acc) = pending.take().unwrap_or((k + 1, String::new()));
        let t = raw.trim_end();
        if let Some(body) = t.strip_suffix('&') {
            acc.push_str(body);
            acc.push(' ');
            pending = Some((start, acc));
        } else {
            acc.push_str(t);
            lines.push((start, acc));
        }
    }
    if let Some(p) = pending {
        lines.push(p);
    }
    for (ln, raw) in lines {
        d.line = ln;
        d.command = raw.split('#').next().unwrap_or("").trim().to_string();
        if d.command.is_empty() {
            continue;
        }
        // `variable` definitions are substituted too (LAMMPS does), except
        // the formula of an equal-style variable keeps its v_ references.
        let line = d.vars.substitute(&strip_comment(&raw)).map_err(|e| d.err(e))?;
        let w = words(&line);
        if w.is_empty() {
            continue;
        }
        command(&mut d, &w)?;
    }
    finish(d, data_name)
}

fn command(d: &mut Deck, w: &[String]) -> Result<()> {
    let a = |k: usize| w.get(k).map(|s| s.as_str()).unwrap_or("");
    match a(0) {
        "variable" => {
            let name = d.arg(w, 1, "the variable name")?.to_string();
            let style = d.arg(w, 2, "the variable style")?.to_string();
            match style.as_str() {
                "equal" | "string" | "atom" => {
                    let value = w[3..].join(" ");
                    if style == "atom" {
                        d.note("an atom-style variable (per-particle output): not translated");
                    }
                    d.vars.map.insert(name, (style, value));
                }
                "index" => {
                    // A definition made earlier (or by --var) wins, as in LAMMPS.
                    if !d.vars.map.contains_key(&name) {
                        let v = d.arg(w, 3, "the index value")?.to_string();
                        d.vars.map.insert(name, (style, v));
                    }
                }
                s => {
                    return Err(
                        d.err(format!("variable style `{s}` is not translated (allowed: equal, index, string, atom)"))
                    );
                }
            }
        }
        "units" => {
            let u = d.arg(w, 1, "the unit system")?;
            let (kb, _) = super::log::unit_constants(u).ok_or_else(|| {
                d.err(format!("unknown unit system `{u}` (lj, real, metal, si, cgs, electron, micro, nano)"))
            })?;
            d.units = Some(u.to_string());
            d.kb = kb;
        }
        "dimension" => {
            d.dim = match a(1) {
                "2" => 2,
                "3" => 3,
                x => return Err(d.err(format!("dimension must be 2 or 3 (got `{x}`)"))),
            }
        }
        "boundary" => {
            if w.len() != 4 || w[1..].iter().any(|x| x != "p") {
                return Err(d.err("only periodic boundaries (`boundary p p p`) are translated: fluctus boxes are periodic (walls are [[body]] slabs)"));
            }
        }
        "atom_style" => {
            d.style_name = Some(a(1).to_string());
            d.atom_style = match a(1) {
                // The extra per-atom fields of fix mvv/dpd and fix shardlow.
                "mdpd" | "dpd" => Some(AtomStyle::Atomic),
                x => Some(AtomStyle::parse(x).ok_or_else(|| {
                    d.err(format!("atom style `{x}` is not translated (allowed: atomic, sph, meso, mdpd, dpd)"))
                })?),
            };
        }
        "labelmap" => {
            if a(1) != "atom" || !w.len().is_multiple_of(2) {
                return Err(d.err("only `labelmap atom N label …` is translated"));
            }
            for pair in w[2..].chunks(2) {
                let t = d.int(&pair[0])? as u32;
                d.labels.insert(t, pair[1].clone());
            }
        }
        "newton" | "comm_modify" | "neighbor" | "neigh_modify" | "run_style" | "processors" | "package" | "suffix" => {
            d.note("tunes how LAMMPS computes (communication, neighbour lists, run style), not the physics");
        }
        "thermo_style" | "thermo_modify" | "compute" | "print" | "echo" | "log" | "info" | "write_data"
        | "write_restart" | "write_dump" | "timer" | "reset_timestep" => {
            d.note("output of LAMMPS only; fluctus writes thermo.csv, summary.json and the outputs its case names");
        }
        "bond_style" | "angle_style" | "dihedral_style" | "improper_style" if a(1) == "none" => {
            d.note("none: nothing to translate");
        }
        "lattice" => {
            let style = d.arg(w, 1, "the lattice style")?.to_string();
            let scale = d.num(d.arg(w, 2, "the lattice scale")?)?;
            let mut origin = [0.0; 3];
            match &w[3..] {
                [] => {}
                [o, x, y, z] if o == "origin" => {
                    origin = [d.num(x)?, d.num(y)?, d.num(z)?];
                    if origin.iter().any(|v| !(0.0..1.0).contains(v)) {
                        return Err(d.err("lattice origin values must be in [0, 1)"));
                    }
                }
                _ => {
                    return Err(
                        d.err("lattice options other than origin (orient, spacing, a1.., basis) are not translated")
                    );
                }
            }
            let s3 = 3f64.sqrt();
            let (basis, cell, two_d): (Vec<[f64; 3]>, [f64; 3], bool) = match style.as_str() {
                "none" => (vec![], [1.0; 3], false),
                "sc" => (vec![[0.0; 3]], [1.0; 3], false),
                "bcc" => (vec![[0.0; 3], [0.5; 3]], [1.0; 3], false),
                "fcc" => (vec![[0.0; 3], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]], [1.0; 3], false),
                "sq" => (vec![[0.0; 3]], [1.0; 3], true),
                "sq2" => (vec![[0.0; 3], [0.5, 0.5, 0.0]], [1.0; 3], true),
                "hex" => (vec![[0.0; 3], [0.5, 0.5, 0.0]], [1.0, s3, 1.0], true),
                s => return Err(d.err(format!("lattice `{s}` is not translated (sc, bcc, fcc, sq, sq2, hex, none)"))),
            };
            if two_d && d.dim != 2 {
                return Err(d.err(format!("lattice {style} is two-dimensional; the deck is 3-D")));
            }
            let lj = d.units.as_deref().is_none_or(|u| u == "lj");
            // LAMMPS lattice.cpp: in lj units the scale is the reduced
            // density, factor = (N_basis / (V_cell ρ*))^(1/dim).
            let factor = if style == "none" || !lj {
                scale
            } else {
                let dim = if two_d { 2.0 } else { 3.0 };
                let vol = if two_d { cell[0] * cell[1] } else { cell.iter().product() };
                (basis.len() as f64 / (vol * scale)).powf(1.0 / dim)
            };
            let simple = style == "sc" || style == "sq";
            d.lattice = Some(Lattice { basis, spacing: std::array::from_fn(|k| factor * cell[k]), origin, simple });
        }
        "region" => {
            let id = d.arg(w, 1, "the region id")?.to_string();
            let style = d.arg(w, 2, "the region style")?.to_string();
            let (n_args, rest) = match style.as_str() {
                "block" => (6, 3),
                "sphere" => (4, 3),
                "cylinder" => (6, 3),
                s => return Err(d.err(format!("region style `{s}` is not translated (block, sphere, cylinder)"))),
            };
            let opts = &w[rest + n_args.min(w.len() - rest)..];
            let mut lattice_units = true;
            let mut k = 0;
            while k < opts.len() {
                match (opts[k].as_str(), opts.get(k + 1).map(|s| s.as_str())) {
                    ("units", Some("box")) => lattice_units = false,
                    ("units", Some("lattice")) => lattice_units = true,
                    ("side", Some("in")) => {}
                    (o, _) => return Err(d.err(format!("region option `{o}` is not translated (units box|lattice)"))),
                }
                k += 2;
            }
            if w.len() < rest + n_args {
                return Err(d.err(format!("region {style} takes {n_args} arguments")));
            }
            let g = &w[rest..rest + n_args];
            let r = match style.as_str() {
                "block" => Region::Block {
                    lo: [
                        d.coord(&g[0], 0, lattice_units, f64::NEG_INFINITY)?,
                        d.coord(&g[2], 1, lattice_units, f64::NEG_INFINITY)?,
                        d.coord(&g[4], 2, lattice_units, f64::NEG_INFINITY)?,
                    ],
                    hi: [
                        d.coord(&g[1], 0, lattice_units, f64::INFINITY)?,
                        d.coord(&g[3], 1, lattice_units, f64::INFINITY)?,
                        d.coord(&g[5], 2, lattice_units, f64::INFINITY)?,
                    ],
                },
                "sphere" => Region::Sphere {
                    c: [
                        d.coord(&g[0], 0, lattice_units, 0.0)?,
                        d.coord(&g[1], 1, lattice_units, 0.0)?,
                        d.coord(&g[2], 2, lattice_units, 0.0)?,
                    ],
                    r: d.num(&g[3])? * if lattice_units { d.scale(0)? } else { 1.0 },
                },
                _ => {
                    let axis = match g[0].as_str() {
                        "x" => 0,
                        "y" => 1,
                        "z" => 2,
                        x => return Err(d.err(format!("cylinder axis `{x}` must be x, y or z"))),
                    };
                    let o: Vec<usize> = (0..3).filter(|&k| k != axis).collect();
                    Region::Cylinder {
                        axis,
                        c: [d.coord(&g[1], o[0], lattice_units, 0.0)?, d.coord(&g[2], o[1], lattice_units, 0.0)?],
                        r: d.num(&g[3])? * if lattice_units { d.scale(o[0])? } else { 1.0 },
                        lo: d.coord(&g[4], axis, lattice_units, f64::NEG_INFINITY)?,
                        hi: d.coord(&g[5], axis, lattice_units, f64::INFINITY)?,
                    }
                }
            };
            d.regions.insert(id, r);
        }
        "create_box" => {
            let n = d.int(d.arg(w, 1, "the number of atom types")?)? as u32;
            let rid = d.arg(w, 2, "the region")?;
            let Some(Region::Block { lo, hi }) = d.regions.get(rid).cloned() else {
                return Err(d.err(format!("region `{rid}` must be a block defined before (the box)")));
            };
            if w.len() > 3 {
                return Err(d.err("create_box options (bond/type, extra/...) are not translated"));
            }
            if (0..d.dim).any(|k| !(lo[k].is_finite() && hi[k].is_finite() && hi[k] > lo[k])) {
                return Err(d.err("the box region must have finite bounds, hi > lo"));
            }
            if d.dim == 2 && !(lo[2] < 0.0 && hi[2] > 0.0) {
                return Err(d.err("in 2-D the box's z range must straddle 0 (LAMMPS refuses this too; e.g. -0.5 0.5)"));
            }
            d.types = n;
            d.lo = lo;
            d.hi = hi;
            d.has_box = true;
        }
        "create_atoms" => {
            if !d.has_box {
                return Err(d.err("create_atoms before create_box"));
            }
            let t = d.int(d.arg(w, 1, "the atom type")?)? as u32;
            if t < 1 || t > d.types {
                return Err(d.err(format!("atom type {t} is outside 1..{}", d.types)));
            }
            match a(2) {
                "random" => {
                    let n = d.int(d.arg(w, 3, "the number of atoms")?)?;
                    if n > MAX_ATOMS {
                        return Err(d.err(format!("{n} atoms: more than fluctus holds ({MAX_ATOMS})")));
                    }
                    let seed = d.int(d.arg(w, 4, "the seed")?)?;
                    let rid = d.arg(w, 5, "the region (or NULL)")?;
                    if w.len() > 6 {
                        return Err(d.err("create_atoms random options (overlap, maxtry, …) are not translated"));
                    }
                    d.note("random positions: fluctus draws its own (LAMMPS's cannot be reproduced); the same count and region");
                    if rid == "NULL" || d.regions.get(rid).is_some_and(|r| is_whole_box(r, d)) {
                        d.random.push((t, n, seed));
                    } else {
                        if n + d.atoms.len() as u64 > MAX_PLACED {
                            return Err(d.err(format!("{n} atoms in a region: the translator writes at most {MAX_PLACED} placed atoms to a data file")));
                        }
                        d.place_lattice_fill();
                        let r = d.regions.get(rid).cloned().ok_or_else(|| d.err(format!("unknown region `{rid}`")))?;
                        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
                        let mut placed = 0;
                        let mut tries = 0u64;
                        while placed < n {
                            tries += 1;
                            if tries > 1000 + 1000 * n {
                                return Err(
                                    d.err(format!("region `{rid}` holds too little of the box to place {n} atoms"))
                                );
                            }
                            let x: [f64; 3] = std::array::from_fn(|k| {
                                if k < d.dim { d.lo[k] + rng.random::<f64>() * (d.hi[k] - d.lo[k]) } else { 0.0 }
                            });
                            if r.contains(&x) {
                                d.atoms.push((t, x, None, [0; 3]));
                                placed += 1;
                            }
                        }
                    }
                }
                "box" | "region" => {
                    let region = if a(2) == "region" {
                        let rid = d.arg(w, 3, "the region")?;
                        Some(d.regions.get(rid).cloned().ok_or_else(|| d.err(format!("unknown region `{rid}`")))?)
                    } else {
                        None
                    };
                    let extra = if a(2) == "region" { 4 } else { 3 };
                    if w.len() > extra {
                        return Err(d.err("create_atoms options (basis, units, …) are not translated"));
                    }
                    let lat = d
                        .lattice
                        .clone()
                        .ok_or_else(|| d.err("create_atoms on a lattice needs a lattice command first"))?;
                    if lat.basis.is_empty() {
                        return Err(d.err("`lattice none` has no sites to create atoms on"));
                    }
                    // A whole-box simple lattice with its sites at the cell
                    // centres is fluctus's `lattice = "sc"` (kept as such
                    // unless a later command needs the positions).
                    let a = lat.spacing[0];
                    let centred = (0..d.dim).all(|k| lat.origin[k] == 0.5) && (d.dim == 3 || lat.origin[2] == 0.0);
                    let divides = (0..d.dim).all(|k| {
                        let m = (d.hi[k] - d.lo[k]) / a;
                        d.lo[k] == 0.0 && (m - m.round()).abs() < 1e-9 * m.max(1.0) && m.round() >= 1.0
                    });
                    if region.is_none()
                        && lat.simple
                        && centred
                        && divides
                        && (0..d.dim).all(|k| lat.spacing[k] == a)
                        && d.atoms.is_empty()
                        && d.lattice_fill.is_none()
                    {
                        d.lattice_fill = Some((t, a));
                        return Ok(());
                    }
                    d.place_lattice_fill();
                    let n0: Vec<i64> = (0..3).map(|k| (d.lo[k] / lat.spacing[k]).floor() as i64 - 1).collect();
                    let n1: Vec<i64> = (0..3).map(|k| (d.hi[k] / lat.spacing[k]).ceil() as i64 + 1).collect();
                    let sites: f64 =
                        (0..d.dim).map(|k| (n1[k] - n0[k] + 1) as f64).product::<f64>() * lat.basis.len() as f64;
                    if sites.is_nan() || sites + d.atoms.len() as f64 > MAX_PLACED as f64 {
                        return Err(d.err(format!(
                            "the lattice has ≈ {sites:.3e} sites in the box: the translator writes at most {MAX_PLACED} placed atoms \
                             to a data file (give the species as lattice = \"sc\" or number_density in the case instead)"
                        )));
                    }
                    // 2-D: the z = 0 plane only.
                    let (k0, k1) = if d.dim == 2 { (0, 0) } else { (n0[2], n1[2]) };
                    let eps = 1e-10;
                    for i in n0[0]..=n1[0] {
                        for j in n0[1]..=n1[1] {
                            for k in k0..=k1 {
                                for b in &lat.basis {
                                    let ijk = [i as f64, j as f64, k as f64];
                                    let x: [f64; 3] = std::array::from_fn(|m| {
                                        if m == 2 && d.dim == 2 {
                                            0.0
                                        } else {
                                            (ijk[m] + b[m] + lat.origin[m]) * lat.spacing[m]
                                        }
                                    });
                                    let inside = (0..d.dim).all(|m| {
                                        let l = d.hi[m] - d.lo[m];
                                        x[m] >= d.lo[m] - eps * l && x[m] < d.hi[m] - eps * l
                                    });
                                    if inside && region.as_ref().is_none_or(|r| r.contains(&x)) {
                                        d.atoms.push((t, x, None, [0; 3]));
                                    }
                                }
                            }
                        }
                    }
                }
                s => return Err(d.err(format!("create_atoms style `{s}` is not translated (box, region, random)"))),
            }
        }
        "read_data" => {
            let f = d.arg(w, 1, "the data file")?;
            if w.len() > 2 {
                return Err(d.err("read_data options (add, offset, shift, extra/…) are not translated"));
            }
            let p = d.dir.join(f);
            let data = DataFile::read(&p, d.atom_style).map_err(|e| d.err(e.to_string()))?;
            if d.has_box {
                return Err(d.err("read_data after create_box (add) is not translated"));
            }
            if matches!(d.style_name.as_deref(), Some("mdpd" | "dpd")) {
                return Err(d.err("read_data with atom_style mdpd or dpd is not translated (atomic, sph, meso)"));
            }
            d.types = data.types;
            d.lo = data.lo;
            d.hi = data.hi;
            d.has_box = true;
            d.masses.extend(data.masses.iter().map(|(k, v)| (*k, *v)));
            for at in &data.atoms {
                d.atoms.push((at.kind, at.x, at.v, at.image));
            }
            if !data.pair_coeffs.is_empty() {
                let lines = data.pair_coeffs.clone();
                read_pair_coeffs(d, &lines)?;
            }
        }
        "mass" => {
            let (lo, hi) = d.range(d.arg(w, 1, "the type")?)?;
            let m = d.num(d.arg(w, 2, "the mass")?)?;
            if m <= 0.0 {
                return Err(d.err("the mass must be > 0"));
            }
            for t in lo..=hi {
                d.masses.insert(t, m);
            }
        }
        "group" => {
            let id = d.arg(w, 1, "the group id")?.to_string();
            match a(2) {
                "type" => {
                    let mut ts = Vec::new();
                    for x in &w[3..] {
                        let (lo, hi) = d.range(x)?;
                        ts.extend(lo..=hi);
                    }
                    d.groups.insert(id, ts);
                }
                s => return Err(d.err(format!("group style `{s}` is not translated (type)"))),
            }
        }
        "set" => set(d, w)?,
        "velocity" => {
            if a(1) != "all" || a(2) != "create" {
                return Err(d.err("only `velocity all create T seed` is translated (fluctus draws Maxwell–Boltzmann velocities at kT)"));
            }
            let t = d.num(d.arg(w, 3, "the temperature")?)?;
            d.velocity_t = Some(t);
            d.note("fluctus draws its own Maxwell–Boltzmann velocities at system.kT with zero total momentum (not LAMMPS's numbers)");
        }
        "pair_style" => pair_style(d, w)?,
        "pair_coeff" => pair_coeff(d, w, None)?,
        "pair_modify" => {
            if w.len() == 3 && a(1) == "shift" {
                d.lj_shift = a(2) == "yes";
            } else if w.len() == 3 && a(1) == "mix" && a(2) == "geometric" {
            } else {
                return Err(d.err("only `pair_modify shift yes|no` is translated"));
            }
        }
        "fix" => fix(d, w)?,
        "unfix" => return Err(d.err("unfix is not translated (a case has one set of physics for the whole run)")),
        "timestep" => d.dt = Some(d.num(d.arg(w, 1, "the time step")?)?),
        "thermo" => d.thermo = d.int(d.arg(w, 1, "N")?)?,
        "dump" => {
            let every = d.int(d.arg(w, 4, "N")?)?;
            if a(2) != "all" {
                return Err(d.err("a dump of a group is not translated (fluctus dumps every particle)"));
            }
            d.dump = every;
            d.note("written as trajectory.lammpstrj (dump custom id type x y z vx vy vz ix iy iz) in the run's folder");
        }
        "dump_modify" => d.note("dump layout: fluctus writes its fixed dump columns"),
        "run" => {
            let n = d.int(d.arg(w, 1, "N")?)?;
            if w.len() > 2 {
                return Err(d.err("run options (upto, start/stop, every, pre/post) are not translated"));
            }
            d.runs.push(n);
        }
        "kspace_style" | "kspace_modify" => return Err(d.err("long-range electrostatics are not in fluctus")),
        "include" | "jump" | "label" | "next" | "if" | "clear" | "shell" => {
            return Err(d.err("control flow and includes are not translated: give the deck as one file without loops"));
        }
        c => return Err(d.err(format!("command `{c}` is not translated"))),
    }
    Ok(())
}

fn is_whole_box(r: &Region, d: &Deck) -> bool {
    match r {
        Region::Block { lo, hi } => (0..d.dim).all(|k| lo[k] <= d.lo[k] && hi[k] >= d.hi[k]),
        _ => false,
    }
}

fn set(d: &mut Deck, w: &[String]) -> Result<()> {
    let a = |k: usize| w.get(k).map(|s| s.as_str()).unwrap_or("");
    let (sel, id) = (a(1).to_string(), a(2).to_string());
    let kw = a(3);
    let value = d.arg(w, 4, "the value")?.to_string();
    if w.len() > 5 {
        return Err(d.err("set with more than one keyword is not translated"));
    }
    let every = |d: &Deck, t: u32, x: &[f64; 3]| -> Result<bool> {
        Ok(match sel.as_str() {
            "region" => d.regions.get(&id).ok_or_else(|| d.err(format!("unknown region `{id}`")))?.contains(x),
            "group" if id == "all" => true,
            "group" => d.groups.get(&id).ok_or_else(|| d.err(format!("unknown group `{id}`")))?.contains(&t),
            "type" => {
                let (lo, hi) = d.range(&id)?;
                (lo..=hi).contains(&t)
            }
            s => return Err(d.err(format!("set `{s}` is not translated (region, group, type)"))),
        })
    };
    match kw {
        "type" => {
            let t = d.int(&value)? as u32;
            if t < 1 || t > d.types {
                return Err(d.err(format!("atom type {t} is outside 1..{}", d.types)));
            }
            // The fills get their positions now (the set needs them).
            d.check_placed()?;
            d.place_lattice_fill();
            if !d.random.is_empty() {
                let s = d.random[0].2;
                d.place_random(s);
            }
            for k in 0..d.atoms.len() {
                let (tt, x, _, _) = d.atoms[k];
                if every(d, tt, &x)? {
                    d.atoms[k].0 = t;
                }
            }
        }
        "sph/rho" | "meso/rho" => {
            d.rho_set = Some(d.num(&value)?);
            d.note("the initial density: fluctus starts SDPD's continuity density at rho0 (the pair's), checked equal");
        }
        k => return Err(d.err(format!("set keyword `{k}` is not translated (type, sph/rho)"))),
    }
    Ok(())
}

fn pair_style(d: &mut Deck, w: &[String]) -> Result<()> {
    let style = d.arg(w, 1, "the pair style")?.to_string();
    d.pairs.clear();
    if style == "hybrid/overlay" || style == "hybrid" {
        let mut k = 2;
        while k < w.len() {
            let name = w[k].clone();
            let Some(kind) = PairKind::parse(&name) else {
                return Err(d.err(format!("pair style `{name}` is not translated (dpd, dpd/tstat, dpd/ext, dpd/ext/tstat, sdpd/taitwater/isothermal, lj/cut)")));
            };
            let n = match kind {
                PairKind::Dpd | PairKind::DpdExt => 3,
                PairKind::DpdTstat | PairKind::DpdExtTstat => 4,
                PairKind::Sdpd => 3,
                PairKind::LjCut => 1,
            };
            let args: Vec<String> = w.get(k + 1..(k + 1 + n).min(w.len())).unwrap_or(&[]).to_vec();
            add_style(d, &name, kind, &args)?;
            k += 1 + n;
        }
        return Ok(());
    }
    let Some(kind) = PairKind::parse(&style) else {
        return Err(d.err(format!("pair style `{style}` is not translated (dpd, dpd/tstat, dpd/ext, dpd/ext/tstat, sdpd/taitwater/isothermal, lj/cut, hybrid/overlay of them)")));
    };
    add_style(d, &style, kind, &w[2..])
}

fn add_style(d: &mut Deck, name: &str, kind: PairKind, g: &[String]) -> Result<()> {
    let mut s = PairStyle {
        name: name.into(),
        kind: kind.clone(),
        temperature: None,
        cutoff: None,
        mu: 0.0,
        coeffs: BTreeMap::new(),
        line: format!("line {}: `{}`", d.line, d.command),
    };
    let need = |n: usize| -> Result<()> {
        if g.len() < n { Err(d.err(format!("pair style {name} takes {n} arguments"))) } else { Ok(()) }
    };
    match kind {
        PairKind::Dpd | PairKind::DpdExt => {
            need(3)?;
            s.temperature = Some(d.num(&g[0])?);
            s.cutoff = Some(d.num(&g[1])?);
            d.seed.get_or_insert(d.int(&g[2])?);
        }
        PairKind::DpdTstat | PairKind::DpdExtTstat => {
            need(4)?;
            let (t0, t1) = (d.num(&g[0])?, d.num(&g[1])?);
            if t0 != t1 {
                return Err(d.err(format!(
                    "Tstart {t0} ≠ Tstop {t1}: a temperature ramp is not translated (fluctus has one kT)"
                )));
            }
            s.temperature = Some(t0);
            s.cutoff = Some(d.num(&g[2])?);
            d.seed.get_or_insert(d.int(&g[3])?);
        }
        PairKind::Sdpd => {
            need(2)?;
            s.temperature = Some(d.num(&g[0])?);
            s.mu = d.num(&g[1])?;
            if let Some(x) = g.get(2) {
                d.seed.get_or_insert(d.int(x)?);
            }
        }
        PairKind::LjCut => {
            need(1)?;
            s.cutoff = Some(d.num(&g[0])?);
        }
    }
    d.pairs.push(s);
    Ok(())
}

fn pair_coeff(d: &mut Deck, w: &[String], _from_data: Option<()>) -> Result<()> {
    if d.pairs.is_empty() {
        return Err(d.err("pair_coeff before pair_style"));
    }
    let (i0, i1) = d.range(d.arg(w, 1, "type I")?)?;
    let (j0, j1) = d.range(d.arg(w, 2, "type J")?)?;
    let mut rest = &w[3..];
    let idx = if d.pairs.len() > 1 || rest.first().is_some_and(|x| *x == d.pairs[0].name) {
        let name = rest.first().ok_or_else(|| d.err("missing the sub-style name"))?;
        let k = d
            .pairs
            .iter()
            .position(|p| &p.name == name)
            .ok_or_else(|| d.err(format!("`{name}` is not a sub-style of the hybrid pair style")))?;
        rest = &rest[1..];
        k
    } else {
        0
    };
    let vals: Vec<f64> = rest.iter().map(|x| d.num(x)).collect::<Result<_>>()?;
    let (lo, hi) = match d.pairs[idx].kind {
        PairKind::Dpd => (2, 3),
        PairKind::DpdTstat => (1, 2),
        PairKind::DpdExt => (5, 6),
        PairKind::DpdExtTstat => (4, 5),
        PairKind::Sdpd => (3, 3),
        PairKind::LjCut => (2, 3),
    };
    if vals.len() < lo || vals.len() > hi {
        return Err(d.err(format!(
            "pair_coeff of {} takes {lo}–{hi} numbers after I J, got {}",
            d.pairs[idx].name,
            vals.len()
        )));
    }
    for i in i0..=i1 {
        for j in j0..=j1 {
            let key = (i.min(j), i.max(j));
            d.pairs[idx].coeffs.insert(key, vals.clone());
        }
    }
    Ok(())
}

/// A data file's `Pair Coeffs` (i args) or `PairIJ Coeffs` (i j args).
fn read_pair_coeffs(d: &mut Deck, lines: &[String]) -> Result<()> {
    let mut ij = false;
    for l in lines {
        if l.starts_with("PairIJ") {
            ij = true;
            continue;
        }
        if l.starts_with("Pair Coeffs") {
            ij = false;
            continue;
        }
        let mut w: Vec<String> = vec!["pair_coeff".into()];
        let parts: Vec<String> = l.split_whitespace().map(String::from).collect();
        if ij {
            w.extend(parts);
        } else if let Some((first, rest)) = parts.split_first() {
            w.push(first.clone());
            w.push(first.clone());
            w.extend(rest.iter().cloned());
        }
        pair_coeff(d, &w, Some(()))?;
    }
    Ok(())
}

fn fix(d: &mut Deck, w: &[String]) -> Result<()> {
    let a = |k: usize| w.get(k).map(|s| s.as_str()).unwrap_or("");
    let group = a(2);
    let style = a(3);
    let all = |d: &Deck| group == "all" || d.groups.get(group).is_some_and(|ts| (1..=d.types).all(|t| ts.contains(&t)));
    let set_int = |d: &mut Deck, kind: &str, lambda: Option<f64>| -> Result<()> {
        if !all(d) {
            // Refused at the end unless another fix covers the rest (a
            // refusal of that fix names its own line first).
            d.partial.push(format!("line {}: `{}`", d.line, d.command));
        }
        if let Some((k, _)) = &d.integrator
            && k != kind
            && !(k == "shardlow" && kind == "vv")
        {
            return Err(d.err(format!("a second time integrator ({style}) besides {k}")));
        }
        if d.integrator.as_ref().is_none_or(|(k, _)| k != "shardlow") {
            d.integrator = Some((kind.into(), lambda));
        }
        Ok(())
    };
    match style {
        "nve" => {
            if w.len() > 4 {
                return Err(d.err("fix nve options are not translated"));
            }
            set_int(d, "vv", None)?
        }
        "mvv/dpd" => {
            let l = match w.get(4) {
                Some(x) => d.num(x)?,
                None => 0.5,
            };
            set_int(d, "gw-vv", Some(l))?
        }
        "sph" | "meso" => set_int(d, "gw-vv", Some(1.0))?,
        "shardlow" => set_int(d, "shardlow", None)?,
        "enforce2d" => d.note("2-D is native in fluctus (dimension = 2)"),
        "rigid/meso" | "rigid" | "rigid/nve" => {
            return Err(d.err("rigid bodies from LAMMPS groups are not translated yet: write them as [[body]] entries (README, \"Colloids, bodies and driven flows\")"));
        }
        "meso/move" | "move" => {
            return Err(d.err("imposed atom motion is not translated: moving walls are [[body]] slabs with motion"));
        }
        "ave/time" | "ave/correlate" | "ave/chunk" | "print" => d.note("output of LAMMPS only: not translated"),
        s => {
            return Err(
                d.err(format!("fix style `{s}` is not translated (nve, mvv/dpd, sph, meso, shardlow, enforce2d)"))
            );
        }
    }
    Ok(())
}

/// The case (and data file) from the deck's state.
fn finish(mut d: Deck, data_name: &str) -> Result<Translation> {
    d.line = 0;
    d.command = "(end of deck)".into();
    let file = d.file.clone();
    let end = |why: String| Error::input(file.as_str(), "(deck)", why);
    if !d.has_box {
        return Err(end("the deck creates no box (create_box or read_data)".into()));
    }
    if d.pairs.is_empty() {
        return Err(end("the deck has no pair_style".into()));
    }
    let (int_kind, lambda) = d.integrator.clone().ok_or_else(|| {
        end("no time integration (fix nve, mvv/dpd, sph/meso, shardlow): the atoms would not move".into())
    })?;
    let dt = d.dt.unwrap_or(match d.units.as_deref().unwrap_or("lj") {
        "lj" => 0.005,
        "real" => 1.0,
        "metal" => 0.001,
        "micro" => 2.0,
        "nano" => 0.00045,
        "electron" => 0.001,
        _ => 1e-8,
    });
    if d.runs.is_empty() {
        return Err(end("the deck has no run".into()));
    }
    if let Some(p) = d.partial.first() {
        return Err(end(format!("{p} integrates only some atoms: fluctus integrates every particle with one scheme")));
    }
    // One kT: every thermostat's T.
    let temps: Vec<f64> = d.pairs.iter().filter_map(|p| p.temperature).collect();
    let t = temps.first().copied().unwrap_or(d.velocity_t.unwrap_or(0.0));
    if temps.iter().any(|&x| x != t) {
        return Err(end(format!("the pair styles name different temperatures ({temps:?}); fluctus has one kT")));
    }
    let kt = d.kb * t;
    if let Some(v) = d.velocity_t
        && v != t
    {
        d.notes
            .push(format!("velocity create at T = {v}, the thermostat at T = {t}: fluctus starts at the thermostat's"));
    }
    if d.velocity_t.is_none() {
        d.notes.push("the deck sets no velocities (LAMMPS starts at rest): fluctus starts from Maxwell–Boltzmann at kT; compare after equilibration".into());
    }
    for t in 1..=d.types {
        if !d.masses.contains_key(&t) {
            return Err(end(format!("atom type {t} has no mass (a mass command or a Masses section)")));
        }
    }
    // Every species pair's physics.
    let mut pair_entries: Vec<toml::Table> = Vec::new();
    for i in 1..=d.types {
        for j in i..=d.types {
            let mut any = false;
            for p in &d.pairs {
                let c = match p.coeffs.get(&(i, j)) {
                    Some(c) => c.clone(),
                    None if p.kind == PairKind::LjCut => {
                        // LAMMPS's default geometric mixing of lj/cut.
                        let (Some(a), Some(b)) = (p.coeffs.get(&(i, i)), p.coeffs.get(&(j, j))) else { continue };
                        let cut = |c: &Vec<f64>| c.get(2).copied().or(p.cutoff).unwrap_or(0.0);
                        vec![(a[0] * b[0]).sqrt(), (a[1] * b[1]).sqrt(), (cut(a) * cut(b)).sqrt()]
                    }
                    None => continue,
                };
                any = true;
                let mut e = toml::Table::new();
                e.insert("between".into(), toml::Value::Array(vec![format!("t{i}").into(), format!("t{j}").into()]));
                let rc = |k: usize| c.get(k).copied().or(p.cutoff).unwrap_or(0.0);
                match p.kind {
                    PairKind::Dpd => {
                        e.insert("model".into(), "dpd".into());
                        e.insert("a".into(), c[0].into());
                        e.insert("gamma".into(), c[1].into());
                        e.insert("cutoff".into(), rc(2).into());
                    }
                    PairKind::DpdTstat => {
                        e.insert("model".into(), "dpd-tstat".into());
                        e.insert("gamma".into(), c[0].into());
                        e.insert("cutoff".into(), rc(1).into());
                    }
                    PairKind::DpdExt => {
                        e.insert("model".into(), "dpd-ext".into());
                        e.insert("a".into(), c[0].into());
                        e.insert("gamma_parallel".into(), c[1].into());
                        e.insert("gamma_perpendicular".into(), c[2].into());
                        e.insert("s_parallel".into(), c[3].into());
                        e.insert("s_perpendicular".into(), c[4].into());
                        e.insert("cutoff".into(), rc(5).into());
                    }
                    PairKind::DpdExtTstat => {
                        e.insert("model".into(), "dpd-ext-tstat".into());
                        e.insert("gamma_parallel".into(), c[0].into());
                        e.insert("gamma_perpendicular".into(), c[1].into());
                        e.insert("s_parallel".into(), c[2].into());
                        e.insert("s_perpendicular".into(), c[3].into());
                        e.insert("cutoff".into(), rc(4).into());
                    }
                    PairKind::LjCut => {
                        e.insert("model".into(), "lj".into());
                        e.insert("epsilon".into(), c[0].into());
                        e.insert("sigma".into(), c[1].into());
                        e.insert("cutoff".into(), rc(2).into());
                        e.insert("shift".into(), d.lj_shift.into());
                    }
                    PairKind::Sdpd => {
                        // LAMMPS stores rho0, c0 per type I and h per pair.
                        if let Some(r) = d.rho_set
                            && r != c[0]
                        {
                            return Err(end(format!(
                                "set sph/rho {r} differs from rho0 = {} of pair {i} {j}: fluctus starts the density at rho0",
                                c[0]
                            )));
                        }
                        e.insert("model".into(), "sdpd".into());
                        e.insert("kernel".into(), "lucy".into());
                        e.insert("h".into(), c[2].into());
                        e.insert("eta".into(), p.mu.into());
                        e.insert("zeta".into(), 0.0.into());
                        e.insert("eos".into(), "tait".into());
                        e.insert("c0".into(), c[1].into());
                        e.insert("rho0".into(), c[0].into());
                        e.insert("tait_gamma".into(), 7.0.into());
                        e.insert("viscous_form".into(), "general".into());
                        e.insert("density".into(), "continuity".into());
                    }
                }
                pair_entries.push(e);
            }
            if !any {
                return Err(end(format!("types {i} and {j} have no pair_coeff (these styles do not mix)")));
            }
        }
    }
    // Particles: counts, a lattice, or a data file.
    let mut particles: Vec<toml::Table> = Vec::new();
    if !d.atoms.is_empty() {
        d.check_placed()?;
        d.place_lattice_fill();
    }
    let use_data = !d.atoms.is_empty();
    if use_data && !d.random.is_empty() {
        let s = d.random[0].2;
        d.place_random(s);
    }
    let mut data_out = None;
    if use_data {
        let style = d.atom_style.unwrap_or(AtomStyle::Atomic);
        let rho = d.rho_set;
        let atoms = d
            .atoms
            .iter()
            .enumerate()
            .map(|(k, (t, x, v, img))| super::data::Atom {
                id: k as u64 + 1,
                kind: *t,
                x: *x,
                image: *img,
                v: *v,
                rho: (style == AtomStyle::Sph).then_some(rho.unwrap_or(1.0)),
            })
            .collect();
        let df = DataFile {
            path: data_name.into(),
            style,
            types: d.types,
            lo: d.lo,
            hi: d.hi,
            masses: d.masses.clone(),
            atoms,
            pair_coeffs: vec![],
            has_velocities: false,
        };
        let mut df = df;
        if !df.atoms.iter().all(|a| a.v.is_some()) {
            for a in &mut df.atoms {
                a.v = None;
            }
        }
        if d.dim == 2 {
            df.lo[2] = -0.5;
            df.hi[2] = 0.5;
        }
        data_out = Some((
            data_name.to_string(),
            df.to_text(&format!("LAMMPS data file from {} (fluctus import-lammps)", d.file)),
        ));
        for t in 1..=d.types {
            let mut p = toml::Table::new();
            p.insert("species".into(), format!("t{t}").into());
            p.insert("from".into(), data_name.into());
            p.insert("type".into(), (t as i64).into());
            if df.count_of(t) == 0 {
                d.notes.push(format!("atom type {t} has no atoms"));
                continue;
            }
            particles.push(p);
        }
    } else {
        for t in 1..=d.types {
            let n: u64 = d.random.iter().filter(|r| r.0 == t).map(|r| r.1).sum();
            let lattice = d.lattice_fill.filter(|f| f.0 == t);
            if n == 0 && lattice.is_none() {
                d.notes.push(format!("atom type {t} has no atoms"));
                continue;
            }
            if n > 0 && lattice.is_some() {
                return Err(end(format!(
                    "atom type {t} is both on a lattice and placed at random: give them two types"
                )));
            }
            let mut p = toml::Table::new();
            p.insert("species".into(), format!("t{t}").into());
            p.insert("mass".into(), d.masses[&t].into());
            match lattice {
                Some((_, a)) => {
                    p.insert("lattice".into(), "sc".into());
                    p.insert("spacing".into(), a.into());
                }
                None => {
                    p.insert("count".into(), (n as i64).into());
                }
            }
            particles.push(p);
        }
    }
    // Species named by `labelmap atom` (else t1, t2, …).
    let name = |t: u32| d.labels.get(&t).cloned().unwrap_or_else(|| format!("t{t}"));
    let renamed = |v: &toml::Value| -> toml::Value {
        match v.as_str().and_then(|s| s.strip_prefix('t')).and_then(|x| x.parse::<u32>().ok()) {
            Some(t) => toml::Value::String(name(t)),
            None => v.clone(),
        }
    };
    for p in &mut particles {
        let v = renamed(&p["species"]);
        p.insert("species".into(), v);
    }
    for e in &mut pair_entries {
        let b: Vec<toml::Value> = e["between"].as_array().map(|b| b.iter().map(renamed).collect()).unwrap_or_default();
        e.insert("between".into(), toml::Value::Array(b));
    }
    // fluctus's continuity density has one initial value: one SDPD species.
    if let Some(p) = d.pairs.iter().find(|p| p.kind == PairKind::Sdpd)
        && particles.len() > 1
    {
        return Err(Error::input(
            file.as_str(),
            p.line.split(':').next().unwrap_or("(deck)"),
            format!(
                "{}: {} atom types with SDPD: fluctus evolves the continuity density (as fix sph) for one species only (a mixture needs density = \"summation\", which LAMMPS lacks)",
                p.line.split_once(": ").map_or("", |x| x.1),
                particles.len()
            ),
        ));
    }
    // Pairs of a type without atoms are dropped (the case has no such species).
    let present: Vec<String> =
        particles.iter().filter_map(|p| p.get("species").and_then(|s| s.as_str()).map(String::from)).collect();
    pair_entries.retain(|e| {
        e["between"]
            .as_array()
            .is_some_and(|b| b.iter().all(|s| s.as_str().is_some_and(|s| present.iter().any(|p| p == s))))
    });
    let total: u64 = d.runs.iter().sum();
    let equilibration: u64 = total - d.runs.last().copied().unwrap_or(0);
    let mut case = toml::Table::new();
    let mut system = toml::Table::new();
    system.insert("dimension".into(), (d.dim as i64).into());
    system
        .insert("box".into(), toml::Value::Array((0..d.dim).map(|k| toml::Value::Float(d.hi[k] - d.lo[k])).collect()));
    system.insert("kT".into(), kt.into());
    system.insert("seed".into(), (d.seed.unwrap_or(1) as i64 % (1 << 47)).into());
    case.insert("system".into(), system.into());
    case.insert("particles".into(), toml::Value::Array(particles.into_iter().map(toml::Value::Table).collect()));
    case.insert("pair".into(), toml::Value::Array(pair_entries.into_iter().map(toml::Value::Table).collect()));
    let mut it = toml::Table::new();
    it.insert("kind".into(), int_kind.clone().into());
    if let Some(l) = lambda {
        it.insert("lambda".into(), l.into());
    }
    it.insert("dt".into(), dt.into());
    it.insert("steps".into(), (total as i64).into());
    it.insert("equilibration".into(), (equilibration as i64).into());
    case.insert("integrator".into(), it.into());
    let mut out = toml::Table::new();
    out.insert("thermo_every".into(), (d.thermo as i64).into());
    if d.dump > 0 {
        out.insert("dump_every".into(), (d.dump as i64).into());
    }
    case.insert("output".into(), out.into());
    let mut head = format!(
        "# Translated from the LAMMPS deck {} by fluctus import-lammps {}.\n",
        d.file,
        env!("CARGO_PKG_VERSION")
    );
    let units = d.units.clone().unwrap_or_else(|| "lj".into());
    head += &format!(
        "# units {units}: kT = k_B T = {:e} x {t} = {kt:e} (energy units of `{units}`; LAMMPS prints T, fluctus kT).\n",
        d.kb
    );
    head += "# LAMMPS's noise (and its random positions) cannot be reproduced: the statistics of this case\n# and of the deck are comparable (fluctus compare), the trajectories are not.\n";
    if d.runs.len() > 1 {
        head += &format!("# The deck's runs {:?}: all but the last are the equilibration.\n", d.runs);
    }
    if use_data {
        head += &format!("# The atoms ({}) are in {data_name}, in the deck's creation order.\n", d.atoms.len());
    }
    for n in &d.notes {
        head += &format!("# note: {n}\n");
    }
    // In the order of a hand-written case: system, particles, pair, integrator, output.
    let mut body = String::new();
    for key in ["system", "particles", "pair", "integrator", "output"] {
        let mut one = toml::Table::new();
        if let Some(v) = case.remove(key) {
            one.insert(key.into(), v);
        }
        body += &toml::to_string(&one).map_err(|e| Error::Other(e.to_string()))?;
        body += "\n";
    }
    Ok(Translation { case: head + "\n" + &body, data: data_out, notes: d.notes })
}
