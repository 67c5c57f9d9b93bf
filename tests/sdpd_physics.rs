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

fn run(text: &str) -> Result<ReplicaResult, Error> {
    let case = case_from_str(text, "test case").expect("valid test case");
    let out = out_dir();
    let r = match case.dim {
        2 => run_replica::<2>(&case, 0, 0, &out),
        _ => run_replica::<3>(&case, 0, 0, &out),
    };
    std::fs::remove_dir_all(&out).ok();
    r
}

fn equilibrium(dim: usize, cells: &str, kernel: &str, t_end: f64) -> String {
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
t_end = {t_end}
t_average_from = 2.0
[output]
thermo_every = 1000
"#
    )
}

#[test]
fn equipartition_2d_and_3d_both_kernels_at_the_chosen_dt() {
    for kernel in ["lucy", "wendland_c2"] {
        for (dim, cells, t_end) in [(2, "[40, 40]", 60.0), (3, "[12, 12, 12]", 30.0)] {
            let r = run(&equilibrium(dim, cells, kernel, t_end)).unwrap();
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
    let text = equilibrium(3, "[10, 10, 10]", "lucy", 1.0).replace("t_end = 1.0", "steps = 1000");
    let r = run(&text).unwrap();
    eprintln!("momentum drift over 1000 steps: {:.3e}", r.momentum_drift);
    assert!(r.momentum_drift < 1e-12, "drift {}", r.momentum_drift);
    // Same in 2D under shear (the noise and the SLLOD terms conserve it too).
    let text = shear(2, "[20, 20]", 3.0, 1.0, 0.2, 1.0).replace("t_end = 1", "steps = 1000");
    let r = run(&text).unwrap();
    assert!(
        r.momentum_drift < 1e-12,
        "drift under shear {}",
        r.momentum_drift
    );
}

fn shear(dim: usize, cells: &str, h: f64, eta: f64, rate: f64, t_end: f64) -> String {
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
shear_rate = {rate}
[time]
t_end = {t_end}
t_average_from = 5.0
[output]
thermo_every = 1000
stress_every = 20
"#
    )
}

#[test]
fn shear_viscosity_matches_input_in_2d_and_3d() {
    let cases = [
        (2, "[30, 30]", 4.0, 5.0, 0.2, 100.0),
        (2, "[30, 30]", 4.0, 10.0, 0.2, 100.0),
        (3, "[12, 12, 12]", 3.0, 5.0, 0.2, 40.0),
        (3, "[12, 12, 12]", 3.0, 10.0, 0.2, 40.0),
    ];
    for (dim, cells, h, eta, rate, t_end) in cases {
        let r = run(&shear(dim, cells, h, eta, rate, t_end)).unwrap();
        let rel = r.viscosity / eta - 1.0;
        eprintln!(
            "D={dim} eta={eta}: measured {:.4} +- {:.4} ({:+.2}%), remaps {}",
            r.viscosity,
            r.viscosity_stderr,
            100.0 * rel,
            r.remaps
        );
        assert!(r.viscosity_stderr < 0.01 * eta, "too noisy to judge");
        assert!(
            rel.abs() < 0.03,
            "D={dim} eta={eta}: viscosity {}",
            r.viscosity
        );
    }
}

#[test]
fn steady_shear_runs_to_strain_50_with_remaps() {
    let text = shear(2, "[8, 8]", 3.0, 1.0, 1.0, 50.0);
    let r = run(&text).unwrap();
    // The tilt passes half a box length at strains 0.5, 1.5, ..., 49.5.
    assert_eq!(r.remaps, 50);
    assert!((r.mean_kinetic_temperature - 1.0).abs() < 0.1);
}

#[test]
fn sustained_planar_extension_stops_with_a_clear_error() {
    let text = shear(2, "[10, 10]", 3.0, 1.0, 0.0, 10.0)
        .replace("shear_rate = 0", "gradient = [[0.5, 0.0], [0.0, -0.5]]");
    let err = run(&text).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, Error::Numerics(_)));
    assert!(msg.contains("thinner than twice the cutoff"), "{msg}");
    // The width 10 exp(-0.5 t) reaches 2 h = 6 at Hencky strain ln(10/6) = 0.511.
    let strain: f64 = msg
        .split("Hencky strain ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .expect("message names the strain");
    assert!(
        (strain - (10.0f64 / 6.0).ln()).abs() < 0.01,
        "strain {strain}"
    );
}

#[test]
fn mixed_gradients_run_in_2d_and_3d() {
    // Shear plus a little extension, within the strain the cell allows.
    let t2 = shear(2, "[20, 20]", 3.0, 2.0, 0.0, 3.0)
        .replace("shear_rate = 0", "gradient = [[0.1, 0.3], [-0.2, -0.1]]");
    let r = run(&t2).unwrap();
    assert!((r.mean_kinetic_temperature - 1.0).abs() < 0.05);
    let t3 = shear(3, "[10, 10, 10]", 3.0, 2.0, 0.0, 3.0).replace(
        "shear_rate = 0",
        "gradient = [[0.05, 0.2, 0.0], [0.0, -0.1, 0.1], [0.1, 0.0, 0.05]]",
    );
    let r = run(&t3).unwrap();
    assert!((r.mean_kinetic_temperature - 1.0).abs() < 0.05);
    assert!(r.hencky_strain > 0.0);
}
