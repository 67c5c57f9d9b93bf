//! Scene `calibrate` through the binary: a "measured" curve made by the model itself at a
//! known (K_s, c_d) = (70, 3) — off the K_s grid, with another seed than the sweep (its 8
//! network realizations are independent of the sweep's 4), written in other units (G x 1000,
//! omega x 10, columns in another order) — is calibrated against the sweep K_s in
//! {25, 50, 100} x c_d in {2, 3, 4}: c_d comes out exactly and K_s within 10%; the fitted
//! exponents of G' = C K_s^a c_d^b; the same calibration.csv and calibration.json bits on 1
//! and 2 ranks; the calibrated tensile case loads and differs from its source in
//! micro.network k_s, c_d and phi_gel only.
//!
//! Quick sizes (a few minutes on 2 cores in all): 2D boxes of 20 x 20 = 400 particles
//! (phi_gel = 0.69, r_c = 1.8, capture 1.4, formed for 1 + 10 time units from the
//! thermalised fluid), eta = 5, kBT = 1, gamma0 = 0.1, frequencies 3, 10, 30 (the top one
//! above the floppy-mode relaxation rates K_s/eta = 5..20, so G' there is close to affine),
//! 8 measured cycles after 1 transient one, 20 spans per cycle, 4 realizations.

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The micro box, medium and SAOS settings shared by the "measurement" and the sweep.
const BASE: &str = r#"dim = 2
seed = 21
[box]
cells = [20, 20]
[sdpd]
h = 3.0
eta = 5.0
kbt = 1.0
c = 10.0
[micro]
model = "network"
[micro.network]
phi_gel = 0.69
c_d = 3
k_s = 50.0
r_c = 1.8
capture = 1.4
equilibration_time = 1.0
formation_time = 10.0
[saos]
gamma0 = 0.1
omegas = [3.0, 10.0, 30.0]
cycles = 8
transient_cycles = 1
spans_per_cycle = 20
[run]
replicas = 4
"#;

/// The hidden parameters of the "measured" sample.
const K_S: f64 = 70.0;
const C_D: usize = 3;
/// Its seed (the sweep's is 21).
const MEASURED_SEED: u64 = 99;
/// Measured units: G in model units x 1000, omega x 10.
const G_UNIT: f64 = 1000.0;
const OMEGA_UNIT: f64 = 10.0;

/// A tensile case (with a comment) to be written calibrated.
const TENSILE: &str = r#"# A network film to calibrate.
scene = "tensile"
dim = 2
seed = 5
[box]
cells = [20, 20]
[sdpd]
h = 3.0
eta = 5.0
kbt = 1.0
c = 10.0
[macro]
kernel = "wendland_c2"
eta = 0.1
c = 10.0
[tensile]
width = 1.0
length = 2.0
nx = 4
pull_speed = 0.25
final_strain = 0.05
[micro]
model = "network"
[micro.network]
phi_gel = 0.5
c_d = 2
k_s = 10.0
r_c = 1.8
capture = 1.4
equilibration_time = 1.0
formation_time = 10.0
[coupling]
t_coupling = 0.02
alpha = 0.1
realizations = 2
"#;

