//! The adaptive coupling (`coupling.adaptive`) on the small network film of
//! `cases/validation/tensile-network.toml` (72 macro particles, 100-particle network
//! boxes): only the particles whose accumulated strain passes the threshold create their
//! micro simulation (checked against the per-particle `micro.csv` and `summary.json`), and a
//! restart of an adaptive run, with switched and unswitched particles in the checkpoint,
//! continues bit for bit.

mod common;

use std::path::{Path, PathBuf};

const CASE: &str = "cases/validation/tensile-network.toml";
const THRESHOLD: f64 = 0.25;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhmm-adaptive-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The adaptive overrides: a one-mode surrogate and the strain threshold.
fn adaptive(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "micro.maxwell.g=[5.0]",
        "micro.maxwell.lambda=[0.2]",
        "micro.maxwell.eta_s=1.0",
        &format!("coupling.adaptive.strain={THRESHOLD}"),
    ]
    .iter()
    .flat_map(|s| ["--set".to_string(), s.to_string()])
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// The adaptive film on 2 ranks into `out` (kept, so that a restart continues there).
fn run(out: &Path, extra: &[&str]) -> String {
    let o = std::process::Command::new("mpirun")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "-n",
            "2",
            "--oversubscribe",
            env!("CARGO_BIN_EXE_lhmm-mpi"),
            CASE,
        ])
        .arg("--out")
        .arg(out)
        .args(adaptive(extra))
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("could not start mpirun: run scripts/setup to install OpenMPI");
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "the adaptive film failed\n{log}");
    log
}

/// `micro.csv` rows: (id, accumulated strain, switched_at).
fn switches(out: &Path) -> Vec<(u64, f64, f64)> {
    common::micro_csv(out)
        .iter()
        .map(|v| {
            (
                v[0].parse().unwrap(),
                v[1].parse().unwrap(),
                v[2].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn only_strained_particles_create_their_simulation_and_a_restart_continues_bit_for_bit() {
    let full = scratch("full");
    run(&full, &[]);
    let rows = switches(&full);
    assert_eq!(rows.len(), 72);
    let created = rows.iter().filter(|r| r.2 >= 0.0).count();
    for &(id, strain, at) in &rows {
        assert_eq!(
            at >= 0.0,
            strain > THRESHOLD,
            "particle {id}: accumulated strain {strain}, switched at {at}"
        );
    }
    assert!(
        created > 0 && created < rows.len(),
        "{created} of {} switched: the threshold should split the film",
        rows.len()
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(full.join("summary.json")).unwrap()).unwrap();
    let micro = &summary["final"]["micro"];
    assert_eq!(micro["micro_simulations_created"], created);
    assert_eq!(micro["micro_simulations"], 72);
    assert!(
        summary["final"]["coupling"]["micro_particle_steps"]
            .as_f64()
            .unwrap()
            > 0.0
    );

    // Stop halfway (some particles switched, some not), continue in the same directory.
    let d = scratch("restart");
    run(&d, &["--set", "tensile.final_strain=0.1"]);
    let half = switches(&d);
    let before = half.iter().filter(|r| r.2 >= 0.0).count();
    assert!(
        before > 0 && before < created,
        "{before} switched by strain 0.1"
    );
    let log = run(&d, &["--restart", "latest"]);
    assert!(log.contains("restarted from"), "{log}");
    for table in ["tensile.csv", "tensile-diagnostics.csv", "micro.csv"] {
        let same =
            std::fs::read(full.join(table)).unwrap() == std::fs::read(d.join(table)).unwrap();
        assert!(same, "{table} differs after the restart");
    }
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&d);
}
