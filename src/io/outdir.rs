//! The output folder of a run: owned by one run at a time, and never holding
//! an earlier run's results beside a new run's.
//!
//! * **Ownership.** `fluctus.lock` in the folder is held with an exclusive OS
//!   file lock (`flock`) for the whole run and names the owner's pid. The OS
//!   releases the lock when the process ends in any way (kill -9 included), so
//!   a lock file left by a dead run is taken over silently; a live owner makes
//!   a second run into the same folder an input error (exit 2).
//! * **Stale results.** A fresh run (not a restart) moves the results an
//!   earlier run left in the folder — the files fluctus writes, by name: the
//!   summary, `thermo.csv`, the checkpoint, the trajectory and the
//!   observables' CSV and PNG files — into `previous-K/` (K = 1, 2, … the first
//!   free), with a warning, before it writes anything. Other files are left
//!   alone. A restart continues the folder's files.
//! * **Temporary files** carry the writer's pid ([`super::unique_tmp`]); the
//!   owner removes the ones dead runs left.

use crate::error::{Error, Result};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name.
pub const LOCK: &str = "fluctus.lock";

/// Names of the series the observables write (each as `.csv` and `.png`).
pub const SERIES: [&str; 7] =
    ["stress_acf", "vacf", "msd", "rdf", "velocity_distribution", "configurational_temperature", "transverse_current"];

/// A locked output folder; the lock is released on drop.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    _lock: std::fs::File,
}

impl OutputDir {
    /// Creates `path` if needed and takes its lock. `fresh`: this run starts
    /// at step 0, so an earlier run's results are moved aside (returned: the
    /// folder they went to).
    pub fn acquire(path: &Path, results: &[&str], fresh: bool) -> Result<(Self, Option<PathBuf>)> {
        if path.exists() && !path.is_dir() {
            return Err(Error::input(
                path.display().to_string(),
                "--out",
                "is a file, not a folder: give a folder for the run's outputs",
            ));
        }
        std::fs::create_dir_all(path).map_err(|e| Error::io(path, e))?;
        let lock_path = path.join(LOCK);
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(|e| Error::io(&lock_path, e))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut owner = String::new();
                let _ = f.read_to_string(&mut owner);
                let owner = owner.lines().next().unwrap_or("").trim().to_string();
                let who = if owner.is_empty() { String::new() } else { format!(" ({owner})") };
                return Err(Error::input(
                    path.display().to_string(),
                    "--out",
                    format!(
                        "the folder is in use by another fluctus run{who}; wait for it to finish, stop it, or choose another --out"
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(&lock_path, e)),
        }
        let me = format!("pid {}\n", std::process::id());
        f.set_len(0)
            .and_then(|_| f.rewind())
            .and_then(|_| f.write_all(me.as_bytes()))
            .map_err(|e| Error::io(&lock_path, e))?;
        let dir = OutputDir { path: path.to_path_buf(), _lock: f };
        dir.remove_dead_temporaries();
        let moved = if fresh { dir.move_aside(results)? } else { None };
        Ok((dir, moved))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The result files of a run in the folder, by the names fluctus writes.
    fn result_files(&self, results: &[&str]) -> Vec<PathBuf> {
        let series = SERIES.iter().flat_map(|s| [format!("{s}.csv"), format!("{s}.png")]);
        results.iter().map(|s| s.to_string()).chain(series).map(|n| self.path.join(n)).filter(|p| p.is_file()).collect()
    }

    /// Moves an earlier run's results into `previous-K/`.
    fn move_aside(&self, results: &[&str]) -> Result<Option<PathBuf>> {
        let files = self.result_files(results);
        if files.is_empty() {
            return Ok(None);
        }
        let mut k = 1;
        let target = loop {
            let t = self.path.join(format!("previous-{k}"));
            match std::fs::create_dir(&t) {
                Ok(()) => break t,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => k += 1,
                Err(e) => return Err(Error::io(&t, e)),
            }
        };
        for f in files {
            let to = target.join(f.file_name().unwrap_or_default());
            std::fs::rename(&f, &to).map_err(|e| Error::io(&f, e))?;
        }
        Ok(Some(target))
    }

    /// Removes `*.<pid>.tmp` files of processes that no longer hold the folder
    /// (we hold the lock, so no other run is writing here).
    fn remove_dead_temporaries(&self) {
        let Ok(entries) = std::fs::read_dir(&self.path) else { return };
        let mine = format!(".{}.tmp", std::process::id());
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let is_ours = name
                .strip_suffix(".tmp")
                .and_then(|s| s.rsplit_once('.'))
                .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()));
            if is_ours && !name.ends_with(&mine) && e.path().is_file() {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
