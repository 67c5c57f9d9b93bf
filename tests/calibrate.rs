//! Scene `calibrate` through the binary, against curves of our own making:
//!
//! - a "measured" curve made by the model itself at a hidden (K_s, c_d) = (70, 3) — off the
//!   K_s grid, with another seed than the sweep (8 realizations independent of the sweep's
//!   4) — on frequencies inside the simulated window, written in hidden units (omega x 37,
//!   G x 2.4e4, columns in another order), neither scale given to the calibration: c_d comes
//!   out exactly and both scales within 15%, while K_s, nearly degenerate with the two
//!   scales (docs/loss-tangent.md, the scaling check), is reported with its range and a
//!   warning; with both scales known c_d comes out; a sweep point's own curve in hidden
//!   units is recovered exactly (K_s, c_d and both scales);
//! - the same calibration bits on 1 and 2 ranks, and again from its own
//!   `calibration-realizations.csv` (`calibrate.sweep_from`);
//! - the calibrated tensile case: the network, eta'_p measured on it, units.time and
//!   units.stress = 1/(alpha g_scale), the stale header replaced, nothing else changed;
//! - a realistic acrylic-PSA-like curve (G' > G'' over most of the window, in Pa and rad/s)
//!   calibrated with its reported error and per-point residuals, and curves the model
//!   cannot represent (a Newtonian liquid, a glassy solid at 1e9 Pa) ending with warnings
//!   that say why.
//!
//! Quick sizes: 2D boxes of 20 x 20 = 400 particles (phi_gel = 0.69, r_c = 1.8, capture
//! 1.4, formed for 1 + 10 time units from the thermalised fluid), eta = 5, kBT = 1, gamma0 =
//! 0.1, 5 frequencies from 3 to 27, 8 measured cycles after 1 transient one, 20 spans per
//! cycle, 4 realizations; K_s in {25, 50, 100} x c_d in {2, 3, 4}.

mod common;

use lhmm::scene::calibrate::{self, Measured, MAX_ERROR};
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
omegas = [3.0, 5.2, 9.0, 15.6, 27.0]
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
/// Its frequencies (model units), inside the sweep's window 3 .. 27.
const MEASURED_OMEGAS: &str = "[4.0, 7.0, 12.0, 20.0]";
/// Hidden units: measured omega = 37 x model omega, measured G = 2.4e4 x model G.
const OMEGA_UNIT: f64 = 37.0;
const G_UNIT: f64 = 2.4e4;

/// A tensile case (with a header comment and a comment kept) to be written calibrated;
/// its eta_p_micro = 1.0 is stale (not measured for any network).
const TENSILE: &str = r#"# A network film to calibrate: this header describes the old network.
scene = "tensile"
dim = 2
seed = 5
[box]
cells = [20, 20]
orientation = "kraynik_reinelt"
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
# beta sets alpha through eta_p_micro.
beta = 0.5
eta_p_micro = 1.0
realizations = 2
[units]
length = 0.005
"#;

