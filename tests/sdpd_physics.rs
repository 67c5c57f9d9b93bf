//! Physics of the SDPD engine against closed forms and conservation laws: equipartition,
//! momentum conservation, shear viscosity, and the deforming periodic cell.
//! Run optimised: `cargo test --release`.

use lhmm::io::case_from_str;
use lhmm::scene::periodic::{run_replica, ReplicaResult};
use lhmm::Error;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

fn out_dir() -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "lhmm-physics-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Replicas 0..n of a case, each on its own random stream.
fn run_replicas(text: &str, n: usize) -> Vec<Result<ReplicaResult, Error>> {
    let case = case_from_str(text, "test case").expect("valid test case");
    let out = out_dir();
    let r = (0..n)
        .map(|k| match case.dim {
            2 => run_replica::<2>(&case, k, 0, &out),
            _ => run_replica::<3>(&case, k, 0, &out),
        })
        .collect();
    std::fs::remove_dir_all(&out).ok();
    r
}

fn run(text: &str) -> Result<ReplicaResult, Error> {
    run_replicas(text, 1).remove(0)
}

fn equilibrium(dim: usize, cells: &str, kernel: &str, length: &str) -> String {
    format!(
        r#"scene = "equilibrium"
dim = {dim}
seed = 7
[box]
cells = {cells}
[sdpd]
kernel = "{kernel}"
h = 3.0
eta = 1.0
zeta = 0.5
kbt = 1.0
c = 10.0
[time]
{length}
[output]
thermo_every = 1000
"#
    )
}

#[test]
fn equipartition_2d_and_3d_both_kernels_at_the_chosen_dt() {
    for kernel in ["lucy", "wendland_c2"] {
        for (dim, cells, length) in [
            (2, "[40, 40]", "t_end = 60.0\nt_average_from = 2.0"),
            (3, "[12, 12, 12]", "t_end = 30.0\nt_average_from = 2.0"),
        ] {
            let r = run(&equilibrium(dim, cells, kernel, length)).unwrap();
            let t = r.mean_kinetic_temperature;
            eprintln!(
                "D={dim} {kernel}: dt {:.4}, T = {t:.5} +- {:.5}",
                r.dt, r.kinetic_temperature_stderr
            );
            // The statistics must be sharp enough for the 1% claim to mean something.
            assert!(r.kinetic_temperature_stderr < 0.003);
            assert!((t - 1.0).abs() < 0.01, "D={dim} {kernel}: T = {t}");
        }
    }
}

#[test]
fn momentum_is_conserved_to_round_off_with_noise() {
    let r = run(&equilibrium(3, "[10, 10, 10]", "lucy", "steps = 1000")).unwrap();
    eprintln!("momentum drift over 1000 steps: {:.3e}", r.momentum_drift);
    assert!(r.momentum_drift < 1e-12, "drift {}", r.momentum_drift);
    // Same in 2D under shear (the noise and the SLLOD terms conserve it too).
    let r = run(&shear(
        2,
        "[20, 20]",
        3.0,
        1.0,
        "shear_rate = 0.2",
        "steps = 1000",
    ))
    .unwrap();
    assert!(
        r.momentum_drift < 1e-12,
        "drift under shear {}",
        r.momentum_drift
    );
}

fn shear(dim: usize, cells: &str, h: f64, eta: f64, flow: &str, length: &str) -> String {
    format!(
        r#"scene = "shear"
dim = {dim}
seed = 11
[box]
cells = {cells}
[sdpd]
h = {h}
eta = {eta}
kbt = 1.0
c = 10.0
[flow]
{flow}
[time]
{length}
[output]
thermo_every = 1000
stress_every = 20
"#
    )
}

/// Mean shear viscosity sxy/gamma_dot over `replicas` independent replicas, with the
/// standard error of that mean.
fn viscosity(text: &str, replicas: usize) -> (f64, f64) {
    let runs: Vec<ReplicaResult> = run_replicas(text, replicas)
        .into_iter()
        .map(Result::unwrap)
        .collect();
    mean_viscosity(&runs)
}

