//! H5MD 1.1 trajectories (`trajectory.h5`), written with the pure-Rust
//! `hdf5-pure` crate (no HDF5 C library at build or run time).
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
//! /parameters                            attr dt = time step (float64)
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
//! supports 3-dimensional simulation boxes"); use h5py.
//!
//! # How frames are appended
//!
//! `hdf5-pure` 0.47 grows only rank-1 datasets in place, so each frame is one
//! edit session whose single commit
//! * replaces every `value` dataset by one a frame longer (the old contents
//!   plus the new frame; a delete and a create at the same path in one commit
//!   is an atomic replacement), and
//! * appends to the rank-1 `step`/`time` datasets.
//!
//! The commit writes the new objects first and repoints the superblock last, so
//! a crash (even mid-commit) leaves the file at its previous frame count. The
//! price is that appending frame F rewrites all F frames: the cost of a frame
//! grows linearly with the frames already written (quadratic over a run), so
//! keep `trajectory_every` such that runs hold tens to a few hundred frames.
//! Free space is persisted on disk (`FsmAggr`, persist = true) so space freed
//! by a replacement is reused by later frames instead of growing the file.
//! [`TrajectoryWriter::compact`] rewrites the file compactly.
//!
//! The file is opened for one frame and closed again, so no lock is held
//! between frames and h5py can read during a run: open, read, close. While a
//! frame is being written the writer holds an exclusive OS lock, so a reader
//! that uses HDF5 file locking (h5py's default) can fail to open with "unable
//! to lock file" at that moment (retry), while one that opens with
//! `h5py.File(path, "r", locking=False)` reads the last committed frame. A
//! reader that *keeps* the file open (an open `h5py.File`, an MDAnalysis
//! `Universe`) holds a shared lock that blocks the writer: `append` then waits
//! up to [`LOCK_WAIT`] (with a warning in the log) and fails after that. Do
//! not keep a lock-free handle open across frames either: a later frame may
//! reuse the space it is reading.
//!
//! Memory: appending frame F holds one element's F frames (F·N·D·8 bytes) at
//! a time.

use crate::error::{Error, Result};
use crate::observe::Series;
use crate::sim::{Engine, Frame};
use hdf5_pure::{
    AttrValue, Datatype, File, FileAccessProperties, FileBuilder, FileSpaceStrategy, MaxExtent, SyncPolicy,
};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const TRAJ: &str = "particles/trajectory";
/// The time-dependent elements, as paths below [`TRAJ`].
const ELEMENTS: [&str; 4] = ["position", "velocity", "image", "box/edges"];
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

/// The frames a file is built with: each element's `value` as little-endian
/// bytes of its datatype, in [`ELEMENTS`] order, and the shared steps and times.
struct Frames {
    values: Vec<(Datatype, Vec<u8>)>,
    steps: Vec<i64>,
    times: Vec<f64>,
}

impl Frames {
    fn none() -> Self {
        let f64s = || (hdf5_pure::make_f64_type(), Vec::new());
        Frames {
            values: vec![f64s(), f64s(), (hdf5_pure::make_i32_type(), Vec::new()), f64s()],
            steps: Vec::new(),
            times: Vec::new(),
        }
    }
}

impl TrajectoryWriter {
    /// New file (truncating any old one), holding no frames yet. Species (by
    /// tag) from `e.species_by_tag()`, box from `e.box_edges()`, dimension
    /// `e.dimension()`, N `e.particles()`.
    ///
    /// The file is built beside `path` and renamed over it, so a failure never
    /// leaves a torn file at `path`.
    pub fn create(path: &Path, e: &dyn Engine) -> Result<Self> {
        let w = Self::for_engine(path, e)?;
        w.build(Frames::none(), &[])?;
        Ok(w)
    }

