//! One run at a time per output directory (issue 18, item 3): a second run on a directory
//! in use is refused with exit 2 naming the holder, on every rank, before it touches
//! anything, and the first run's outputs come out complete; a stale lock (its pid gone) is
//! taken over with a warning, one held on another host is refused with how to remove it;
//! the lock is gone after a normal run, a numerical stop and a stop on SIGTERM; `--check`
//! takes none.
//!
//! Every moment is tied to the first run's own progress (its lock file, its first
//! checkpoint), never to the clock: the first run is held with SIGSTOP while the second
//! one tries, and continued with SIGCONT after.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CASE: &str = "cases/validation/tensile-newtonian.toml";
const LOCK: &str = "lhmm-mpi.lock";
/// A short film with a checkpoint every 0.05 of simulated time (about 3 s on one core).
const SETS: [&str; 4] = [
    "--set",
    "tensile.final_strain=0.3",
    "--set",
    "checkpoint.every=0.05",
];

/// Generous limit on one run: only to tell a hang from an exit.
const HANG_LIMIT: Duration = Duration::from_secs(300);

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("out-lock-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `lhmm-mpi CASE --out out extra` on `ranks` ranks (1: a singleton, whose pid is the
/// lock's holder).
fn command(ranks: usize, out: &Path, extra: &[&str]) -> Command {
    let mut c = common::command(ranks, CASE, out);
    c.args(extra);
    c
}

/// Run to the end: exit code and log.
fn run(ranks: usize, out: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let o = command(ranks, out, extra)
        .output()
        .expect("cannot start lhmm-mpi (mpirun: run scripts/setup)");
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!log.contains("panicked"), "{log}");
    (o.status.code(), log)
}

/// [`common::wait_until`] within [`HANG_LIMIT`].
fn wait_until(child: &mut Child, done: impl FnMut() -> bool) -> bool {
    common::wait_until(child, HANG_LIMIT, done)
}

/// The exit code of `child`; panics after [`HANG_LIMIT`].
fn exit_code(child: &mut Child) -> Option<i32> {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s.code();
        }
        if start.elapsed() > HANG_LIMIT {
            let _ = child.kill();
            panic!("lhmm-mpi did not end within {HANG_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(sig: &str, pid: u32) {
    let sent = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(sent.success(), "kill {sig} {pid}");
}

fn has_checkpoint(out: &Path) -> bool {
    std::fs::read_dir(out.join("checkpoints")).is_ok_and(|r| {
        r.flatten()
            .any(|e| e.file_name().to_string_lossy().ends_with(".h5"))
    })
}

/// Every file under `dir` with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut all = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            all.extend(snapshot(&p));
        } else {
            all.insert(p.clone(), std::fs::read(&p).unwrap());
        }
    }
    all
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string()
}

/// A lock naming `pid` on `host`, as an earlier run would have left it.
fn plant_lock(dir: &Path, host: &str, pid: u32) {
    std::fs::create_dir_all(dir).unwrap();
    let text = format!(
        "host = \"{host}\"\npid = {pid}\nstarted = \"2020-01-01T00:00:00Z\"\n\
         command = \"lhmm-mpi old.toml --out {}\"\n",
        dir.display()
    );
    std::fs::write(dir.join(LOCK), text).unwrap();
}

