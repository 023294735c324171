//! What a pair model's spec declares beside its evaluator: its keys, its
//! range, the force parts it installs, the speed its force gives a particle,
//! and the checks of its values. The case's registry of kinds
//! ([`crate::case::PairPhysics`]) derives the kind list, the key checks and
//! the messages from these.

use crate::error::{Error, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A force part a physics contributes, by name (two `[[pair]]` entries on
/// one species pair may combine physics but not hold the same part twice).
/// A new model names its parts in its own file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Part(pub &'static str);

impl Part {
    pub const SOFT: Part = Part("soft repulsion");
    pub const THERMOSTAT: Part = Part("DPD thermostat");
    pub const TRANSVERSE: Part = Part("transverse DPD thermostat");
    pub const LJ: Part = Part("Lennard-Jones");
    pub const SPH: Part = Part("SPH");
}

/// The spec (parameters as a case gives them) of one pair model.
pub trait PairSpec: Clone + std::fmt::Debug + PartialEq + Serialize + DeserializeOwned {
    /// Its keys in a case or model file, besides `between` and `model`.
    const KEYS: &'static [&'static str];
    /// The largest range at which it acts.
    fn cutoff(&self) -> f64;
    /// The force parts it installs.
    fn parts(&self) -> &'static [Part];
    /// The largest speed its force gives a particle of mass `m` (for the
    /// crossing time that bounds a sensible time step); 0 without a
    /// conservative force.
    fn speed(&self, m: f64) -> f64;
    /// Checks its values; `c` names the file and the key.
    fn validate(&self, c: &Checker<'_>) -> Result<()>;
}

/// Names the file and the `pair.N` key of the spec being checked.
pub struct Checker<'a> {
    pub file: &'a str,
    /// `pair.N`.
    pub prefix: String,
    pub dimension: usize,
}

impl Checker<'_> {
    /// The key `pair.N.key`.
    pub fn key(&self, key: &str) -> String {
        format!("{}.{key}", self.prefix)
    }
    /// An input error at `pair.N.key`.
    pub fn fail(&self, key: &str, message: impl Into<String>) -> Error {
        Error::input(self.file, self.key(key), message)
    }
    /// `v` must be finite and > 0.
    pub fn positive(&self, key: &str, v: f64) -> Result<()> {
        if v.is_finite() && v > 0.0 { Ok(()) } else { Err(self.fail(key, format!("must be > 0 (got {v})"))) }
    }
    /// `v` must be finite and ≥ 0.
    pub fn non_negative(&self, key: &str, v: f64) -> Result<()> {
        if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(self.fail(key, format!("must be ≥ 0 (got {v})"))) }
    }
    /// `v` must be finite.
    pub fn finite(&self, key: &str, v: f64) -> Result<()> {
        if v.is_finite() { Ok(()) } else { Err(self.fail(key, format!("must be finite (got {v})"))) }
    }
}
