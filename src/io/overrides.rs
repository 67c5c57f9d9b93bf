//! `--set key.path=value` overrides, applied to the parsed TOML table before it is
//! checked and deserialised (so an override goes through exactly the same checks as the
//! file itself).

use crate::{Error, Result};
use toml::{Table, Value};

/// Parse the value of a `--set`: a TOML value (`2.5`, `[10, 10]`, `"lucy"`, `true`,
/// `{ duration = 1.0, gradient = [[0, 1], [0, 0]] }`); a bare word that is not a TOML value
/// (`shear`, `wendland_c2`) is taken as a string. Text that looks like an array, an inline
/// table or a quoted string but does not parse is an error.
pub fn parse_value(key: &str, raw: &str) -> Result<Value> {
    let text = raw.trim();
    if text.is_empty() {
        return Err(Error::case(
            key,
            format!("`--set {key}=` has no value; give a TOML value, e.g. `--set {key}=1.0`"),
        ));
    }
    let doc = format!("value = {text}");
    if let Ok(mut table) = toml::from_str::<Table>(&doc) {
        if table.len() == 1 {
            if let Some(v) = table.remove("value") {
                return Ok(v);
            }
        }
    }
    let structured = text.starts_with(['[', '{', '"', '\'']);
    let bare_word = text
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.');
    if structured || !bare_word {
        let reason = toml::from_str::<Table>(&doc)
            .err()
            .map(|e| e.message().to_string())
            .unwrap_or_else(|| "it holds more than one value".to_string());
        return Err(Error::case(
            key,
            format!(
                "malformed value in `--set {key}={raw}`: not a TOML value ({reason}); \
                 write arrays as [1, 2], strings as \"text\" or a bare word"
            ),
        ));
    }
    Ok(Value::String(text.to_string()))
}

/// Split `key.path=value` into the dotted key and the raw value.
pub fn split_set(set: &str) -> Result<(&str, &str)> {
    let Some((key, raw)) = set.split_once('=') else {
        return Err(Error::case(
            set.trim(),
            format!("`--set {set}` is not of the form key.path=value"),
        ));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|part| part.trim().is_empty()) {
        return Err(Error::case(
            key,
            format!("`--set {set}`: the key path `{key}` has an empty component"),
        ));
    }
    Ok((key, raw))
}

/// Apply one `--set key.path=value` to `table`, creating intermediate tables as needed.
/// Whether the key exists in the schema is checked afterwards, with the file's own keys.
pub fn apply_set(table: &mut Table, set: &str) -> Result<()> {
    let (key, raw) = split_set(set)?;
    let value = parse_value(key, raw)?;
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let (last, inner) = match parts.split_last() {
        Some(split) => split,
        None => return Err(Error::case(key, "empty key path in `--set`")),
    };
    let mut current = table;
    for (i, part) in inner.iter().enumerate() {
        let entry = current
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        current = match entry {
            Value::Table(t) => t,
            other => {
                return Err(Error::case(
                    key,
                    format!(
                        "`--set {key}=...`: `{}` is a {}, not a table, so it has no key `{}`",
                        parts[..=i].join("."),
                        other.type_str(),
                        parts[i + 1..].join(".")
                    ),
                ))
            }
        };
    }
    current.insert(last.to_string(), value);
    Ok(())
}

/// Apply every `--set`, in order (a later one wins).
pub fn apply_all(table: &mut Table, sets: &[String]) -> Result<()> {
    sets.iter().try_for_each(|s| apply_set(table, s))
}
