//! `[[particles]] from = "x.data"`: species whose particles come from a
//! LAMMPS data file ([`crate::lammps::data`]).
//!
//! Every `from` of a case names the same file (one id table). Each entry
//! takes the file's atoms of its LAMMPS `type` (default 1 when the file has
//! one type); together the entries must take every atom of the file. The
//! file's atoms become tags 0..M in id order (before any placed species),
//! at x − lo wrapped into the box with their image flags, with the file's
//! velocities when it has a `Velocities` section (other particles draw
//! theirs). When the case gives no `mass` the file's `Masses` line is used,
//! and when it gives no `system.box` the file's box; given ones must agree
//! with the file. LAMMPS ids are kept: the dump writes them
//! ([`super::ResolvedCase::atom_ids`]).

use crate::error::{Error, Result};
use crate::lammps::data::{AtomStyle, DataFile};
use std::path::Path;
use std::sync::Arc;

/// Reads the data files the case's `[[particles]]` name and completes
/// `mass`, `type` and `system.box` in `table` from them; returns each
/// species' file (None for placed species).
pub fn read(table: &mut toml::Table, case_path: &Path, file: &str) -> Result<Vec<Option<Arc<DataFile>>>> {
    let Some(toml::Value::Array(entries)) = table.get_mut("particles") else { return Ok(Vec::new()) };
    let dir = case_path.parent().unwrap_or(Path::new("."));
    let mut out: Vec<Option<Arc<DataFile>>> = Vec::with_capacity(entries.len());
    let mut first: Option<(String, Arc<DataFile>)> = None;
    for (n, e) in entries.iter_mut().enumerate() {
        let k = |x: &str| format!("particles.{n}.{x}");
        let Some(t) = e.as_table_mut() else {
            out.push(None);
            continue;
        };
        let Some(from) = t.get("from") else {
            out.push(None);
            continue;
        };
        let Some(from) = from.as_str().map(str::to_string) else {
            return Err(Error::input(file, k("from"), "must be the path of a LAMMPS data file (a string)"));
        };
        let style = match t.get("atom_style") {
            None => None,
            Some(v) => Some(v.as_str().and_then(AtomStyle::parse).ok_or_else(|| {
                Error::input(file, k("atom_style"), format!("must be \"atomic\", \"sph\" or \"meso\" (got {v})"))
            })?),
        };
        let data = match &first {
            Some((f, d)) if *f == from => d.clone(),
            Some((f, _)) => {
                return Err(Error::input(
                    file,
                    k("from"),
                    format!(
                        "every `from` of a case names one data file (particles before name \"{f}\", this one \"{from}\")"
                    ),
                ));
            }
            None => {
                let path = dir.join(&from);
                let d = Arc::new(DataFile::read(&path, style).map_err(|e| match e {
                    Error::Input { file: df, key, message } if df == "(file)" || key == "(file)" => {
                        Error::input(file, k("from"), format!("{}: {message}", path.display()))
                    }
                    other => other,
                })?);
                first = Some((from.clone(), d.clone()));
                d
            }
        };
        let kind = match t.get("type") {
            Some(v) => match v.as_integer() {
                Some(x) if x >= 1 && x <= data.types as i64 => x as u32,
                _ => {
                    return Err(Error::input(
                        file,
                        k("type"),
                        format!("must be a LAMMPS atom type of {from}, 1..{} (got {v})", data.types),
                    ));
                }
            },
            None if data.types == 1 => 1,
            None => {
                return Err(Error::input(
                    file,
                    k("type"),
                    format!("{from} has {} atom types: give the one this species is", data.types),
                ));
            }
        };
        t.insert("type".into(), toml::Value::Integer(kind as i64));
        if data.count_of(kind) == 0 {
            return Err(Error::input(file, k("type"), format!("{from} has no atoms of type {kind}")));
        }
        match (t.get("mass").and_then(|m| m.as_float().or(m.as_integer().map(|i| i as f64))), data.masses.get(&kind)) {
            (None, Some(&m)) => {
                t.insert("mass".into(), toml::Value::Float(m));
            }
            (None, None) => {
                return Err(Error::input(
                    file,
                    k("mass"),
                    format!("{from} has no Masses line for type {kind}: give the mass here"),
                ));
            }
            (Some(m), Some(&fm)) if m != fm => {
                return Err(Error::input(
                    file,
                    k("mass"),
                    format!("is {m}, but {from} gives type {kind} the mass {fm}: leave it out or make them agree"),
                ));
            }
            _ => {}
        }
        out.push(Some(data));
    }
    let Some((from, data)) = first else { return Ok(out) };
    // Every atom taken by one entry.
    let types: Vec<u32> = entries
        .iter()
        .zip(&out)
        .filter(|(_, d)| d.is_some())
        .filter_map(|(e, _)| e.get("type").and_then(|v| v.as_integer()).map(|x| x as u32))
        .collect();
    for t in 1..=data.types {
        let taken = types.iter().filter(|&&x| x == t).count();
        let n = data.count_of(t);
        if taken > 1 {
            return Err(Error::input(file, "particles", format!("two species take type {t} of {from}")));
        }
        if taken == 0 && n > 0 {
            return Err(Error::input(
                file,
                "particles",
                format!(
                    "{from} has {n} atoms of type {t}, which no [[particles]] entry takes (add one with from = \"{from}\", type = {t})"
                ),
            ));
        }
    }
    // The box.
    let dim = table.get("system").and_then(|s| s.get("dimension")).and_then(|d| d.as_integer()).unwrap_or(3) as usize;
    if dim == 2
        && let Some(a) = data.atoms.iter().find(|a| a.x[2] != 0.0 || a.v.is_some_and(|v| v[2] != 0.0))
    {
        return Err(Error::input(
            file,
            "system.dimension",
            format!("is 2, but atom {} of {from} has z = {} or vz ≠ 0 (a 2-D data file has z = 0)", a.id, a.x[2]),
        ));
    }
    let edges: Vec<f64> = data.edges().iter().take(dim.clamp(1, 3)).copied().collect();
    let system = table.entry("system").or_insert_with(|| toml::Value::Table(Default::default()));
    if let Some(s) = system.as_table_mut() {
        match s.get("box").and_then(|b| b.as_array()) {
            None => {
                s.insert("box".into(), toml::Value::Array(edges.iter().map(|&x| toml::Value::Float(x)).collect()));
            }
            Some(b) => {
                let given: Vec<f64> =
                    b.iter().filter_map(|v| v.as_float().or(v.as_integer().map(|i| i as f64))).collect();
                let agree = given.len() == edges.len()
                    && given.iter().zip(&edges).all(|(g, e)| (g - e).abs() <= 1e-12 * e.abs().max(1.0));
                if !agree {
                    return Err(Error::input(
                        file,
                        "system.box",
                        format!(
                            "is {given:?}, but {from}'s box has edges {edges:?}: leave system.box out or make them agree"
                        ),
                    ));
                }
            }
        }
    }
    Ok(out)
}
