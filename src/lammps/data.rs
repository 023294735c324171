//! LAMMPS data files (`read_data` / `write_data`, LAMMPS doc "read_data"):
//! the initial state of a case (`[[particles]] from = "x.data"`) and what
//! `export-lammps` writes.
//!
//! Read: the header counts (`atoms`, `atom types`, bonds etc. only when
//! zero), an orthogonal box (`xlo xhi`, …; a `xy xz yz` tilt line is refused:
//! triclinic), and the sections `Masses`, `Atoms` (styles `atomic`: `id
//! type x y z [ix iy iz]`; `sph` and its old name `meso`: `id type rho esph
//! cv x y z [ix iy iz]`), `Velocities` (`id vx vy vz`), `Pair Coeffs` /
//! `PairIJ Coeffs` (kept as text for the translator). The style comes from
//! the `Atoms # style` hint, else from the caller. Every other section is
//! refused by name; so are a duplicate id, a missing atom or a type outside
//! `atom types`.

use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Atom styles a data file's `Atoms` section may have here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtomStyle {
    Atomic,
    /// `sph` (and the old `meso`): rho esph cv before x y z.
    Sph,
}

impl AtomStyle {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "atomic" => Some(AtomStyle::Atomic),
            "sph" | "meso" => Some(AtomStyle::Sph),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            AtomStyle::Atomic => "atomic",
            AtomStyle::Sph => "sph",
        }
    }
    /// Columns before x y z.
    fn lead(self) -> usize {
        match self {
            AtomStyle::Atomic => 2,
            AtomStyle::Sph => 5,
        }
    }
}

/// One atom of a data file.
#[derive(Clone, Debug, PartialEq)]
pub struct Atom {
    pub id: u64,
    pub kind: u32,
    pub x: [f64; 3],
    pub image: [i32; 3],
    pub v: Option<[f64; 3]>,
    /// ρ of the `sph` style.
    pub rho: Option<f64>,
}

/// A parsed data file.
#[derive(Clone, Debug, PartialEq)]
pub struct DataFile {
    pub path: String,
    pub style: AtomStyle,
    pub types: u32,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
    /// Mass by type (1-based), when the file has a `Masses` section.
    pub masses: BTreeMap<u32, f64>,
    /// Atoms sorted by id.
    pub atoms: Vec<Atom>,
    /// The `Pair Coeffs` / `PairIJ Coeffs` lines as written (style hint first).
    pub pair_coeffs: Vec<String>,
    pub has_velocities: bool,
}

const IGNORED_ZERO_COUNTS: [&str; 10] = [
    "bonds",
    "angles",
    "dihedrals",
    "impropers",
    "bond types",
    "angle types",
    "dihedral types",
    "improper types",
    "ellipsoids",
    "lines",
];

