//! Output files: `thermo.csv`, `summary.json`, H5MD trajectories, the
//! observables' series (CSV, PNG).
pub mod h5md;
pub mod series;
pub mod summary;
pub mod thermo;
