//! One run at a time per output directory: `<out>/lhmm-mpi.lock`.
//!
//! Two runs writing into one directory truncate each other's tables and remove each other's
//! checkpoints, so rank 0 takes this lock before anything in the directory is written or
//! removed, and the run refuses to start (exit 2, naming the holder) when another run holds
//! it. The file names its holder (host, pid, start time in UTC, command line; and, to tell a
//! reused pid or a reboot, the holder's start tick and the machine's boot id) and is created
//! atomically: written under a private name, then hard-linked to the lock's name, which fails
//! when the lock exists, so no reader ever sees half a lock.
//!
//! A lock left by a run that was killed (kill -9, a node crash) is stale. On the holder's
//! host that is decided from `/proc`: its pid is gone, a zombie, another process by now, or
//! the machine has rebooted; such a lock is taken over with a warning. A lock held on
//! another host (or on a system without `/proc`) cannot be checked from here: the run
//! refuses and says how to remove it.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

/// The lock's file name inside the output directory.
pub const LOCK_FILE: &str = "lhmm-mpi.lock";

/// First line of a lock file, for a person who finds one.
const HEADER: &str = "# lhmm-mpi: this output directory is in use by the run below; the lock \
                      is removed when the run ends\n";

/// Who holds a lock.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Holder {
    /// Host name of the holding process.
    pub host: String,
    /// Its process id.
    pub pid: u32,
    /// When it took the lock, UTC (`YYYY-MM-DDTHH:MM:SSZ`).
    pub started: String,
    /// Its command line.
    pub command: String,
    /// `/proc/sys/kernel/random/boot_id` of its machine (empty if unknown): another boot id
    /// on the same host means the machine has rebooted since.
    #[serde(default)]
    pub boot_id: String,
    /// Its start time in clock ticks since boot (`/proc/<pid>/stat` field 22; 0 if
    /// unknown): another value under the same pid means the pid was reused.
    #[serde(default)]
    pub start_ticks: u64,
}

impl Holder {
    /// This process.
    pub fn me() -> Self {
        let pid = std::process::id();
        Holder {
            host: host_name(),
            pid,
            started: utc_now(),
            command: command_line(),
            boot_id: boot_id(),
            start_ticks: start_ticks(pid).unwrap_or(0),
        }
    }

    /// One line naming the holder for messages.
    pub fn describe(&self) -> String {
        format!(
            "pid {} on host `{}`, started {}, command `{}`",
            self.pid, self.host, self.started, self.command
        )
    }

    /// Whether this holder is the same process as `other` (pid, host and start tick).
    fn same_process(&self, other: &Holder) -> bool {
        self.pid == other.pid && self.host == other.host && self.start_ticks == other.start_ticks
    }
}

/// The lock of one output directory, held by this process until [`OutLock::release`] (or,
/// as a fallback when a panic unwinds, its drop).
#[derive(Debug)]
pub struct OutLock {
    path: PathBuf,
    me: Holder,
    held: bool,
}

/// What is known about the process named in an existing lock.
enum Liveness {
    /// It still runs (on this host).
    Alive,
    /// It has ended; the reason, for the warning.
    Dead(String),
    /// It cannot be checked from here: why (another host, no `/proc`).
    Unknowable(String),
}

impl OutLock {
    /// Take the lock of `dir` (which must exist) for this process, taking over a stale lock
    /// with a warning; refused with an input error (exit 2) naming the holder when another
    /// run holds it.
    pub fn acquire(dir: &Path) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let me = Holder::me();
        let text = format!("{HEADER}{}", toml::to_string(&me).map_err(io_text)?);
        // A stale lock is taken over at most a few times: a run that keeps finding stale
        // locks is racing another run doing the same, and gives up.
        for _ in 0..3 {
            if create_exclusive(&path, &text)? {
                crate::error::remove_at_end(&path, false);
                return Ok(OutLock {
                    path,
                    me,
                    held: true,
                });
            }
            let Some(found) = read_lock(&path)? else {
                continue; // removed in between: try again
            };
            let holder = parse(&path, &found)?;
            match liveness(&holder, &me) {
                Liveness::Alive => return Err(busy(&path, &holder)),
                Liveness::Unknowable(why) => return Err(unknowable(&path, &holder, &why)),
                Liveness::Dead(why) => {
                    log::warn!(
                        "taking over the stale lock `{}` of an earlier run ({}): {why}",
                        path.display(),
                        holder.describe()
                    );
                    take_over(&path, &found)?;
                }
            }
        }
        Err(Error::case(
            "--out",
            format!(
                "cannot take the lock `{}`: another run keeps replacing it; make sure only \
                 one run uses this directory",
                path.display()
            ),
        ))
    }

    /// The lock file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Remove the lock (when the run ends, whatever its outcome). A lock that is no longer
    /// this process's (someone removed it or took it over) is left alone, with a warning.
    pub fn release(mut self) {
        self.remove();
    }

    fn remove(&mut self) {
        if !std::mem::take(&mut self.held) {
            return;
        }
        crate::error::remove_at_end(&self.path, true);
        let ours = read_lock(&self.path)
            .ok()
            .flatten()
            .and_then(|t| toml::from_str::<Holder>(&t).ok())
            .is_some_and(|h| h.same_process(&self.me));
        if !ours {
            log::warn!(
                "the lock `{}` is no longer this run's (removed or taken over while it ran); \
                 leaving it",
                self.path.display()
            );
            return;
        }
        if let Err(e) = std::fs::remove_file(&self.path) {
            log::warn!(
                "cannot remove the lock `{}` ({e}); remove it by hand before the next run",
                self.path.display()
            );
        }
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        self.remove();
    }
}

