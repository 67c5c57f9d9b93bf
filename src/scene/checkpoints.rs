//! When a macroscale run writes its checkpoints, and the stop on SIGTERM/SIGUSR1.
//!
//! The schedule is decided on the macro ranks after every step, collectively: by simulated
//! time (`checkpoint.every`: at the first step end past each multiple, so the steps never
//! change), by wall time (`checkpoint.every_wall`, rank 0's clock) and when a signal arrived
//! on any rank (then the run stops after the checkpoint with [`Error::Interrupted`], exit
//! code 5: a batch system's time limit, Slurm's `--signal`). The file itself is written by
//! every rank holding part of the state ([`crate::io::checkpoint`]).

use crate::continuum::comm::Comm;
use crate::io::checkpoint::{self, CaseIdentity, Checkpoint, Header, Part, Store};
use crate::io::Case;
use crate::{Error, Result};
use mpi::topology::SimpleCommunicator;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

/// The process's stop flag, raised by SIGTERM or SIGUSR1 (handlers installed on first use;
/// a second SIGTERM while the flag is up ends the process at once, as a plain one would).
pub fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        use signal_hook::consts::{SIGTERM, SIGUSR1};
        let installed = signal_hook::flag::register_conditional_shutdown(SIGTERM, 1, flag.clone())
            .and_then(|_| signal_hook::flag::register(SIGTERM, flag.clone()))
            .and_then(|_| signal_hook::flag::register(SIGUSR1, flag.clone()));
        if let Err(e) = installed {
            log::warn!("cannot install the SIGTERM/SIGUSR1 handlers ({e}); a signal then ends the run without a checkpoint");
        }
        flag
    })
    .clone()
}

/// Refuse checkpoint `c` unless it is of a `dim`-dimensional run of `scene`.
fn continues(c: &Checkpoint, scene: &str, dim: usize) -> Result<()> {
    if c.header.scene == scene && c.header.dim == dim {
        return Ok(());
    }
    Err(Error::case(
        "--restart",
        format!(
            "checkpoint `{}` is of a {}D `{}` run, this case is a {dim}D `{scene}`",
            c.path().display(),
            c.header.dim,
            c.header.scene,
        ),
    ))
}

/// Every rank of `io` resolved the same checkpoint (a rank that skipped a file the others
/// read would continue another state). Collective.
fn same_checkpoint(io: &SimpleCommunicator, c: &Checkpoint) -> Result<()> {
    use mpi::collective::SystemOperation;
    use mpi::traits::CommunicatorCollectives;
    let (mut lo, mut hi) = (0u64, 0u64);
    io.all_reduce_into(&c.header.step, &mut lo, SystemOperation::min());
    io.all_reduce_into(&c.header.step, &mut hi, SystemOperation::max());
    if lo == hi {
        return Ok(());
    }
    Err(Error::Io(format!(
        "the ranks resolved different checkpoints (steps {lo} to {hi}; this one `{}`): one \
         could not read a newer file; restart from an explicit file",
        c.path().display()
    )))
}

/// What `--check --restart ARG` reports: the checkpoint `ARG` names (a file, or `latest`
/// in `<out>/checkpoints`) opened and verified as a restart would ([`checkpoint::resolve`]),
/// and that it continues `case` (scene `tensile`, the dimension, the physics of the
/// resolved case `resolved`, or other physics with `force`). Not collective.
pub fn check_restart(
    case: &Case,
    out: &Path,
    resolved: &str,
    arg: &str,
    force: bool,
) -> Result<String> {
    crate::scene::restartable(case)?;
    let store = Store::new(out, case.checkpoint.keep);
    let c = checkpoint::resolve(arg, &store, &checkpoint::identity(resolved)?, force)?;
    continues(&c, "tensile", case.dim)?;
    Ok(format!(
        "--restart {arg}: checkpoint `{}` (t = {}, step {}, written on {} ranks) is complete \
         and continues this case",
        c.path().display(),
        c.header.time,
        c.header.step,
        c.header.ranks
    ))
}

/// The checkpoints of one run as every rank holding state sees them.
pub struct Checkpointer {
    store: Store,
    identity: CaseIdentity,
    io: SimpleCommunicator,
    every: Option<f64>,
    every_wall: Option<f64>,
    at_end: bool,
    last_wall: Instant,
    last_time: f64,
    flag: Arc<AtomicBool>,
    scene: &'static str,
    dim: usize,
    ranks: usize,
    macro_ranks: usize,
    /// Checkpoints written by this run: path, wall time it took [s], size [bytes].
    pub written: Vec<(PathBuf, f64, u64)>,
    /// Wall time of opening the restart checkpoint and restoring every state from it on
    /// this rank [s] (see [`Self::restored`]).
    pub restart_seconds: Option<f64>,
    opened_at: Option<Instant>,
    /// Time of the last checkpoint written (the end of a run needs no second one there).
    last_written: Option<f64>,
}

