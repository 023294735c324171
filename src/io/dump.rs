//! LAMMPS text dump (`output.dump_every`): the frames of a run as LAMMPS
//! `dump custom … id type x y z vx vy vz ix iy iz` writes them, which OVITO,
//! VMD and MDAnalysis (`LAMMPSDUMP`) read.
//!
//! Per frame: `ITEM: TIMESTEP`, `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS pp
//! pp pp` (lo hi per axis; 2-D gets z from −½ to ½, as a LAMMPS 2-D box),
//! then `ITEM: ATOMS id type x y z vx vy vz ix iy iz`, one line per particle
//! in tag order, with the case's LAMMPS ids and types (a data file's,
//! else id = tag + 1 and type = species index + 1 in `[[particles]]` order), x the position inside the box, ix the image
//! count, so that the unwrapped position is x + ix L. Numbers are written in
//! the shortest form that reads back to the same f64, so a dump gives back
//! the run's positions and velocities bit for bit.
//!
//! A frame is appended (O(1) in the file's length) and flushed; on a
//! checkpoint the file is synced. A restart drops every frame after the
//! checkpoint's step, and a frame a crash left incomplete, before it
//! appends.

use crate::case::ResolvedCase;
use crate::error::{Error, Result};
use crate::sim::{Engine, Frame};
use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Appends frames to a LAMMPS dump file.
#[derive(Debug)]
pub struct DumpWriter {
    path: PathBuf,
    file: File,
    n: usize,
    dim: usize,
    edges: Vec<f64>,
    /// LAMMPS type (species index + 1) and id by tag.
    types: Vec<u32>,
    ids: Vec<u64>,
    last_step: Option<u64>,
}

impl DumpWriter {
    /// A new, empty dump file at `path` (replacing any old one) for the
    /// particles of `case`: its LAMMPS ids and types
    /// ([`crate::case::ResolvedCase::atom_ids`], `atom_types`).
    pub fn create(path: &Path, e: &dyn Engine, case: &ResolvedCase) -> Result<Self> {
        let file = File::create(path).map_err(|err| Error::io(path, err))?;
        Self::with_file(path, file, e, case, None)
    }

    /// Restart: keeps the complete frames of `path` up to step `after`,
    /// truncates the rest, and appends after them. Creates the file if it
    /// does not exist. A kept frame must hold the engine's particle count.
    pub fn open_append(path: &Path, e: &dyn Engine, case: &ResolvedCase, after: u64) -> Result<Self> {
        if !path.exists() {
            return Self::create(path, e, case);
        }
        let (keep_bytes, last) = scan(path, e.particles(), after)?;
        let file = OpenOptions::new().read(true).write(true).open(path).map_err(|err| Error::io(path, err))?;
        file.set_len(keep_bytes).map_err(|err| Error::io(path, err))?;
        let mut w = Self::with_file(path, file, e, case, last)?;
        w.file.seek(SeekFrom::End(0)).map_err(|err| Error::io(path, err))?;
        Ok(w)
    }

    fn with_file(path: &Path, file: File, e: &dyn Engine, case: &ResolvedCase, last_step: Option<u64>) -> Result<Self> {
        let ids = case.atom_ids();
        let by_species = case.atom_types();
        if ids.len() != e.particles() {
            return Err(Error::Other(format!(
                "{}: {} atom ids for {} particles",
                path.display(),
                ids.len(),
                e.particles()
            )));
        }
        Ok(DumpWriter {
            path: path.to_path_buf(),
            file,
            n: e.particles(),
            dim: e.dimension(),
            edges: e.box_edges(),
            types: e.species_by_tag().iter().map(|&s| by_species.get(s as usize).copied().unwrap_or(0)).collect(),
            ids,
            last_step,
        })
    }

