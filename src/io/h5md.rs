//! H5MD 1.1 trajectories (`trajectory.h5`), written with the pure-Rust
//! `rust-hdf5` crate (no HDF5 C library at build or run time).
//!
//! # Layout
//!
//! ```text
//! /h5md                                  attr version = [1, 1] (int32)
//!     author/                            attr name = $USER (or "unknown")
//!     creator/                           attr name = "fluctus", version = CARGO_PKG_VERSION
//! /particles/trajectory
//!     position/{value, step, time}       value (F, N, D) float64, chunks (1, N, D)
//!     velocity/{value, step, time}       value (F, N, D) float64
//!     image/{value, step, time}          value (F, N, D) int32 (periodic image counts)
//!     species                            (N,) int32, time-independent, species index by tag
//!     box/                               attr dimension = D (int32), boundary = "periodic" × D
//!         edges/{value, step, time}      value (F, D) float64 (constant within a run)
//! /parameters                            attr dt = time step (float64), fluctus_layout = 2
//! /observables/<series>/<column>         (n,) float64: the `[[observe]]` series
//!                                        (the CSV files' columns; written when
//!                                        the run ends)
//! ```
//!
//! Every `step` is `(F,)` int64 and every `time` `(F,)` float64 (= step · dt);
//! all time-dependent elements share the same frames. Particles are in tag
//! order, positions wrapped into the box (unwrapped = position + image · edges),
//! all in the run's reduced units (no `unit` attributes).
//!
//! # Readers
//!
//! h5py reads every file. MDAnalysis' `H5MDReader` reads 3-D files with
//! `convert_units=False` (there are no unit attributes). H5MD holds no
//! topology and MDAnalysis does not recognise the `.h5` suffix, so load it as
//! `u = mda.Universe.empty(N, trajectory=True);
//! u.load_new("trajectory.h5", format="H5MD", convert_units=False)` (or with a
//! topology file). A 2-D run is written truthfully, with `box/dimension = 2`
//! and `(…, 2)` arrays: **MDAnalysis cannot read 2-D files** ("MDAnalysis only
//! supports 3-dimensional simulation boxes"); use h5py. MDAnalysis 2.11 also
//! refuses a file whose `/observables` holds plain datasets (it expects every
//! entry there to be a time series with `value`): read the observables of a
//! finished run with h5py, or from the CSV files.
//!
//! # How frames are appended: O(1) per frame
//!
//! Every `value` dataset is chunked one frame per chunk and unlimited along
//! the frame axis; `step`/`time` are chunked 512 frames per chunk. Appending
//! frame F opens the file, appends one chunk to each `value` and one entry to
//! each `step`/`time` in place, and closes it: its cost does not depend on F
//! (N = 24 000: see the README). The library writes the new chunk at a fresh
//! place, then the chunk indices and object headers, the superblock last, so
//! a crash (SIGKILL) leaves the file at its previous frame count or, if it
//! falls between the headers and the superblock, with only the newest frame
//! unreadable; opening the file for writing again (a restart does) repairs
//! that. Frames are not synced to disk one by one (that would cost one
//! `fdatasync` per dataset per frame): the file is synced when the run ends
//! and at every checkpoint, so a power loss can lose the frames since then.
//!
//! The file is opened for one frame and closed again, so no lock is held
//! between frames and h5py can read during a run: open, read, close. While a
//! frame is being written the writer holds an exclusive OS lock, so a reader
//! that uses HDF5 file locking (h5py's default) can fail to open with "unable
//! to lock file" at that moment (retry), while one that opens with
//! `h5py.File(path, "r", locking=False)` reads the last committed frame. A
//! reader that *keeps* the file open (an open `h5py.File`, an MDAnalysis
//! `Universe`) holds a shared lock that blocks the writer: `append` then waits
//! up to [`LOCK_WAIT`] (with a warning in the log) and fails after that.
//!
//! Memory: appending holds one frame.

use crate::error::{Error, Result};
use crate::observe::Series;
use crate::sim::{Engine, Frame};
use rust_hdf5::{H5File, Hdf5Error};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const TRAJ: &str = "particles/trajectory";
/// The time-dependent elements, as paths below [`TRAJ`].
const ELEMENTS: [&str; 4] = ["position", "velocity", "image", "box/edges"];
/// The layout this writer appends to in place (`/parameters` attribute);
/// files without it (written by fluctus before 0.2) are rebuilt once.
const LAYOUT: i32 = 2;
/// How long [`TrajectoryWriter::append`] waits for a reader to release the file.
pub const LOCK_WAIT: Duration = Duration::from_secs(60);

