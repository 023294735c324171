//! H5MD trajectories (placeholder until the HDF5 route is chosen).

use crate::error::{Error, Result};
use crate::sim::{Engine, Frame};
use std::path::{Path, PathBuf};

pub struct TrajectoryWriter {
    #[allow(dead_code)]
    path: PathBuf,
}

impl TrajectoryWriter {
    pub fn create(path: &Path, _e: &dyn Engine) -> Result<Self> {
        Err(Error::Other(format!(
            "{}: H5MD output is not available yet",
            path.display()
        )))
    }
    pub fn open_append(path: &Path, _e: &dyn Engine, _after: u64) -> Result<Self> {
        Err(Error::Other(format!(
            "{}: H5MD output is not available yet",
            path.display()
        )))
    }
    pub fn append(&mut self, _f: &Frame) -> Result<()> {
        Ok(())
    }
}