impl DataFile {
    /// Reads `path`; `style` is used when the `Atoms` line has no hint.
    pub fn read(path: &Path, style: Option<AtomStyle>) -> Result<Self> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| Error::input(&file, "(file)", format!("cannot read: {e}")))?;
        Self::parse(&text, &file, style)
    }

    /// Parses the text of a data file named `file` (for messages).
    pub fn parse(text: &str, file: &str, style: Option<AtomStyle>) -> Result<Self> {
        let err = |line: usize, msg: String| Error::input(file, format!("line {line}"), msg);
        let lines: Vec<&str> = text.lines().collect();
        let mut n_atoms: Option<usize> = None;
        let mut types: Option<u32> = None;
        let mut lo = [f64::NAN; 3];
        let mut hi = [f64::NAN; 3];
        // Header: after the title line, until the first section keyword.
        let mut k = 1;
        while k < lines.len() {
            let raw = lines[k];
            let t = strip(raw);
            if t.is_empty() {
                k += 1;
                continue;
            }
            if is_section(t) {
                break;
            }
            let w: Vec<&str> = t.split_whitespace().collect();
            let num = |s: &str| -> Result<f64> {
                s.parse::<f64>().map_err(|_| err(k + 1, format!("`{s}` is not a number in `{}`", raw.trim())))
            };
            match w.as_slice() {
                [n, "atoms"] => n_atoms = Some(num(n)? as usize),
                [n, "atom", "types"] => types = Some(num(n)? as u32),
                [a, b, lo_, hi_] if lo_.ends_with("lo") && hi_.ends_with("hi") && lo_.len() == 3 => {
                    let axis = match *lo_ {
                        "xlo" => 0,
                        "ylo" => 1,
                        "zlo" => 2,
                        _ => return Err(err(k + 1, format!("unknown box line `{}`", raw.trim()))),
                    };
                    lo[axis] = num(a)?;
                    hi[axis] = num(b)?;
                }
                [_, _, _, "xy", "xz", "yz"] => {
                    return Err(err(
                        k + 1,
                        "the box is triclinic (`xy xz yz` tilt factors); fluctus boxes are orthogonal".into(),
                    ));
                }
                _ => {
                    let count = w.first().and_then(|s| s.parse::<f64>().ok());
                    let what = w[1..].join(" ");
                    match count {
                        Some(c) if IGNORED_ZERO_COUNTS.contains(&what.as_str()) => {
                            if c != 0.0 {
                                return Err(err(
                                    k + 1,
                                    format!("the file has {what} ({c}); fluctus has no bonded interactions"),
                                ));
                            }
                        }
                        Some(_) if what.ends_with("per type") || what.starts_with("extra") => {}
                        _ => return Err(err(k + 1, format!("unknown header line `{}`", raw.trim()))),
                    }
                }
            }
            k += 1;
        }
        let n_atoms = n_atoms.ok_or_else(|| err(1, "the header has no `N atoms` line".into()))?;
        let types = types.ok_or_else(|| err(1, "the header has no `N atom types` line".into()))?;
        for a in 0..3 {
            if !(lo[a].is_finite() && hi[a].is_finite() && hi[a] > lo[a]) {
                return Err(err(1, format!("the box has no valid `{0}lo {0}hi` line", ["x", "y", "z"][a])));
            }
        }
        let mut masses = BTreeMap::new();
        let mut atoms: Vec<Atom> = Vec::new();
        let mut velocities: Vec<(u64, [f64; 3], usize)> = Vec::new();
        let mut pair_coeffs = Vec::new();
        let mut style_used = style;
        while k < lines.len() {
            let t = strip(lines[k]);
            if t.is_empty() {
                k += 1;
                continue;
            }
            let name = t.to_string();
            let hint = lines[k].split_once('#').map(|(_, h)| h.trim().to_string());
            let head = k + 1;
            k += 1;
            // The section's lines: up to the next section keyword.
            let mut body = Vec::new();
            while k < lines.len() {
                let s = strip(lines[k]);
                if is_section(s) {
                    break;
                }
                if !s.is_empty() {
                    body.push((k + 1, s));
                }
                k += 1;
            }
            match name.as_str() {
                "Masses" => {
                    for (ln, s) in body {
                        let w: Vec<&str> = s.split_whitespace().collect();
                        let (Some(t), Some(m)) = (
                            w.first().and_then(|x| x.parse::<u32>().ok()),
                            w.get(1).and_then(|x| x.parse::<f64>().ok()),
                        ) else {
                            return Err(err(ln, format!("a Masses line is `type mass` (got `{s}`)")));
                        };
                        if t == 0 || t > types {
                            return Err(err(ln, format!("type {t} is outside 1..{types} (`atom types`)")));
                        }
                        if !(m.is_finite() && m > 0.0) {
                            return Err(err(ln, format!("mass {m} of type {t} must be > 0")));
                        }
                        masses.insert(t, m);
                    }
                }
                "Atoms" => {
                    let st = match hint.as_deref() {
                        Some(h) if !h.is_empty() => AtomStyle::parse(h).ok_or_else(|| {
                            err(head, format!("atom style `{h}` is not read here (allowed: atomic, sph, meso)"))
                        })?,
                        _ => style.unwrap_or(AtomStyle::Atomic),
                    };
                    style_used = Some(st);
                    for (ln, s) in body {
                        atoms.push(parse_atom(s, st, types).map_err(|m| err(ln, m))?);
                    }
                }
                "Velocities" => {
                    for (ln, s) in body {
                        let w: Vec<&str> = s.split_whitespace().collect();
                        let nums: Option<Vec<f64>> =
                            w.get(1..4).map(|v| v.iter().filter_map(|x| x.parse().ok()).collect());
                        match (w.first().and_then(|x| x.parse::<u64>().ok()), nums) {
                            (Some(id), Some(v)) if v.len() == 3 => velocities.push((id, [v[0], v[1], v[2]], ln)),
                            _ => return Err(err(ln, format!("a Velocities line is `id vx vy vz` (got `{s}`)"))),
                        }
                    }
                }
                "Pair Coeffs" | "PairIJ Coeffs" => {
                    pair_coeffs.push(format!("{name} # {}", hint.unwrap_or_default()));
                    pair_coeffs.extend(body.iter().map(|(_, s)| s.to_string()));
                }
                other => {
                    return Err(err(
                        head,
                        format!(
                            "section `{other}` is not read here (allowed: Masses, Atoms, Velocities, Pair Coeffs, PairIJ Coeffs)"
                        ),
                    ));
                }
            }
        }
        if atoms.len() != n_atoms {
            return Err(err(1, format!("the header says {n_atoms} atoms, the Atoms section has {}", atoms.len())));
        }
        atoms.sort_by_key(|a| a.id);
        if let Some(w) = atoms.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(err(1, format!("atom id {} appears twice", w[0].id)));
        }
        let has_velocities = !velocities.is_empty();
        if has_velocities && velocities.len() != atoms.len() {
            return Err(err(1, format!("{} atoms but {} Velocities lines", atoms.len(), velocities.len())));
        }
        for (id, v, ln) in velocities {
            let Ok(i) = atoms.binary_search_by_key(&id, |a| a.id) else {
                return Err(err(ln, format!("velocity of atom id {id}, which the Atoms section does not have")));
            };
            atoms[i].v = Some(v);
        }
        Ok(DataFile {
            path: file.to_string(),
            style: style_used.unwrap_or(AtomStyle::Atomic),
            types,
            lo,
            hi,
            masses,
            atoms,
            pair_coeffs,
            has_velocities,
        })
    }

    /// Box edges hi − lo.
    pub fn edges(&self) -> [f64; 3] {
        std::array::from_fn(|k| self.hi[k] - self.lo[k])
    }

    /// Atoms of `kind`.
    pub fn count_of(&self, kind: u32) -> usize {
        self.atoms.iter().filter(|a| a.kind == kind).count()
    }

    /// The text of a data file holding this content (`write_data` layout;
    /// numbers in their shortest exact form, so reading it back gives the
    /// same values bit for bit).
    pub fn to_text(&self, title: &str) -> String {
        let mut s = format!("{title}\n\n{} atoms\n{} atom types\n\n", self.atoms.len(), self.types);
        for (k, a) in ["x", "y", "z"].iter().enumerate() {
            let _ = writeln!(s, "{:?} {:?} {a}lo {a}hi", self.lo[k], self.hi[k]);
        }
        if !self.masses.is_empty() {
            s.push_str("\nMasses\n\n");
            for (t, m) in &self.masses {
                let _ = writeln!(s, "{t} {m:?}");
            }
        }
        let _ = write!(s, "\nAtoms # {}\n\n", self.style.name());
        for a in &self.atoms {
            let _ = write!(s, "{} {}", a.id, a.kind);
            if self.style == AtomStyle::Sph {
                let _ = write!(s, " {:?} 0 1", a.rho.unwrap_or(1.0));
            }
            let _ = writeln!(s, " {:?} {:?} {:?} {} {} {}", a.x[0], a.x[1], a.x[2], a.image[0], a.image[1], a.image[2]);
        }
        if self.atoms.iter().all(|a| a.v.is_some()) && !self.atoms.is_empty() {
            s.push_str("\nVelocities\n\n");
            for a in &self.atoms {
                let v = a.v.unwrap_or_default();
                let _ = writeln!(s, "{} {:?} {:?} {:?}", a.id, v[0], v[1], v[2]);
            }
        }
        s
    }
}

