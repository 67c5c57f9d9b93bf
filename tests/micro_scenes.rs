//! The micro scenes through the binary: `saos` (closed form and network), `form` + `load`,
//! and `shear` with a micro model; reproducibility by seed.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

fn dir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "micro-scenes-{}-{tag}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run the binary on `case` text with `--set` overrides; returns the output directory.
fn run(case: &str, sets: &[&str], tag: &str) -> PathBuf {
    let d = dir(tag);
    let file = d.join("case.in.toml");
    std::fs::write(&file, case).unwrap();
    let out = d.join("out");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"));
    cmd.arg(&file).arg("--out").arg(&out);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "run failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn rows(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

const NETWORK: &str = r#"scene = "saos"
dim = 2
seed = 3
[box]
cells = [20, 20]
[sdpd]
h = 3.0
kbt = 0.1
eta = 5.0
[micro]
model = "network"
[micro.network]
phi_gel = 0.69
c_d = 3
k_s = 50.0
r_c = 1.8
capture = 1.2
equilibration_time = 1.0
formation_time = 5.0
[saos]
gamma0 = 0.05
omegas = [5.0]
cycles = 2
transient_cycles = 1
spans_per_cycle = 20
"#;

#[test]
fn saos_of_oldroyd_b_through_the_binary_is_maxwell() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let case = std::fs::read_to_string(root.join("cases/micro/saos-oldroyd-b.toml")).unwrap();
    let out = run(&case, &[], "ob");
    for r in rows(&out.join("saos.csv")) {
        let (w, g1, g2) = (r[0], r[1], r[2]);
        let x = w * w / (1.0 + w * w);
        assert!((g1 / x - 1.0).abs() < 1e-3, "omega {w}: G' {g1} vs {x}");
        let y = w / (1.0 + w * w);
        assert!((g2 / y - 1.0).abs() < 1e-3, "omega {w}: G'' {g2} vs {y}");
    }
}

#[test]
fn network_saos_is_reproducible_by_seed() {
    let a = std::fs::read(run(NETWORK, &[], "a").join("saos.csv")).unwrap();
    let b = std::fs::read(run(NETWORK, &[], "b").join("saos.csv")).unwrap();
    assert_eq!(a, b, "same seed, different saos.csv");
    let c = std::fs::read(run(NETWORK, &["seed=4"], "c").join("saos.csv")).unwrap();
    assert_ne!(a, c, "a different seed gave the same realization");
}

#[test]
fn formed_networks_are_saved_and_reloaded() {
    let form = NETWORK
        .replace("scene = \"saos\"", "scene = \"form\"")
        .split("[saos]")
        .next()
        .unwrap()
        .to_string()
        + "[run]\nreplicas = 2\n";
    let out = run(&form, &[], "form");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let reals = summary["final"]["realizations"].as_array().unwrap();
    assert_eq!(reals.len(), 2);
    assert_ne!(
        reals[0]["bonds"], reals[1]["bonds"],
        "realizations should differ"
    );
    for r in reals {
        assert!(r["max_bond_length"].as_f64().unwrap() <= 1.8);
        let hist = r["bonds_per_gel_histogram"].as_array().unwrap();
        assert_eq!(hist.len(), 4, "histogram over 0..=c_d");
    }
    // SAOS on the saved realizations: loading replaces formation.
    let load = format!(
        "micro.network.load=\"{}/network-r{{r}}.json\"",
        out.display()
    );
    let a = run(NETWORK, &[&load, "run.replicas=2"], "load");
    let b = run(NETWORK, &[&load, "run.replicas=2"], "load2");
    assert_eq!(
        std::fs::read(a.join("saos.csv")).unwrap(),
        std::fs::read(b.join("saos.csv")).unwrap()
    );
}

#[test]
fn dumbbell_shear_reports_the_polymer_viscosity() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let case = std::fs::read_to_string(root.join("cases/micro/shear-dumbbell.toml")).unwrap();
    let out = run(&case, &[], "db");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let eta = s["final"]["polymer_viscosity"].as_f64().unwrap();
    let err = s["final"]["polymer_viscosity_stderr"].as_f64().unwrap();
    assert!(err > 0.0 && err < 0.05, "stderr {err}");
    assert!((eta - 1.0).abs() < 3.0 * err, "eta_p {eta} +- {err}");
}

#[test]
fn large_shear_breaks_bonds_and_reports_the_fraction() {
    let shear = NETWORK
        .replace("scene = \"saos\"", "scene = \"shear\"")
        .split("[saos]")
        .next()
        .unwrap()
        .to_string()
        + "[flow]\nshear_rate = 1.0\n[time]\nt_end = 6.0\n[output]\nstress_every = 20\n";
    let out = run(&shear, &[], "break");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let broken = s["final"]["broken_bond_fraction"].as_f64().unwrap();
    assert!(
        broken > 0.05 && broken <= 1.0,
        "broken fraction {broken} after strain 6"
    );
    // The column grows monotonically (breaking is irreversible).
    let col: Vec<f64> = rows(&out.join("stress.csv")).iter().map(|r| r[5]).collect();
    assert!(col.windows(2).all(|w| w[1] >= w[0]));
    assert_eq!(*col.last().unwrap(), broken);
    // A small strain breaks nothing.
    let out = run(&shear, &["flow.shear_rate=0.01"], "nobreak");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["final"]["broken_bond_fraction"].as_f64().unwrap(), 0.0);
}

#[test]
fn network_saos_does_not_depend_on_the_rank_count() {
    let d = dir("ranks");
    let file = d.join("case.in.toml");
    std::fs::write(
        &file,
        NETWORK.replace("omegas = [5.0]", "omegas = [5.0, 10.0]") + "[run]\nreplicas = 2\n",
    )
    .unwrap();
    let tables: Vec<Vec<u8>> = [1, 2, 3]
        .iter()
        .map(|n| {
            let out = d.join(format!("n{n}"));
            common::mpirun_ok(*n, &file, &out, &[]);
            std::fs::read(out.join("saos.csv")).unwrap()
        })
        .collect();
    assert_eq!(tables[0], tables[1], "1 vs 2 ranks");
    assert_eq!(tables[0], tables[2], "1 vs 3 ranks");
}

#[test]
fn dumbbells_in_planar_extension_follow_oldroyd_b() {
    // A 2D `flow.gradient` (once a panic: the summary read it as 3 x 3). Steady planar
    // extension of an Oldroyd-B fluid at Wi = lambda rate = 0.1: sigma_yy - sigma_xx =
    // 2 eta_p rate (1/(1 - 2 Wi) + 1/(1 + 2 Wi)) = 0.41667, so n1 = sxx - syy = -0.41667.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let case = std::fs::read_to_string(root.join("cases/micro/shear-dumbbell.toml")).unwrap();
    let case = case.replace("shear_rate = 0.5", "gradient = [[-0.1, 0.0], [0.0, 0.1]]");
    // Averaged from t = 5 (transient below 0.5%) to 40: about 1% statistical error.
    let out = run(&case, &["time.t_end=40"], "ext");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let n1 = s["final"]["n1"].as_f64().unwrap();
    let expect = -2.0 * 0.1 * (1.0 / 0.8 + 1.0 / 1.2);
    assert!((n1 / expect - 1.0).abs() < 0.04, "n1 {n1} against {expect}");
}
