//! Checkpoints and restarts of the coupled tensile film with network micro models
//! (`cases/validation/tensile-network.toml`: 72 macro particles, each with a 100-particle
//! gel/sol network box): a restart continues bit for bit as the run that was never
//! interrupted, on 1, 2 and 3 ranks; a kill -9 at any moment leaves a checkpoint that
//! restarts correctly; SIGTERM and SIGUSR1 leave a final checkpoint; bad checkpoints are
//! refused with the right message, never a panic or a hang.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const CASE: &str = "cases/validation/tensile-network.toml";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhmm-restart-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The command of `lhmm-mpi CASE --out out extra` on `ranks` ranks (1: without mpirun, a
/// singleton), output directory kept.
fn command(ranks: usize, out: &Path, extra: &[&str]) -> Command {
    command_for(CASE, ranks, out, extra)
}

/// [`command`] for another case.
fn command_for(case: &str, ranks: usize, out: &Path, extra: &[&str]) -> Command {
    let mut c = common::command(ranks, case, out);
    c.args(extra);
    c
}

fn run(ranks: usize, out: &Path, extra: &[&str]) -> Output {
    command(ranks, out, extra)
        .output()
        .expect("cannot start lhmm-mpi (mpirun: run scripts/setup)")
}

fn run_ok(ranks: usize, out: &Path, extra: &[&str]) -> String {
    let o = run(ranks, out, extra);
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "run on {ranks} rank(s) failed:\n{log}");
    log
}

/// The uninterrupted run on 2 ranks (one per test binary).
fn reference() -> &'static Path {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let d = scratch("reference");
        run_ok(2, &d, &[]);
        d
    })
}

/// The outputs that must be bit-identical: the tables, the XDMF index (it lists the
/// snapshots from before the restart too) and every field file both have.
fn assert_same_outputs(a: &Path, b: &Path, what: &str) {
    for table in ["tensile.csv", "tensile-diagnostics.csv", "fields.xdmf"] {
        let (x, y) = (
            std::fs::read(a.join(table)).unwrap(),
            std::fs::read(b.join(table)).unwrap_or_default(),
        );
        assert!(x == y, "{what}: {table} differs from the uninterrupted run");
    }
    let mut fields = 0;
    for e in std::fs::read_dir(b).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("fields-") {
            let x = std::fs::read(a.join(&name)).unwrap();
            assert!(
                x == std::fs::read(e.path()).unwrap(),
                "{what}: {name} differs"
            );
            fields += 1;
        }
    }
    assert!(fields > 0, "{what}: no field snapshot after the restart");
}

fn checkpoints(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("checkpoints"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|x| x == "h5"));
    v.sort();
    v
}

/// Fresh directory holding only `ckpt`'s checkpoints directory (what a later job sees).
fn with_checkpoints(name: &str, from: &Path) -> PathBuf {
    let d = scratch(name);
    std::fs::create_dir_all(d.join("checkpoints")).unwrap();
    for c in checkpoints(from) {
        std::fs::copy(&c, d.join("checkpoints").join(c.file_name().unwrap())).unwrap();
    }
    d
}

#[test]
fn restart_continues_bit_for_bit_on_other_rank_counts() {
    let full = reference();
    // Half the run on 2 ranks; its end checkpoint is continued to the full strain.
    let half = scratch("half");
    run_ok(2, &half, &["--set", "tensile.final_strain=0.1"]);
    assert_eq!(checkpoints(&half).len(), 1, "one checkpoint at the end");
    for ranks in [1, 2, 3] {
        let d = with_checkpoints(&format!("cont{ranks}"), &half);
        let log = run_ok(ranks, &d, &["--restart", "latest"]);
        assert!(log.contains("restarted from"), "{log}");
        assert_same_outputs(
            full,
            &d,
            &format!("restart at strain 0.1 on {ranks} rank(s)"),
        );
    }
    // Checkpoints every 0.0733 (mid coupling interval too), 2 macro ranks: writing them
    // changes nothing; continuing one on 3 macro ranks neither.
    let mid = scratch("mid");
    run_ok(
        2,
        &mid,
        &[
            "--set",
            "checkpoint.every=0.0733",
            "--set",
            "checkpoint.keep=20",
            "--set",
            "run.macro_ranks=2",
        ],
    );
    assert_same_outputs(full, &mid, "run with checkpoints");
    let all = checkpoints(&mid);
    assert!(all.len() >= 10, "{} checkpoints", all.len());
    // The first is at t = 0.075, between the coupling updates at 0.07 and 0.08.
    for (k, ranks) in [(0, 3), (4, 1)] {
        let d = scratch(&format!("mid{k}"));
        let ck = all[k].to_str().unwrap().to_string();
        let macro_ranks = format!("run.macro_ranks={ranks}");
        run_ok(ranks, &d, &["--restart", &ck, "--set", &macro_ranks]);
        assert_same_outputs(full, &d, &format!("restart from {ck} on {ranks} rank(s)"));
    }
}

