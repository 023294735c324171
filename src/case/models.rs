//! Model files (`models/NAME.toml`) and the resolution of one `[[pair]]`:
//! its model (a file or a built-in kind) merged with the inline keys.

use super::ResolvedPair;
use super::pairs::{BUILTIN_KINDS, PairPhysics};
use super::set::{syntax_error, typed};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Where model files are looked up: `$FLUCTUS_MODELS`, then `models/` beside
/// and above the case file's folder, then `./models`.
pub fn model_search_path(case_path: &Path) -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Ok(p) = std::env::var("FLUCTUS_MODELS") {
        dirs.extend(std::env::split_paths(&p));
    }
    let parent = case_path.parent().unwrap_or(Path::new("."));
    let parent = if parent.as_os_str().is_empty() { Path::new(".") } else { parent };
    dirs.push(parent.join("models"));
    dirs.push(parent.join("..").join("models"));
    dirs.push(PathBuf::from("models"));
    dirs
}

pub(crate) fn resolve_pair(raw: &toml::Table, n: usize, file: &str, model_dirs: &[PathBuf]) -> Result<ResolvedPair> {
    let key = |k: &str| format!("pair.{n}.{k}");
    let mut inline = raw.clone();
    let between = match inline.remove("between") {
        Some(v) => typed::<[String; 2]>(v, file, &key("between"))?,
        None => {
            return Err(Error::input(
                file,
                key("between"),
                "missing: give the two species, e.g. between = [\"fluid\", \"fluid\"]",
            ));
        }
    };
    let model = model_name(&mut inline, n, file)?;
    // Model file: `kind`, optional `description`/`reference`, then parameters.
    let (kind, params, model_file) = model_parameters(&model, n, file, model_dirs)?;
    let mut params = params;
    check_kind_keys(&kind, &inline, file, &format!("pair.{n}"))?;
    for (k, v) in inline {
        params.insert(k, v);
    }
    let v = toml::Value::Table(params);
    let prefix = format!("pair.{n}");
    let Some(physics) = PairPhysics::parse(&kind, v, file, &prefix)? else {
        return Err(Error::input(
            file,
            key("model"),
            format!("unknown kind `{kind}`: allowed are {}", BUILTIN_KINDS.join(", ")),
        ));
    };
    Ok(ResolvedPair { between, model, model_file, physics })
}

/// The `model` (or `kind`) of `pair.N`, taken out of the inline table.
fn model_name(inline: &mut toml::Table, n: usize, file: &str) -> Result<String> {
    let key = |k: &str| format!("pair.{n}.{k}");
    // `kind` (the key model files use) is accepted as another name of `model`.
    let model_value = match (inline.remove("model"), inline.remove("kind")) {
        (Some(m), Some(k)) if m != k => {
            return Err(Error::input(
                file,
                key("kind"),
                format!("`kind` is another name of `model`; give one of them (got model = {m}, kind = {k})"),
            ));
        }
        (m, k) => m.or(k),
    };
    match model_value {
        Some(toml::Value::String(s)) if !is_model_name(&s) => Err(Error::input(
            file,
            key("model"),
            format!(
                "`{s}` is not a model name: a name of letters, digits, '-', '_' and '.' (not starting with '.') naming a file in a models folder, or one of {}",
                BUILTIN_KINDS.join(", ")
            ),
        )),
        Some(toml::Value::String(s)) => Ok(s),
        Some(_) => Err(Error::input(
            file,
            key("model"),
            format!("must be a string: a model in models/ or one of {}", BUILTIN_KINDS.join(", ")),
        )),
        None => Err(Error::input(
            file,
            key("model"),
            format!("missing: a model in models/ or one of {}", BUILTIN_KINDS.join(", ")),
        )),
    }
}

/// The kind of `model` and the parameters its model file gives (none for a
/// built-in kind), with the file's name.
fn model_parameters(
    model: &str,
    n: usize,
    file: &str,
    model_dirs: &[PathBuf],
) -> Result<(String, toml::Table, Option<String>)> {
    let key = |k: &str| format!("pair.{n}.{k}");
    match model_dirs.iter().map(|d| d.join(format!("{model}.toml"))).find(|p| p.is_file()) {
        Some(mf) => {
            let mname = mf.display().to_string();
            let text = std::fs::read_to_string(&mf)
                .map_err(|e| Error::input(&mname, "(file)", format!("cannot read: {e}")))?;
            let mut t: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(&mname, &text, &e))?;
            t.remove("description");
            t.remove("reference");
            t.remove("number_density");
            let kind = match t.remove("kind") {
                Some(toml::Value::String(k)) => k,
                _ => {
                    return Err(Error::input(
                        &mname,
                        "kind",
                        format!("missing or not a string: one of {}", BUILTIN_KINDS.join(", ")),
                    ));
                }
            };
            if !BUILTIN_KINDS.contains(&kind.as_str()) {
                return Err(Error::input(
                    &mname,
                    "kind",
                    format!("unknown kind `{kind}`: allowed are {}", BUILTIN_KINDS.join(", ")),
                ));
            }
            // Check the model's own keys against its kind, naming the model file.
            check_kind_keys(&kind, &t, &mname, "")?;
            Ok((kind, t, Some(mname)))
        }
        None if BUILTIN_KINDS.contains(&model) => Ok((model.to_string(), toml::Table::new(), None)),
        None => {
            let looked: Vec<String> = model_dirs.iter().map(|d| d.display().to_string()).collect();
            Err(Error::input(
                file,
                key("model"),
                format!(
                    "unknown model `{model}`: no {model}.toml in {} and not a built-in kind ({})",
                    looked.join(", "),
                    BUILTIN_KINDS.join(", ")
                ),
            ))
        }
    }
}

/// A model name stays inside the model folders: no path separators, no
/// leading dot (so no `..`), nothing but letters, digits, `-`, `_`, `.`.
fn is_model_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.len() <= 128
        && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// Rejects keys the kind does not know, before merging (so the error names the
/// file the key came from).
fn check_kind_keys(kind: &str, t: &toml::Table, file: &str, prefix: &str) -> Result<()> {
    let Some(allowed) = PairPhysics::keys(kind) else {
        return Err(Error::input(
            file,
            "kind",
            format!("unknown kind `{kind}`: allowed are {}", BUILTIN_KINDS.join(", ")),
        ));
    };
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            return Err(Error::input(
                file,
                key,
                format!("unknown key for a `{kind}` pair: allowed are between, model, {}", allowed.join(", ")),
            ));
        }
    }
    Ok(())
}