/// Appends frames to an H5MD trajectory file (see the module documentation).
#[derive(Debug)]
pub struct TrajectoryWriter {
    path: PathBuf,
    /// Particles.
    n: usize,
    /// Dimension.
    dim: usize,
    /// Box edges, written with every frame.
    edges: Vec<f64>,
    /// Species index of each particle, by tag.
    species: Vec<i32>,
    dt: f64,
    /// Frames in the file.
    frames: u64,
    /// Step of the last frame in the file.
    last_step: Option<u64>,
}

/// Frames held in memory (a rebuild of an old file): each element's
/// `value`, and the shared steps and times.
struct Frames {
    positions: Vec<f64>,
    velocities: Vec<f64>,
    images: Vec<i32>,
    edges: Vec<f64>,
    steps: Vec<i64>,
    times: Vec<f64>,
}

impl TrajectoryWriter {
    /// New file (replacing any old one), holding no frames yet. Species (by
    /// tag) from `e.species_by_tag()`, box from `e.box_edges()`, dimension
    /// `e.dimension()`, N `e.particles()`.
    ///
    /// The file is built beside `path` and renamed over it, so a failure never
    /// leaves a torn file at `path`.
    pub fn create(path: &Path, e: &dyn Engine) -> Result<Self> {
        let w = Self::for_engine(path, e)?;
        w.build(None)?;
        Ok(w)
    }

    /// Restart: opens an existing trajectory and drops every frame with
    /// step > `after` (an earlier run may have gone further than the
    /// checkpoint), so that appending continues after it. If the file does not
    /// exist, creates it. The file must hold the engine's particles (number,
    /// dimension and species).
    ///
    /// Frames are dropped from the first one whose step exceeds `after` on (the
    /// steps of a file this writer made increase), by shrinking the datasets
    /// in place. A file of the older layout (rewritten whole per frame, by
    /// fluctus before 0.2) is rebuilt once from the frames it keeps.
    pub fn open_append(path: &Path, e: &dyn Engine, after: u64) -> Result<Self> {
        if !path.exists() {
            return Self::create(path, e);
        }
        let mut w = Self::for_engine(path, e)?;
        let (steps, layout) = {
            let file = H5File::open(path).map_err(|err| w.h5(err))?;
            let steps = w.check_file(&file)?;
            let layout = file
                .root_group()
                .group("parameters")
                .and_then(|g| g.attr("fluctus_layout"))
                .and_then(|a| a.read_numeric::<i32>())
                .ok();
            (steps, layout)
        };
        let frames = steps.len();
        let keep = steps.iter().position(|&s| s < 0 || s as u64 > after).unwrap_or(frames);
        if layout == Some(LAYOUT) {
            // Opening for writing also repairs a frame a crash left half-committed.
            let file = w.open_rw()?;
            if keep < frames {
                for el in ELEMENTS {
                    let mut shape = w.inner_shape(el);
                    shape.insert(0, keep);
                    w.ds(&file, &format!("{TRAJ}/{el}/value"))?.set_extent(&shape).map_err(|err| w.h5(err))?;
                    for s in ["step", "time"] {
                        w.ds(&file, &format!("{TRAJ}/{el}/{s}"))?.set_extent(&[keep]).map_err(|err| w.h5(err))?;
                    }
                }
            }
            file.close().map_err(|err| w.h5(err))?;
        } else {
            let kept = w.read_frames(keep)?;
            w.build(Some(kept))?;
        }
        w.frames = keep as u64;
        w.last_step = keep.checked_sub(1).map(|i| steps[i] as u64);
        Ok(w)
    }