fn tmp() -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The measured CSV (written once): SAOS of the model at (K_S, C_D), converted to the
/// measured units, columns `g_loss,omega,g_storage,realizations`.
fn measured() -> &'static PathBuf {
    static M: OnceLock<PathBuf> = OnceLock::new();
    M.get_or_init(|| {
        let d = tmp();
        let case = d.join("measure.toml");
        std::fs::write(&case, format!("scene = \"saos\"\n{BASE}")).unwrap();
        let out = d.join("measure-out");
        let seed = format!("seed={MEASURED_SEED}");
        let k = format!("micro.network.k_s={K_S}");
        let c = format!("micro.network.c_d={C_D}");
        let sets = [
            "--set",
            &seed,
            "--set",
            &k,
            "--set",
            &c,
            "--set",
            "run.replicas=8",
        ];
        common::mpirun_ok(2, &case, &out, &sets);
        let text = std::fs::read_to_string(out.join("saos.csv")).unwrap();
        let mut csv =
            String::from("# SAOS of the model at K_s = 70, c_d = 3 (seed 99, 8 realizations)\n");
        csv.push_str("g_loss,omega,g_storage,realizations\n");
        for l in text.lines().skip(1) {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            eprintln!(
                "measured (model units): omega {} G' {:.4} G'' {:.4}",
                v[0], v[1], v[2]
            );
            csv.push_str(&format!(
                "{},{},{},{}\n",
                v[2] * G_UNIT,
                v[0] * OMEGA_UNIT,
                v[1] * G_UNIT,
                v[5]
            ));
        }
        let path = d.join("data").join("measured.csv");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, csv).unwrap();
        path
    })
}

/// The calibration case, in `tmp()`: the measured file and the tensile case are given
/// relative to it.
fn calibration_case() -> PathBuf {
    measured();
    let d = tmp();
    std::fs::write(d.join("tensile-in.toml"), TENSILE).unwrap();
    let case = d.join("calibrate.toml");
    std::fs::write(
        &case,
        format!(
            "scene = \"calibrate\"\n{BASE}[calibrate]\nmeasured = \"data/measured.csv\"\n\
             k_s = [25.0, 50.0, 100.0]\nc_d = [2, 3, 4]\ng_scale = {}\nomega_scale = {}\n\
             tensile_case = \"tensile-in.toml\"\n",
            1.0 / G_UNIT,
            1.0 / OMEGA_UNIT
        ),
    )
    .unwrap();
    case
}

/// The calibration on `ranks` ranks (run once each); its output directory.
fn calibration(ranks: usize) -> &'static PathBuf {
    static ONE: OnceLock<PathBuf> = OnceLock::new();
    static TWO: OnceLock<PathBuf> = OnceLock::new();
    let cell = if ranks == 1 { &ONE } else { &TWO };
    cell.get_or_init(|| {
        let case = calibration_case();
        let out = tmp().join(format!("calibrate-n{ranks}"));
        let t = std::time::Instant::now();
        common::mpirun_ok(ranks, &case, &out, &[]);
        eprintln!(
            "calibration on {ranks} rank(s): {:.1} s",
            t.elapsed().as_secs_f64()
        );
        out
    })
}

/// A JSON array of numbers as a Vec.
fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn calibration_recovers_the_hidden_parameters() {
    let out = calibration(2);
    let j = json(&out.join("calibration.json"));
    for c in j["candidates"].as_array().unwrap() {
        eprintln!(
            "c_d {}: K_s {:.3} (in sweep {}), slope {:.4}, G''/G' {:.3?}, score {:.4}",
            c["c_d"],
            c["k_s"].as_f64().unwrap(),
            c["k_s_in_sweep"],
            c["slope"].as_f64().unwrap(),
            floats(&c["ratio"]),
            c["score"].as_f64().unwrap()
        );
    }
    let t = &j["measured"]["target"];
    eprintln!(
        "measured: omega_scale {}, G'(top) {:.4}, slope {:.4}, G''/G' {:.3?}",
        t["omega_scale"],
        t["g_storage_top"].as_f64().unwrap(),
        t["slope"].as_f64().unwrap(),
        floats(&t["ratio"])
    );
    let k_s = j["chosen"]["k_s"].as_f64().unwrap();
    let c_d = j["chosen"]["c_d"].as_u64().unwrap() as usize;
    let best = &j["candidates"].as_array().unwrap()[1];
    eprintln!(
        "recovered K_s = {k_s:.3} ({:+.1}% from {K_S}; the sweep's own G' gives {}), c_d = \
         {c_d} (hidden {C_D})",
        100.0 * (k_s / K_S - 1.0),
        best["k_s_sweep"]
    );
    assert_eq!(c_d, C_D, "c_d");
    assert!((k_s / K_S - 1.0).abs() <= 0.1, "K_s = {k_s}, hidden {K_S}");
    // The measured units were undone: the scaled top frequency is the SAOS one.
    assert!((t["omega_scale"].as_f64().unwrap() - 0.1).abs() < 1e-15);
    assert_eq!(t["omegas"].as_array().unwrap().len(), 3);
    // summary.json carries the same choice.
    let s = json(&out.join("summary.json"));
    assert_eq!(s["scene"], "calibrate");
    assert_eq!(s["final"]["k_s"], j["chosen"]["k_s"]);
    assert_eq!(s["final"]["c_d"], j["chosen"]["c_d"]);
}

