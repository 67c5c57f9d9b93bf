//! Helpers shared by the integration tests that start the binary under `mpirun`.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The command `lhmm-mpi case --out out` under `mpirun -n ranks` (`scripts/setup` installs
/// OpenMPI), from the crate root, allowing root as CI runs it.
pub fn mpirun_command(ranks: usize, case: impl AsRef<OsStr>, out: &Path) -> Command {
    let mut c = Command::new("mpirun");
    c.args(["-n", &ranks.to_string(), "--oversubscribe"])
        .arg(env!("CARGO_BIN_EXE_lhmm-mpi"));
    with_case(c, case, out)
}

/// Like [`mpirun_command`], but one rank runs as a singleton, without mpirun (its pid is
/// then the run's own).
pub fn command(ranks: usize, case: impl AsRef<OsStr>, out: &Path) -> Command {
    match ranks {
        1 => with_case(Command::new(env!("CARGO_BIN_EXE_lhmm-mpi")), case, out),
        _ => mpirun_command(ranks, case, out),
    }
}

fn with_case(mut c: Command, case: impl AsRef<OsStr>, out: &Path) -> Command {
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg(case)
        .arg("--out")
        .arg(out)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    c
}

/// Poll until `done` holds (true) or `child` has exited (false); after `limit` (only there
/// to tell a hang from progress) the child is killed and the test fails.
pub fn wait_until(child: &mut Child, limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    loop {
        if done() {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("lhmm-mpi made no progress within {limit:?}");
        }
        std::thread::sleep(Duration::from_micros(500));
    }
}

/// Run `lhmm-mpi case --out out [extra...]` on `ranks` ranks through OpenMPI's `mpirun`
/// (`scripts/setup` installs it), from the crate root, allowing root as CI runs it.
pub fn mpirun(ranks: usize, case: &Path, out: &Path, extra: &[&str]) -> Output {
    let _ = std::fs::remove_dir_all(out);
    mpirun_in(ranks, case, out, extra)
}

/// Like [`mpirun`], but into `out` as it is (a restart continues there).
pub fn mpirun_in(ranks: usize, case: &Path, out: &Path, extra: &[&str]) -> Output {
    mpirun_command(ranks, case, out)
        .args(extra)
        .output()
        .expect("could not start mpirun: run scripts/setup to install OpenMPI")
}

/// Run `lhmm-mpi case --out out` with `--set` overrides as one rank (no mpirun), from the
/// crate root; panic with the log unless it succeeds.
pub fn run_single_ok(case: &Path, out: &Path, sets: &[&str]) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg(case)
        .arg("--out")
        .arg(out);
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    let o = cmd
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("cannot start lhmm-mpi");
    assert!(
        o.status.success(),
        "lhmm-mpi {} failed:\n{}",
        case.display(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Like [`mpirun`], but panic with the log unless the run succeeds; returns the log.
pub fn mpirun_ok(ranks: usize, case: &Path, out: &Path, extra: &[&str]) -> String {
    let _ = std::fs::remove_dir_all(out);
    mpirun_ok_in(ranks, case, out, extra)
}

/// Like [`mpirun_ok`], but into `out` as it is (a restart continues there).
pub fn mpirun_ok_in(ranks: usize, case: &Path, out: &Path, extra: &[&str]) -> String {
    let o = mpirun_in(ranks, case, out, extra);
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "mpirun -n {ranks} failed\n{log}");
    log
}

/// A small coupled network film (under a second in release mode): 32 fluid particles, each
/// with a 144-particle gel/sol network box (two realizations; bonds break at 1.3 r0, so a
/// few percent break under the thermal noise alone), pulled to strain 0.05 (t = 0.4, 20
/// coupling intervals). Micro box of particle 0 every 0.1.
pub const NETWORK_FILM: &str = r#"scene = "tensile"
dim = 2
seed = 3
[box]
cells = [12, 12]
[sdpd]
h = 3.0
eta = 1.0
kbt = 1.0
c = 10.0
[macro]
kernel = "wendland_c2"
eta = 0.1
c = 10.0
rho0 = 1.0
[tensile]
width = 1.0
length = 2.0
nx = 4
pull_speed = 0.25
final_strain = 0.05
sample_strain = 0.01
snapshot_strains = [0.05]
[micro]
model = "network"
[micro.network]
phi_gel = 0.69
c_d = 3
k_s = 50.0
r_c = 1.3
equilibration_time = 1.0
formation_time = 5.0
[coupling]
t_coupling = 0.02
alpha = 0.1
realizations = 2
[output]
micro_boxes = [0]
micro_box_every = 0.1
"#;

/// The rows of `micro.csv` in `out` (its header checked), each as its fields.
pub fn micro_csv(out: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(out.join("micro.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("id,accumulated_strain,switched_at,particle_steps,region,model")
    );
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

/// A SAOS case of the 2D network box the rheology tests share (phi_gel 0.69, r_c 1.8,
/// capture 1.4, medium eta 20, kBT 1, formed at rest), `cells` x `cells` particles, at one
/// frequency `omega`.
pub fn network_saos_case(cells: usize, k_s: f64, c_d: usize, omega: f64) -> String {
    format!(
        r#"scene = "saos"
dim = 2
seed = 21
[box]
cells = [{cells}, {cells}]
[sdpd]
h = 3.0
eta = 20.0
kbt = 1.0
c = 10.0
[micro]
model = "network"
[micro.network]
phi_gel = 0.69
c_d = {c_d}
k_s = {k_s}
r_c = 1.8
capture = 1.4
equilibration_time = 1.0
formation_time = 10.0
[saos]
gamma0 = 0.05
omegas = [{omega:?}]
"#
    )
}

/// The rows of a committed csv (plain, no quoting), each as its fields by column name.
pub fn csv_rows(path: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}
