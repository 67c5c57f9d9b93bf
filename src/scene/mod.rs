//! Scene drivers: what a case asks the program to do.

use crate::io::Case;
use crate::parallel::World;
use crate::Result;
use std::fmt;
use std::path::PathBuf;

/// Derived quantities of a case, printed by `--check` and logged at start-up.
#[derive(Debug, Clone)]
pub struct Plan {
    /// One line per derived quantity, already formatted (name, value).
    pub lines: Vec<(String, String)>,
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, v) in &self.lines {
            writeln!(f, "{k:<32} {v}")?;
        }
        Ok(())
    }
}

/// Where and how a run writes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory (created if missing).
    pub out_dir: PathBuf,
    /// The resolved case (after `--set` overrides) as TOML, copied into the output directory.
    pub resolved_case_toml: String,
}

/// Validate the physics of a case and compute its derived quantities without running.
pub fn plan(_case: &Case) -> Result<Plan> {
    Ok(Plan { lines: vec![] })
}

/// Run a case on `world`. Rank 0 writes the run-level outputs.
pub fn run(_case: &Case, _opts: &RunOptions, _world: &World) -> Result<()> {
    Ok(())
}
