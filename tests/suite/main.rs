//! The integration tests, one binary (one link instead of one per file):
//! `cargo test --release` runs them all; one module or test by its path,
//! e.g. `cargo test --release --test suite -- equilibrium::`.

// libtest starts tests in name order, two at a time on two cores: the suite's
// two longest tests (`absolute_transport::`) go first so that they do not
// end the run alone on one core.
mod absolute_transport;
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
