//! Case and model files (TOML): the schema ([`schema`]), model files and
//! pair resolution ([`models`]), the registry of pair kinds ([`pairs`]),
//! `--set` and typed reading ([`set`]), validation ([`validate`]). Unknown
//! keys are rejected; every error names the file, the key and what is
//! allowed.
//!
//! A case names its system, particle species, pair interactions (a model from
//! `models/` plus inline overrides), integrator and outputs. The key names are a
//! contract (see the README); new keys may be added, none renamed.

pub mod from_data;
pub mod models;
pub mod pairs;
pub mod scene;
pub mod schema;
pub mod set;
pub mod validate;

pub use crate::pair::dpd::{DpdSpec, TstatSpec};
pub use crate::pair::lj::{LjSpec, WcaSpec};
pub use crate::pair::spec::Part;
pub use crate::sph::spec::{DT_REFUSE_FACTOR, DtLimit, SphSpec};
pub use models::model_search_path;
pub use pairs::{BUILTIN_KINDS, PairPhysics};
pub use schema::*;
pub use set::apply_set;
pub use validate::check_time_step;

use crate::error::{Error, Result};
use models::resolve_pair;
use set::{syntax_error, typed};
use std::path::Path;

/// One resolved `[[pair]]`.
#[derive(Clone, Debug)]
pub struct ResolvedPair {
    pub between: [String; 2],
    /// The model name as the case gave it.
    pub model: String,
    /// The model file it came from, if any.
    pub model_file: Option<String>,
    pub physics: PairPhysics,
}

/// A parsed, resolved and validated case.
#[derive(Clone, Debug)]
pub struct ResolvedCase {
    /// Path of the case file as given.
    pub file: String,
    /// Case file stem (default output folder name).
    pub name: String,
    pub case: Case,
    pub pairs: Vec<ResolvedPair>,
    /// Particles per species as the scene places them (cases with bodies,
    /// where carving makes the count a matter of placement; computed once).
    pub(crate) census: std::sync::OnceLock<Vec<u64>>,
    /// The LAMMPS data file of each species that has `from` (None for
    /// placed species; empty when none has).
    pub data: Vec<Option<std::sync::Arc<crate::lammps::data::DataFile>>>,
}

impl ResolvedCase {
    pub fn species_index(&self, name: &str) -> Option<usize> {
        self.case.particles.iter().position(|p| p.species == name)
    }
    pub fn max_cutoff(&self) -> f64 {
        self.pairs.iter().map(|p| p.physics.cutoff()).fold(0.0, f64::max)
    }
    /// The resolved case as a case file (`fluctus check --emit-case`): each
    /// pair's model expanded into its built-in kind and every parameter, so
    /// that `check` and `run` accept it again and it runs the same trajectory
    /// bit for bit (floats are written in their shortest exact form). Comments
    /// at the top name the model each pair came from.
    pub fn to_toml(&self) -> String {
        let mut v = toml::Table::try_from(&self.case).unwrap_or_default();
        let mut head = format!("# {} resolved by fluctus {}\n", self.file, env!("CARGO_PKG_VERSION"));
        let pairs: Vec<toml::Value> = self
            .pairs
            .iter()
            .enumerate()
            .map(|(n, p)| {
                let mut t = p.physics.to_table();
                t.insert(
                    "between".into(),
                    toml::Value::Array(p.between.iter().map(|s| toml::Value::String(s.clone())).collect()),
                );
                t.insert("model".into(), toml::Value::String(p.physics.kind().into()));
                let from = p.model_file.as_ref().map_or(String::new(), |f| format!(" ({f})"));
                head += &format!("# pair.{n}: model `{}`{from}\n", p.model);
                toml::Value::Table(t)
            })
            .collect();
        v.insert("pair".into(), toml::Value::Array(pairs));
        head + &toml::to_string(&v).unwrap_or_default()
    }
    /// The data file of species `s`, with its LAMMPS type, if it has `from`.
    pub fn data_of(&self, s: usize) -> Option<(&crate::lammps::data::DataFile, u32)> {
        let d = self.data.get(s)?.as_deref()?;
        Some((d, self.case.particles[s].lammps_type.unwrap_or(1)))
    }
    /// The LAMMPS atom id of every particle, by tag: a data file's ids for
    /// its atoms (tags 0..M in id order), then one past the largest for
    /// each placed particle; 1..N without a data file.
    pub fn atom_ids(&self) -> Vec<u64> {
        let n = self.particle_count() as usize;
        let mut ids: Vec<u64> =
            self.data.iter().flatten().next().map(|d| d.atoms.iter().map(|a| a.id).collect()).unwrap_or_default();
        let mut next = ids.last().copied().unwrap_or(0);
        while ids.len() < n {
            next += 1;
            ids.push(next);
        }
        ids
    }
    /// The LAMMPS atom type of each species: its data file's `type`, else
    /// one past the largest such type, in case order (1, 2, … without a
    /// data file).
    pub fn atom_types(&self) -> Vec<u32> {
        let ns = self.case.particles.len();
        let mut next = (0..ns).filter_map(|s| self.data_of(s).map(|d| d.1)).max().unwrap_or(0);
        (0..ns)
            .map(|s| match self.data_of(s) {
                Some((_, t)) => t,
                None => {
                    next += 1;
                    next
                }
            })
            .collect()
    }
    /// The species of every tag as the scene creates them: a data file's
    /// atoms first (id order), then the placed species in case order.
    pub fn species_by_tag(&self) -> Vec<u16> {
        let ns = self.case.particles.len();
        let mut out = Vec::with_capacity(self.particle_count() as usize);
        if let Some(d) = self.data.iter().flatten().next() {
            let of_type: Vec<Option<u16>> = (0..=d.types)
                .map(|t| (0..ns).find(|&s| self.data_of(s).is_some_and(|(_, k)| k == t)).map(|s| s as u16))
                .collect();
            out.extend(d.atoms.iter().filter_map(|a| of_type[a.kind as usize]));
        }
        for s in (0..ns).filter(|&s| self.data_of(s).is_none()) {
            out.extend(std::iter::repeat_n(s as u16, self.species_count(s) as usize));
        }
        out
    }
    /// Total particle count the case creates.
    pub fn particle_count(&self) -> u64 {
        (0..self.case.particles.len()).map(|s| self.species_count(s)).sum()
    }
    /// Number density n = N/V and mass density ρ = Σ m_s N_s / V of the
    /// whole box (V the product of the edges), as the case creates it.
    pub fn densities(&self) -> (f64, f64) {
        let vol: f64 = self.case.system.box_.iter().product();
        let counts = (0..self.case.particles.len()).map(|s| self.species_count(s));
        let (n, m) =
            self.case.particles.iter().zip(counts).fold((0u64, 0.0), |(n, m), (p, k)| (n + k, m + p.mass * k as f64));
        (n as f64 / vol, m / vol)
    }
    /// Particles of species `s` (index in case order) the case creates.
    /// With bodies, as the scene places them ([`scene::census`]; the
    /// validation has checked that it can).
    pub fn species_count(&self, s: usize) -> u64 {
        if !self.case.body.is_empty() {
            let n = self.census.get_or_init(|| scene::census(self).unwrap_or_default());
            return n.get(s).copied().unwrap_or(0);
        }
        if let Some(Some(d)) = self.data.get(s) {
            return d.count_of(self.case.particles[s].lammps_type.unwrap_or(1)) as u64;
        }
        let l = &self.case.system.box_;
        let vol: f64 = l.iter().product();
        let Some(p) = self.case.particles.get(s) else { return 0 };
        if let Some(c) = p.count {
            c
        } else if let Some(rho) = p.number_density {
            (rho * vol).round() as u64
        } else {
            lattice_cells(l, p.spacing.unwrap_or(1.0)).iter().product::<usize>() as u64
        }
    }
}

