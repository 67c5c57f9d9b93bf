//! Measured curves given to a case: the CSV they share ([`Table`]: a header naming the
//! columns, `#` comment and blank lines skipped), and the tensile curve (`tensile.measured`):
//! strain against stress, in Pa (`strain,stress_pa`, converted with units.stress) or in
//! model units (`strain,stress`), read and checked before the run so that `--check` refuses
//! a bad file. (The SAOS curve of scene `calibrate` is read on the same [`Table`].)

use crate::units::Units;
use crate::{Error, Result};
use std::path::Path;

const KEY: &str = "tensile.measured";

/// A measured curve's CSV: its header and its data lines, each split at commas and trimmed.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The header line as written.
    pub header: String,
    /// The column names (trimmed, quotes removed).
    pub names: Vec<String>,
    /// The data lines: (line number in the file, fields).
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// Read the CSV at `path`, skipping blank lines and lines starting with `#`. Errors name
    /// `key` and the file; an empty file's says it needs the header `expect`.
    pub fn read(path: &Path, key: &str, expect: &str) -> Result<Self> {
        let shown = path.display();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::case(
                key,
                format!("cannot read the measured curve `{shown}`: {e}"),
            )
        })?;
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let (_, header) = lines.next().ok_or_else(|| {
            Error::case(
                key,
                format!("`{shown}` is empty; it needs a header {expect} and rows"),
            )
        })?;
        let split = |l: &str| {
            l.split(',')
                .map(|f| f.trim().to_string())
                .collect::<Vec<_>>()
        };
        Ok(Table {
            header: header.to_string(),
            names: header
                .split(',')
                .map(|h| h.trim().trim_matches('"').to_string())
                .collect(),
            rows: lines.map(|(n, l)| (n, split(l))).collect(),
        })
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// The (strain, stress) rows of the file at `path` in model stress units, in strain order.
/// Errors name `tensile.measured`, the file and the line.
pub fn read_tensile_curve(path: &Path, units: &Units) -> Result<Vec<(f64, f64)>> {
    let shown = path.display();
    let table = Table::read(path, KEY, "`strain,stress_pa` or `strain,stress`")?;
    let header = &table.header;
    let strain = table.column("strain");
    let (stress, pa) = match (table.column("stress_pa"), table.column("stress")) {
        (Some(c), _) => (Some(c), true),
        (None, c) => (c, false),
    };
    let (Some(strain), Some(stress)) = (strain, stress) else {
        return Err(Error::case(
            KEY,
            format!(
                "`{shown}` needs columns `strain` and `stress_pa` (Pa) or `stress` (model \
                 units); found `{header}`"
            ),
        ));
    };
    if pa && units.stress_model(1.0).is_none() {
        return Err(Error::case(
            KEY,
            format!(
                "`{shown}` is in Pa (column stress_pa) but the case gives no units.stress to \
                 convert it with; give [units] stress (the calibrated case has it) or a \
                 `stress` column in model units"
            ),
        ));
    }
    let mut rows = Vec::new();
    for (line, v) in &table.rows {
        let num = |c: usize| {
            v.get(c)
                .and_then(|x| x.parse::<f64>().ok())
                .filter(|x| x.is_finite())
        };
        let (Some(e), Some(s)) = (num(strain), num(stress)) else {
            return Err(Error::case(KEY, format!("`{shown}` line {line}: not two finite numbers in the strain and stress columns")));
        };
        if rows.last().is_some_and(|&(p, _): &(f64, f64)| e <= p) {
            return Err(Error::case(
                KEY,
                format!("`{shown}` line {line}: strain {e} does not increase"),
            ));
        }
        rows.push((
            e,
            if pa {
                units.stress_model(s).expect("checked above")
            } else {
                s
            },
        ));
    }
    if rows.len() < 2 {
        return Err(Error::case(
            KEY,
            format!("`{shown}` has {} rows; at least 2", rows.len()),
        ));
    }
    Ok(rows)
}