/// Wait for `child` at most `limit`, killing it after (a hang is a failure).
fn wait(mut child: Child, limit: Duration) -> (Option<i32>, String) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut log = String::new();
            use std::io::Read;
            if let Some(mut e) = child.stderr.take() {
                let _ = e.read_to_string(&mut log);
            }
            return (status.code(), log);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("lhmm-mpi did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn sigterm_and_sigusr1_leave_a_checkpoint_that_restarts() {
    let full = reference();
    for (ranks, signal) in [(1, "-TERM"), (2, "-USR1")] {
        let d = scratch(&format!("signal{ranks}"));
        let every = [
            "--set",
            "checkpoint.every=0.05",
            "--set",
            "checkpoint.keep=20",
        ];
        let mut child = command(ranks, &d, &every)
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        // Into the stepping loop (its first checkpoint written), then the signal to the
        // launched process (mpirun forwards SIGUSR1 to every rank; srun signals every task).
        let started = wait_until(&mut child, || !checkpoints(&d).is_empty());
        assert!(
            started,
            "{signal}: the run ended before its first checkpoint"
        );
        let sent = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let (code, log) = wait(child, HANG_LIMIT);
        assert_eq!(code, Some(5), "exit code after {signal}:\n{log}");
        assert!(log.contains("stopped by SIGTERM/SIGUSR1"), "{log}");
        assert!(
            !d.join("summary.json").exists(),
            "an interrupted run has no summary"
        );
        let written = checkpoints(&d).len();
        assert!(
            written >= 2,
            "the scheduled one and the last: {written}\n{log}"
        );
        run_ok(ranks, &d, &["--restart", "latest"]);
        assert_same_outputs(full, &d, &format!("restart after {signal}"));
    }
}

/// Generous limit on any one run of this file: only to tell a hang from an exit, never to
/// decide an outcome.
const HANG_LIMIT: Duration = Duration::from_secs(300);

/// [`common::wait_until`] within [`HANG_LIMIT`].
fn wait_until(child: &mut Child, done: impl FnMut() -> bool) -> bool {
    common::wait_until(child, HANG_LIMIT, done)
}

/// The step of the newest complete checkpoint in `out` (0: none yet).
fn newest_step(out: &Path) -> u64 {
    checkpoints(out)
        .iter()
        .filter_map(|p| {
            let name = p.file_stem()?.to_str()?;
            name.strip_prefix("checkpoint-")?.parse().ok()
        })
        .max()
        .unwrap_or(0)
}

/// Whether a checkpoint is being written in `out` (its `.h5.tmp` exists).
fn writing(out: &Path) -> bool {
    std::fs::read_dir(out.join("checkpoints"))
        .map(|r| {
            r.flatten()
                .any(|e| e.file_name().to_string_lossy().ends_with(".h5.tmp"))
        })
        .unwrap_or(false)
}

/// kill -9 the run of `child` at once: its ranks (mpirun's children) and `child` itself.
fn kill_9(child: &mut Child) {
    let children = Command::new("pgrep")
        .args(["-P", &child.id().to_string()])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    let pids: Vec<&str> = children.split_whitespace().collect();
    if !pids.is_empty() {
        let _ = Command::new("kill").arg("-9").args(&pids).status();
    }
    let _ = child.kill();
    let _ = child.wait();
}

