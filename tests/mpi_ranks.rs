//! Results do not depend on the number of ranks: a sheared box with three replicas gives
//! byte-identical tables and the same final figures on 1, 2 and 3 ranks (each replica owns
//! its random stream, keyed by the case seed and the replica index). The macroscale channel,
//! decomposed in slabs over the ranks, gives bit-identical profiles on 1, 2 and 3 ranks, and
//! so does the tensile film (free surfaces, particle shifting; its `tensile.csv`, HDF5 field
//! snapshots, XDMF index and VTK files) and the coupled Oldroyd-B channel with 1, 2 or 3
//! macro ranks.

mod common;

use std::path::{Path, PathBuf};

const CASE: &str = r#"scene = "shear"
dim = 2
seed = 99
[box]
cells = [12, 12]
[sdpd]
h = 3.0
eta = 2.0
[flow]
shear_rate = 0.5
[time]
steps = 400
[output]
thermo_every = 10
stress_every = 10
[run]
replicas = 3
"#;

fn run_on(ranks: usize, case: &Path, tag: &str) -> PathBuf {
    run_logged(ranks, case, tag).0
}

/// Run `case` on `ranks` ranks; the output directory and the log (stderr).
fn run_logged(ranks: usize, case: &Path, tag: &str) -> (PathBuf, String) {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("mpi_ranks-{}-{tag}", std::process::id()));
    let log = common::mpirun_ok(ranks, case, &out, &[]);
    (out, log)
}

fn final_figures(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["final"].clone()
}

#[test]
fn outputs_are_identical_on_1_2_and_3_ranks() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let case = dir.join(format!("mpi_ranks-{}.toml", std::process::id()));
    std::fs::write(&case, CASE).unwrap();
    let runs: Vec<PathBuf> = [1, 2, 3]
        .iter()
        .map(|&n| run_on(n, &case, &format!("n{n}")))
        .collect();
    let files = [
        "thermo.csv",
        "thermo-r1.csv",
        "thermo-r2.csv",
        "stress.csv",
        "stress-r1.csv",
        "stress-r2.csv",
    ];
    for f in files {
        let reference = std::fs::read(runs[0].join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(reference.len() > 100, "{f} is nearly empty");
        for (k, run) in runs.iter().enumerate().skip(1) {
            let other = std::fs::read(run.join(f)).unwrap();
            assert!(
                other == reference,
                "{f} differs between 1 and {} ranks",
                k + 1
            );
        }
    }
    // Replicas differ from each other (their streams are distinct) ...
    let r0 = std::fs::read(runs[0].join("stress.csv")).unwrap();
    let r1 = std::fs::read(runs[0].join("stress-r1.csv")).unwrap();
    assert!(
        r0 != r1,
        "replicas 0 and 1 produced the same stress history"
    );
    // ... and the final figures agree across rank counts.
    let f1 = final_figures(&runs[0]);
    for run in &runs[1..] {
        assert_eq!(final_figures(run), f1);
    }
    for r in runs {
        let _ = std::fs::remove_dir_all(r);
    }
    let _ = std::fs::remove_file(case);
}

#[test]
fn decomposed_channel_profiles_are_bit_identical_on_1_2_and_3_ranks() {
    let case =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/channel-poiseuille.toml");
    let mut tables = Vec::new();
    for ranks in [1, 2, 3] {
        let (dir, log) = run_logged(ranks, &case, &format!("channel{ranks}"));
        // The decomposition is real: every rank owns part of the particles.
        let line = log.lines().find(|l| l.contains("particles per rank"));
        if ranks == 1 {
            assert!(line.is_none(), "one rank is not decomposed: {line:?}");
            tables.push(std::fs::read(dir.join("profile.csv")).unwrap());
            continue;
        }
        let line = line.unwrap_or_else(|| panic!("no decomposition line in the log:\n{log}"));
        let counts: Vec<usize> = line
            .rsplit('[')
            .next()
            .unwrap()
            .trim_end_matches(']')
            .split(", ")
            .map(|c| c.parse().unwrap())
            .collect();
        assert_eq!(counts.len(), ranks, "{line}");
        assert!(counts.iter().all(|&c| c > 0), "{line}");
        tables.push(std::fs::read(dir.join("profile.csv")).unwrap());
    }
    assert!(tables[0].len() > 100);
    assert_eq!(tables[0], tables[1], "1 vs 2 ranks");
    assert_eq!(tables[0], tables[2], "1 vs 3 ranks");
}

