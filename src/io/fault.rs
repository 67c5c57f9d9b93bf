//! Fault injection, for the failure tests and for anyone checking how a job script reacts
//! to a failed write: with `LHMM_FAULT=<point>[@<ranks>][#<n>]` in the environment, the
//! `n`-th time (1-based, default 1) a rank of `ranks` (world ranks, comma-separated, or
//! `all`, the default) reaches `point`, that write fails as a full disk would. The points:
//!
//! | point | where | who writes |
//! |---|---|---|
//! | `checkpoint-write` | each collective dataset write of a checkpoint | every rank |
//! | `checkpoint-rename` | the rename of a complete checkpoint into place | rank 0 |
//! | `field-snapshot` | a field snapshot (`fields-NNNN.h5`, `fields.xdmf`) | rank 0 |
//! | `csv-row` | a row of an output table (`tensile.csv`, ...) | rank 0 |
//! | `micro-box` | a micro box snapshot (`micro-<id>-NNNN.h5`) | the box's worker |
//!
//! Without the variable nothing here costs more than one check of a cached `None`.

use crate::{Error, Result};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// The environment variable that arms a fault.
pub const VAR: &str = "LHMM_FAULT";

/// The points a fault can be injected at.
pub const POINTS: [&str; 5] = [
    "checkpoint-write",
    "checkpoint-rename",
    "field-snapshot",
    "csv-row",
    "micro-box",
];

/// A parsed `LHMM_FAULT`.
#[derive(Debug, Clone, PartialEq)]
struct Spec {
    point: String,
    /// World ranks it applies to (`None`: all).
    ranks: Option<Vec<usize>>,
    /// Which occurrence fails (1-based).
    nth: u64,
    text: String,
}

fn parse(text: &str) -> std::result::Result<Spec, String> {
    let (rest, nth) = match text.split_once('#') {
        Some((r, n)) => (r, n.parse::<u64>().map_err(|_| format!("bad count `{n}`"))?),
        None => (text, 1),
    };
    let (point, ranks) = match rest.split_once('@') {
        Some((p, "all")) => (p, None),
        Some((p, r)) => {
            let list: std::result::Result<Vec<usize>, _> =
                r.split(',').map(|x| x.trim().parse::<usize>()).collect();
            (p, Some(list.map_err(|_| format!("bad rank list `{r}`"))?))
        }
        None => (rest, None),
    };
    if !POINTS.contains(&point) {
        return Err(format!("unknown point `{point}` (one of {POINTS:?})"));
    }
    if nth == 0 {
        return Err("the count after `#` starts at 1".into());
    }
    Ok(Spec {
        point: point.into(),
        ranks,
        nth,
        text: text.into(),
    })
}

/// The armed fault, read once. A malformed variable is reported and ignored.
fn spec() -> Option<&'static Spec> {
    static SPEC: OnceLock<Option<Spec>> = OnceLock::new();
    SPEC.get_or_init(|| {
        let text = std::env::var(VAR).ok()?;
        parse(&text)
            .map_err(|e| log::warn!("{VAR}={text} ignored: {e}"))
            .ok()
    })
    .as_ref()
}

/// This process's rank in the world (0 without MPI).
fn world_rank() -> usize {
    use mpi::topology::Communicator;
    match mpi::environment::is_initialized() && !mpi::environment::is_finalized() {
        true => mpi::topology::SimpleCommunicator::world().rank() as usize,
        false => 0,
    }
}

/// An error if the armed fault is `point` on this rank and this is its `n`-th occurrence;
/// `file` is the file being written.
pub fn check(point: &str, file: &Path) -> Result<()> {
    static SEEN: AtomicU64 = AtomicU64::new(0);
    let Some(s) = spec() else { return Ok(()) };
    if s.point != point || s.ranks.as_ref().is_some_and(|r| !r.contains(&world_rank())) {
        return Ok(());
    }
    if SEEN.fetch_add(1, Ordering::Relaxed) + 1 != s.nth {
        return Ok(());
    }
    Err(Error::Io(format!(
        "cannot write `{}`: No space left on device (injected: {VAR}={})",
        file.display(),
        s.text
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_bad_ones_are_refused() {
        let s = parse("csv-row").unwrap();
        assert_eq!((s.ranks, s.nth), (None, 1));
        let s = parse("micro-box@1,2#3").unwrap();
        assert_eq!((s.ranks, s.nth), (Some(vec![1, 2]), 3));
        assert_eq!(parse("checkpoint-write@all#2").unwrap().ranks, None);
        for bad in ["disk", "csv-row#0", "csv-row#x", "csv-row@a"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
