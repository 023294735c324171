//! The integration tests, one binary (one link instead of one per file):
//! `cargo test --release` runs them all; one module or test by its path,
//! e.g. `cargo test --release --test suite -- equilibrium::`.

mod bodies;
mod cli;
mod common;
mod contract;
mod determinism;
mod dpd_ext;
mod equilibrium;
mod fuzz;
mod h5md;
mod hostile;
mod lammps;
mod noise_stats;
mod observables;
mod pair_forces;
mod sdpd_equilibrium;
mod sph;
mod sph_forces;
mod sweep;
mod transport;