    /// Appends one frame (a frame at the last frame's step is already there
    /// and skipped); the frame is written whole and flushed.
    pub fn append(&mut self, f: &Frame) -> Result<()> {
        let (n, d) = (self.n, self.dim);
        if f.positions.len() != n * d || f.velocities.len() != n * d || f.images.len() != n * d {
            return Err(Error::Other(format!(
                "{}: frame at step {} does not hold {n} particles in {d}-D",
                self.path.display(),
                f.step
            )));
        }
        match self.last_step {
            Some(last) if f.step == last => return Ok(()),
            Some(last) if f.step < last => {
                return Err(Error::Other(format!(
                    "{}: frame at step {} comes after one at step {last}",
                    self.path.display(),
                    f.step
                )));
            }
            _ => {}
        }
        let mut s = String::with_capacity(64 * n + 256);
        let _ = write!(s, "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n", f.step);
        for k in 0..3 {
            match self.edges.get(k) {
                Some(l) if k < d => {
                    let _ = writeln!(s, "0 {l:?}");
                }
                _ => s.push_str("-0.5 0.5\n"),
            }
        }
        s.push_str("ITEM: ATOMS id type x y z vx vy vz ix iy iz\n");
        for i in 0..n {
            let _ = write!(s, "{} {}", self.ids[i], self.types[i]);
            for part in [&f.positions, &f.velocities] {
                for k in 0..3 {
                    if k < d {
                        let _ = write!(s, " {:?}", part[i * d + k]);
                    } else {
                        s.push_str(" 0");
                    }
                }
            }
            for k in 0..3 {
                let _ = write!(s, " {}", if k < d { f.images[i * d + k] } else { 0 });
            }
            s.push('\n');
        }
        self.file.write_all(s.as_bytes()).map_err(|err| Error::io(&self.path, err))?;
        self.file.flush().map_err(|err| Error::io(&self.path, err))?;
        self.last_step = Some(f.step);
        Ok(())
    }

    /// Makes the frames written so far durable.
    pub fn sync(&self) -> Result<()> {
        self.file.sync_data().map_err(|err| Error::io(&self.path, err))
    }
}

/// The byte length of the complete frames of `path` with step ≤ `after`
/// (stopping at the first later, incomplete or malformed frame), and the
/// step of the last of them.
fn scan(path: &Path, n: usize, after: u64) -> Result<(u64, Option<u64>)> {
    let file = File::open(path).map_err(|err| Error::io(path, err))?;
    let mut r = BufReader::new(file);
    let (mut offset, mut keep, mut last) = (0u64, 0u64, None);
    let mut line = String::new();
    let read = |r: &mut BufReader<File>, line: &mut String| -> Result<Option<usize>> {
        line.clear();
        let k = r.read_line(line).map_err(|err| Error::io(path, err))?;
        Ok((k > 0 && line.ends_with('\n')).then_some(k))
    };
    'frames: loop {
        let start = offset;
        // Header: 9 lines; the step on line 2 and N on line 4.
        let mut step = None;
        for h in 0..9 {
            let Some(k) = read(&mut r, &mut line)? else { break 'frames };
            offset += k as u64;
            let t = line.trim();
            match h {
                0 if t != "ITEM: TIMESTEP" => {
                    // Not a torn end (that ends inside a frame): damage.
                    return Err(Error::Other(format!(
                        "{}: no frame starts at byte {start} (`{}`): the dump is damaged; move it away to start a new one",
                        path.display(),
                        t.chars().take(40).collect::<String>()
                    )));
                }
                1 => step = t.parse::<u64>().ok(),
                3 if t.parse::<usize>().ok() != Some(n) => {
                    return Err(Error::Other(format!(
                        "{}: the frame at byte {start} does not hold {n} particles (the run's); move the file away to start a new one",
                        path.display()
                    )));
                }
                _ => {}
            }
        }
        let Some(step) = step else { break };
        if step > after {
            break;
        }
        for _ in 0..n {
            let Some(k) = read(&mut r, &mut line)? else { break 'frames };
            offset += k as u64;
        }
        keep = offset;
        last = Some(step);
    }
    Ok((keep, last))
}