/// Create `path` holding `text` if it does not exist (`Ok(false)` if it does), atomically:
/// the text goes to a private file first, which is then hard-linked to `path`. On a file
/// system without hard links, `create_new` (the text follows the creation).
fn create_exclusive(path: &Path, text: &str) -> Result<bool> {
    let tmp = path.with_extension(format!("lock.{}.tmp", std::process::id()));
    std::fs::write(&tmp, text)
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", tmp.display())))?;
    let linked = std::fs::hard_link(&tmp, path);
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == ErrorKind::AlreadyExists => Ok(false),
        Err(_) => create_new(path, text),
    }
}

/// [`create_exclusive`] without hard links.
fn create_new(path: &Path, text: &str) -> Result<bool> {
    use std::io::Write;
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
    {
        Ok(mut f) => {
            f.write_all(text.as_bytes())
                .and_then(|()| f.sync_all())
                .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", path.display())))?;
            Ok(true)
        }
        Err(e) if e.kind() == ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(Error::Io(format!(
            "cannot create the lock `{}`: {e}",
            path.display()
        ))),
    }
}

/// The text of the lock at `path` (`None` if there is none).
fn read_lock(path: &Path) -> Result<Option<String>> {
    match std::fs::read_to_string(path) {
        Ok(t) => Ok(Some(t)),
        Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::Io(format!(
            "cannot read the lock `{}`: {e}",
            path.display()
        ))),
    }
}

/// The holder named in lock text `found`; a lock that does not read as one is refused
/// (a person or another program put it there).
fn parse(path: &Path, found: &str) -> Result<Holder> {
    toml::from_str(found).map_err(|e| {
        Error::case(
            "--out",
            format!(
                "the output directory has a lock `{}` that does not name its holder ({}); \
                 if no run uses this directory, remove the file and start again",
                path.display(),
                e.message()
            ),
        )
    })
}

/// Whether the holder of a lock still runs, as far as this process can tell.
fn liveness(holder: &Holder, me: &Holder) -> Liveness {
    if holder.host != me.host {
        return Liveness::Unknowable(format!(
            "it runs on another host (this one is `{}`)",
            me.host
        ));
    }
    if process_state(std::process::id()).is_none() {
        return Liveness::Unknowable("this system has no /proc to look it up".into());
    }
    if !holder.boot_id.is_empty() && !me.boot_id.is_empty() && holder.boot_id != me.boot_id {
        return Liveness::Dead("the machine has rebooted since".into());
    }
    match process_state(holder.pid) {
        None => Liveness::Dead(format!("process {} no longer exists", holder.pid)),
        Some(('Z' | 'X', _)) => Liveness::Dead(format!("process {} has exited", holder.pid)),
        Some((_, ticks)) if holder.start_ticks != 0 && ticks != holder.start_ticks => {
            Liveness::Dead(format!(
                "pid {} belongs to another process by now",
                holder.pid
            ))
        }
        Some(_) => Liveness::Alive,
    }
}

/// Remove the stale lock whose text is `found`: renamed aside first, so that of two runs
/// taking over the same stale lock only one removes it; if what was renamed is not the
/// stale lock (another run's fresh one), it is put back.
fn take_over(path: &Path, found: &str) -> Result<()> {
    let aside = path.with_extension(format!("lock.stale-{}", std::process::id()));
    match std::fs::rename(path, &aside) {
        Ok(()) => {}
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(Error::Io(format!(
                "cannot remove the stale lock `{}`: {e}",
                path.display()
            )))
        }
    }
    if std::fs::read_to_string(&aside).ok().as_deref() != Some(found) {
        let _ = std::fs::hard_link(&aside, path);
    }
    let _ = std::fs::remove_file(&aside);
    Ok(())
}