#[test]
fn kill_9_at_any_moment_leaves_a_checkpoint_that_restarts() {
    let full = reference();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(full.join("summary.json")).unwrap()).unwrap();
    let steps = summary["final"]["steps"].as_u64().expect("final.steps");
    // A checkpoint after every step, so most of the run is spent writing them.
    let every = [
        "--set",
        "checkpoint.every=1e-9",
        "--set",
        "checkpoint.keep=2",
    ];
    // Every kill moment is set by the run's own progress, never by the clock: kill k waits
    // for the checkpoint of a step drawn from the first 80% of the run, and every other
    // kill then for the next checkpoint's `.h5.tmp` (a kill while it is being written).
    // Every kill thus finds a complete checkpoint, on any machine and under any load.
    let (mut restarted, mut mid_write, mut finished) = (0, 0, 0);
    let mut lcg: u64 = 0x2545_f491_4f6c_dd1d;
    for k in 0..20 {
        let ranks = 1 + k % 2;
        let d = scratch(&format!("kill{k}"));
        let mut child = command(ranks, &d, &every)
            .stderr(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .unwrap();
        lcg = lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let target = 1 + (lcg >> 33) % (steps * 4 / 5);
        let in_write = k % 2 == 1;
        let reached = wait_until(&mut child, || {
            newest_step(&d) >= target && (!in_write || writing(&d))
        });
        kill_9(&mut child);
        let tmp = writing(&d);
        if !reached || d.join("summary.json").exists() {
            finished += 1; // ended before the moment came (it never should)
            continue;
        }
        assert!(
            !checkpoints(&d).is_empty(),
            "kill {k} at step {target}: no complete checkpoint left"
        );
        mid_write += usize::from(tmp);
        let log = run_ok(1, &d, &["--restart", "latest"]);
        assert!(log.contains("restarted from"), "{log}");
        assert_same_outputs(
            full,
            &d,
            &format!("restart after kill -9 number {k} (at step {target} of {steps})"),
        );
        restarted += 1;
    }
    eprintln!(
        "kill -9: {restarted} of 20 restarted bit for bit, {mid_write} of them killed while \
         writing a checkpoint, {finished} finished before their moment"
    );
    assert!(
        restarted >= 18,
        "only {restarted} of 20 kills came while the run was going"
    );
    assert!(mid_write >= 1, "no kill hit a checkpoint being written");
}

/// Run a restart from `ckpt` into a fresh directory; returns exit code and log.
fn restart_from(name: &str, ckpt: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let d = scratch(name);
    let mut args = vec!["--restart", ckpt.to_str().unwrap()];
    args.extend_from_slice(extra);
    let child = command(1, &d, &args)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let (code, log) = wait(child, HANG_LIMIT);
    assert!(!log.contains("panicked"), "{name}: panic\n{log}");
    (code, log)
}

#[test]
fn bad_checkpoints_are_refused_with_the_reason() {
    let half = scratch("source");
    run_ok(1, &half, &["--set", "tensile.final_strain=0.05"]);
    let good = checkpoints(&half).pop().unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let dir = scratch("bad");

    // Truncated (a copy interrupted half way).
    let truncated = dir.join("truncated.h5");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let (code, log) = restart_from("truncated", &truncated, &[]);
    assert_eq!(code, Some(4), "{log}");
    assert!(log.contains("cannot be opened as HDF5"), "{log}");

    // Not a checkpoint at all.
    let text = dir.join("text.h5");
    std::fs::write(&text, "not a checkpoint\n").unwrap();
    let (code, log) = restart_from("text", &text, &[]);
    assert_eq!(code, Some(4), "{log}");

    // A flipped value in a micro simulation's state.
    let corrupt = dir.join("corrupt.h5");
    std::fs::copy(&good, &corrupt).unwrap();
    {
        let f = hdf5::File::open_rw(&corrupt).unwrap();
        let ds = f.dataset("micro/bytes").unwrap();
        let mut v: Vec<u8> = ds.read_raw().unwrap();
        let k = v.len() / 2;
        v[k] ^= 0x10;
        ds.write_raw(&v).unwrap();
    }
    let (code, log) = restart_from("corrupt", &corrupt, &[]);
    assert_eq!(code, Some(4), "{log}");
    assert!(
        log.contains("is corrupt") && log.contains("micro/bytes"),
        "{log}"
    );

    // Another format version.
    let version = dir.join("version.h5");
    std::fs::copy(&good, &version).unwrap();
    {
        let f = hdf5::File::open_rw(&version).unwrap();
        f.attr("version").unwrap().write_scalar(&99u64).unwrap();
    }
    let (code, log) = restart_from("version", &version, &[]);
    assert_eq!(code, Some(4), "{log}");
    assert!(log.contains("format version 99"), "{log}");

    // Another case: refused with the keys that differ, accepted with --force; a changed
    // output key is no change of the physics.
    let (code, log) = restart_from("case", &good, &["--set", "macro.eta=0.2"]);
    assert_eq!(code, Some(2), "{log}");
    assert!(
        log.contains("macro.eta: 0.1 -> 0.2") && log.contains("--force"),
        "{log}"
    );
    let (code, log) = restart_from("forced", &good, &["--set", "macro.eta=0.2", "--force"]);
    assert_eq!(code, Some(0), "{log}");
    let (code, log) = restart_from("output", &good, &["--set", "output.progress_seconds=5"]);
    assert_eq!(code, Some(0), "{log}");

    // Flipped bytes anywhere: refused (2 or 4) or, where the byte is unused, a correct
    // continuation; never a panic, a hang or a silently different run.
    let mut lcg: u64 = 0x9e37_79b9_7f4a_7c15;
    let full = scratch("flip-reference");
    run_ok(1, &full, &["--set", "tensile.final_strain=0.1"]);
    for k in 0..12 {
        lcg = lcg
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let at = (lcg >> 11) as usize % bytes.len();
        let mut b = bytes.clone();
        b[at] ^= 0xff;
        let f = dir.join(format!("flip{k}.h5"));
        std::fs::write(&f, &b).unwrap();
        let name = format!("flip{k}");
        let (code, log) = restart_from(&name, &f, &["--set", "tensile.final_strain=0.1"]);
        match code {
            Some(2) | Some(4) => {}
            Some(0) => {
                let d = std::env::temp_dir()
                    .join(format!("lhmm-restart-{}-{name}", std::process::id()));
                let same = std::fs::read(d.join("tensile.csv")).unwrap()
                    == std::fs::read(full.join("tensile.csv")).unwrap();
                assert!(
                    same,
                    "byte {at} flipped: the run went on with different results"
                );
            }
            other => panic!("byte {at} flipped: exit {other:?}\n{log}"),
        }
    }
}

