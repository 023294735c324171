//! Working beside LAMMPS: its data files ([`data`]) as initial states and
//! exports, its logs' thermo tables beside a fluctus run ([`log`]).

pub mod data;
pub mod log;
