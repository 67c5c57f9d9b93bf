//! The memory estimate (issue 18, item 4): `--check` prints it per rank; a case that cannot
//! fit the machine is refused with exit 2 naming the key that drives it, by `--check` and
//! by a run, before anything is allocated (the two reproducers of the issue, under an
//! address-space limit far below what they would allocate); and the estimate is within a
//! factor 2 of the peak resident memory (VmHWM) of small runs.

use std::path::{Path, PathBuf};
use std::process::Command;

const BOX: &str = "cases/validation/equilibrium-2d.toml";
const FILM: &str = "cases/validation/tensile-newtonian.toml";
const NETWORK_FILM: &str = "cases/validation/tensile-network.toml";

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("memory-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `lhmm-mpi case args` as one rank under `ulimit -v limit_kb` (0: none), without the
/// memory override from the environment; exit code and log.
fn run(case: &str, args: &[&str], limit_kb: u64, env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut c = Command::new("sh");
    let script = match limit_kb {
        0 => "exec \"$0\" \"$@\"".to_string(),
        kb => format!("ulimit -v {kb} && exec \"$0\" \"$@\""),
    };
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["-c", &script, env!("CARGO_BIN_EXE_lhmm-mpi"), case])
        .args(args)
        .env_remove("LHMM_MEMORY_LIMIT")
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().expect("cannot start lhmm-mpi");
    let log = String::from_utf8_lossy(&o.stderr).into_owned() + &String::from_utf8_lossy(&o.stdout);
    assert!(!log.contains("panicked"), "{log}");
    (o.status.code(), log)
}

#[test]
fn cases_too_large_for_the_machine_are_refused_before_they_allocate() {
    // 1e9 particles (16 GB of positions alone) and the largest documented film (4e8
    // particles), under a 4 GB address-space limit: an allocation would abort, not exit 2.
    for (case, set, key) in [
        (BOX, "box.cells=[31623, 31623]", "box.cells"),
        (FILM, "tensile.nx=10000", "tensile.nx"),
    ] {
        let out = scratch("huge");
        let out_arg = out.to_str().unwrap();
        for extra in [&["--check"][..], &["--out", out_arg][..]] {
            let args = [&["--set", set][..], extra].concat();
            let (code, log) = run(case, &args, 4_000_000, &[]);
            assert_eq!(code, Some(2), "{case} {args:?}:\n{log}");
            assert!(
                log.contains(&format!("`{key}`")) && log.contains("of memory"),
                "the key is not named:\n{log}"
            );
            assert!(!out.exists(), "a refused case created its output directory");
        }
    }
}

#[test]
fn the_limit_can_be_set_and_check_prints_the_estimate() {
    let (code, log) = run(NETWORK_FILM, &["--check"], 0, &[]);
    assert_eq!(code, Some(0), "{log}");
    for line in [
        "memory (estimate)",
        "memory, largest part",
        "memory available per node",
    ] {
        assert!(log.contains(line), "`{line}` missing:\n{log}");
    }
    // A node of 20 MiB cannot hold the coupled film: refused, naming the network's size.
    let (code, log) = run(
        NETWORK_FILM,
        &["--check"],
        0,
        &[("LHMM_MEMORY_LIMIT", "20MiB")],
    );
    assert_eq!(code, Some(2), "{log}");
    assert!(
        log.contains("`box.cells`") && log.contains("LHMM_MEMORY_LIMIT=20MiB"),
        "{log}"
    );
}

/// (peak, estimate) [MiB] from a run's closing line `memory: peak resident X on rank 0
/// (VmHWM; estimated Y)`.
fn peak_and_estimate(log: &str) -> (f64, f64) {
    let line = log
        .lines()
        .find(|l| l.contains("memory: peak resident"))
        .unwrap_or_else(|| panic!("no memory line in\n{log}"));
    let mib = |s: &str| -> f64 {
        let mut it = s.split_whitespace();
        let v: f64 = it.next().unwrap().parse().unwrap();
        match it.next().unwrap() {
            "GiB" => v * 1024.0,
            "TiB" => v * 1024.0 * 1024.0,
            _ => v,
        }
    };
    let peak = line.split("peak resident ").nth(1).unwrap();
    let est = line
        .split("estimated ")
        .nth(1)
        .unwrap()
        .trim_end_matches(')');
    (mib(peak), mib(est))
}

#[test]
fn the_estimate_is_within_a_factor_2_of_the_peak_resident_memory() {
    let runs: [(&str, &[&str]); 3] = [
        (
            BOX,
            &[
                "box.cells=[250, 250]",
                "run.replicas=1",
                "time.t_end=0.2",
                "time.t_average_from=0",
            ],
        ),
        (
            FILM,
            &[
                "tensile.nx=40",
                "tensile.final_strain=0.005",
                "tensile.sample_strain=0.005",
                "tensile.snapshot_strains=[0.0]",
            ],
        ),
        (
            NETWORK_FILM,
            &[
                "tensile.nx=8",
                "box.cells=[16, 16]",
                "tensile.final_strain=0.025",
            ],
        ),
    ];
    for (k, (case, sets)) in runs.iter().enumerate() {
        let out = scratch(&format!("peak{k}"));
        let mut args = vec!["--out", out.to_str().unwrap()];
        for s in sets.iter() {
            args.extend(["--set", s]);
        }
        let (code, log) = run(case, &args, 0, &[]);
        assert_eq!(code, Some(0), "{case}:\n{log}");
        let (peak, est) = peak_and_estimate(&log);
        eprintln!("{case} {sets:?}: peak {peak} MiB, estimate {est} MiB");
        let ratio = est / peak;
        assert!(
            (0.5..=2.0).contains(&ratio),
            "{case} {sets:?}: estimate {est} MiB against a peak of {peak} MiB"
        );
    }
}
