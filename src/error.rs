//! One error type for the whole crate: input errors (bad case), numerical stops, I/O.
//!
//! On several ranks a failure must end every rank, and be printed once. Two routes do it:
//! a failure met at an agreement point (a collective that every rank enters, such as the
//! checkpoint's) is shared, so every rank returns it, the failing one with its own message
//! and the others with [`Error::Relayed`]; a failure only this rank knows of, met where the
//! others may be waiting for it, goes through [`local`], which ends the whole job at once.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

/// Why a run could not start or had to stop. Every variant carries a message meant for a
/// user: what happened, where, and what to change.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A case key is malformed, unknown or out of range. `key` is the dotted path.
    Case { key: String, message: String },
    /// The simulation stopped because a numerical limit was crossed (NaN, density out of
    /// range, cell too thin, ...).
    Numerics(String),
    /// Reading or writing a file failed.
    Io(String),
    /// MPI or another part of the parallel layer failed.
    Parallel(String),
    /// The run was asked to stop (SIGTERM/SIGUSR1, e.g. a batch system's time limit) and
    /// stopped cleanly after writing a checkpoint.
    Interrupted(String),
    /// Another rank failed and printed why; this rank stops with the same exit code.
    Relayed {
        /// The failing rank's exit code.
        code: i32,
        /// The failing rank (of the world communicator).
        rank: usize,
    },
}

impl Error {
    /// An input error about `key`.
    pub fn case(key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Case {
            key: key.into(),
            message: message.into(),
        }
    }

    /// A numerical stop.
    pub fn numerics(message: impl Into<String>) -> Self {
        Error::Numerics(message.into())
    }

    /// The message without its kind.
    pub fn message(&self) -> String {
        match self {
            Error::Io(m) | Error::Numerics(m) | Error::Parallel(m) | Error::Interrupted(m) => {
                m.clone()
            }
            Error::Case { message, .. } => message.clone(),
            relayed @ Error::Relayed { .. } => relayed.to_string(),
        }
    }

    /// The same error with `what: ` before its message (where it happened).
    pub fn context(self, what: &str) -> Self {
        let add = |m: String| format!("{what}: {m}");
        match self {
            Error::Case { key, message } => Error::Case {
                key,
                message: add(message),
            },
            Error::Numerics(m) => Error::Numerics(add(m)),
            Error::Io(m) => Error::Io(add(m)),
            Error::Parallel(m) => Error::Parallel(add(m)),
            Error::Interrupted(m) => Error::Interrupted(add(m)),
            relayed @ Error::Relayed { .. } => relayed,
        }
    }

    /// Process exit code: 2 for bad input, 3 for numerical stops, 4 for I/O and parallel,
    /// 5 for a run interrupted by a signal after its checkpoint was written.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Case { .. } => 2,
            Error::Numerics(_) => 3,
            Error::Io(_) | Error::Parallel(_) => 4,
            Error::Interrupted(_) => 5,
            Error::Relayed { code, .. } => *code,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Case { key, message } => write!(f, "invalid case: `{key}`: {message}"),
            Error::Numerics(m) => write!(f, "numerical stop: {m}"),
            Error::Io(m) => write!(f, "i/o error: {m}"),
            Error::Parallel(m) => write!(f, "parallel error: {m}"),
            Error::Interrupted(m) => write!(f, "interrupted: {m}"),
            Error::Relayed { rank, .. } => {
                write!(f, "stopped because rank {rank} failed (it printed why)")
            }
        }
    }
}

impl std::error::Error for Error {}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e.to_string())
    }
}

/// Whether a failure was shared by every rank at an agreement point (then every rank ends
/// through its normal exit, and nobody waits for a rank that is gone).
static SHARED: AtomicBool = AtomicBool::new(false);

/// How this process ends the whole job with an exit code, its rank and the number of ranks
/// (set by the parallel layer).
static END_JOB: OnceLock<JobEnd> = OnceLock::new();