    /// Appends one frame; on return the frame is committed and the file
    /// readable by h5py/MDAnalysis. A frame whose step is the last frame's is
    /// already in the file and is skipped; an earlier step is an error.
    pub fn append(&mut self, f: &Frame) -> Result<()> {
        let nd = self.n * self.dim;
        if f.positions.len() != nd || f.velocities.len() != nd || f.images.len() != nd {
            return Err(self.err(format!(
                "frame at step {} has {}/{}/{} position/velocity/image components, expected {nd}",
                f.step,
                f.positions.len(),
                f.velocities.len(),
                f.images.len()
            )));
        }
        match self.last_step {
            Some(last) if f.step == last => return Ok(()),
            Some(last) if f.step < last => {
                return Err(self.err(format!("frame at step {} comes after one at step {last}", f.step)));
            }
            _ => {}
        }
        let step = i64::try_from(f.step).map_err(|_| self.err(format!("step {} does not fit an int64", f.step)))?;
        let file = self.open_rw()?;
        let h5 = |err| self.h5(err);
        self.ds(&file, &format!("{TRAJ}/position/value"))?.append(&f.positions).map_err(h5)?;
        self.ds(&file, &format!("{TRAJ}/velocity/value"))?.append(&f.velocities).map_err(h5)?;
        self.ds(&file, &format!("{TRAJ}/image/value"))?.append(&f.images).map_err(h5)?;
        self.ds(&file, &format!("{TRAJ}/box/edges/value"))?.append(&self.edges).map_err(h5)?;
        for el in ELEMENTS {
            self.ds(&file, &format!("{TRAJ}/{el}/step"))?.append(&[step]).map_err(h5)?;
            self.ds(&file, &format!("{TRAJ}/{el}/time"))?.append(&[f.time]).map_err(h5)?;
        }
        file.close_no_sync().map_err(h5)?;
        self.frames += 1;
        self.last_step = Some(f.step);
        Ok(())
    }

    /// Frames in the file.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Syncs the file to disk (at checkpoints, so that the trajectory is as
    /// durable as the checkpoint).
    pub fn sync(&self) -> Result<()> {
        let f = std::fs::File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        f.sync_all().map_err(|e| Error::io(&self.path, e))
    }

    /// Ends the run's writing: adds the observables' series under
    /// `/observables/<name>/<column>` (replacing those of an earlier leg of
    /// the run) and syncs the file. Appending may continue afterwards.
    pub fn finish(&self, observables: &[Series]) -> Result<()> {
        let file = self.open_rw()?;
        let h5 = |err| self.h5(err);
        if !observables.is_empty() {
            if file.root_group().group_names().map_err(h5)?.iter().any(|g| g == "observables") {
                file.delete_group("observables").map_err(h5)?;
            }
            let obs = file.create_group("observables").map_err(h5)?;
            for s in observables {
                let g = obs.create_group(&s.name).map_err(h5)?;
                for (name, v) in &s.columns {
                    let ds = g.new_dataset::<f64>().shape([v.len()]).create(name).map_err(h5)?;
                    ds.write_raw(v).map_err(h5)?;
                }
            }
        }
        file.close().map_err(h5)
    }

    fn for_engine(path: &Path, e: &dyn Engine) -> Result<Self> {
        let w = TrajectoryWriter {
            path: path.to_path_buf(),
            n: e.particles(),
            dim: e.dimension(),
            edges: e.box_edges(),
            species: e.species_by_tag(),
            dt: e.dt(),
            frames: 0,
            last_step: None,
        };
        if w.edges.len() != w.dim || w.species.len() != w.n {
            return Err(w.err(format!(
                "the engine reports {} box edges and {} species indices for {} particles in {} dimensions",
                w.edges.len(),
                w.species.len(),
                w.n,
                w.dim
            )));
        }
        Ok(w)
    }

    /// The shape of one frame of `el`.
    fn inner_shape(&self, el: &str) -> Vec<usize> {
        if el == "box/edges" { vec![self.dim] } else { vec![self.n, self.dim] }
    }

    fn ds(&self, file: &H5File, path: &str) -> Result<rust_hdf5::H5Dataset> {
        file.dataset_writer(path).map_err(|err| self.h5(err))
    }

    /// Checks that `file` holds this run's particles and that all elements
    /// hold the same frames; returns their steps.
    fn check_file(&self, file: &H5File) -> Result<Vec<i64>> {
        let h5 = |err| self.h5(err);
        let species = file.dataset(&format!("{TRAJ}/species")).and_then(|ds| ds.read_raw::<i32>()).map_err(h5)?;
        if species != self.species {
            return Err(self.err(format!(
                "holds {} particles (species by tag) that differ from the run's {}",
                species.len(),
                self.n
            )));
        }
        let mut steps: Option<Vec<i64>> = None;
        for el in ELEMENTS {
            let s = file.dataset(&format!("{TRAJ}/{el}/step")).and_then(|ds| ds.read_raw::<i64>()).map_err(h5)?;
            let t = file.dataset(&format!("{TRAJ}/{el}/time")).map_err(h5)?.shape();
            let v = file.dataset(&format!("{TRAJ}/{el}/value")).map_err(h5)?.shape();
            let frames = s.len();
            let inner = self.inner_shape(el);
            if t != [frames] || v.len() != inner.len() + 1 || v[0] != frames || v[1..] != inner[..] {
                return Err(self.err(format!(
                    "`{el}` holds values of shape {v:?} and {frames} steps, {t:?} times; the run needs \
                     [{frames}, {inner:?}] and as many steps and times"
                )));
            }
            match &steps {
                Some(first) if *first != s => {
                    return Err(self.err(format!("`{el}/step` differs from `position/step`")));
                }
                Some(_) => {}
                None => steps = Some(s),
            }
        }
        Ok(steps.unwrap_or_default())
    }