fn tmp() -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The measured CSV (written once): SAOS of the model at (K_S, C_D), converted to the
/// hidden units, columns `g_loss,omega,g_storage,realizations`.
fn measured() -> &'static PathBuf {
    static M: OnceLock<PathBuf> = OnceLock::new();
    M.get_or_init(|| {
        let d = tmp();
        let case = d.join("measure.toml");
        let base = BASE.replace(
            "omegas = [3.0, 5.2, 9.0, 15.6, 27.0]",
            &format!("omegas = {MEASURED_OMEGAS}"),
        );
        std::fs::write(&case, format!("scene = \"saos\"\n{base}")).unwrap();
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
        csv.push_str("g_loss_pa,omega_rad_s,g_storage_pa,realizations\n");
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

/// The calibration case text, with `extra` lines added to [calibrate]; the measured file
/// and the tensile case are given relative to it.
fn calibration_text(extra: &str) -> String {
    measured();
    // Tests run in parallel and each writes this file before its calibration while another may
    // be reading it (calibrated_tensile_case_is_consistent): written whole by a rename, never
    // seen truncated.
    let part = tmp().join(format!("tensile-in.toml.{:?}", std::thread::current().id()));
    std::fs::write(&part, TENSILE).unwrap();
    std::fs::rename(&part, tmp().join("tensile-in.toml")).unwrap();
    format!(
        "scene = \"calibrate\"\n{BASE}[calibrate]\nmeasured = \"data/measured.csv\"\n\
         k_s = [25.0, 50.0, 100.0]\nc_d = [2, 3, 4]\ntensile_case = \"tensile-in.toml\"\n{extra}"
    )
}

fn write_case(name: &str, text: &str) -> PathBuf {
    let case = tmp().join(name);
    std::fs::write(&case, text).unwrap();
    case
}

/// The calibration on `ranks` ranks (run once each); its output directory.
fn calibration(ranks: usize) -> &'static PathBuf {
    static ONE: OnceLock<PathBuf> = OnceLock::new();
    static TWO: OnceLock<PathBuf> = OnceLock::new();
    let cell = if ranks == 1 { &ONE } else { &TWO };
    cell.get_or_init(|| {
        let case = write_case("calibrate.toml", &calibration_text(""));
        let out = tmp().join(format!("calibrate-n{ranks}"));
        common::mpirun_ok(ranks, &case, &out, &[]);
        out
    })
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The calibration spec of `text` (a case loaded from the temporary directory).
fn spec_of(text: &str) -> lhmm::io::case::CalibrateSpec {
    let case = write_case("spec.toml", text);
    let (c, _) = lhmm::io::load_case(&case, &[]).unwrap();
    c.calibrate.unwrap()
}

#[test]
fn hidden_scales_and_network_are_recovered() {
    let out = calibration(2);
    let j = json(&out.join("calibration.json"));
    for fam in j["families"].as_array().unwrap() {
        eprintln!(
            "c_d {}: K_s {:.3}, s_omega {:.4e}, s_G {:.4e}, error {:.4}",
            fam["c_d"],
            f(&fam["k_s"]),
            f(&fam["omega_scale"]),
            f(&fam["g_scale"]),
            f(&fam["error"])
        );
    }
    let ch = &j["chosen"];
    let (k_s, so, sg) = (f(&ch["k_s"]), f(&ch["omega_scale"]), f(&ch["g_scale"]));
    let range = [f(&ch["k_s_range"][0]), f(&ch["k_s_range"][1])];
    eprintln!(
        "recovered K_s = {k_s:.3} (hidden {K_S}; range {range:.3?}, jackknife {:.3}), s_omega \
         {so:.4e} (hidden {:.4e}), s_G {sg:.4e} (hidden {:.4e}); warnings {}",
        f(&ch["k_s_rel_err"]),
        1.0 / OMEGA_UNIT,
        1.0 / G_UNIT,
        j["warnings"]
    );
    assert_eq!(ch["c_d"].as_u64().unwrap() as usize, C_D, "c_d");
    assert!(
        f(&ch["error"]) < MAX_ERROR,
        "a model-made curve fits: {}",
        ch["error"]
    );
    assert_eq!(
        f(&ch["covered"]),
        4.0,
        "every measured point inside the window"
    );
    for (name, got, hidden) in [("s_omega", so, 1.0 / OMEGA_UNIT), ("s_G", sg, 1.0 / G_UNIT)] {
        eprintln!(
            "{name}: {got:.4e} against {hidden:.4e} ({:+.1}%)",
            100.0 * (got / hidden - 1.0)
        );
        assert!(
            (got / hidden - 1.0).abs() < 0.15,
            "{name} = {got}, hidden {hidden}"
        );
    }
    // K_s is nearly degenerate with the two scales (docs/loss-tangent.md): what the
    // calibration must do is say so. The hidden K_s lies in the reported range, or the range
    // ends at an edge of the sweep, which is said too.
    let warned = |needle: &str| {
        j["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains(needle))
    };
    let edge = |x: f64| (x / 25.0 - 1.0).abs() < 1e-9 || (x / 100.0 - 1.0).abs() < 1e-9;
    let at_edge = edge(k_s);
    assert_eq!(at_edge, warned("lies at the"), "edge warning");
    // A range that runs into an edge of the sweep is open there: the scales trade off
    // against K_s beyond it, and the warning says K_s is poorly determined.
    let open = edge(range[0]) || edge(range[1]);
    assert!(
        (range[0] <= K_S && K_S <= range[1]) || at_edge || (open && warned("poorly determined")),
        "hidden K_s {K_S} outside {range:?}"
    );
    let wide = range[0] < 0.9 * k_s || range[1] > 1.1 * k_s;
    assert_eq!(
        wide,
        warned("K_s is poorly determined"),
        "range {range:?} around {k_s}"
    );
    // summary.json carries the same choice.
    let s = json(&out.join("summary.json"));
    assert_eq!(s["scene"], "calibrate");
    assert_eq!(s["final"]["k_s"], ch["k_s"]);
    assert_eq!(s["final"]["c_d"], ch["c_d"]);
}

#[test]
fn known_scales_and_the_sweeps_own_curve() {
    let out = calibration(2);
    let refit = |extra: &str, m: &Measured| {
        let spec = spec_of(&calibration_text(extra));
        let r = calibrate::refit(&out.join("calibration.csv"), &spec, m).unwrap();
        let s = r.solutions[r.chosen].clone().unwrap();
        (r.families[r.chosen].c_d, s)
    };
    // The hidden curve with both scales given: only the network is fitted.
    let m = Measured::read(measured()).unwrap();
    let given = format!(
        "g_scale = {}\nomega_scale = {}\n",
        1.0 / G_UNIT,
        1.0 / OMEGA_UNIT
    );
    let (c_d, s) = refit(&given, &m);
    eprintln!(
        "both scales given: c_d {c_d}, K_s {:.3} (hidden {K_S}), error {:.4}",
        s.best.ln_k.exp(),
        s.best.error
    );
    assert_eq!(c_d, C_D);
    assert!(s.best.error < MAX_ERROR);
    assert_eq!(
        s.best.ln_g_scale,
        (1.0 / G_UNIT).ln(),
        "the given scale is kept"
    );
    assert_eq!(
        s.best.ln_omega_scale,
        (1.0 / OMEGA_UNIT).ln(),
        "the given scale is kept"
    );
    // A sweep point's own curve (K_s 50, c_d 4) in hidden units, both scales free: the fit
    // is exact there (error 0 at the grid point), and found.
    let text = std::fs::read_to_string(out.join("calibration.csv")).unwrap();
    let rows: Vec<(f64, f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .filter(|v| v[0] == 50.0 && v[1] == 4.0)
        .map(|v| (v[2] * OMEGA_UNIT, v[3] * G_UNIT, v[4] * G_UNIT))
        .collect();
    assert_eq!(rows.len(), 5);
    let own = Measured::read(&write_curve("own.csv", &rows)).unwrap();
    let (c_d, s) = refit("", &own);
    let (k_s, so, sg) = (
        s.best.ln_k.exp(),
        s.best.ln_omega_scale.exp(),
        s.best.ln_g_scale.exp(),
    );
    eprintln!(
        "own curve: c_d {c_d}, K_s {k_s}, s_omega x 37 {}, s_G x 2.4e4 {}, error {:.2e}",
        so * OMEGA_UNIT,
        sg * G_UNIT,
        s.best.error
    );
    assert_eq!(c_d, 4);
    assert!(s.best.error < 1e-9, "error {}", s.best.error);
    assert!((k_s / 50.0 - 1.0).abs() < 1e-9, "K_s {k_s}");
    assert!((so * OMEGA_UNIT - 1.0).abs() < 1e-9 && (sg * G_UNIT - 1.0).abs() < 1e-9);
}

#[test]
fn calibration_is_the_same_on_1_and_2_ranks_and_from_its_own_realizations() {
    let (one, two) = (calibration(1), calibration(2));
    let files = [
        "calibration.csv",
        "calibration-realizations.csv",
        "calibration.json",
        "calibrated-tensile.toml",
    ];
    for name in files {
        let (a, b) = (
            std::fs::read(one.join(name)).unwrap(),
            std::fs::read(two.join(name)).unwrap(),
        );
        assert!(a == b, "{name} differs between 1 and 2 ranks");
    }
    let text = std::fs::read_to_string(one.join("calibration.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("k_s,c_d,omega,g_storage,g_loss,g_storage_err,g_loss_err,phi_gel,eta")
    );
    assert_eq!(lines.count(), 9 * 5, "every sweep point at every frequency");
    // The same fit from the written realizations, without simulating the sweep.
    let from = two.join("calibration-realizations.csv");
    let case = write_case(
        "calibrate-from.toml",
        &calibration_text(&format!("sweep_from = \"{}\"\n", from.display())),
    );
    let out = tmp().join("calibrate-from");
    common::mpirun_ok(2, &case, &out, &[]);
    let (a, b) = (
        json(&two.join("calibration.json")),
        json(&out.join("calibration.json")),
    );
    assert_eq!(a["chosen"], b["chosen"]);
    assert_eq!(a["points"], b["points"]);
    assert_eq!(a["jackknife"], b["jackknife"]);
}

#[test]
fn calibrated_tensile_case_is_consistent() {
    let out = calibration(2);
    let j = json(&out.join("calibration.json"));
    let ch = &j["chosen"];
    let path = out.join("calibrated-tensile.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        !text.contains("describes the old network"),
        "stale header replaced:\n{text}"
    );
    assert!(
        text.contains("# beta sets alpha through eta_p_micro."),
        "comments kept:\n{text}"
    );
    let (cal, _) = lhmm::io::load_case(&path, &[]).expect("calibrated-tensile.toml loads");
    let (src, _) = lhmm::io::load_case(&tmp().join("tensile-in.toml"), &[]).unwrap();
    let n = cal.micro.as_ref().unwrap().network.as_ref().unwrap();
    assert_eq!(n.k_s, f(&ch["k_s"]));
    assert_eq!(n.c_d as u64, ch["c_d"].as_u64().unwrap());
    assert_eq!(n.phi_gel, 0.69);
    let eta_p = cal.coupling.as_ref().unwrap().eta_p_micro.unwrap();
    assert_eq!(
        eta_p,
        f(&ch["eta_p_micro"]),
        "eta'_p measured on the calibrated network"
    );
    // The medium 5 and the network add up to several times the stale 1.0.
    assert!(eta_p > 5.0, "eta'_p = {eta_p}");
    let u = cal.units.unwrap();
    assert_eq!(u.length, Some(0.005), "the case's length unit kept");
    assert_eq!(
        u.time,
        Some(f(&ch["omega_scale"])),
        "one model time unit = s_omega seconds"
    );
    // alpha = beta eta / ((1 - beta) eta'_p) with beta = 0.5, macro eta = 0.1.
    let alpha = 0.5 * 0.1 / (0.5 * eta_p);
    let stress = 1.0 / (alpha * f(&ch["g_scale"]));
    assert!(
        (u.stress.unwrap() / stress - 1.0).abs() < 1e-12,
        "{:?} against {stress}",
        u.stress
    );
    let mut expected = src;
    {
        let m = expected.micro.as_mut().unwrap().network.as_mut().unwrap();
        m.k_s = n.k_s;
        m.c_d = n.c_d;
        m.phi_gel = n.phi_gel;
    }
    expected.coupling.as_mut().unwrap().eta_p_micro = Some(eta_p);
    let recorded = cal.coupling.as_ref().unwrap().eta_p_micro_for.clone();
    assert_eq!(
        recorded,
        cal.network_fingerprint(),
        "eta_p_micro recorded for this network"
    );
    expected.coupling.as_mut().unwrap().eta_p_micro_for = recorded;
    expected.units = cal.units;
    assert_eq!(
        cal, expected,
        "only the network, eta_p_micro and the units may change"
    );
}

/// A measured CSV from (omega, G', G'') rows.
fn write_curve(name: &str, rows: &[(f64, f64, f64)]) -> PathBuf {
    let path = tmp().join(name);
    let mut text = String::from("omega_rad_s,g_storage_pa,g_loss_pa\n");
    for (w, s, l) in rows {
        text.push_str(&format!("{w},{s},{l}\n"));
    }
    std::fs::write(&path, text).unwrap();
    path
}

/// A crosslinked acrylic PSA's master curve shape (our own, not a measurement): a plateau
/// of 3e4 Pa with a broad relaxation (a power-law spectrum of 12 Maxwell modes, times
/// 1e-3 .. 1e2 s), 9 frequencies 0.1 .. 100 rad/s: G' from about 1.5e4 to 1e5 Pa, G''/G'
/// about 0.3 .. 0.8.
fn acrylic() -> Vec<(f64, f64, f64)> {
    let modes: Vec<(f64, f64)> = (0..12)
        .map(|k| {
            let tau = 1e-3 * 10f64.powf(k as f64 * 5.0 / 11.0);
            (4e4 * tau.powf(-0.35) / 6.0, tau)
        })
        .collect();
    (0..9)
        .map(|i| {
            let w = 0.1 * 10f64.powf(i as f64 * 3.0 / 8.0);
            let (mut gs, mut gl) = (1.2e4, 0.0);
            for (g, t) in &modes {
                let x = w * t;
                gs += g * x * x / (1.0 + x * x);
                gl += g * x / (1.0 + x * x);
            }
            (w, gs, gl)
        })
        .collect()
}

#[test]
fn a_realistic_psa_curve_calibrates_with_its_reported_error() {
    let two = calibration(2);
    let rows = acrylic();
    for (w, s, l) in &rows {
        eprintln!(
            "acrylic: omega {w:.3} rad/s, G' {s:.4e} Pa, G'' {l:.4e} Pa, G''/G' {:.3}",
            l / s
        );
    }
    let path = write_curve("acrylic.csv", &rows);
    let from = two.join("calibration-realizations.csv");
    let text = calibration_text(&format!("sweep_from = \"{}\"\n", from.display()))
        .replace("data/measured.csv", &path.display().to_string());
    let case = write_case("calibrate-acrylic.toml", &text);
    let out = tmp().join("calibrate-acrylic");
    common::mpirun_ok(2, &case, &out, &[]);
    let j = json(&out.join("calibration.json"));
    let ch = &j["chosen"];
    eprintln!("acrylic: chosen {ch}\nwarnings {}", j["warnings"]);
    // The reported error is the rms of the reported residuals of the points inside.
    let pts = j["points"].as_array().unwrap();
    let inside: Vec<&serde_json::Value> = pts.iter().filter(|p| p["inside"] == true).collect();
    let ss: f64 = inside
        .iter()
        .map(|p| f(&p["residual_storage"]).powi(2) + f(&p["residual_loss"]).powi(2))
        .sum();
    let e = (ss / (2 * inside.len()) as f64).sqrt();
    assert!(
        (e / f(&ch["error"]) - 1.0).abs() < 1e-12,
        "{e} against {}",
        ch["error"]
    );
    assert_eq!(inside.len() as f64, f(&ch["covered"]));
    // The 3 measured decades do not fit into the 0.95 simulated ones: the points left out
    // are named, with the window that would cover them.
    let w = j["warnings"].as_array().unwrap();
    assert!(inside.len() < 9);
    assert!(
        w.iter().any(|x| x
            .as_str()
            .unwrap()
            .contains("fall outside the simulated window")),
        "{w:?}"
    );
    let poor = f(&ch["error"]) > MAX_ERROR;
    assert_eq!(
        poor,
        w.iter().any(|x| x.as_str().unwrap().contains("exceeds")),
        "{w:?}"
    );
    // The fitted moduli in Pa, per point: the model's over s_G.
    for p in &inside {
        let r = (f(&p["g_storage_fit"]) / f(&p["g_storage"])).ln();
        assert!((r - f(&p["residual_storage"])).abs() < 1e-9);
    }
    // A consistent tensile case: it loads, with its units.
    let (cal, _) = lhmm::io::load_case(&out.join("calibrated-tensile.toml"), &[]).unwrap();
    assert_eq!(cal.units.unwrap().time, Some(f(&ch["omega_scale"])));
    assert_eq!(
        cal.coupling.unwrap().eta_p_micro,
        Some(f(&ch["eta_p_micro"]))
    );
}

#[test]
fn curves_the_model_cannot_represent_end_with_a_warning_that_says_why() {
    let two = calibration(2);
    let spec = spec_of(&calibration_text(""));
    let ws: Vec<f64> = (0..6).map(|i| 10f64.powf(i as f64 * 0.2)).collect();
    // A Newtonian liquid of 1 Pa s (G'' = eta omega, G' a trace of elasticity) and a
    // glassy solid at 1e9 Pa (G''/G' = 0.01).
    let liquid: Vec<(f64, f64, f64)> = ws.iter().map(|&w| (w, 1e-3 * w * w, w)).collect();
    let glass: Vec<(f64, f64, f64)> = ws.iter().map(|&w| (w, 1e9, 1e7)).collect();
    for (name, rows, side) in [
        ("liquid.csv", liquid, "more elastic"),
        ("glass.csv", glass, "more viscous"),
    ] {
        let m = Measured::read(&write_curve(name, &rows)).unwrap();
        let r = calibrate::refit(&two.join("calibration.csv"), &spec, &m).unwrap();
        let s = r.solutions[r.chosen].as_ref().unwrap();
        eprintln!(
            "{name}: error {:.3}, warnings {:?}",
            s.best.error, r.warnings
        );
        assert!(s.best.error > MAX_ERROR, "{name}: error {}", s.best.error);
        let w = r
            .warnings
            .iter()
            .find(|w| w.contains("exceeds"))
            .expect("a poor-fit warning");
        assert!(
            w.contains(side) && w.contains("G''/G' spans"),
            "{name}: {w}"
        );
    }
}
