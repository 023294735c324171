//! fluctus: stochastic particle hydrodynamics at the mesoscale.
//!
//! Module map: [`noise`] (counter-based pair noise and the stream registry),
//! [`pair`] (pure pair evaluators), [`neighbour`] (cell + Verlet lists),
//! [`driver`] (the generic, thread-count-deterministic force loop), [`sim`]
//! (state and integrators), [`case`] (input files), [`run`] (the run loop and
//! its outputs), [`observe`] (the `[[observe]]` observables), [`correlator`],
//! [`rdf`], [`stats`] (block averaging), [`checkpoint`], [`combine`]
//! (estimates over independent runs), [`memory`] (the estimate `check`
//! prints and `run` enforces), [`io`].

// Index loops over particle arrays read closer to the equations than iterator
// chains; clippy's preference for the latter is not taken.
#![allow(clippy::needless_range_loop)]

pub mod approx;
pub mod case;
pub mod checkpoint;
pub mod combine;
pub mod correlator;
pub mod driver;
pub mod eos;
pub mod error;
pub mod field;
pub mod geom;
pub mod integrate;
pub mod io;
pub mod kernel;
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
pub mod sph;
pub mod stats;
pub mod system;

pub use error::{Error, Result};