/// `(end, rank, ranks)`: `end(code)` ends every rank of the job and never returns.
type JobEnd = (fn(i32) -> !, usize, usize);

/// Record that every rank knows of a failure (called by each agreement point on every rank).
pub fn mark_shared() {
    SHARED.store(true, Ordering::Relaxed);
}

/// Whether every rank knows of the failure this rank is ending with.
pub fn is_shared() -> bool {
    SHARED.load(Ordering::Relaxed)
}

/// Install how a failure ends the job (once, by the parallel layer): `end(code)` ends every
/// rank and never returns; `rank` is this process's rank of `ranks`.
pub fn set_end_job(end: fn(i32) -> !, rank: usize, ranks: usize) {
    let _ = END_JOB.set((end, rank, ranks));
}

/// Files this process removes when it ends the job abruptly (its output directory's lock).
static REMOVE_AT_END: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Remove `path` if this process ends the job through [`end_job`] (`keep = false` undoes).
pub fn remove_at_end(path: &std::path::Path, keep: bool) {
    if let Ok(mut v) = REMOVE_AT_END.lock() {
        v.retain(|p| p != path);
        if !keep {
            v.push(path.to_path_buf());
        }
    }
}

fn remove_files() {
    if let Ok(v) = REMOVE_AT_END.lock() {
        v.iter().for_each(|p| drop(std::fs::remove_file(p)));
    }
}

/// Whether this process is one of several ranks.
fn several() -> bool {
    END_JOB.get().is_some_and(|&(_, _, ranks)| ranks > 1)
}

/// A result met where other ranks may wait for this one (a rank-local file, a message no
/// one else expects): on several ranks an error ends the whole job here, printed once with
/// this rank, so no rank is left waiting; alone, it is returned as usual.
pub fn local<T>(r: Result<T>) -> Result<T> {
    match r {
        Err(e) if several() && !matches!(e, Error::Relayed { .. }) => end_job(&e),
        r => r,
    }
}

/// End the whole job now, without the usual cleanup, with a failure every rank of a group
/// shares (each calls this; also alone): the failing rank prints it, `sync` (a barrier of
/// the group) lets the message out before any rank ends the job, then every rank ends it.
/// For state the libraries cannot clean up (a parallel HDF5 file whose write failed
/// crashes HDF5's own cleanup at exit). Without the parallel layer, `e` is returned.
pub fn end_job_shared(e: Error, sync: impl FnOnce()) -> Error {
    let Some(&(end, rank, ranks)) = END_JOB.get() else {
        return e;
    };
    print(&e, rank, ranks);
    remove_files();
    sync();
    end(e.exit_code())
}

/// Print `e` for the user, with the rank when there are several ([`Error::Relayed`]: not
/// at all, the failing rank does).
fn print(e: &Error, rank: usize, ranks: usize) {
    match (e, ranks) {
        (Error::Relayed { .. }, _) => {}
        (_, 1) => say(&format!("error: {e}")),
        _ => say(&format!("error (rank {rank}): {e}")),
    }
}

/// Write `line` and a newline to stderr in one call: `eprintln!` writes the pieces of its
/// format one by one, and mpirun interleaved the MPI_ABORT banner of another rank between
/// them ("error (rank " then the banner), cutting the one message a failure prints.
pub fn say(line: &str) {
    use std::io::Write;
    let mut text = String::with_capacity(line.len() + 1);
    text.push_str(line);
    text.push('\n');
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.flush();
}

/// End the whole job now with `e`, printed by this rank ([`Error::Relayed`] silently).
pub fn end_job(e: &Error) -> ! {
    let Some(&(end, rank, ranks)) = END_JOB.get() else {
        say(&format!("error: {e}"));
        std::process::exit(e.exit_code())
    };
    print(e, rank, ranks);
    remove_files();
    end(e.exit_code())
}

/// Crate-wide result.
pub type Result<T> = std::result::Result<T, Error>;
