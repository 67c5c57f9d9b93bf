//! Faults end jobs: every failure point (a checkpoint's collective dataset write, its rename,
//! a field snapshot, a CSV row, a micro box snapshot), on rank 0 only, on another rank only
//! and on all ranks, on 1, 2 and 3 ranks. Each combination must exit 4 (a generous limit
//! only tells a hang from an exit), print its error once with the failing rank and file, and
//! leave the newest earlier checkpoint intact: a restart from it continues bit for bit.
//!
//! Faults are armed with `LHMM_FAULT` (src/io/fault.rs): the write fails as a full disk
//! would. The case reaches every point after its first checkpoint (t = 0.2): CSV rows and
//! the first field snapshot at t = 0.4, the micro boxes at t = 0.3, the second checkpoint at
//! t = 0.4.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const CASE: &str = "cases/validation/tensile-network.toml";

/// The settings that reach every failure point (micro boxes of particles 0..5, so that
/// every rank of 3 holds one).
const SETS: [&str; 4] = [
    "output.micro_boxes=[0, 1, 2, 3, 4, 5]",
    "output.micro_box_every=0.3",
    "checkpoint.every=0.2",
    "tensile.snapshot_strains=[0.1, 0.2]",
];

/// Only tells a hang from an exit: a busy machine cannot reach it.
const HANG: Duration = Duration::from_secs(120);

/// Where a fault is armed: the point, the `LHMM_FAULT` occurrence and the file its message
/// must name.
struct Point {
    name: &'static str,
    nth: u32,
    file: &'static str,
    /// Whether every rank reaches it (else rank 0 alone writes it).
    every_rank: bool,
}

/// A checkpoint has 6 datasets of 2 collective writes each: the 13th write is the first of
/// the second checkpoint. The 9th CSV row (tensile.csv and its diagnostics) is at t = 0.4.
const POINTS: [Point; 5] = [
    Point {
        name: "checkpoint-write",
        nth: 13,
        file: "checkpoint-000000000080.h5.tmp",
        every_rank: true,
    },
    Point {
        name: "checkpoint-rename",
        nth: 2,
        file: "checkpoint-000000000080.h5",
        every_rank: false,
    },
    Point {
        name: "field-snapshot",
        nth: 1,
        file: "fields-0000.h5",
        every_rank: false,
    },
    Point {
        name: "csv-row",
        nth: 9,
        file: "tensile",
        every_rank: false,
    },
    Point {
        name: "micro-box",
        nth: 1,
        file: "micro-",
        every_rank: true,
    },
];

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhmm-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn command(ranks: usize, out: &Path, extra: &[&str]) -> Command {
    let mut c = common::command(ranks, CASE, out);
    for s in SETS {
        c.args(["--set", s]);
    }
    c.args(extra).env_remove("LHMM_FAULT");
    c
}

/// A finished run: exit code (`None`: killed as hung), stderr, and the seconds from the
/// first `error` line to the exit.
struct Ended {
    code: Option<i32>,
    log: String,
    error_to_exit: Option<f64>,
}

/// Run `cmd`, reading its stderr as it comes, killing it after [`HANG`].
fn run(mut cmd: Command) -> Ended {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start lhmm-mpi (mpirun: run scripts/setup)");
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut lines = Vec::new();
        let mut first_error = None;
        for line in BufReader::new(stderr).lines().map_while(|l| l.ok()) {
            if line.starts_with("error") && first_error.is_none() {
                first_error = Some(Instant::now());
            }
            lines.push(line);
        }
        (lines.join("\n"), first_error)
    });
    let start = Instant::now();
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let exited = Instant::now();
    let (log, first_error) = reader.join().unwrap();
    Ended {
        code,
        log,
        error_to_exit: first_error.map(|t| exited.duration_since(t).as_secs_f64()),
    }
}

/// The uninterrupted run, once per test binary.
fn reference() -> &'static Path {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let d = scratch("reference");
        let e = run(command(2, &d, &[]));
        assert_eq!(e.code, Some(0), "reference run failed:\n{}", e.log);
        d
    })
}

/// The files a restart must reproduce bit for bit: the tables, the XDMF indexes and every
/// HDF5 snapshot the reference has.
fn assert_same_outputs(reference: &Path, d: &Path, what: &str) {
    let mut compared = 0;
    for e in std::fs::read_dir(reference).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".csv") || name.ends_with(".xdmf") || name.ends_with(".h5") {
            let other = std::fs::read(d.join(&name)).unwrap_or_default();
            assert!(
                std::fs::read(e.path()).unwrap() == other,
                "{what}: {name} differs"
            );
            compared += 1;
        }
    }
    assert!(compared >= 10, "{what}: only {compared} files compared");
}

