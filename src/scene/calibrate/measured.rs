//! The measured curve of a calibration: a CSV of G'(omega), G''(omega) in the experiment's
//! units, read and checked before anything is simulated.

use super::fit::Curve;
use crate::io::measured::Table;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

const KEY: &str = "calibrate.measured";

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
        Self::read_as(path, KEY)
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

    /// The curve as logs for the fit.
    pub fn curve(&self) -> Curve {
        let ln = |v: &[f64]| v.iter().map(|x| x.ln()).collect();
        Curve {
            ln_w: ln(&self.omega),
            ln_gs: ln(&self.g_storage),
            ln_gl: ln(&self.g_loss),
        }
    }
}