/// Mean viscosity of replica results and the standard error of that mean.
fn mean_viscosity(runs: &[ReplicaResult]) -> (f64, f64) {
    let v: Vec<f64> = runs.iter().map(|r| r.viscosity).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Shear viscosity within 3% of the input, in a regime where SDPD is Newtonian: kinetic
/// and structural (Peclet) contributions small against eta, and enough neighbours that the
/// summation-density bias (mean d above N/V by ~0.2 W(0), entering the friction as
/// 1/(d_i d_j)) stays near 1%. With h = 3 in 3D that bias alone costs 3% (d = 1.016).
fn check_viscosity(dim: usize, cells: &str, h: f64, eta: f64, t_end: f64, replicas: usize) {
    let text = shear(
        dim,
        cells,
        h,
        eta,
        "shear_rate = 0.2",
        &format!("t_end = {t_end}\nt_average_from = 5.0"),
    );
    let (m, err) = viscosity(&text, replicas);
    let rel = m / eta - 1.0;
    eprintln!(
        "D={dim} h={h} eta={eta}: {m:.4} +- {err:.4} ({:+.2}%)",
        100.0 * rel
    );
    assert!(err < 0.008 * eta, "too noisy to judge: stderr {err}");
    assert!(rel.abs() < 0.03, "D={dim} eta={eta}: viscosity {m}");
}

#[test]
fn shear_viscosity_2d_eta_5() {
    check_viscosity(2, "[30, 30]", 4.0, 5.0, 100.0, 8);
}

#[test]
fn shear_viscosity_2d_eta_10() {
    check_viscosity(2, "[30, 30]", 4.0, 10.0, 100.0, 8);
}

#[test]
fn shear_viscosity_3d_eta_5() {
    check_viscosity(3, "[12, 12, 12]", 3.5, 5.0, 40.0, 4);
}

#[test]
fn shear_viscosity_3d_eta_10() {
    check_viscosity(3, "[12, 12, 12]", 3.5, 10.0, 40.0, 4);
}

#[test]
fn steady_shear_runs_to_strain_50_with_remaps() {
    let text = shear(2, "[8, 8]", 3.0, 2.0, "shear_rate = 0.5", "t_end = 100.0");
    let r = run(&text).unwrap();
    // The tilt passes half a box length at strains 0.5, 1.5, ..., 49.5.
    assert_eq!(r.remaps, 50);
    // Simple shear to gamma: largest principal stretch l with l - 1/l = gamma.
    let gamma = 0.5 * r.steps as f64 * r.dt;
    assert!(gamma >= 50.0);
    assert!((r.hencky_strain - (gamma / 2.0).asinh()).abs() < 1e-9);
    assert!(
        (r.mean_kinetic_temperature - 1.0).abs() < 0.05,
        "T {}",
        r.mean_kinetic_temperature
    );
}

#[test]
fn sustained_planar_extension_stops_with_a_clear_error() {
    let text = shear(
        2,
        "[10, 10]",
        3.0,
        1.0,
        "gradient = [[0.5, 0.0], [0.0, -0.5]]",
        "t_end = 10.0\ndt = 0.01",
    );
    let err = run(&text).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, Error::Numerics(_)));
    assert!(msg.contains("thinner than twice the cutoff"), "{msg}");
    // The width 10 exp(-0.5 t) reaches 2 h = 6 at Hencky strain ln(10/6) = 0.511; the
    // stop comes within one step (strain 0.005).
    let strain: f64 = msg
        .split("Hencky strain ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .expect("message names the strain");
    let expect = (10.0f64 / 6.0).ln();
    assert!(
        strain >= expect - 1e-4 && strain < expect + 0.0051,
        "strain {strain}"
    );
}

#[test]
fn mixed_gradients_run_in_2d_and_3d() {
    // Shear plus a little extension, within the strain the cell allows.
    let t2 = shear(
        2,
        "[20, 20]",
        3.0,
        2.0,
        "gradient = [[0.1, 0.3], [-0.2, -0.1]]",
        "t_end = 3.0",
    );
    let r = run(&t2).unwrap();
    assert!((r.mean_kinetic_temperature - 1.0).abs() < 0.05);
    let t3 = shear(
        3,
        "[10, 10, 10]",
        3.0,
        2.0,
        "gradient = [[0.05, 0.2, 0.0], [0.0, -0.1, 0.1], [0.1, 0.0, 0.05]]",
        "t_end = 3.0",
    );
    let r = run(&t3).unwrap();
    assert!((r.mean_kinetic_temperature - 1.0).abs() < 0.05);
    assert!(r.hencky_strain > 0.0);
}

/// The 2D friction is the a-term alone (b = 0 at zeta = 0, `sdpd::viscous`), a force along
/// the relative velocity whose raw virial is eta L, half a Newtonian fluid's N1 in extension.
/// The box reports the a-term's virial plus its transpose, so planar extension measures
/// dev(sigma):L / (2 S:S) = eta, as shear does (the raw virial gave 2.61 +- 0.03 here).
#[test]
fn planar_extension_of_the_2d_medium_measures_its_viscosity() {
    let eta = 5.0;
    let text = shear(
        2,
        "[30, 30]",
        4.0,
        eta,
        "gradient = [[-0.2, 0.0], [0.0, 0.2]]",
        "t_end = 5.0\nt_average_from = 1.0",
    );
    let (m, err) = viscosity(&text, 12);
    eprintln!("planar extension: {m:.4} +- {err:.4} against eta = {eta}");
    assert!(err < 0.01 * eta, "too noisy to judge: stderr {err}");
    // The kinetic and structural parts add 1-3% in shear.
    assert!((m / eta - 1.0).abs() < 0.05, "extension viscosity {m}");
}

/// Planar extension without end: the box turned by the Kraynik–Reinelt angle maps onto
/// itself every Hencky strain 0.9624, so the lattice-reduction remap carries it to Hencky
/// strain 4 (8 remaps), where the aligned box stops at 1.3 (its width 30 e^-eps falls
/// below 2 h = 8), and it still measures the medium's viscosity.
#[test]
fn a_kraynik_reinelt_box_extends_without_end_and_measures_the_viscosity() {
    let eta = 5.0;
    let flow = "gradient = [[-0.2, 0.0], [0.0, 0.2]]";
    let length = "t_end = 20.0\nt_average_from = 1.0";
    let aligned = shear(2, "[30, 30]", 4.0, eta, flow, length);
    let err = run(&aligned).expect_err("an aligned box cannot reach Hencky strain 4");
    assert!(
        err.to_string().contains("thinner than twice the cutoff"),
        "{err}"
    );
    let turned = aligned.replace(
        "cells = [30, 30]",
        "cells = [30, 30]\norientation = \"kraynik_reinelt\"",
    );
    let runs: Vec<ReplicaResult> = run_replicas(&turned, 4)
        .into_iter()
        .map(Result::unwrap)
        .collect();
    let remaps = runs[0].remaps;
    assert!(remaps >= 8, "{remaps} remaps");
    let (m, err) = mean_viscosity(&runs);
    eprintln!("Kraynik–Reinelt box to Hencky 4: {m:.4} +- {err:.4}, {remaps} remaps");
    assert!(err < 0.01 * eta, "too noisy to judge: stderr {err}");
    assert!((m / eta - 1.0).abs() < 0.05, "extension viscosity {m}");
}
