//! The command line of `lhmm-mpi`.

use crate::{Error, Result};
use clap::Parser;
use std::path::{Path, PathBuf};

/// lhmm-mpi: MPI-distributed SDPD multiscale simulator (LHMM for pressure-sensitive
/// adhesives). Runs one TOML case; `--keys` lists every key a case accepts.
#[derive(Debug, Clone, Parser)]
#[command(name = "lhmm-mpi", version, about, long_about = None)]
pub struct Cli {
    /// The case file (TOML).
    #[arg(value_name = "CASE.toml", required_unless_present = "keys")]
    pub case: Option<PathBuf>,

    /// Output directory [default: runs/<case file stem>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Override a case key, e.g. `--set sdpd.eta=2.5`, `--set box.cells=[10,10]`,
    /// `--set scene=shear` (the value is read as TOML; a bare word is a string).
    /// Repeatable; a later one wins.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub sets: Vec<String>,

    /// Check the case and print the derived quantities (the plan) without running; with
    /// --restart, also check that the checkpoint resolves and continues the case.
    #[arg(long)]
    pub check: bool,

    /// Continue from a checkpoint file, or `latest` (the newest complete one in
    /// `<out>/checkpoints` whose data match their hashes), bit for bit as the run that was
    /// never interrupted, on any number of ranks. Changing the physics (a `--set` or an
    /// edited case) is refused.
    #[arg(long, value_name = "FILE|latest")]
    pub restart: Option<String>,

    /// With --restart: continue even though the case's physics differs from the
    /// checkpoint's (the keys that differ are logged).
    #[arg(long, requires = "restart")]
    pub force: bool,

    /// Print the reference of every case key (Markdown) and exit.
    #[arg(long)]
    pub keys: bool,
}

impl Cli {
    /// The case path (present unless `--keys`, which clap enforces).
    pub fn case_path(&self) -> Result<&Path> {
        self.case
            .as_deref()
            .ok_or_else(|| Error::case("CASE.toml", "no case file given; see `lhmm-mpi --help`"))
    }

    /// The output directory: `--out`, or `runs/<case file stem>`.
    pub fn out_dir(&self) -> Result<PathBuf> {
        if let Some(out) = &self.out {
            return Ok(out.clone());
        }
        let path = self.case_path()?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| "case".to_string());
        Ok(Path::new("runs").join(stem))
    }
}