    /// Restart: opens an existing trajectory and drops every frame with
    /// step > `after` (an earlier run may have gone further than the
    /// checkpoint), so that appending continues after it. If the file does not
    /// exist, creates it. The file must hold the engine's particles (number,
    /// dimension and species).
    ///
    /// Frames are dropped from the first one whose step exceeds `after` on (the
    /// steps of a file this writer made increase). Dropping frames, like
    /// continuing a file that does not record its free space (one compacted by
    /// `h5repack`, say), rebuilds the file from the frames it keeps: other
    /// objects a user may have added to it are not kept.
    pub fn open_append(path: &Path, e: &dyn Engine, after: u64) -> Result<Self> {
        if !path.exists() {
            return Self::create(path, e);
        }
        let mut w = Self::for_engine(path, e)?;
        let file = File::open_streaming(path).map_err(|err| w.h5(err))?;
        let steps = w.check_file(&file)?;
        let frames = steps.len();
        let keep = steps.iter().position(|&s| s < 0 || s as u64 > after).unwrap_or(frames);
        let persists = file.file_space_info().is_some_and(|i| i.persist);
        if keep < frames || !persists {
            let kept = w.read_frames(&file, keep as u64)?;
            drop(file);
            w.build(kept, &[])?;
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
        let new_bytes = [le_f64(&f.positions), le_f64(&f.velocities), le_i32(&f.images), le_f64(&self.edges)];
        let file = self.open_rw()?;
        let h5 = |err| self.h5(err);
        let root = file.root();
        for (el, frame_bytes) in ELEMENTS.into_iter().zip(new_bytes) {
            let p = format!("{TRAJ}/{el}/value");
            let old = file.dataset(&p).map_err(h5)?;
            let dtype = old.datatype().map_err(h5)?;
            let mut shape = old.shape().map_err(h5)?;
            let inner = self.inner_shape(el);
            if shape.len() != inner.len() + 1 || shape[1..] != inner[..] || shape[0] != self.frames {
                return Err(
                    self.err(format!("`{el}/value` has shape {shape:?}, expected [{}, {inner:?}]", self.frames))
                );
            }
            // O(frames so far): hdf5-pure 0.47 cannot grow a rank-3 dataset in place.
            let mut bytes = old.read_raw().map_err(h5)?;
            drop(old);
            bytes.extend_from_slice(&frame_bytes);
            shape[0] += 1;
            // Delete + create at one path in one commit: an atomic replacement.
            root.delete(&p).map_err(h5)?;
            root.create_dataset(&p, |b| value_dataset(b, dtype, bytes, &inner, shape[0])).map_err(h5)?;
            file.dataset(&format!("{TRAJ}/{el}/step"))
                .and_then(|mut ds| {
                    ds.append_staged(|a| {
                        a.append_i64(&[step]);
                    })
                })
                .map_err(h5)?;
            file.dataset(&format!("{TRAJ}/{el}/time"))
                .and_then(|mut ds| {
                    ds.append_staged(|a| {
                        a.append_f64(&[f.time]);
                    })
                })
                .map_err(h5)?;
        }
        drop(root);
        file.commit().map_err(h5)?;
        file.close().map_err(h5)?;
        self.frames += 1;
        self.last_step = Some(f.step);
        Ok(())
    }

    /// Frames in the file.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Rewrites the file compactly, dropping the free space the per-frame
    /// replacements leave (the file shrinks to about its payload), through a
    /// temporary file renamed over it. Appending may continue afterwards. Holds
    /// all frames in memory while it runs.
    /// `observables` are written under `/observables/<name>/<column>`.
    pub fn compact(&self, observables: &[Series]) -> Result<()> {
        let file = File::open_streaming(&self.path).map_err(|err| self.h5(err))?;
        let steps = self.check_file(&file)?;
        if steps.len() as u64 != self.frames {
            return Err(self.err(format!("holds {} frames, the writer wrote {}", steps.len(), self.frames)));
        }
        let frames = self.read_frames(&file, self.frames)?;
        drop(file);
        self.build(frames, observables)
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
    fn inner_shape(&self, el: &str) -> Vec<u64> {
        if el == "box/edges" { vec![self.dim as u64] } else { vec![self.n as u64, self.dim as u64] }
    }

    /// Checks that `file` holds this run's particles and that all elements
    /// hold the same frames; returns their steps.
    fn check_file(&self, file: &File) -> Result<Vec<i64>> {
        let h5 = |err| self.h5(err);
        let species = file.dataset(&format!("{TRAJ}/species")).and_then(|ds| ds.read_i32()).map_err(h5)?;
        if species != self.species {
            return Err(self.err(format!(
                "holds {} particles (species by tag) that differ from the run's {}",
                species.len(),
                self.n
            )));
        }
        let mut steps: Option<Vec<i64>> = None;
        for el in ELEMENTS {
            let s = file.dataset(&format!("{TRAJ}/{el}/step")).and_then(|ds| ds.read_i64()).map_err(h5)?;
            let t = file.dataset(&format!("{TRAJ}/{el}/time")).and_then(|ds| ds.shape()).map_err(h5)?;
            let v = file.dataset(&format!("{TRAJ}/{el}/value")).and_then(|ds| ds.shape()).map_err(h5)?;
            let frames = s.len() as u64;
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

    /// The first `keep` frames of `file`.
    fn read_frames(&self, file: &File, keep: u64) -> Result<Frames> {
        let h5 = |err| self.h5(err);
        let mut values = Vec::new();
        for el in ELEMENTS {
            let ds = file.dataset(&format!("{TRAJ}/{el}/value")).map_err(h5)?;
            let bytes = if keep > 0 { ds.read_raw_rows(0, keep).map_err(h5)? } else { Vec::new() };
            values.push((ds.datatype().map_err(h5)?, bytes));
        }
        let rows = |name: &str| file.dataset(&format!("{TRAJ}/position/{name}"));
        let (steps, times) = if keep > 0 {
            (
                rows("step").and_then(|ds| ds.read_i64_rows(0, keep)).map_err(h5)?,
                rows("time").and_then(|ds| ds.read_f64_rows(0, keep)).map_err(h5)?,
            )
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(Frames { values, steps, times })
    }

    /// Writes the whole file, holding `frames`, beside the path and renames it
    /// over the path.
    fn build(&self, frames: Frames, observables: &[Series]) -> Result<()> {
        let mut b = FileBuilder::new();
        b.with_file_space_strategy(FileSpaceStrategy::FsmAggr, true, 1);

        let mut h5md = b.create_group("h5md");
        h5md.set_attr("version", AttrValue::I32Array(vec![1, 1]));
        let mut author = h5md.create_group("author");
        author.set_attr("name", AttrValue::VarLenString(author_name()));
        h5md.add_group(author.finish());
        let mut creator = h5md.create_group("creator");
        creator.set_attr("name", AttrValue::VarLenString("fluctus".into()));
        creator.set_attr("version", AttrValue::VarLenString(env!("CARGO_PKG_VERSION").into()));
        h5md.add_group(creator.finish());
        b.add_group(h5md.finish());

        let count = frames.steps.len() as u64;
        let mut values = frames.values.into_iter();
        let mut series = |g: &mut hdf5_pure::GroupBuilder, el: &str| {
            if let Some((dtype, bytes)) = values.next() {
                value_dataset(g.create_dataset("value"), dtype, bytes, &self.inner_shape(el), count);
            }
            g.create_dataset("step")
                .with_i64_data(&frames.steps)
                .with_shape(&[count])
                .with_maxshape(&[MaxExtent::Unlimited])
                .with_chunks(&[512]);
            g.create_dataset("time")
                .with_f64_data(&frames.times)
                .with_shape(&[count])
                .with_maxshape(&[MaxExtent::Unlimited])
                .with_chunks(&[512]);
        };

        let mut particles = b.create_group("particles");
        let mut traj = particles.create_group("trajectory");
        for el in ["position", "velocity", "image"] {
            let mut g = traj.create_group(el);
            series(&mut g, el);
            traj.add_group(g.finish());
        }
        traj.create_dataset("species").with_i32_data(&self.species);
        let mut bx = traj.create_group("box");
        bx.set_attr("dimension", AttrValue::I32(self.dim as i32));
        bx.set_attr("boundary", AttrValue::VarLenStringArray(vec!["periodic".into(); self.dim]));
        let mut edges = bx.create_group("edges");
        series(&mut edges, "box/edges");
        bx.add_group(edges.finish());
        traj.add_group(bx.finish());
        particles.add_group(traj.finish());
        b.add_group(particles.finish());

        if !observables.is_empty() {
            let mut obs = b.create_group("observables");
            for s in observables {
                let mut g = obs.create_group(&s.name);
                for (name, v) in &s.columns {
                    g.create_dataset(name).with_f64_data(v).with_shape(&[v.len() as u64]);
                }
                obs.add_group(g.finish());
            }
            b.add_group(obs.finish());
        }

        let mut params = b.create_group("parameters");
        params.set_attr("dt", AttrValue::F64(self.dt));
        b.add_group(params.finish());

        let mut tmp = self.path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        if let Err(err) = b.write(&tmp) {
            let _ = std::fs::remove_file(&tmp);
            return Err(self.h5(err));
        }
        std::fs::rename(&tmp, &self.path).map_err(|err| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(&self.path, err)
        })
    }

    /// Opens the file for one edit session, waiting up to [`LOCK_WAIT`] for a
    /// reader that holds it open.
    fn open_rw(&self) -> Result<File> {
        let props = FileAccessProperties::new().with_sync_policy(SyncPolicy::Always);
        let t0 = Instant::now();
        let mut pause = Duration::from_millis(10);
        let mut warned = false;
        loop {
            match File::open_rw_with_options(&self.path, props) {
                Ok(f) => return Ok(f),
                Err(hdf5_pure::Error::FileLocked(reason)) => {
                    if t0.elapsed() >= LOCK_WAIT {
                        return Err(self.err(format!(
                            "still locked after {} s ({reason}); a reader keeps it open: close it \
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

    fn h5(&self, err: hdf5_pure::Error) -> Error {
        match err {
            hdf5_pure::Error::Io(source) => Error::io(&self.path, source),
            other => self.err(other.to_string()),
        }
    }
}

/// Configures `b` as a `value` dataset: `frames` frames of shape `inner` from
/// `bytes` (little-endian elements of `dtype`), unlimited along the frame axis,
/// one frame per chunk.
fn value_dataset(b: &mut hdf5_pure::DatasetBuilder, dtype: Datatype, bytes: Vec<u8>, inner: &[u64], frames: u64) {
    let shape: Vec<u64> = std::iter::once(frames).chain(inner.iter().copied()).collect();
    let chunks: Vec<u64> = std::iter::once(1).chain(inner.iter().copied()).collect();
    let maxshape: Vec<MaxExtent> =
        std::iter::once(MaxExtent::Unlimited).chain(inner.iter().map(|&d| MaxExtent::Fixed(d))).collect();
    b.with_raw_data(dtype, bytes, shape.iter().product())
        .with_shape(&shape)
        .with_maxshape(&maxshape)
        .with_chunks(&chunks);
}

/// `h5md/author/name`: the user running fluctus.
fn author_name() -> String {
    ["USER", "USERNAME", "LOGNAME"]
        .iter()
        .find_map(|k| std::env::var(k).ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown".into())
}

fn le_f64(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn le_i32(v: &[i32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}
