//! Output files: `thermo.csv`, `summary.json`, H5MD trajectories, LAMMPS dumps, the
//! observables' series (CSV, PNG).
pub mod dump;
pub mod h5md;
pub mod outdir;
pub mod series;
pub mod summary;
pub mod thermo;

use std::path::{Path, PathBuf};

/// A temporary file beside `path`, unique to this process
/// (`<name>.<pid>.tmp`), for writes that end in a rename over `path`.
pub fn unique_tmp(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_owned();
    name.push(format!(".{}.tmp", std::process::id()));
    path.with_file_name(name)
}