/// Sites per axis of a simple-cubic (square in 2-D) lattice of spacing `a`
/// filling the box (the validation requires `a` to divide every edge).
pub fn lattice_cells(box_: &[f64], a: f64) -> Vec<usize> {
    box_.iter().map(|l| ((l / a).round() as usize).max(1)).collect()
}

/// Reads and resolves a case file, applying `--set` overrides first.
pub fn load(path: &Path, sets: &[String]) -> Result<ResolvedCase> {
    load_edited(path, sets, |_| Ok(()))
}

/// [`load`], with `edit` applied to the case's table after the `--set`
/// overrides and before it is checked (`fluctus sweep` sets the integrator
/// and adds observables this way); the result is validated as any case.
pub fn load_edited(
    path: &Path,
    sets: &[String],
    edit: impl FnOnce(&mut toml::Table) -> Result<()>,
) -> Result<ResolvedCase> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(&file, "(file)", format!("cannot read: {e}")))?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(&file, &text, &e))?;
    for s in sets {
        apply_set(&mut table, s)?;
    }
    edit(&mut table)?;
    let data = from_data::read(&mut table, path, &file)?;
    let case: Case = typed(toml::Value::Table(table), &file, "")?;
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "case".into());
    let model_dirs = model_search_path(path);
    let mut pairs = Vec::new();
    for (n, raw) in case.pair.iter().enumerate() {
        pairs.push(resolve_pair(raw, n, &file, &model_dirs)?);
    }
    let rc = ResolvedCase { file, name, case, pairs, census: Default::default(), data };
    validate::validate(&rc)?;
    Ok(rc)
}

/// The shortest time in which a particle crosses the largest cutoff: at the
/// thermal speed √(kT/m) of the lightest species, the sound speed c0 of
/// SPH/SDPD, or the speed √(a/m), √(ε/m) the conservative forces give. `None`
/// when nothing moves (kT = 0 and no force scale).
pub fn crossing_time(rc: &ResolvedCase) -> Option<f64> {
    let c = &rc.case;
    let m = c.particles.iter().map(|p| p.mass).fold(f64::INFINITY, f64::min);
    let mut v = (c.system.kt / m).sqrt();
    for p in &rc.pairs {
        v = v.max(p.physics.speed(m));
    }
    let t = rc.max_cutoff() / v;
    (t.is_finite() && t > 0.0).then_some(t)
}

/// Below this fraction of [`crossing_time`] a time step is refused: nothing
/// would move within any affordable number of steps.
pub const DT_FLOOR: f64 = 1e-12;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_overrides_nested_and_indexed_keys() {
        let mut t: toml::Table =
            toml::from_str("[system]\nbox = [10.0, 10.0, 10.0]\n[integrator]\ndt = 0.04\n[[pair]]\na = 25.0\n")
                .unwrap();
        apply_set(&mut t, "integrator.dt=0.02").unwrap();
        apply_set(&mut t, "pair.0.a=18.75").unwrap();
        apply_set(&mut t, "system.box=[8,8,8]").unwrap();
        apply_set(&mut t, "integrator.kind=gw-vv").unwrap();
        assert_eq!(t["integrator"]["dt"].as_float(), Some(0.02));
        assert_eq!(t["pair"][0]["a"].as_float(), Some(18.75));
        assert_eq!(t["system"]["box"].as_array().unwrap().len(), 3);
        assert_eq!(t["integrator"]["kind"].as_str(), Some("gw-vv"));
        assert!(apply_set(&mut t, "pair.3.a=1").is_err());
        assert!(apply_set(&mut t, "pair.x.a=1").is_err());
        assert!(apply_set(&mut t, "nonsense").is_err());
    }
}