    /// The first `keep` frames of the file.
    fn read_frames(&self, keep: usize) -> Result<Frames> {
        let file = H5File::open(&self.path).map_err(|err| self.h5(err))?;
        let h5 = |err| self.h5(err);
        let nd = self.n * self.dim;
        let rows = |inner: &[usize]| -> (Vec<usize>, Vec<usize>) {
            (vec![0; inner.len() + 1], std::iter::once(keep).chain(inner.iter().copied()).collect())
        };
        let read_f64 = |el: &str| -> Result<Vec<f64>> {
            if keep == 0 {
                return Ok(Vec::new());
            }
            let (s, c) = rows(&self.inner_shape(el));
            file.dataset(&format!("{TRAJ}/{el}/value")).and_then(|ds| ds.read_slice::<f64>(&s, &c)).map_err(h5)
        };
        let images = if keep == 0 {
            Vec::new()
        } else {
            let (s, c) = rows(&[self.n, self.dim]);
            file.dataset(&format!("{TRAJ}/image/value")).and_then(|ds| ds.read_slice::<i32>(&s, &c)).map_err(h5)?
        };
        let steps: Vec<i64> =
            file.dataset(&format!("{TRAJ}/position/step")).and_then(|ds| ds.read_raw::<i64>()).map_err(h5)?;
        let times: Vec<f64> =
            file.dataset(&format!("{TRAJ}/position/time")).and_then(|ds| ds.read_raw::<f64>()).map_err(h5)?;
        let frames = Frames {
            positions: read_f64("position")?,
            velocities: read_f64("velocity")?,
            images,
            edges: read_f64("box/edges")?,
            steps: steps[..keep.min(steps.len())].to_vec(),
            times: times[..keep.min(times.len())].to_vec(),
        };
        if frames.positions.len() != keep * nd || frames.images.len() != keep * nd {
            return Err(self.err(format!("could not read its first {keep} frames")));
        }
        Ok(frames)
    }

    /// Writes the whole file, holding `frames` (if any), beside the path and
    /// renames it over the path.
    fn build(&self, frames: Option<Frames>) -> Result<()> {
        let tmp = crate::io::unique_tmp(&self.path);
        let res = self.build_at(&tmp, frames);
        if let Err(e) = res {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        std::fs::rename(&tmp, &self.path).map_err(|err| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(&self.path, err)
        })
    }

