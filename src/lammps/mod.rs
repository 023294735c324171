//! Working beside LAMMPS: its data files ([`data`]) as initial states and
//! exports.

pub mod data;