#[test]
fn decomposed_tensile_film_is_bit_identical_on_1_2_and_3_ranks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let case = root.join("cases/validation/tensile-newtonian.toml");
    let set = [
        "--set",
        "tensile.final_strain=0.6",
        "--set",
        "tensile.snapshot_strains=[0.5]",
        "--set",
        "output.fields=both",
    ];
    // The HDF5 files hold no modification times: byte identity is the test.
    let names = [
        "tensile.csv",
        "fields-0000.h5",
        "fields.xdmf",
        "fields-0000.vtk",
    ];
    let mut files = Vec::new();
    for ranks in [1, 2, 3] {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("mpi_ranks-{}-tensile{ranks}", std::process::id()));
        common::mpirun_ok(ranks, &case, &out, &set);
        files.push(
            names
                .iter()
                .map(|f| std::fs::read(out.join(f)).unwrap_or_else(|_| panic!("{f} missing")))
                .collect::<Vec<_>>(),
        );
    }
    assert!(files[0][0].len() > 1000);
    assert!(files[0][1].len() > 10_000, "fields-0000.h5 is nearly empty");
    for (k, f) in names.iter().enumerate() {
        for r in 1..3 {
            assert!(
                files[0][k] == files[r][k],
                "{f} differs between 1 and {} ranks",
                r + 1
            );
        }
    }
}

#[test]
fn micro_boxes_and_broken_fractions_are_the_same_bits_on_1_and_2_ranks() {
    // Boxes 0 and 31 sit on different workers with 2 ranks (placement by cost).
    let case = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("mpi_ranks-{}-network.toml", std::process::id()));
    std::fs::write(&case, common::NETWORK_FILM).unwrap();
    let set = ["--set", "output.micro_boxes=[0, 31]"];
    let mut names = vec!["fields-0000.h5".to_string(), "tensile.csv".to_string()];
    for id in [0, 31] {
        names.push(format!("micro-{id}.xdmf"));
        names.extend((0..4).map(|k| format!("micro-{id}-{k:04}.h5")));
    }
    let mut files = Vec::new();
    // 1 rank; 2 ranks with one macro rank; 2 ranks with the film in two slabs (the
    // broken-bond fractions travel with the particles).
    for (ranks, macro_ranks) in [(1, 1), (2, 1), (2, 2)] {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
            "mpi_ranks-{}-boxes{ranks}{macro_ranks}",
            std::process::id()
        ));
        let m = format!("run.macro_ranks={macro_ranks}");
        let set = [set[0], set[1], "--set", &m];
        common::mpirun_ok(ranks, &case, &out, &set);
        files.push(
            names
                .iter()
                .map(|f| std::fs::read(out.join(f)).unwrap_or_else(|_| panic!("{f} missing")))
                .collect::<Vec<_>>(),
        );
    }
    for (k, f) in names.iter().enumerate() {
        for r in 1..3 {
            assert!(files[0][k] == files[r][k], "{f} differs in run {r}");
        }
    }
}

#[test]
fn coupled_channel_is_bit_identical_on_1_2_3_ranks_and_macro_ranks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let case = root.join("cases/validation/channel-oldroyd-b.toml");
    let mut tables = Vec::new();
    for (ranks, macro_ranks) in [(1, 1), (2, 1), (3, 1), (3, 2), (3, 3)] {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
            "mpi_ranks-{}-ob{ranks}{macro_ranks}",
            std::process::id()
        ));
        let m = format!("run.macro_ranks={macro_ranks}");
        common::mpirun_ok(ranks, &case, &out, &["--set", &m]);
        tables.push(std::fs::read(out.join("profile.csv")).unwrap());
    }
    for (k, t) in tables.iter().enumerate().skip(1) {
        assert_eq!(&tables[0], t, "run {k} differs from the single-rank run");
    }
}

#[test]
fn a_plan_refused_on_two_ranks_stops_both() {
    // A time step above the bond limit is refused by the plan: every rank checks it, so the
    // job ends with exit 2 instead of rank 1 waiting for rank 0 forever.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("lhmm-plan-refused-{}", std::process::id()));
    let mut child = std::process::Command::new("mpirun")
        .current_dir(root)
        .args(["-n", "2", "--oversubscribe"])
        .arg(env!("CARGO_BIN_EXE_lhmm-mpi"))
        .arg("cases/psa/ad1-saos.toml")
        .arg("--out")
        .arg(&out)
        .args(["--set", "time.dt=0.5"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > std::time::Duration::from_secs(60) {
            let _ = child.kill();
            panic!("the job did not end within 60 s: a rank is waiting");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(2));
}
