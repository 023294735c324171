//! Output files: `thermo.csv`, `summary.json`, H5MD trajectories.
pub mod h5md;
pub mod summary;
pub mod thermo;
