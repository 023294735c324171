//! Reading values: `--set PATH=VALUE` overrides, typed deserialisation that
//! names the failing key, and error messages in the words of the case file.

use crate::error::{Error, Result};
use serde::de::DeserializeOwned;

/// Applies one `--set PATH=VALUE` to a TOML table. Path components that are
/// integers index arrays (`pair.0.a`); VALUE is a TOML value (`0.02`, `[8,8,8]`,
/// `"gw-vv"`), or a bare string if it does not parse as one.
pub fn apply_set(table: &mut toml::Table, assignment: &str) -> Result<()> {
    let bad = |m: &str| Error::input("--set", assignment, m);
    let (path, value) =
        assignment.split_once('=').ok_or_else(|| bad("expected PATH=VALUE, e.g. integrator.dt=0.02"))?;
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.to_string())),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad("empty path component"));
    }
    let mut cur: &mut toml::Value =
        table.entry(parts[0].to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for (depth, part) in parts.iter().enumerate().skip(1) {
        cur = match cur {
            toml::Value::Table(t) => {
                t.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let idx: usize = part
                    .parse()
                    .map_err(|_| bad(&format!("`{}` is an array: index it with a number", parts[..depth].join("."))))?;
                let len = a.len();
                a.get_mut(idx).ok_or_else(|| {
                    bad(&format!("index {idx} is out of range (`{}` has {len} entries)", parts[..depth].join(".")))
                })?
            }
            _ => {
                return Err(bad(&format!("`{}` is a value, not a table", parts[..depth].join("."))));
            }
        };
    }
    *cur = value;
    Ok(())
}

/// Deserializes `value` into `T`, naming the failing key (`prefix.key`).
pub(crate) fn typed<T: DeserializeOwned>(value: toml::Value, file: &str, prefix: &str) -> Result<T> {
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        let inner = dotted(&e.path().to_string());
        let key = match (prefix.is_empty(), inner == ".") {
            (true, _) => inner,
            (false, true) => prefix.to_string(),
            (false, false) => format!("{prefix}.{inner}"),
        };
        let mut message = plain_types(e.into_inner().message().trim());
        if let Some(m) = choice_message(&key, &message) {
            message = m;
        }
        if message.contains("missing field `seed`") {
            message.push_str(" (the seed is required: fluctus has no hidden default seed)");
        }
        Error::input(file, key, message)
    })
}

/// A physics choice's key (by its last component), in the words of the
/// case file, with its allowed values (read from the enum itself).
fn choice_of(key: &str) -> Option<(&'static str, Vec<String>)> {
    use crate::case::{InitialFlow, IntegratorKind, Lattice};
    Some(match key.rsplit('.').next().unwrap_or(key) {
        "kernel" => ("kernel", variants::<crate::kernel::KernelKind>()),
        "eos" => ("equation of state", variants::<crate::eos::EosKind>()),
        "viscous_form" => ("viscous form", variants::<crate::sph::ViscousForm>()),
        "density" => ("density mode", variants::<crate::sph::DensityMode>()),
        "lattice" => ("lattice", variants::<Lattice>()),
        "initial_flow" => ("initial flow", variants::<InitialFlow>()),
        "noise" => ("noise", variants::<crate::noise::NoiseKind>()),
        "kind" if key.starts_with("integrator") => ("integrator", variants::<IntegratorKind>()),
        _ => return None,
    })
}

/// The names of an enum's variants, as serde lists them when refusing a
/// name that is none of them.
fn variants<T: DeserializeOwned>() -> Vec<String> {
    match T::deserialize(toml::Value::String("\u{1}".into())) {
        Ok(_) => Vec::new(),
        Err(e) => quoted(e.message().split_once("expected").map_or("", |x| x.1)),
    }
}

/// The `back-quoted` words of `s`.
fn quoted(s: &str) -> Vec<String> {
    s.split('`').skip(1).step_by(2).map(String::from).collect()
}

/// A refused physics choice in the words of the case file: serde's
/// "unknown variant `x`, expected one of `a`, `b`" as "unknown kernel `x`:
/// allowed are a, b"; a value that is not a string as "must be a string
/// naming the kernel: one of a, b".
fn choice_message(key: &str, message: &str) -> Option<String> {
    if key.starts_with("observe")
        && let Some(rest) = message.strip_prefix("unknown variant `")
    {
        let (value, rest) = rest.split_once('`')?;
        return Some(format!("unknown observable `{value}`: allowed are {}", quoted(rest).join(", ")));
    }
    let (noun, allowed) = choice_of(key)?;
    let hint = if noun == "lattice" { " (simple cubic; square in 2-D)" } else { "" };
    let list = allowed.join(", ");
    if let Some(rest) = message.strip_prefix("unknown variant `") {
        let (value, _) = rest.split_once('`')?;
        let verb = if allowed.len() == 1 { "allowed is" } else { "allowed are" };
        Some(format!("unknown {noun} `{value}`: {verb} {list}{hint}"))
    } else if message.starts_with("invalid type") {
        Some(format!("must be a string naming the {noun}: one of {list}{hint}"))
    } else {
        None
    }
}

/// A TOML syntax error as `line L, column C: what` (duplicate keys are
/// syntax errors in TOML and are named by the parser).
pub(crate) fn syntax_error(file: &str, text: &str, e: &toml::de::Error) -> Error {
    let mut message = e.message().trim().to_string();
    let at = e.span().map(|sp| {
        let before = text.get(..sp.start).unwrap_or(text);
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        // The text the error points at (a duplicate key's name, say).
        let here = text.get(sp.clone()).unwrap_or("").trim();
        if !here.is_empty() && here.len() <= 60 && !here.contains('\n') {
            message = format!("{message} (at `{here}`)");
        }
        format!("line {line}, column {col}: ")
    });
    Error::input(file, "(syntax)", format!("not valid TOML at {}{message}", at.unwrap_or_default()))
}

/// Serde's wording of the expected types, in the words of the case file.
pub(crate) fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    // Longer patterns first.
    for (rust, plain) in [
        ("internally tagged enum ObserveSpec", "a table with a `kind`"),
        ("a sequence", "an array"),
        ("a map", "a table"),
        ("a boolean", "true or false"),
        ("unit variant", "value"),
    ] {
        m = m.replace(rust, plain);
    }
    let words: Vec<String> = m
        .split(' ')
        .map(|w| {
            let core = w.trim_end_matches([',', '.', ';', ')']);
            let tail = &w[core.len()..];
            let plain = match core {
                "f64" | "f32" => "a number",
                "u64" | "u32" | "u16" | "u8" | "usize" => "a whole number ≥ 0",
                "i64" | "i32" => "a whole number",
                _ => return w.to_string(),
            };
            format!("{plain}{tail}")
        })
        .collect();
    let mut m = words.join(" ");
    // `struct FooSpec` / `struct Case` → a table.
    while let Some(i) = m.find("struct ") {
        let rest = &m[i + 7..];
        let end = rest.find(|c: char| !c.is_alphanumeric() && c != '_').unwrap_or(rest.len());
        m = format!("{}a table{}", &m[..i], &rest[end..]);
    }
    m.replace("a a table", "a table")
}

/// `particles[0].count` → `particles.0.count`: one spelling of key paths, the
/// one `--set` takes.
pub(crate) fn dotted(path: &str) -> String {
    path.replace('[', ".").replace(']', "")
}