    fn build_at(&self, path: &Path, frames: Option<Frames>) -> Result<()> {
        let h5 = |err| self.h5(err);
        let f = H5File::create(path).map_err(h5)?;
        let h5md = f.create_group("h5md").map_err(h5)?;
        h5md.set_attr_array_numeric::<i32>("version", &[1, 1]).map_err(h5)?;
        h5md.create_group("author").and_then(|g| g.set_attr_string("name", &author_name())).map_err(h5)?;
        let creator = h5md.create_group("creator").map_err(h5)?;
        creator.set_attr_string("name", "fluctus").map_err(h5)?;
        creator.set_attr_string("version", env!("CARGO_PKG_VERSION")).map_err(h5)?;

        let traj = f.create_group("particles").and_then(|p| p.create_group("trajectory")).map_err(h5)?;
        let (n, d) = (self.n, self.dim);
        let series = |g: &rust_hdf5::H5Group, steps: &[i64], times: &[f64]| -> Result<()> {
            let s =
                g.new_dataset::<i64>().shape([0usize]).chunk(&[512]).max_shape(&[None]).create("step").map_err(h5)?;
            let t =
                g.new_dataset::<f64>().shape([0usize]).chunk(&[512]).max_shape(&[None]).create("time").map_err(h5)?;
            if !steps.is_empty() {
                s.append(steps).map_err(h5)?;
                t.append(times).map_err(h5)?;
            }
            Ok(())
        };
        let (steps, times) = frames.as_ref().map_or((&[][..], &[][..]), |fr| (&fr.steps[..], &fr.times[..]));
        for el in ["position", "velocity", "image"] {
            let g = traj.create_group(el).map_err(h5)?;
            let has = frames.as_ref().filter(|fr| !fr.steps.is_empty());
            match el {
                "image" => frames_dataset(&g, &[n, d], has.map(|fr| &fr.images[..])).map_err(h5)?,
                "position" => frames_dataset(&g, &[n, d], has.map(|fr| &fr.positions[..])).map_err(h5)?,
                _ => frames_dataset(&g, &[n, d], has.map(|fr| &fr.velocities[..])).map_err(h5)?,
            }
            series(&g, steps, times)?;
        }
        let sp = traj.new_dataset::<i32>().shape([n]).create("species").map_err(h5)?;
        sp.write_raw(&self.species).map_err(h5)?;
        let bx = traj.create_group("box").map_err(h5)?;
        bx.set_attr_numeric::<i32>("dimension", &(d as i32)).map_err(h5)?;
        bx.set_attr_string_array("boundary", &vec!["periodic"; d]).map_err(h5)?;
        let edges = bx.create_group("edges").map_err(h5)?;
        let has = frames.as_ref().filter(|fr| !fr.steps.is_empty());
        frames_dataset(&edges, &[d], has.map(|fr| &fr.edges[..])).map_err(h5)?;
        series(&edges, steps, times)?;

        let params = f.create_group("parameters").map_err(h5)?;
        params.set_attr_numeric::<f64>("dt", &self.dt).map_err(h5)?;
        params.set_attr_numeric::<i32>("fluctus_layout", &LAYOUT).map_err(h5)?;
        f.close().map_err(h5)
    }

    /// Opens the file for one edit session, waiting up to [`LOCK_WAIT`] for a
    /// reader that holds it open.
    fn open_rw(&self) -> Result<H5File> {
        let t0 = Instant::now();
        let mut pause = Duration::from_millis(10);
        let mut warned = false;
        loop {
            match H5File::open_rw(&self.path) {
                Ok(f) => return Ok(f),
                Err(Hdf5Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    if t0.elapsed() >= LOCK_WAIT {
                        return Err(self.err(format!(
                            "still locked after {} s ({e}); a reader keeps it open: close it \
                             in h5py/MDAnalysis between reads",
                            LOCK_WAIT.as_secs()
                        )));
                    }
                    if !warned && t0.elapsed() >= Duration::from_secs(1) {
                        log::warn!(
                            "{}: locked by a reader that keeps it open; waiting up to {} s for it \
                             to close the file",
                            self.path.display(),
                            LOCK_WAIT.as_secs()
                        );
                        warned = true;
                    }
                    std::thread::sleep(pause);
                    pause = (pause * 2).min(Duration::from_millis(500));
                }
                Err(err) => return Err(self.h5(err)),
            }
        }
    }

    fn err(&self, message: String) -> Error {
        Error::Other(format!("{}: {message}", self.path.display()))
    }

    fn h5(&self, err: Hdf5Error) -> Error {
        match err {
            Hdf5Error::Io(source) => Error::io(&self.path, source),
            other => self.err(other.to_string()),
        }
    }
}

/// The `value` dataset of a time-dependent element in `g`: frames of shape
/// `inner`, one frame per chunk, unlimited along the frame axis; filled with
/// `data` (whole frames) when given.
fn frames_dataset<T: rust_hdf5::H5Type>(
    g: &rust_hdf5::H5Group,
    inner: &[usize],
    data: Option<&[T]>,
) -> std::result::Result<(), Hdf5Error> {
    let shape: Vec<usize> = std::iter::once(0).chain(inner.iter().copied()).collect();
    let chunk: Vec<usize> = std::iter::once(1).chain(inner.iter().copied()).collect();
    let max: Vec<Option<usize>> = std::iter::once(None).chain(inner.iter().map(|&x| Some(x))).collect();
    let v = g.new_dataset::<T>().shape(shape).chunk(&chunk).max_shape(&max).create("value")?;
    if let Some(data) = data {
        v.append(data)?;
    }
    Ok(())
}

/// `h5md/author/name`: the user running fluctus.
fn author_name() -> String {
    ["USER", "USERNAME", "LOGNAME"]
        .iter()
        .find_map(|k| std::env::var(k).ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown".into())
}
