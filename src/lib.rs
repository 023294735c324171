//! fluctus: stochastic particle hydrodynamics at the mesoscale.
//!
//! Module map, from the ground floor up (nothing imports upward): [`geom`]
//! (vectors, tensors), [`noise`] (counter-based pair noise and the stream
//! registry), [`pair`] (pure pair evaluators, each beside its spec),
//! [`system`] (box, particles, degrees of freedom), [`reduce`] (ordered
//! sums), [`neighbour`] (cell + Verlet lists), [`driver`] (the generic,
//! thread-count-deterministic pair sweep), [`sph`] (kernels, equations of
//! state, particle approximations, the SDPD pair force and field),
//! [`field`] (force fields), [`integrate`] (the integrators), [`sim`] (the
//! state of a run behind [`sim::Engine`]), [`case`] (input files), [`setup`]
//! (case → engine), [`observe`] (the `[[observe]]` observables),
//! [`correlator`], [`rdf`], [`stats`] (block averaging), [`checkpoint`],
//! [`memory`] (the estimate `check` prints and `run` enforces), [`io`],
//! [`run`] (the run loop and its outputs), [`combine`] (estimates over
//! independent runs). The physics: `docs/physics.md`.

// Index loops over particle arrays read closer to the equations than iterator
// chains; clippy's preference for the latter is not taken.
#![allow(clippy::needless_range_loop)]

pub mod body;
pub mod case;
pub mod checkpoint;
pub mod combine;
pub mod correlator;
pub mod driver;
pub mod error;
pub mod field;
pub mod geom;
pub mod integrate;
pub mod io;
pub mod lammps;
pub mod memory;
pub mod neighbour;
pub mod noise;
pub mod observe;
pub mod pair;
pub mod rdf;
pub mod reduce;
pub mod run;
pub mod setup;
pub mod sim;
#[cfg(target_arch = "x86_64")]
pub mod simd;
pub mod sph;
pub mod stats;
pub mod sweep;
pub mod system;

pub use error::{Error, Result};
/// The SPH family's toolkit, also at the crate root.
pub use sph::{approx, eos, kernel};