#[test]
fn a_second_run_on_a_busy_directory_is_refused_and_the_first_completes() {
    let reference = scratch("reference");
    let (code, log) = run(1, &reference, &SETS);
    assert_eq!(code, Some(0), "{log}");
    assert!(
        !reference.join(LOCK).exists(),
        "lock left after a normal run"
    );

    let d = scratch("busy");
    let mut first = command(1, &d, &SETS)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Held once it owns the directory and has written a checkpoint: the open tables and
    // the checkpoint are what a second run used to truncate and remove.
    let going = wait_until(&mut first, || d.join(LOCK).exists() && has_checkpoint(&d));
    assert!(going, "the first run ended before its first checkpoint");
    signal("-STOP", first.id());
    let before = snapshot(&d);
    let holder = format!("pid {}", first.id());
    for (ranks, extra) in [
        (1, &[][..]),
        (2, &[][..]),
        (1, &["--restart", "latest"][..]),
    ] {
        let (code, log) = run(ranks, &d, &[&SETS[..], extra].concat());
        assert_eq!(
            code,
            Some(2),
            "second run on {ranks} rank(s) {extra:?}:\n{log}"
        );
        assert!(
            log.contains("in use by another run") && log.contains(&holder),
            "the holder is not named:\n{log}"
        );
        assert!(
            !log.contains("error (rank"),
            "one message, rank 0's:\n{log}"
        );
        assert!(
            snapshot(&d) == before,
            "the refused run touched the directory"
        );
    }
    signal("-CONT", first.id());
    assert_eq!(exit_code(&mut first), Some(0), "the first run failed");
    assert!(!d.join(LOCK).exists(), "lock left after a normal run");
    for table in ["tensile.csv", "tensile-diagnostics.csv", "fields.xdmf"] {
        let same =
            std::fs::read(d.join(table)).unwrap() == std::fs::read(reference.join(table)).unwrap();
        assert!(
            same,
            "{table} of the first run differs from an undisturbed run"
        );
    }
}

#[test]
fn a_stale_lock_is_taken_over_and_a_foreign_one_refused() {
    // A pid above any pid_max: the process that left the lock is gone.
    let d = scratch("stale");
    plant_lock(&d, &host(), u32::MAX - 7);
    let (code, log) = run(2, &d, &SETS);
    assert_eq!(code, Some(0), "{log}");
    assert!(
        log.contains("taking over the stale lock") && log.contains("no longer exists"),
        "no warning:\n{log}"
    );
    assert!(!d.join(LOCK).exists());

    // Held on another host: cannot be checked from here, so refused with the way out.
    let d = scratch("foreign");
    plant_lock(&d, "another-node.example", 4242);
    let (code, log) = run(1, &d, &SETS);
    assert_eq!(code, Some(2), "{log}");
    for needle in ["another host", "another-node.example", "pid 4242", "remove"] {
        assert!(log.contains(needle), "`{needle}` missing:\n{log}");
    }
    let names: Vec<_> = std::fs::read_dir(&d).unwrap().flatten().collect();
    assert_eq!(names.len(), 1, "only the lock: {names:?}");

    // `--check` takes no lock and does not mind one.
    let (code, log) = run(1, &d, &["--check"]);
    assert_eq!(code, Some(0), "{log}");
    assert!(std::fs::read_to_string(d.join(LOCK))
        .unwrap()
        .contains("another-node.example"));
}

#[test]
fn the_lock_is_gone_after_a_numerical_stop_and_after_sigterm() {
    // Exit 3: the film clumps without a remedy (2 ranks: rank 0 releases after the stop
    // reached every rank).
    let d = scratch("clump");
    let (code, log) = run(2, &d, &["--set", "tensile.remedy=none"]);
    assert_eq!(code, Some(3), "{log}");
    assert!(d.join("tensile.csv").exists());
    assert!(!d.join(LOCK).exists(), "lock left after a numerical stop");

    // Exit 5: SIGTERM once the run holds the lock and has written a checkpoint.
    let d = scratch("term");
    let mut child = command(1, &d, &SETS)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let going = wait_until(&mut child, || d.join(LOCK).exists() && has_checkpoint(&d));
    assert!(going, "the run ended before its first checkpoint");
    signal("-TERM", child.id());
    assert_eq!(exit_code(&mut child), Some(5));
    assert!(!d.join(LOCK).exists(), "lock left after SIGTERM");
    // The interrupted run continues in its directory.
    let (code, log) = run(1, &d, &[&SETS[..], &["--restart", "latest"]].concat());
    assert_eq!(code, Some(0), "{log}");
    assert!(!d.join(LOCK).exists());
}