/// The refusal when a live run on this host holds the lock.
fn busy(path: &Path, holder: &Holder) -> Error {
    Error::case(
        "--out",
        format!(
            "the output directory `{}` is in use by another run ({}; lock `{}`): wait for \
             it to end, or choose another --out",
            path.parent().unwrap_or(path).display(),
            holder.describe(),
            path.display()
        ),
    )
}

/// The refusal when the holder cannot be checked (`why`).
fn unknowable(path: &Path, holder: &Holder, why: &str) -> Error {
    Error::case(
        "--out",
        format!(
            "the output directory `{}` is locked by another run ({}; lock `{}`) that this \
             run cannot check, as {why}: if that run has ended (e.g. killed with its node), \
             remove `{}` and start again; otherwise choose another --out",
            path.parent().unwrap_or(path).display(),
            holder.describe(),
            path.display(),
            path.display()
        ),
    )
}

fn io_text(e: toml::ser::Error) -> Error {
    Error::Io(format!("cannot write the lock: {e}"))
}

/// This machine's host name (`/proc/sys/kernel/hostname`, else `$HOSTNAME`, else
/// `unknown`).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// This boot's id (empty if unknown).
fn boot_id() -> String {
    std::fs::read_to_string("/proc/sys/kernel/random/boot_id")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// State letter and start tick of process `pid` from `/proc/<pid>/stat` (`None`: no such
/// process).
fn process_state(pid: u32) -> Option<(char, u64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `pid (comm) state ...`: comm may hold spaces and parentheses, so split after the last
    // `)`; the state is field 3 and the start tick field 22.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let state = fields.first()?.chars().next()?;
    let ticks = fields.get(19)?.parse().ok()?;
    Some((state, ticks))
}

/// Start tick of process `pid`.
fn start_ticks(pid: u32) -> Option<u64> {
    process_state(pid).map(|(_, t)| t)
}

/// The command line of this process, arguments with spaces quoted.
fn command_line() -> String {
    std::env::args()
        .map(|a| {
            if a.contains(char::is_whitespace) || a.is_empty() {
                format!("'{a}'")
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Now, UTC, as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    utc(secs)
}

/// Seconds since the Unix epoch as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian calendar;
/// Howard Hinnant's `civil_from_days`).
fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let s = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        s / 3600,
        s % 3600 / 60,
        s % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lhmm-lock-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn utc_dates() {
        assert_eq!(utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc(1_709_251_199), "2024-02-29T23:59:59Z");
    }

    #[test]
    fn a_held_lock_refuses_a_second_and_is_removed_on_release() {
        let d = scratch("held");
        let lock = OutLock::acquire(&d).unwrap();
        let text = std::fs::read_to_string(lock.path()).unwrap();
        assert!(
            text.starts_with("# lhmm-mpi") && text.contains(&host_name()),
            "{text}"
        );
        // This process is alive: a second taker is refused with the holder named.
        let e = OutLock::acquire(&d).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        lock.release();
        assert!(!d.join(LOCK_FILE).exists());
        let names: Vec<_> = std::fs::read_dir(&d).unwrap().flatten().collect();
        assert!(names.is_empty(), "left behind: {names:?}");
    }

    #[test]
    fn stale_locks_are_taken_over_and_foreign_ones_refused() {
        let d = scratch("stale");
        let mut dead = Holder::me();
        dead.pid = u32::MAX - 7; // above any pid_max
        std::fs::write(d.join(LOCK_FILE), toml::to_string(&dead).unwrap()).unwrap();
        let lock = OutLock::acquire(&d).unwrap();
        drop(lock);
        assert!(!d.join(LOCK_FILE).exists(), "dropped: removed");

        let mut foreign = Holder::me();
        foreign.host = "elsewhere.example".into();
        std::fs::write(d.join(LOCK_FILE), toml::to_string(&foreign).unwrap()).unwrap();
        let msg = OutLock::acquire(&d).unwrap_err().to_string();
        assert!(
            msg.contains("elsewhere.example") && msg.contains("remove"),
            "{msg}"
        );

        std::fs::write(d.join(LOCK_FILE), "garbage").unwrap();
        let msg = OutLock::acquire(&d).unwrap_err().to_string();
        assert!(msg.contains("does not name its holder"), "{msg}");
    }

    #[test]
    fn a_reused_pid_is_stale() {
        let me = Holder::me();
        let mut old = me.clone();
        old.start_ticks = me.start_ticks.wrapping_add(1);
        assert!(matches!(liveness(&old, &me), Liveness::Dead(_)));
        assert!(matches!(liveness(&me, &me), Liveness::Alive));
    }
}