/// The line without its comment, trimmed.
fn strip(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

fn is_section(t: &str) -> bool {
    let first = t.split_whitespace().next().unwrap_or("");
    first.chars().next().is_some_and(|c| c.is_ascii_uppercase())
        && !t.chars().next().is_some_and(|c| c.is_ascii_digit() || c == '-')
}

fn parse_atom(s: &str, style: AtomStyle, types: u32) -> std::result::Result<Atom, String> {
    let w: Vec<&str> = s.split_whitespace().collect();
    let lead = style.lead();
    let shape = match style {
        AtomStyle::Atomic => "id type x y z [ix iy iz]",
        AtomStyle::Sph => "id type rho esph cv x y z [ix iy iz]",
    };
    if w.len() != lead + 3 && w.len() != lead + 6 {
        return Err(format!("an Atoms line of style {} is `{shape}` (got {} columns: `{s}`)", style.name(), w.len()));
    }
    let id: u64 = w[0].parse().map_err(|_| format!("atom id `{}` is not a positive integer", w[0]))?;
    let kind: u32 = w[1].parse().map_err(|_| format!("atom type `{}` is not a positive integer", w[1]))?;
    if id == 0 {
        return Err("atom id 0: ids start at 1".into());
    }
    if kind == 0 || kind > types {
        return Err(format!("atom type {kind} is outside 1..{types} (`atom types`)"));
    }
    let f = |c: &str| -> std::result::Result<f64, String> {
        c.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("`{c}` is not a finite number"))
    };
    let rho = if style == AtomStyle::Sph { Some(f(w[2])?) } else { None };
    let x = [f(w[lead])?, f(w[lead + 1])?, f(w[lead + 2])?];
    let mut image = [0; 3];
    if w.len() == lead + 6 {
        for k in 0..3 {
            image[k] =
                w[lead + 3 + k].parse().map_err(|_| format!("image flag `{}` is not an integer", w[lead + 3 + k]))?;
        }
    }
    Ok(Atom { id, kind, x, image, v: None, rho })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "LAMMPS data file\n\n 3 atoms\n 2 atom types\n 0 bonds\n\n0.0 5.0 xlo xhi\n0 5 ylo yhi\n-0.5 0.5 zlo zhi\n\nMasses\n\n1 1.0\n2 2.5 # heavy\n\nAtoms # atomic\n\n7 2 1.0 2.0 0.0 1 0 -1\n2 1 0.5 0.25 0.125\n3 1 4.9 4.9 0.0 0 0 0\n\nVelocities\n\n2 0.1 0.2 0.3\n3 -1 0 0\n7 1e-3 2e-3 3e-3\n";

    #[test]
    fn reads_atoms_in_id_order_with_images_masses_and_velocities() {
        let d = DataFile::parse(TEXT, "t.data", None).unwrap();
        assert_eq!(d.atoms.iter().map(|a| a.id).collect::<Vec<_>>(), vec![2, 3, 7]);
        assert_eq!(d.atoms[2].image, [1, 0, -1]);
        assert_eq!(d.atoms[2].v, Some([1e-3, 2e-3, 3e-3]));
        assert_eq!(d.masses[&2], 2.5);
        assert_eq!(d.edges(), [5.0, 5.0, 1.0]);
        assert_eq!(d.count_of(1), 2);
        // What it writes reads back the same.
        let again = DataFile::parse(&d.to_text("again"), "u.data", None).unwrap();
        assert_eq!(again.atoms, d.atoms);
        assert_eq!(again.masses, d.masses);
        assert_eq!((again.lo, again.hi), (d.lo, d.hi));
    }

    #[test]
    fn refusals_name_the_line() {
        for (edit, line, what) in [
            (TEXT.replace("-0.5 0.5 zlo zhi", "-0.5 0.5 zlo zhi\n0 0 0 xy xz yz"), "line 10", "triclinic"),
            (TEXT.replace(" 0 bonds", " 4 bonds"), "line 5", "bonds"),
            (TEXT.replace("7 2 1.0", "7 3 1.0"), "line 18", "outside 1..2"),
            (TEXT.replace("Atoms # atomic", "Atoms # full"), "line 16", "full"),
            (TEXT.replace("3 1 4.9 4.9 0.0 0 0 0", "2 1 4.9 4.9 0.0 0 0 0"), "line 1", "twice"),
            (TEXT.replace("Velocities", "Bonds"), "line 22", "Bonds"),
        ] {
            let e = DataFile::parse(&edit, "t.data", None).unwrap_err().to_string();
            assert!(e.contains("t.data") && e.contains(line) && e.contains(what), "{e}");
        }
    }
}
