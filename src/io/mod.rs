//! The input/output layer: case files (TOML -> typed structs), the key reference, outputs.
//!
//! Loading a case ([`load_case`]) goes: read the file -> parse TOML into a table -> apply
//! `--set` overrides ([`overrides`]) -> check the table against the key reference
//! ([`validate::check_table`]: unknown keys, types, names) -> deserialise into [`Case`] ->
//! check every value ([`Case::validate`]). Every failure is an [`Error::Case`] naming the
//! dotted key (exit code 2), or the path of a file that cannot be read as a case
//! ([`read_case_text`]).

pub mod case;
pub mod checkpoint;
pub mod cli;
pub mod fault;
pub mod fields;
pub mod h5;
pub mod lock;
pub mod measured;
pub mod output;
pub mod overrides;
pub mod quantity;
pub mod reference;
pub mod validate;

pub use case::Case;

use crate::{Error, Result};
use std::path::Path;
use toml::Table;

/// Read, override, check and deserialise a case file. Returns the case and its resolved
/// TOML (after overrides, with every default filled in), which a run copies into its
/// output directory; loading that text again gives the same case.
pub fn load_case(path: &Path, sets: &[String]) -> Result<(Case, String)> {
    let text = read_case_text(path)?;
    let mut table = parse_table(&text, &path.display().to_string())?;
    overrides::apply_all(&mut table, sets)?;
    resolve_case_relative(&mut table, path);
    let case = case_from_table(table)?;
    let resolved = resolved_toml(&case)?;
    Ok((case, resolved))
}

/// Largest case file read, 16 MiB: a case is a page of keys (the biggest shipped is a few
/// KiB), so a bigger file is the wrong file (a mesh, a device like `/dev/zero`), refused
/// before it is read into memory.
pub const MAX_CASE_BYTES: u64 = 16 << 20;

/// The text of a case file: at most [`MAX_CASE_BYTES`], UTF-8. A file that is missing,
/// unreadable, bigger or not text is an input error naming it (exit code 2).
pub fn read_case_text(path: &Path) -> Result<String> {
    use std::io::Read;
    let shown = path.display();
    let refuse = |why: String| Error::case(shown.to_string(), why);
    let file = std::fs::File::open(path)
        .map_err(|e| refuse(format!("cannot read the case file `{shown}`: {e}")))?;
    let mut bytes = Vec::new();
    file.take(MAX_CASE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| refuse(format!("cannot read the case file `{shown}`: {e}")))?;
    if bytes.len() as u64 > MAX_CASE_BYTES {
        return Err(refuse(format!(
            "the case file `{shown}` is larger than {} MiB, the limit of a case file; give \
             the TOML case, not another file",
            MAX_CASE_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        refuse(format!(
            "the case file `{shown}` is not UTF-8 text (invalid byte at offset {}); save it as \
             UTF-8",
            e.utf8_error().valid_up_to()
        ))
    })
}

/// Keys naming input files beside the case: a relative path is taken from the case file's
/// directory (and written back absolute, so the resolved case loads from anywhere). Other
/// paths (`micro.network.load`, `--out`) are relative to the working directory.
pub const CASE_RELATIVE_PATHS: &[&str] = &[
    "calibrate.measured",
    "calibrate.sweep_from",
    "calibrate.tensile_case",
    "tensile.measured",
    "micro.maxwell.saos",
];

/// Make the [`CASE_RELATIVE_PATHS`] of `table` absolute, from the directory of `case_path`.
fn resolve_case_relative(table: &mut Table, case_path: &Path) {
    let dir = case_path.parent().unwrap_or(Path::new(""));
    for key in CASE_RELATIVE_PATHS {
        let Some((sections, leaf)) = key.rsplit_once('.') else {
            continue;
        };
        let mut t = Some(&mut *table);
        for section in sections.split('.') {
            t = match t.and_then(|t| t.get_mut(section)) {
                Some(toml::Value::Table(inner)) => Some(inner),
                _ => None,
            };
        }
        let Some(toml::Value::String(p)) = t.and_then(|t| t.get_mut(leaf)) else {
            continue;
        };
        if p.trim().is_empty() || Path::new(p.as_str()).is_absolute() {
            continue;
        }
        let joined = dir.join(p.as_str());
        let joined = std::path::absolute(&joined).unwrap_or(joined);
        *p = joined.display().to_string();
    }
}

/// Parse and check case text (no overrides), e.g. a resolved case or a test fixture.
/// `origin` names the text in messages.
pub fn case_from_str(text: &str, origin: &str) -> Result<Case> {
    case_from_table(parse_table(text, origin)?)
}

/// Check a table against the key reference, deserialise it and validate the values.
pub fn case_from_table(mut table: Table) -> Result<Case> {
    quantity::resolve(&mut table)?;
    validate::check_table(&table)?;
    let case: Case = table.try_into().map_err(|e: toml::de::Error| {
        // The structural check should have caught everything serde can reject; this is
        // the fallback, still without a panic.
        Error::case("case", e.to_string().trim().to_string())
    })?;
    case.validate()?;
    let flow_given = case.flow.shear_rate.is_some()
        || case.flow.gradient.is_some()
        || !case.flow.segments.is_empty();
    match case.scene {
        case::SceneKind::Equilibrium => {
            if flow_given {
                log::warn!("scene `equilibrium` ignores the [flow] table");
            }
            if case.micro.is_some() {
                log::warn!("scene `equilibrium` ignores the [micro] table");
            }
        }
        case::SceneKind::Saos if flow_given => {
            log::warn!("scene `saos` ignores the [flow] table (the flow comes from [saos])");
        }
        case::SceneKind::Form if flow_given => {
            log::warn!("scene `form` ignores the [flow] table");
        }
        _ => {}
    }
    Ok(case)
}

/// The case as TOML text with every default filled in (absent optional keys stay absent).
pub fn resolved_toml(case: &Case) -> Result<String> {
    toml::to_string(case).map_err(|e| Error::Io(format!("cannot write the resolved case: {e}")))
}

/// Parse TOML text into a table; a syntax error names the key being parsed (the dotted
/// path of the line it is on) and the line and column in `origin`.
fn parse_table(text: &str, origin: &str) -> Result<Table> {
    toml::from_str::<Table>(text).map_err(|e| {
        let mut offset = e.span().map_or(0, |s| s.start).min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = text[..offset].matches('\n').count() + 1;
        let column = text[..offset]
            .rfind('\n')
            .map_or(offset, |nl| offset - nl - 1)
            + 1;
        let key = syntax_error_key(text, line).unwrap_or_else(|| origin.to_string());
        Error::case(
            key,
            format!(
                "TOML syntax error at line {line}, column {column} of `{origin}`: {}",
                e.message().trim()
            ),
        )
    })
}

/// Best guess of the dotted key on line `line` (1-based): the last `[table]` header above
/// it joined with the text before `=` on that line.
fn syntax_error_key(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line.checked_sub(1)?)?.trim();
    if let Some(h) = here.strip_prefix('[') {
        let name = h
            .trim_start_matches('[')
            .split(']')
            .next()
            .unwrap_or("")
            .trim();
        return (!name.is_empty()).then(|| name.to_string());
    }
    let header = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|l| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        })
        .unwrap_or_default();
    let key = match here.split_once('=') {
        Some((k, _)) if !here.starts_with('[') => k.trim().trim_matches('"').to_string(),
        _ => String::new(),
    };
    match (header.is_empty(), key.is_empty()) {
        (true, true) => None,
        (true, false) => Some(key),
        (false, true) => Some(header),
        (false, false) => Some(format!("{header}.{key}")),
    }
}
