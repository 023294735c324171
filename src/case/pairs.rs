//! The registry of pair kinds: one line per kind, `Variant(Spec) = "name"`.
//! The kind list, the key check, the parsing and every per-kind question
//! (range, force parts, speed, validation) derive from it and from the
//! spec's [`PairSpec`] (beside its evaluator), so a kind is named once and
//! a kind that is not handled somewhere fails to compile: there is no
//! catch-all arm.
//!
//! # Adding a pair model
//! 1. Its file, `src/pair/NAME.rs` (declared in `src/pair/mod.rs`): the
//!    evaluator ([`crate::pair::PairEvaluator`], equations and source in its
//!    doc comment) and its spec, a serde struct implementing [`PairSpec`]
//!    (its keys, cutoff, parts, speed and checks).
//! 2. Its line in `pair_kinds!` below.
//! 3. Its parameter table and its place in the evaluator type, in
//!    `src/setup/forces.rs` (the compiler points there: `build_parts`
//!    matches every kind, and `pair_engine` names every part).
//!
//! Its force parts are named in its own file (a [`Part`] constant), for
//! the check that no species pair holds one part twice.

use super::set::typed;
use crate::error::Result;
use crate::pair::dpd::{DpdSpec, TstatSpec};
use crate::pair::dpd_ext::{DpdExtSpec, DpdExtTstatSpec};
use crate::pair::lj::{LjSpec, WcaSpec};
use crate::pair::spec::{Checker, PairSpec, Part};
use crate::sph::spec::SphSpec;

macro_rules! pair_kinds {
    ($($(#[$doc:meta])* $variant:ident($spec:ty) = $name:literal,)*) => {
        /// The physics of one `[[pair]]` entry once its model is resolved.
        #[derive(Clone, Debug, PartialEq)]
        pub enum PairPhysics {
            $($(#[$doc])* $variant($spec),)*
        }

        /// The pair kinds, as case and model files spell them.
        pub const BUILTIN_KINDS: &[&str] = &[$($name),*];

        impl PairPhysics {
            /// The kind's name as case and model files spell it.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(PairPhysics::$variant(_) => $name,)*
                }
            }
            /// The keys of `kind` (besides `between`, `model`); `None` for an
            /// unknown kind.
            pub fn keys(kind: &str) -> Option<&'static [&'static str]> {
                match kind {
                    $($name => Some(<$spec as PairSpec>::KEYS),)*
                    _ => None,
                }
            }
            /// Reads the parameters of `kind` from `v` (`prefix` is `pair.N`);
            /// `None` for an unknown kind.
            pub fn parse(kind: &str, v: toml::Value, file: &str, prefix: &str) -> Result<Option<Self>> {
                Ok(match kind {
                    $($name => Some(PairPhysics::$variant(typed(v, file, prefix)?)),)*
                    _ => None,
                })
            }
            /// Its parameters as a table (without `kind`).
            pub fn to_table(&self) -> toml::Table {
                match self {
                    $(PairPhysics::$variant(s) => toml::Table::try_from(s).unwrap_or_default(),)*
                }
            }
            /// Largest range at which this physics acts.
            pub fn cutoff(&self) -> f64 {
                match self {
                    $(PairPhysics::$variant(s) => s.cutoff(),)*
                }
            }
            /// The force parts it installs.
            pub fn parts(&self) -> &'static [Part] {
                match self {
                    $(PairPhysics::$variant(s) => s.parts(),)*
                }
            }
            /// The largest speed its force gives a particle of mass `m`.
            pub fn speed(&self, m: f64) -> f64 {
                match self {
                    $(PairPhysics::$variant(s) => s.speed(m),)*
                }
            }
            /// Checks its values, naming `file` and `pair.N` (`prefix`).
            pub fn validate(&self, file: &str, prefix: String, dimension: usize) -> Result<()> {
                let c = Checker { file, prefix, dimension };
                match self {
                    $(PairPhysics::$variant(s) => s.validate(&c),)*
                }
            }
        }
    };
}

