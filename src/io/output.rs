//! Run outputs: streaming CSV tables (flushed often, so a crash loses little; a non-finite
//! value is refused, so no NaN reaches a file) and `summary.json`.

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
        let f = File::create(path)
            .map_err(|e| Error::Io(format!("cannot create `{}`: {e}", path.display())))?;
        let mut w = BufWriter::new(f);
        writeln!(w, "{}", header.join(","))?;
        Ok(Csv {
            path: path.to_path_buf(),
            w,
            columns: header.len(),
            last_flush: Instant::now(),
        })
    }

    /// Append one row; refuses non-finite values with a message naming the file and column.
    pub fn row(&mut self, values: &[f64]) -> Result<()> {
        debug_assert_eq!(values.len(), self.columns);
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::numerics(format!(
                "non-finite value {} in column {} of `{}`; refusing to write it",
                values[k],
                k + 1,
                self.path.display()
            )));
        }
        let line: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
        writeln!(self.w, "{}", line.join(","))?;
        if self.last_flush.elapsed() > FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Flush buffered rows to disk.
    pub fn flush(&mut self) -> Result<()> {
        self.w.flush()?;
        self.last_flush = Instant::now();
        Ok(())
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