/// One combination: the fault, then the checks and the restart. Returns the seconds from
/// the error message to the exit.
fn one(ranks: usize, p: &Point, on: &str) -> f64 {
    let what = format!("{} on rank(s) {on} of {ranks}", p.name);
    let d = scratch(&format!("{}-{on}-{ranks}", p.name));
    let mut cmd = command(ranks, &d, &[]);
    cmd.env("LHMM_FAULT", format!("{}@{on}#{}", p.name, p.nth));
    let e = run(cmd);
    assert!(
        e.code.is_some(),
        "{what}: hung (killed after {HANG:?}):\n{}",
        e.log
    );
    assert_eq!(e.code, Some(4), "{what}: exit code\n{}", e.log);
    let errors: Vec<&str> = e.log.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{what}: the error once\n{}", e.log);
    let failing = if on == "all" { "0" } else { on };
    let tag = match ranks {
        1 => "error: ".to_string(),
        _ => format!("error (rank {failing}): "),
    };
    assert!(
        errors[0].starts_with(&tag),
        "{what}: `{tag}` expected\n{}",
        e.log
    );
    assert!(
        errors[0].contains(p.file),
        "{what}: file {} not named\n{}",
        p.file,
        e.log
    );
    assert!(
        errors[0].contains("injected"),
        "{what}: not the injected fault\n{}",
        e.log
    );
    let restarted = run(command(ranks, &d, &["--restart", "latest"]));
    assert_eq!(
        restarted.code,
        Some(0),
        "{what}: restart\n{}",
        restarted.log
    );
    assert!(
        restarted.log.contains("restarted from"),
        "{what}:\n{}",
        restarted.log
    );
    assert_same_outputs(reference(), &d, &what);
    let _ = std::fs::remove_dir_all(&d);
    e.error_to_exit.unwrap_or(f64::NAN)
}

/// Every point on rank 0, on the last rank and on all (rank-0 points on rank 0 only).
fn matrix(ranks: usize) {
    let last = (ranks - 1).to_string();
    let mut times = Vec::new();
    for p in &POINTS {
        let mut ons = vec!["0".to_string()];
        if ranks > 1 && p.every_rank {
            ons.extend([last.clone(), "all".to_string()]);
        }
        for on in &ons {
            times.push((format!("{}@{on}", p.name), one(ranks, p, on)));
        }
    }
    let worst = times.iter().map(|t| t.1).fold(0.0, f64::max);
    eprintln!(
        "{ranks} rank(s): seconds from the error message to the exit {times:?}, at most {worst:.2}"
    );
}

#[test]
fn faults_on_one_rank_exit_4_and_restart() {
    matrix(1);
}

#[test]
fn faults_on_two_ranks_exit_4_and_restart() {
    matrix(2);
}

#[test]
fn faults_on_three_ranks_exit_4_and_restart() {
    matrix(3);
}

/// A real full disk where the machine allows a mount: a 1 MiB tmpfs as `--out` holds the
/// first checkpoint (0.59 MB) but not the second. Exit 4 on 1 and 2 ranks, the error once,
/// and the newest checkpoint, copied to a disk with room, restarts bit for bit.
#[test]
fn a_full_tmpfs_ends_the_job_with_exit_4_and_the_checkpoint_restarts() {
    for ranks in [1, 2] {
        let mnt = scratch(&format!("tmpfs-{ranks}"));
        std::fs::create_dir_all(&mnt).unwrap();
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
            .arg(&mnt)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            eprintln!("skipped: this machine does not allow a tmpfs mount (the injected faults cover the same points)");
            return;
        }
        let out = mnt.join("run");
        let e = run(command(ranks, &out, &[]));
        let copy = scratch(&format!("tmpfs-copy-{ranks}"));
        let copied = Command::new("cp").arg("-a").arg(&out).arg(&copy).status();
        let _ = Command::new("umount").arg(&mnt).status();
        assert!(
            e.code.is_some(),
            "{ranks} rank(s): hung on a full disk:\n{}",
            e.log
        );
        assert_eq!(
            e.code,
            Some(4),
            "{ranks} rank(s): exit code on a full disk\n{}",
            e.log
        );
        let errors = e.log.lines().filter(|l| l.starts_with("error")).count();
        assert_eq!(errors, 1, "{ranks} rank(s): the error once\n{}", e.log);
        assert!(
            e.log.contains("No space left on device") || e.log.contains("H5Dwrite"),
            "{}",
            e.log
        );
        assert!(copied.is_ok_and(|s| s.success()));
        let restarted = run(command(ranks, &copy, &["--restart", "latest"]));
        assert_eq!(
            restarted.code,
            Some(0),
            "restart after a full disk\n{}",
            restarted.log
        );
        assert_same_outputs(
            reference(),
            &copy,
            &format!("full tmpfs on {ranks} rank(s)"),
        );
        eprintln!(
            "full tmpfs on {ranks} rank(s): exit 4, {:.2} s from the message to the exit",
            e.error_to_exit.unwrap_or(f64::NAN)
        );
    }
}
