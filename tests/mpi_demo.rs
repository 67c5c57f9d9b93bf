//! Runs the demo case on two MPI ranks through `mpirun` and checks its outputs.
//!
//! Needs OpenMPI's `mpirun` on PATH (`scripts/setup` installs it).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The first `name` on PATH, if any.
fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| p.is_file())
}

#[test]
fn demo_runs_on_two_ranks() {
    let mpirun = on_path("mpirun")
        .unwrap_or_else(|| panic!("mpirun is not on PATH: run scripts/setup to install OpenMPI"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = env!("CARGO_BIN_EXE_lhmm-mpi");
    let out =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("mpi_demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);

    let output = Command::new(&mpirun)
        .current_dir(root)
        .args([
            "-n",
            "2",
            "--oversubscribe",
            bin,
            "cases/demo.toml",
            "--out",
        ])
        .arg(&out)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("could not start mpirun");
    assert!(
        output.status.success(),
        "mpirun -n 2 lhmm-mpi cases/demo.toml failed ({})\n--- stdout\n{}\n--- stderr\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );

    for name in ["summary.json", "case.toml", "thermo.csv"] {
        assert!(
            out.join(name).is_file(),
            "{name} missing in {}",
            out.display()
        );
    }
    let text = std::fs::read_to_string(out.join("summary.json")).expect("read summary.json");
    let summary: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("summary.json does not parse: {e}\n{text}"));
    assert_eq!(
        summary["ranks"].as_u64(),
        Some(2),
        "summary.json should say \"ranks\": 2\n{text}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
