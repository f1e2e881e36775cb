//! `KEY=VALUE` overrides of a config (`crumple run --set`, a study's `[set]` and `[axes]`),
//! applied to the raw TOML before the config is parsed and resolved.
//!
//! A key is a dotted path into the config (`material.k_bend`, `dynamics.seed`, `wall.speed`);
//! a value is a TOML value (`1000.0`, `true`, `[0.1, 0.2]`, `"pressure"`), or, when it does not
//! parse as one, a bare word taken as a string (`wall.control=pressure`). Each override is
//! checked on its own: an unknown key or a value of the wrong type is an error naming the key,
//! the value and what is allowed there; the values themselves are then checked by
//! [`Config::resolve`] as those of a config file are.

use crate::config::Config;
use std::fmt;
use std::path::Path;

/// One override: a dotted key and its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Set {
    pub key: String,
    pub value: toml::Value,
}

/// An override that cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SetError {
    pub key: String,
    pub value: String,
    pub problem: String,
}

impl fmt::Display for SetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "--set {} = {}: {}", self.key, self.value, self.problem)
    }
}

/// A value as written in TOML (strings quoted).
pub fn shown(v: &toml::Value) -> String {
    v.to_string()
}

impl Set {
    /// Parses `KEY=VALUE`.
    pub fn parse(s: &str) -> Result<Set, SetError> {
        let Some((key, value)) = s.split_once('=') else {
            return Err(SetError {
                key: s.trim().into(),
                value: String::new(),
                problem: "give KEY=VALUE, e.g. material.k_bend=100.0 or material.plastic=true"
                    .into(),
            });
        };
        let key = key.trim();
        let value = value.trim();
        let ok_key = !key.is_empty()
            && key.split('.').all(|p| {
                !p.is_empty()
                    && p.bytes()
                        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
            });
        if !ok_key {
            return Err(SetError {
                key: key.into(),
                value: value.into(),
                problem: "the key must be a dotted path of config keys, e.g. material.k_bend"
                    .into(),
            });
        }
        Ok(Set {
            key: key.into(),
            value: parse_value(value).map_err(|problem| SetError {
                key: key.into(),
                value: value.into(),
                problem,
            })?,
        })
    }

    fn error(&self, problem: impl Into<String>) -> SetError {
        SetError {
            key: self.key.clone(),
            value: shown(&self.value),
            problem: problem.into(),
        }
    }
}

/// A TOML value, or a bare word (letters, digits, `_`, `-`, `.`) as a string.
pub fn parse_value(text: &str) -> Result<toml::Value, String> {
    if let Ok(mut t) = format!("v = {text}").parse::<toml::Table>() {
        if let Some(v) = t.remove("v") {
            if t.is_empty() {
                return Ok(v);
            }
        }
    }
    let bare = !text.is_empty()
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
    if bare {
        Ok(toml::Value::String(text.into()))
    } else {
        Err(format!(
            "not a TOML value (numbers 1.5, 100; booleans true, false; strings \"text\"; arrays [1, 2]): {text}"
        ))
    }
}

/// Puts `set` into `table` (creating the tables on its path).
fn put(table: &mut toml::Table, set: &Set) -> Result<(), SetError> {
    let parts: Vec<&str> = set.key.split('.').collect();
    let mut t = table;
    for (k, p) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            other => {
                return Err(set.error(format!(
                    "{} is a {}, not a table of keys",
                    parts[..=k].join("."),
                    other.type_str()
                )))
            }
        };
    }
    t.insert(parts[parts.len() - 1].to_string(), set.value.clone());
    Ok(())
}

/// The raw table of a config text with `sets` applied in order. Each set is checked against the
/// config's keys and types: the base first (its errors are the text's), then one set at a time.
pub fn apply(text: &str, sets: &[Set]) -> Result<toml::Table, String> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| e.to_string())?;
    if sets.is_empty() {
        return Ok(table);
    }
    // A base missing a required key is fine as long as a set provides it: only keys and types
    // of what is there are checked (unknown keys, wrong types), by a parse with the required
    // tables filled in.
    check_shape(&table).map_err(|e| format!("the base config: {e}"))?;
    for s in sets {
        put(&mut table, s).map_err(|e| e.to_string())?;
        check_shape(&table).map_err(|e| s.error(e).to_string())?;
    }
    Ok(table)
}

