//! A measured tensile curve (`tensile.measured`): a CSV of strain against stress, in Pa
//! (`strain,stress_pa`, converted with units.stress) or in model units (`strain,stress`),
//! read and checked before the run so that `--check` refuses a bad file.

use crate::units::Units;
use crate::{Error, Result};
use std::path::Path;

const KEY: &str = "tensile.measured";

/// The (strain, stress) rows of the file at `path` in model stress units, in strain order.
/// Errors name `tensile.measured`, the file and the line.
pub fn read_tensile_curve(path: &Path, units: &Units) -> Result<Vec<(f64, f64)>> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::case(
            KEY,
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
            KEY,
            format!("`{shown}` is empty; it needs a header and rows"),
        )
    })?;
    let names: Vec<&str> = header
        .split(',')
        .map(|h| h.trim().trim_matches('"'))
        .collect();
    let col = |n: &str| names.iter().position(|h| *h == n);
    let strain = col("strain");
    let (stress, pa) = match (col("stress_pa"), col("stress")) {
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
    for (line, l) in lines {
        let v: Vec<&str> = l.split(',').map(str::trim).collect();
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