pair_kinds! {
    /// Groot–Warren DPD: soft repulsion plus the DPD thermostat.
    Dpd(DpdSpec) = "dpd",
    /// DPD thermostat only (dissipative + random), as LAMMPS dpd/tstat.
    DpdTstat(TstatSpec) = "dpd-tstat",
    /// DPD with parallel and perpendicular friction (LAMMPS dpd/ext).
    DpdExt(DpdExtSpec) = "dpd-ext",
    /// Its two thermostats alone (LAMMPS dpd/ext/tstat).
    DpdExtTstat(DpdExtTstatSpec) = "dpd-ext-tstat",
    /// Lennard-Jones, truncated (and shifted when `shift`).
    Lj(LjSpec) = "lj",
    /// Weeks–Chandler–Andersen: LJ cut at 2^{1/6} σ and shifted.
    Wca(WcaSpec) = "wca",
    /// SDPD (Español & Revenga 2003): SPH with thermal fluctuations at kT.
    Sdpd(SphSpec) = "sdpd",
    /// Deterministic SPH (no fluctuations, whatever kT).
    Sph(SphSpec) = "sph",
}

impl PairPhysics {
    /// The SPH parameters and whether fluctuations are on, for SPH/SDPD.
    pub fn sph(&self) -> Option<(&SphSpec, bool)> {
        match self {
            PairPhysics::Sdpd(p) => Some((p, true)),
            PairPhysics::Sph(p) => Some((p, false)),
            PairPhysics::Dpd(_)
            | PairPhysics::DpdTstat(_)
            | PairPhysics::DpdExt(_)
            | PairPhysics::DpdExtTstat(_)
            | PairPhysics::Lj(_)
            | PairPhysics::Wca(_) => None,
        }
    }
    /// The neighbour skin used when the case gives none: 0 for DPD-like
    /// physics (see [`super::NeighbourSpec`]), 0.2 h for SPH/SDPD, whose
    /// particles move ≈ 0.01 h per step (measured in `bench/`, README).
    pub fn default_skin(&self) -> f64 {
        match self.sph() {
            Some((p, _)) => 0.2 * p.h,
            None => 0.0,
        }
    }
    /// γ of the DPD thermostat part, if there is one.
    pub fn thermostat_gamma(&self) -> Option<f64> {
        match self {
            PairPhysics::Dpd(p) => Some(p.gamma),
            PairPhysics::DpdTstat(p) => Some(p.gamma),
            PairPhysics::DpdExt(p) => Some(p.gamma_parallel.max(p.gamma_perpendicular)),
            PairPhysics::DpdExtTstat(p) => Some(p.gamma_parallel.max(p.gamma_perpendicular)),
            PairPhysics::Lj(_) | PairPhysics::Wca(_) | PairPhysics::Sdpd(_) | PairPhysics::Sph(_) => None,
        }
    }
    /// (ε, σ) of a Lennard-Jones part, if there is one.
    pub fn lj_scales(&self) -> Option<(f64, f64)> {
        match self {
            PairPhysics::Lj(p) => Some((p.epsilon, p.sigma)),
            PairPhysics::Wca(p) => Some((p.epsilon, p.sigma)),
            PairPhysics::Dpd(_)
            | PairPhysics::DpdTstat(_)
            | PairPhysics::DpdExt(_)
            | PairPhysics::DpdExtTstat(_)
            | PairPhysics::Sdpd(_)
            | PairPhysics::Sph(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each kind's declared keys are the keys its spec reads: a table of all
    /// of them parses, what it writes is declared, one more key is refused.
    #[test]
    fn declared_keys_are_the_spec_keys() {
        let value = |k: &str| -> toml::Value {
            match k {
                "noise" => "gaussian".into(),
                "kernel" => "lucy".into(),
                "eos" => "tait".into(),
                "viscous_form" => "general".into(),
                "density" => "summation".into(),
                "shift" | "allow_large_dt" => false.into(),
                _ => 1.5.into(),
            }
        };
        for kind in BUILTIN_KINDS {
            let keys = PairPhysics::keys(kind).unwrap();
            let mut t: toml::Table = keys.iter().map(|k| (k.to_string(), value(k))).collect();
            let p = PairPhysics::parse(kind, toml::Value::Table(t.clone()), "f", "pair.0").unwrap().unwrap();
            assert_eq!(p.kind(), *kind);
            // Every key the spec writes is declared (and every declared key
            // was read above: the spec refuses unknown keys).
            for k in p.to_table().keys() {
                assert!(keys.contains(&k.as_str()), "{kind}: `{k}` is not declared");
            }
            t.insert("extra".into(), 1.0.into());
            assert!(PairPhysics::parse(kind, toml::Value::Table(t), "f", "pair.0").is_err(), "{kind}");
        }
        assert!(PairPhysics::parse("nothing", toml::Value::Table(toml::Table::new()), "f", "p").unwrap().is_none());
    }
}