/// Whether `table` has only known keys of the right types (missing required keys are filled
/// with placeholders for the check).
fn check_shape(table: &toml::Table) -> Result<(), String> {
    let mut t = table.clone();
    let placeholder = |t: &mut toml::Table, section: &str, key: &str, v: toml::Value| {
        if let toml::Value::Table(s) = t
            .entry(section.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            s.entry(key.to_string()).or_insert(v);
        }
    };
    placeholder(&mut t, "sheet", "r0", toml::Value::Float(1.0));
    placeholder(&mut t, "material", "k_bend", toml::Value::Float(1.0));
    t.entry("stop".to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    toml::Value::Table(t)
        .try_into::<Config>()
        .map(|_| ())
        .map_err(|e| one_line(&e.to_string()))
}

/// A deserialisation error on one line (`… in `material.k_bend``).
fn one_line(e: &str) -> String {
    e.trim().replace('\n', " ")
}

/// The config of `text` with `sets` applied (not yet resolved).
pub fn config_with(text: &str, sets: &[Set]) -> Result<Config, String> {
    if sets.is_empty() {
        return Config::from_toml(text);
    }
    let table = apply(text, sets)?;
    toml::Value::Table(table)
        .try_into::<Config>()
        .map_err(|e| one_line(&e.to_string()))
}

/// Reads the config file at `path`, applies `sets` and resolves it; errors name the file.
pub fn read_resolved_with(path: &Path, sets: &[Set]) -> anyhow::Result<Config> {
    use anyhow::Context as _;
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let cfg = config_with(&text, sets).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    cfg.resolve().map_err(|e| {
        let by_set = sets.iter().any(|s| s.key == e.key);
        anyhow::anyhow!(
            "{}: config error{}: {e}",
            path.display(),
            if by_set { " (from --set)" } else { "" }
        )
    })
}

/// The keys whose values differ between two configs (as written to `config.toml`), each as
/// `key: a -> b`.
pub fn differences(a: &Config, b: &Config) -> Vec<String> {
    let ta: toml::Table = a.to_toml().parse().unwrap_or_default();
    let tb: toml::Table = b.to_toml().parse().unwrap_or_default();
    let (mut fa, mut fb) = (Vec::new(), Vec::new());
    flatten("", &ta, &mut fa);
    flatten("", &tb, &mut fb);
    let mut out = Vec::new();
    for (k, va) in &fa {
        match fb.iter().find(|(kb, _)| kb == k) {
            Some((_, vb)) if vb == va => {}
            Some((_, vb)) => out.push(format!("{k}: {} -> {}", shown(va), shown(vb))),
            None => out.push(format!("{k}: {} -> (absent)", shown(va))),
        }
    }
    for (k, vb) in &fb {
        if !fa.iter().any(|(ka, _)| ka == k) {
            out.push(format!("{k}: (absent) -> {}", shown(vb)));
        }
    }
    out
}

/// The leaves of `t` (not tables) with their dotted keys, in order.
pub fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) => flatten(&key, inner, out),
            _ => out.push((key, v.clone())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_as_toml_or_bare_words() {
        assert_eq!(parse_value("100.0").unwrap(), toml::Value::Float(100.0));
        assert_eq!(parse_value("3").unwrap(), toml::Value::Integer(3));
        assert_eq!(parse_value("true").unwrap(), toml::Value::Boolean(true));
        assert_eq!(
            parse_value("pressure").unwrap(),
            toml::Value::String("pressure".into())
        );
        assert!(parse_value("[1, 2").is_err());
        assert!(Set::parse("material.k_bend").is_err());
        assert!(Set::parse("material..k=1").is_err());
    }

    const BASE: &str = "[sheet]\nr0 = 8.0\n[material]\nk_bend = 1000.0\n[stop]\nd1 = 0.1\n";

    #[test]
    fn a_set_changes_the_key_and_bad_ones_are_named() {
        let set = |s: &str| Set::parse(s).unwrap();
        let c = config_with(BASE, &[set("material.k_bend=100"), set("dynamics.seed=7")]).unwrap();
        assert_eq!(c.material.k_bend, 100.0);
        assert_eq!(c.dynamics.seed, Some(7));
        let e = config_with(BASE, &[set("material.k_bnd=1.0")]).unwrap_err();
        assert!(e.contains("material.k_bnd") && e.contains("k_bend"), "{e}");
        let e = config_with(BASE, &[set("dynamics.seed=1.5")]).unwrap_err();
        assert!(e.contains("dynamics.seed") && e.contains("u64"), "{e}");
        let e = config_with(BASE, &[set("sheet.r0.x=1")]).unwrap_err();
        assert!(e.contains("sheet.r0 is a float"), "{e}");
    }
}
