//! Working beside LAMMPS: its data files ([`data`]) as initial states and
//! exports, cases as LAMMPS decks ([`export`]), its input decks
//! translated into cases ([`deck`], with its
//! variable arithmetic in [`expr`]), its logs' thermo tables beside a
//! fluctus run ([`log`]).

pub mod data;
pub mod deck;
pub mod export;
pub mod expr;
pub mod log;
