//! Measured curves given to a case: the CSV they share ([`Table`]: a header naming the
//! columns, `#` comment and blank lines skipped), and the tensile curve (`tensile.measured`):
//! strain against stress, in Pa (`strain,stress_pa`, converted with units.stress) or in
//! model units (`strain,stress`), read and checked before the run so that `--check` refuses
//! a bad file; and a measured SAOS curve, G'(omega), G''(omega) ([`Measured`]: scene
//! `calibrate`, `micro.maxwell.saos`).

use crate::units::Units;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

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

/// The key of the calibration's measured curve.
const SAOS_KEY: &str = "calibrate.measured";

/// A measured G'(omega), G''(omega), in its own units, sorted by frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// The file it was read from.
    pub path: PathBuf,
    /// Angular frequencies, increasing.
    pub omega: Vec<f64>,
    /// Storage moduli.
    pub g_storage: Vec<f64>,
    /// Loss moduli.
    pub g_loss: Vec<f64>,
    /// Whether the header names SI columns (`omega_rad_s`, `g_storage_pa`, `g_loss_pa`: the
    /// curve is in rad/s and Pa) rather than `omega`, `g_storage`, `g_loss` (any units).
    pub si: bool,
}

/// The SI column names of a measured curve (rad/s, Pa), as `scripts/plot --measured` reads
/// them.
pub const SI_COLUMNS: [&str; 3] = ["omega_rad_s", "g_storage_pa", "g_loss_pa"];

impl Measured {
    /// Read a CSV with a header naming (at least) `omega`, `g_storage` and `g_loss`, in any
    /// order; blank lines and lines starting with `#` are skipped. Every value must be
    /// finite and > 0, frequencies distinct, at least two rows. Errors name
    /// `calibrate.measured` and the file.
    pub fn read(path: &Path) -> Result<Self> {
        Self::read_as(path, SAOS_KEY)
    }

    /// [`Self::read`] for the case key `key` (named in the errors).
    pub fn read_as(path: &Path, key: &str) -> Result<Self> {
        let shown = path.display();
        let table = Table::read(path, key, "`omega,g_storage,g_loss`")?;
        let (header, names) = (&table.header, &table.names);
        let column = |name: &str| {
            table.column(name).ok_or_else(|| {
                Error::case(
                    key,
                    format!(
                        "`{shown}` has no column `{name}`: its header must name omega, \
                         g_storage and g_loss (any units) or omega_rad_s, g_storage_pa and \
                         g_loss_pa (rad/s and Pa), comma-separated; found `{header}`"
                    ),
                )
            })
        };
        let si = SI_COLUMNS.iter().all(|c| table.column(c).is_some());
        let cols = if si {
            [
                column(SI_COLUMNS[0])?,
                column(SI_COLUMNS[1])?,
                column(SI_COLUMNS[2])?,
            ]
        } else {
            [column("omega")?, column("g_storage")?, column("g_loss")?]
        };
        let mut rows: Vec<[f64; 3]> = Vec::new();
        for (line, fields) in &table.rows {
            if fields.len() != names.len() {
                return Err(Error::case(
                    key,
                    format!(
                        "`{shown}` line {line}: {} fields, the header has {}",
                        fields.len(),
                        names.len()
                    ),
                ));
            }
            let mut row = [0.0; 3];
            for (k, &c) in cols.iter().enumerate() {
                let v: f64 = fields[c].parse().map_err(|_| {
                    Error::case(
                        key,
                        format!(
                            "`{shown}` line {line}: `{}` in column {} is not a number",
                            fields[c], names[c]
                        ),
                    )
                })?;
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::case(
                        key,
                        format!(
                            "`{shown}` line {line}: {} = {v}; every omega, g_storage and \
                             g_loss must be finite and > 0 (they are compared in logs)",
                            names[c]
                        ),
                    ));
                }
                row[k] = v;
            }
            rows.push(row);
        }
        if rows.len() < 2 {
            return Err(Error::case(
                key,
                format!(
                    "`{shown}` has {} data rows; the measured curve needs at least 2",
                    rows.len()
                ),
            ));
        }
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        if let Some(w) = rows.windows(2).find(|w| w[0][0] == w[1][0]) {
            return Err(Error::case(
                key,
                format!("`{shown}` lists omega = {} twice", w[0][0]),
            ));
        }
        Ok(Measured {
            path: path.to_path_buf(),
            omega: rows.iter().map(|r| r[0]).collect(),
            g_storage: rows.iter().map(|r| r[1]).collect(),
            g_loss: rows.iter().map(|r| r[2]).collect(),
            si,
        })
    }
}