impl Checkpointer {
    /// The checkpoints of `case` (resolved TOML `resolved`) written into `<out>/checkpoints`
    /// by the ranks of `io` (every rank holding state); the run has `ranks` ranks of which
    /// `macro_ranks` hold the macroscale.
    pub fn new(
        case: &Case,
        out: &Path,
        resolved: &str,
        io: SimpleCommunicator,
        scene: &'static str,
        (ranks, macro_ranks): (usize, usize),
    ) -> Result<Self> {
        let c = &case.checkpoint;
        Ok(Checkpointer {
            store: Store::new(out, c.keep),
            identity: checkpoint::identity(resolved)?,
            io,
            every: c.every,
            every_wall: c.every_wall,
            at_end: c.at_end,
            last_wall: Instant::now(),
            last_time: 0.0,
            flag: stop_flag(),
            scene,
            dim: case.dim,
            ranks,
            macro_ranks,
            written: Vec::new(),
            restart_seconds: None,
            opened_at: None,
            last_written: None,
        })
    }

    /// The checkpoint `--restart` names (`latest` or a file), opened and checked on every
    /// rank of `io`; refused everywhere if refused anywhere. Sets the time schedule to
    /// continue from it.
    pub fn open(&mut self, arg: &str, force: bool) -> Result<Checkpoint> {
        self.opened_at = Some(Instant::now());
        let opened = checkpoint::resolve(arg, &self.store, &self.identity, force);
        let status = opened.as_ref().map(|_| ()).map_err(|e| e.clone());
        checkpoint::agree(&self.io, status)?;
        let c = opened?;
        same_checkpoint(&self.io, &c)?;
        continues(&c, self.scene, self.dim)?;
        self.last_time = c.header.time;
        Ok(c)
    }

    /// Every state is restored from the checkpoint: its read time is known.
    pub fn restored(&mut self) {
        self.restart_seconds = self.opened_at.map(|t| t.elapsed().as_secs_f64());
    }

    /// A run that starts afresh (rank 0): the checkpoints of an earlier run in the same
    /// directory are removed, so that `--restart latest` can never pick one of them up.
    pub fn clear_earlier_run(&self) {
        let old = self.store.list();
        if !old.is_empty() {
            log::warn!(
                "a new run in this directory: removing {} checkpoint(s) of an earlier run \
                 from {} (continue a run with --restart latest instead)",
                old.len(),
                self.store.dir.display()
            );
        }
        for path in old {
            let _ = std::fs::remove_file(path);
        }
    }

    /// After a step on the macro ranks (collective over `comm`): whether to write a
    /// checkpoint now and whether to stop after it. `last`: the run is complete;
    /// `workers_signalled`: a worker reported a signal.
    pub fn decide(
        &mut self,
        comm: &Comm,
        time: f64,
        last: bool,
        workers_signalled: bool,
    ) -> (bool, bool) {
        let signal = self.flag.load(Ordering::Relaxed) || workers_signalled;
        let wall_due = comm.rank() == 0
            && self
                .every_wall
                .is_some_and(|w| self.last_wall.elapsed().as_secs_f64() >= w);
        let mut v = [f64::from(u8::from(signal)), f64::from(u8::from(wall_due))];
        comm.max(&mut v);
        let time_due = self
            .every
            .is_some_and(|e| (time / e).floor() > (self.last_time / e).floor());
        self.last_time = time;
        let stop = v[0] > 0.0 && !last;
        let at_end = last && (self.at_end || v[0] > 0.0) && self.last_written != Some(time);
        let write = stop || v[1] > 0.0 || time_due || at_end;
        (write, stop)
    }

    /// Write a checkpoint (collective over every rank holding state: macro ranks with
    /// their `part` and `header`, worker-only ranks with their micro part and any header).
    pub fn write(&mut self, header: &Header, part: &Part) -> Result<PathBuf> {
        let start = Instant::now();
        let path = checkpoint::write(&self.store, &self.io, &self.identity, header, part)?;
        let seconds = start.elapsed().as_secs_f64();
        self.last_wall = Instant::now();
        self.last_written = Some(header.time);
        if mpi::topology::Communicator::rank(&self.io) == 0 {
            log::info!(
                "checkpoint {} written in {seconds:.2} s (t = {:.6}, step {})",
                path.display(),
                header.time,
                header.step
            );
        }
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        self.written.push((path.clone(), seconds, bytes));
        Ok(path)
    }

    /// The checkpoint figures of `summary.json`: count, size and write time of each, the
    /// write bandwidth, and the restart's read time.
    pub fn summary(&self) -> serde_json::Value {
        let seconds: f64 = self.written.iter().map(|w| w.1).sum();
        let bytes: u64 = self.written.iter().map(|w| w.2).sum();
        serde_json::json!({
            "written": self.written.len(),
            "bytes_last": self.written.last().map(|w| w.2),
            "write_seconds": self.written.iter().map(|w| w.1).collect::<Vec<_>>(),
            "write_seconds_total": seconds,
            "write_mb_per_second": (seconds > 0.0).then(|| bytes as f64 / 1e6 / seconds),
            "restart_read_seconds": self.restart_seconds,
        })
    }

    /// A header for this run at `time` and `step` with the scene's progress `state`.
    pub fn header(&self, time: f64, step: u64, state: String) -> Header {
        Header {
            scene: self.scene.to_string(),
            dim: self.dim,
            time,
            step,
            ranks: self.ranks,
            macro_ranks: self.macro_ranks,
            scene_state: state,
        }
    }

    /// The error that ends a run stopped by a signal after checkpoint `path`.
    pub fn interrupted(path: &Path, time: f64) -> Error {
        Error::Interrupted(format!(
            "stopped by SIGTERM/SIGUSR1 at t = {time:.6} after writing checkpoint `{}`; \
             continue with --restart latest",
            path.display()
        ))
    }
}
