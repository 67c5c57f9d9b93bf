//! Run outputs: streaming CSV tables (flushed often, so a crash loses little; a non-finite
//! value is refused, so no NaN reaches a file), `summary.json` and legacy VTK point files.

use crate::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How often a CSV table is flushed to disk.
const FLUSH_EVERY: Duration = Duration::from_secs(2);

/// A CSV table written row by row.
pub struct Csv {
    path: PathBuf,
    w: BufWriter<File>,
    columns: usize,
    last_flush: Instant,
}

impl Csv {
    /// Create (truncate) `path` and write the header.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self> {
        let cannot =
            |e: std::io::Error| Error::Io(format!("cannot create `{}`: {e}", path.display()));
        let f = crate::error::local(File::create(path).map_err(cannot))?;
        let mut w = BufWriter::new(f);
        crate::error::local(writeln!(w, "{}", header.join(",")).map_err(cannot))?;
        Ok(Csv {
            path: path.to_path_buf(),
            w,
            columns: header.len(),
            last_flush: Instant::now(),
        })
    }

    /// Append one row; refuses non-finite values with a message naming the file and column.
    pub fn row(&mut self, values: &[f64]) -> Result<()> {
        self.row_values(values, None)
    }

    /// One row of `values`, then the text column `label` if any. Only this rank writes the
    /// table, so a failure ends the job here ([`crate::error::local`]).
    fn row_values(&mut self, values: &[f64], label: Option<&str>) -> Result<()> {
        crate::error::local(self.try_row(values, label))
    }

    fn try_row(&mut self, values: &[f64], label: Option<&str>) -> Result<()> {
        debug_assert_eq!(values.len() + label.is_some() as usize, self.columns);
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::numerics(format!(
                "non-finite value {} in column {} of `{}`; refusing to write it",
                values[k],
                k + 1,
                self.path.display()
            )));
        }
        super::fault::check("csv-row", &self.path)?;
        let line: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
        let written = match label {
            Some(text) => writeln!(self.w, "{},{text}", line.join(",")),
            None => writeln!(self.w, "{}", line.join(",")),
        };
        written.map_err(|e| self.failed(e))?;
        if self.last_flush.elapsed() > FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    fn failed(&self, e: std::io::Error) -> Error {
        Error::Io(format!("cannot write `{}`: {e}", self.path.display()))
    }

    /// Append one row of `values` and a last, text column `label` (a name without commas).
    pub fn row_labelled(&mut self, values: &[f64], label: &str) -> Result<()> {
        debug_assert!(!label.contains([',', '\n']));
        self.row_values(values, Some(label))
    }

    /// Flush buffered rows to disk.
    pub fn flush(&mut self) -> Result<()> {
        let flushed = self.w.flush().map_err(|e| self.failed(e));
        self.last_flush = Instant::now();
        crate::error::local(flushed)
    }
}

impl Drop for Csv {
    fn drop(&mut self) {
        let _ = self.w.flush();
    }
}

/// Write `value` as pretty JSON to `path` (via a temporary file and a rename, so a reader
/// never sees half a summary).
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::Io(e.to_string()))?;
    std::fs::write(&tmp, text + "\n")
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", tmp.display())))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| Error::Io(format!("cannot rename to `{}`: {e}", path.display())))?;
    Ok(())
}

/// Create the output directory (idempotent; every rank may call it).
pub fn prepare_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::Io(format!(
            "cannot create output directory `{}`: {e}",
            dir.display()
        ))
    })
}

/// File name of a per-replica table: `thermo.csv` for replica 0, `thermo-r3.csv` for 3.
pub fn replica_file(stem: &str, replica: usize) -> String {
    if replica == 0 {
        format!("{stem}.csv")
    } else {
        format!("{stem}-r{replica}.csv")
    }
}

/// Deserialise an f64 that JSON may carry as null (NaN is written as null).
pub fn nan_f64<'de, De: serde::Deserializer<'de>>(d: De) -> std::result::Result<f64, De::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`nan_f64`] for a vector.
pub fn nan_vec<'de, De: serde::Deserializer<'de>>(
    d: De,
) -> std::result::Result<Vec<f64>, De::Error> {
    use serde::Deserialize;
    let v = Vec::<Option<f64>>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// Point data of a legacy VTK file.
pub enum VtkField<'a> {
    /// One value per point.
    Scalar(&'a str, &'a [f64]),
    /// Three components per point.
    Vector(&'a str, &'a [[f64; 3]]),
    /// A 3 x 3 tensor per point, row by row.
    Tensor(&'a str, &'a [[f64; 9]]),
}

/// Write points and their data as a legacy VTK (ASCII) POLYDATA file with one vertex cell
/// per point, which ParaView opens directly. A non-finite value is refused (naming the file
/// and field), so no NaN reaches a file; written to a temporary name and renamed.
pub fn write_vtk_points(
    path: &Path,
    title: &str,
    points: &[[f64; 3]],
    fields: &[VtkField],
) -> Result<()> {
    use std::fmt::Write as _;
    let n = points.len();
    let bad = |name: &str| {
        Error::numerics(format!(
            "non-finite value in `{name}` of `{}`; refusing to write it",
            path.display()
        ))
    };
    let mut s = String::new();
    let _ = writeln!(s, "# vtk DataFile Version 3.0");
    let _ = writeln!(s, "{}", title.replace('\n', " "));
    let _ = writeln!(s, "ASCII\nDATASET POLYDATA\nPOINTS {n} double");
    for p in points {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(bad("points"));
        }
        let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    for f in fields {
        match f {
            VtkField::Scalar(name, v) => {
                assert_eq!(v.len(), n, "one value per point");
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(bad(name));
                }
                let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
                for x in v.iter() {
                    let _ = writeln!(s, "{x}");
                }
            }
            VtkField::Vector(name, v) => {
                assert_eq!(v.len(), n, "one vector per point");
                if v.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(bad(name));
                }
                let _ = writeln!(s, "VECTORS {name} double");
                for x in v.iter() {
                    let _ = writeln!(s, "{} {} {}", x[0], x[1], x[2]);
                }
            }
            VtkField::Tensor(name, v) => {
                assert_eq!(v.len(), n, "one tensor per point");
                if v.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(bad(name));
                }
                let _ = writeln!(s, "TENSORS {name} double");
                for x in v.iter() {
                    let _ = writeln!(
                        s,
                        "{} {} {}\n{} {} {}\n{} {} {}",
                        x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]
                    );
                }
            }
        }
    }
    let tmp = path.with_extension("vtk.tmp");
    std::fs::write(&tmp, s)
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", tmp.display())))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| Error::Io(format!("cannot rename to `{}`: {e}", path.display())))?;
    Ok(())
}
