//! One error type for the whole crate: input errors (bad case), numerical stops, I/O.

use std::fmt;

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

    /// An error of the kind that exits with `code` (for errors relayed between ranks).
    pub fn from_code(code: i32, message: impl Into<String>) -> Self {
        match code {
            2 => Error::case("case", message),
            3 => Error::Numerics(message.into()),
            5 => Error::Interrupted(message.into()),
            _ => Error::Parallel(message.into()),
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
        }
    }
}

impl std::error::Error for Error {}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e.to_string())
    }
}

/// Crate-wide result.
pub type Result<T> = std::result::Result<T, Error>;