#[test]
fn power_law_exponents_are_near_the_papers() {
    let j = json(&calibration(2).join("calibration.json"));
    let f = &j["fit"];
    let (a, b, c) = (
        f["a"].as_f64().unwrap(),
        f["b"].as_f64().unwrap(),
        f["c"].as_f64().unwrap(),
    );
    eprintln!(
        "G' = {c:.4} K_s^{a:.3} c_d^{b:.3} at omega {} (rms log residual {:.3}, R^2 {:.4}); \
         the paper: a ~ 1, b ~ 1.4",
        f["omega"],
        f["residual_rms_log"].as_f64().unwrap(),
        f["r2"].as_f64().unwrap()
    );
    for p in j["sweep"].as_array().unwrap() {
        eprintln!(
            "K_s {} c_d {}: G'(top) {:.4}, bonds per gel {:.3}, largest cluster {:.3}",
            p["k_s"],
            p["c_d"],
            p["g_storage_top"].as_f64().unwrap(),
            p["mean_bonds_per_gel"].as_f64().unwrap(),
            p["largest_cluster_fraction"].as_f64().unwrap()
        );
    }
    assert!((0.7..=1.3).contains(&a), "a = {a}");
    assert!(b > 0.0, "b = {b}");
    assert_eq!(f["points"], 9);
}

#[test]
fn calibration_is_the_same_on_1_and_2_ranks() {
    let (one, two) = (calibration(1), calibration(2));
    for f in [
        "calibration.csv",
        "calibration.json",
        "calibrated-tensile.toml",
    ] {
        let (a, b) = (
            std::fs::read(one.join(f)).unwrap(),
            std::fs::read(two.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs between 1 and 2 ranks");
    }
    let text = std::fs::read_to_string(one.join("calibration.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("k_s,c_d,omega,g_storage,g_loss,g_storage_err,g_loss_err")
    );
    assert_eq!(lines.count(), 9 * 3, "every sweep point at every frequency");
}

#[test]
fn calibrated_tensile_case_loads_with_only_the_network_replaced() {
    let out = calibration(2);
    let j = json(&out.join("calibration.json"));
    let path = out.join("calibrated-tensile.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("# A network film to calibrate."),
        "comments kept:\n{text}"
    );
    let (cal, _) = lhmm::io::load_case(&path, &[]).expect("calibrated-tensile.toml loads");
    let (src, _) = lhmm::io::load_case(&tmp().join("tensile-in.toml"), &[]).unwrap();
    let n = cal.micro.as_ref().unwrap().network.as_ref().unwrap();
    assert_eq!(n.k_s, j["chosen"]["k_s"].as_f64().unwrap());
    assert_eq!(n.c_d as u64, j["chosen"]["c_d"].as_u64().unwrap());
    assert_eq!(n.phi_gel, 0.69);
    let mut expected = src;
    {
        let m = expected.micro.as_mut().unwrap().network.as_mut().unwrap();
        m.k_s = n.k_s;
        m.c_d = n.c_d;
        m.phi_gel = n.phi_gel;
    }
    assert_eq!(
        cal, expected,
        "only micro.network k_s, c_d, phi_gel may change"
    );
}