#[test]
fn newtonian_film_restarts_bit_for_bit_on_more_macro_ranks() {
    // Every rank is a macro rank here: written by 2, continued by 3 slabs.
    let case = "cases/validation/tensile-newtonian.toml";
    let snaps = "tensile.snapshot_strains=[0.2, 0.4]";
    let go = |ranks: usize, out: &Path, extra: &[&str]| {
        let o = command_for(
            case,
            ranks.max(2),
            out,
            &[&["--set", snaps], extra].concat(),
        )
        .output()
        .unwrap();
        let log = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{log}");
        log
    };
    let full = scratch("newtonian-full");
    go(2, &full, &["--set", "tensile.final_strain=0.4"]);
    let half = scratch("newtonian-half");
    go(2, &half, &["--set", "tensile.final_strain=0.2"]);
    let d = with_checkpoints("newtonian-cont", &half);
    let log = go(
        3,
        &d,
        &["--set", "tensile.final_strain=0.4", "--restart", "latest"],
    );
    assert!(log.contains("restarted from"), "{log}");
    assert_same_outputs(&full, &d, "Newtonian film continued on 3 macro ranks");
}

#[test]
fn micro_boxes_a_stress_filter_and_an_odd_final_strain_continue_bit_for_bit() {
    // final_strain 0.15 is no exact multiple of sample_strain 0.025 in floating point; the
    // restart continues in the same directory (the way a job chain does), so the micro box
    // series of the workers continue their numbering and index from the files already there.
    // The coupled stress is time-filtered: the filter's memory is the particles' stress, and
    // the noise columns of the diagnostics continue from the saved tally.
    let boxes = [
        "--set",
        "output.micro_boxes=[0, 40]",
        "--set",
        "output.micro_box_every=0.1",
        "--set",
        "coupling.filter_time=0.03",
    ];
    let full = scratch("boxes-full");
    run_ok(2, &full, &boxes);
    let d = scratch("boxes");
    let mut first = boxes.to_vec();
    first.extend(["--set", "tensile.final_strain=0.15"]);
    run_ok(2, &d, &first);
    let mut more = boxes.to_vec();
    more.extend(["--restart", "latest"]);
    run_ok(3, &d, &more);
    let mut compared = 0;
    for e in std::fs::read_dir(&full).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with("micro-") || name.starts_with("fields") || name.starts_with("tensile") {
            let same = std::fs::read(e.path()).unwrap() == std::fs::read(d.join(&name)).unwrap();
            assert!(same, "{name} differs after the restart");
            compared += 1;
        }
    }
    assert!(compared >= 20, "{compared} files compared");
}

#[test]
fn the_semi_implicit_coupling_continues_bit_for_bit() {
    // Its Maxwell element and the element's shadow are per-particle state of the film
    // (carried by the checkpoint's particle records); the restart is on another rank count.
    let semi = [
        "--set",
        "coupling.scheme=\"semi_implicit\"",
        "--set",
        "coupling.lambda_micro=2.0",
        "--set",
        "coupling.eta_p_micro=5.0",
        "--set",
        "coupling.t_coupling=0.02",
    ];
    let full = scratch("semi-full");
    run_ok(2, &full, &semi);
    let d = scratch("semi");
    let mut first = semi.to_vec();
    first.extend(["--set", "tensile.final_strain=0.15"]);
    run_ok(2, &d, &first);
    let mut more = semi.to_vec();
    more.extend(["--restart", "latest"]);
    run_ok(3, &d, &more);
    assert_same_outputs(&full, &d, "semi-implicit restart");
    // And it is another run than the explicit one (the element is in use).
    let t = |p: &Path| std::fs::read(p.join("tensile.csv")).unwrap();
    assert_ne!(t(&full), t(reference()), "semi-implicit = explicit?");
}
