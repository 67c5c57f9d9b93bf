//! Stability at the extremes (issue 8, quick part): each parameter driven to its edge must
//! either run stably with the automatic time step (finite outputs, bounded kinetic
//! temperature and momentum) or stop with the right exit code and a message naming the
//! limit and the key to change. Every CSV, JSON and HDF5 file a run wrote is scanned for
//! NaN/inf, stopped runs included. The long cases (strain 1000, K_s sweeps) are
//! `scripts/extremes`, whose table is `docs/extremes.md`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The calibrated AD1 bond strength (cases/psa/ad1-tensile.toml).
const K_S: f64 = 55.87;

/// A 64-particle gel/sol network sheared at 0.1 for t = 2 (about 0.1 s).
const NETWORK_SHEAR: &str = r#"scene = "shear"
dim = 2
seed = 3
[box]
cells = [8, 8]
[sdpd]
h = 3.0
eta = 1.0
kbt = 1.0
c = 10.0
[micro]
model = "network"
[micro.network]
phi_gel = 0.69
c_d = 3
k_s = 55.87
r_c = 1.8
equilibration_time = 0.5
formation_time = 2.0
[flow]
shear_rate = 0.1
[time]
t_end = 2.0
"#;

/// The plain 64-particle SDPD box sheared at rate 1 (writes thermo.csv).
const FLUID_SHEAR: &str = r#"scene = "shear"
dim = 2
seed = 5
[box]
cells = [8, 8]
[sdpd]
h = 3.0
[flow]
shear_rate = 1.0
[time]
t_end = 10.0
[output]
thermo_every = 100
stress_every = 100
"#;

/// Highest kinetic temperature [kBT] of a stable network box (viscous heating of a
/// 49-particle box at rate 1 reaches 2.2).
const T_MAX: f64 = 2.5;

/// What a run did.
struct Run {
    code: Option<i32>,
    log: String,
    out: PathBuf,
}

/// Run `case` (TOML text) as one rank with `--set` overrides into a fresh directory named
/// `name`, then scan everything it wrote for non-finite numbers.
fn run(name: &str, case: &str, sets: &[&str]) -> Run {
    let dir = std::env::temp_dir().join(format!("lhmm-extremes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, case).expect("write case");
    let out = dir.join(name);
    let _ = std::fs::remove_dir_all(&out);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg(&path)
        .arg("--out")
        .arg(&out);
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    let clock = Instant::now();
    let o = cmd
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("cannot start lhmm-mpi");
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    eprintln!(
        "{name} {sets:?}: exit {:?} in {:.2} s",
        o.status.code(),
        clock.elapsed().as_secs_f64()
    );
    assert!(
        !log.contains("panicked"),
        "{name}: the program panicked\n{log}"
    );
    if out.exists() {
        assert_finite_outputs(&out);
    }
    Run {
        code: o.status.code(),
        log,
        out,
    }
}

/// Assert the run finished (exit 0).
fn assert_ok(r: &Run) {
    assert_eq!(
        r.code,
        Some(0),
        "{}: expected success\n{}",
        r.out.display(),
        r.log
    );
}

/// Assert the run stopped with `code` and its log names every one of `needles`.
fn assert_stopped(r: &Run, code: i32, needles: &[&str]) {
    assert_eq!(
        r.code,
        Some(code),
        "{}: expected exit {code}\n{}",
        r.out.display(),
        r.log
    );
    for n in needles {
        assert!(
            r.log.contains(n),
            "{}: log lacks `{n}`\n{}",
            r.out.display(),
            r.log
        );
    }
}

/// Assert the log says which limit bound the automatic time step.
fn assert_binding(r: &Run, limit: &str) {
    let line = r
        .log
        .lines()
        .find(|l| l.starts_with("binding limit"))
        .unwrap_or_else(|| panic!("no `binding limit` line\n{}", r.log));
    assert!(line.contains(limit), "expected the {limit} limit: {line}");
}

/// Every number in every CSV, JSON and HDF5 file under `dir` is finite (JSON: no null,
/// which is how NaN would travel).
fn assert_finite_outputs(dir: &Path) {
    for entry in std::fs::read_dir(dir).expect("read output dir") {
        let path = entry.expect("dir entry").path();
        let name = path.display().to_string();
        match path.extension().and_then(|e| e.to_str()) {
            _ if path.is_dir() => assert_finite_outputs(&path),
            Some("csv") => {
                let text = std::fs::read_to_string(&path).expect("read csv");
                for (n, line) in text.lines().enumerate().skip(1) {
                    for field in line.split(',') {
                        let bad = field.parse::<f64>().is_ok_and(|x| !x.is_finite())
                            || ["nan", "inf"]
                                .iter()
                                .any(|w| field.to_lowercase().contains(w));
                        assert!(!bad, "{name} line {}: `{field}`", n + 1);
                    }
                }
            }
            Some("json") => {
                let text = std::fs::read_to_string(&path).expect("read json");
                let v: serde_json::Value = serde_json::from_str(&text)
                    .unwrap_or_else(|e| panic!("{name} is not JSON ({e})"));
                assert_no_null(&v, &name);
            }
            Some("h5") => assert_finite_h5(&hdf5::File::open(&path).expect("open h5"), &name),
            _ => {}
        }
    }
}

/// Keys whose null means "absent" by design (an `Option`), not NaN.
const OPTIONAL_KEYS: [&str; 6] = [
    "coupling",
    "failure_strain",
    "restart_read_seconds",
    "resolution_limited_from_strain",
    "particle_steps",
    "particle_steps_per_second",
];

fn assert_no_null(v: &serde_json::Value, name: &str) {
    match v {
        serde_json::Value::Null => panic!("{name}: a null (NaN) value"),
        serde_json::Value::Array(a) => a.iter().for_each(|x| assert_no_null(x, name)),
        serde_json::Value::Object(o) => o
            .iter()
            .filter(|(k, x)| !(x.is_null() && OPTIONAL_KEYS.contains(&k.as_str())))
            .for_each(|(k, x)| assert_no_null(x, &format!("{name}: {k}"))),
        _ => {}
    }
}

/// Every float dataset and attribute in `g` and its subgroups is finite.
fn assert_finite_h5(g: &hdf5::Group, name: &str) {
    let floats = |v: Vec<f64>, what: &str| {
        assert!(
            v.iter().all(|x| x.is_finite()),
            "{name}: {what} is not finite"
        );
    };
    for a in g.attr_names().unwrap_or_default() {
        if let Ok(v) = g.attr(&a).and_then(|a| a.read_raw::<f64>()) {
            floats(v, &a);
        }
    }
    for m in g.member_names().expect("h5 members") {
        if let Ok(sub) = g.group(&m) {
            assert_finite_h5(&sub, name);
        } else if let Ok(ds) = g.dataset(&m) {
            if ds.dtype().is_ok_and(|t| t.is::<f64>() || t.is::<f32>()) {
                floats(ds.read_raw::<f64>().expect("read dataset"), &m);
            }
        }
    }
}

/// Column `col` of a CSV file.
fn column(path: &Path, col: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|_| panic!("{}", path.display()));
    let mut lines = text.lines();
    let k = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == col))
        .unwrap_or_else(|| panic!("{} has no column {col}", path.display()));
    lines
        .map(|l| l.split(',').nth(k).expect("field").parse().expect("number"))
        .collect()
}

/// The network box stayed within (0.5 kBT, `t_max`) after formation (kBT = 1) and kept its
/// (zero) total momentum.
fn assert_network_bounded(r: &Run, t_max: f64) {
    let csv = r.out.join("stress.csv");
    let t = column(&csv, "kinetic_temperature");
    assert!(!t.is_empty(), "no rows in {}", csv.display());
    assert!(
        t.iter().all(|&x| (0.5..t_max).contains(&x)),
        "kinetic temperature out of [0.5, {t_max}] kBT: {t:?}"
    );
    let p = column(&csv, "momentum");
    assert!(p.iter().all(|&x| x < 1e-9), "momentum not conserved: {p:?}");
}

/// A number from summary.json under `final`.
fn summary(r: &Run, key: &str) -> f64 {
    let text = std::fs::read_to_string(r.out.join("summary.json")).expect("summary.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["final"][key]
        .as_f64()
        .unwrap_or_else(|| panic!("summary has no final.{key}"))
}

#[test]
fn stiff_bonds_run_at_ten_times_and_stop_by_name_at_ten_thousand_times() {
    let ks = |f: f64| format!("micro.network.k_s={}", f * K_S);
    for f in [1.0, 10.0] {
        let r = run(&format!("ks-{f}"), NETWORK_SHEAR, &[&ks(f)]);
        assert_ok(&r);
        assert_binding(&r, "bond");
        assert_network_bounded(&r, T_MAX);
    }
    // Bonds captured well inside r0 store ~1e6 kBT and heat the box: a loud stop.
    let r = run("ks-1e4", NETWORK_SHEAR, &[&ks(1e4)]);
    assert_stopped(&r, 3, &["runaway heating", "micro.network.k_s", "kBT"]);
}

#[test]
fn crosslinking_degree_and_gel_fraction_at_their_ends() {
    for (name, set) in [
        ("cd-1", "micro.network.c_d=1"),
        ("cd-8", "micro.network.c_d=8"),
        ("phi-0", "micro.network.phi_gel=0.0"),
        ("phi-1", "micro.network.phi_gel=1.0"),
    ] {
        let r = run(name, NETWORK_SHEAR, &[set]);
        assert_ok(&r);
        assert_network_bounded(&r, T_MAX);
    }
}

#[test]
fn bonds_breaking_barely_above_r0_all_break_and_the_box_goes_on() {
    let r = run("rc-1.001", NETWORK_SHEAR, &["micro.network.r_c=1.001"]);
    assert_ok(&r);
    assert_network_bounded(&r, T_MAX);
    assert!(summary(&r, "broken_bond_fraction") > 0.9);
}

#[test]
fn tiny_and_huge_viscosity() {
    let r = run("eta-1e-4", NETWORK_SHEAR, &["sdpd.eta=1e-4"]);
    assert_ok(&r);
    assert_binding(&r, "bond");
    // The friction hardly thermostats: the energy of bonds captured off r0 stays (T ~ 3 kBT).
    assert_network_bounded(&r, 4.0);
    // eta = 1e4: the friction limit binds, dt ~ 3e-5.
    let r = run(
        "eta-1e4",
        NETWORK_SHEAR,
        &["sdpd.eta=1e4", "time.t_end=0.2"],
    );
    assert_ok(&r);
    assert_binding(&r, "friction");
    assert_network_bounded(&r, T_MAX);
}

#[test]
fn sound_speed_down_to_mach_0_3_and_below() {
    // Thermal Mach number sqrt(kBT/m)/c = 0.3: stable.
    let r = run("c-3.3", NETWORK_SHEAR, &["sdpd.c=3.3"]);
    assert_ok(&r);
    assert_network_bounded(&r, T_MAX);
    // Mach 3.3: the density leaves its band, and the log says why.
    let r = run("c-0.3", NETWORK_SHEAR, &["sdpd.c=0.3"]);
    assert_stopped(
        &r,
        3,
        &["density out of range", "thermal speed", "raise sdpd.c"],
    );
    // The tensile pull is refused above Mach 0.1 before anything runs.
    let tensile = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/tensile-newtonian.toml"),
    )
    .expect("tensile case");
    let r = run("tensile-mach-0.3", &tensile, &["tensile.pull_speed=3.0"]);
    assert_stopped(&r, 2, &["tensile.pull_speed", "Mach number V/c = 0.300"]);
}

#[test]
fn strain_rates_up_to_weissenberg_100() {
    // Micro shear at 100: neighbours separate at 30 x the sound speed.
    let r = run("rate-100", NETWORK_SHEAR, &["flow.shear_rate=100"]);
    assert_stopped(&r, 3, &["imposed flow", "sdpd.c"]);
    // Macro Couette of an Oldroyd-B fluid at Wi = lambda V/H = 100 and Mach 0.3: stable,
    // the profile stays between the walls' speeds.
    let channel = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/channel-oldroyd-b.toml"),
    )
    .expect("channel case");
    let r = run(
        "couette-wi-100",
        &channel,
        &[
            "channel.body_force=0.0",
            "channel.wall_speed=0.3",
            "micro.oldroyd_b.lambda=333.3333",
            "channel.times=[0.5]",
        ],
    );
    assert_ok(&r);
    let u = column(&r.out.join("profile.csv"), "vx");
    assert!(
        u.iter().all(|&x| (-0.01..=0.31).contains(&x)),
        "profile outside the walls' speeds: {u:?}"
    );
}

#[test]
fn micro_boxes_just_above_two_cutoffs() {
    // Exactly 2 h: refused for a sheared box, whose remapped width falls to 0.894 of it.
    let r = run("box-6", NETWORK_SHEAR, &["box.cells=[6, 6]"]);
    assert_stopped(&r, 2, &["box.cells", "sqrt(5) h = 6.7082"]);
    // 7 > sqrt(5) h: runs through its remaps.
    let r = run(
        "box-7",
        NETWORK_SHEAR,
        &["box.cells=[7, 7]", "flow.shear_rate=1.0"],
    );
    assert_ok(&r);
    assert_network_bounded(&r, T_MAX);
    // Unsheared, exactly 2 h is fine (and a zero rate writes no viscosity rather than NaN).
    let r = run(
        "box-6-rest",
        NETWORK_SHEAR,
        &["box.cells=[6, 6]", "flow.shear_rate=0.0"],
    );
    assert_ok(&r);
    assert_network_bounded(&r, T_MAX);
}

#[test]
fn long_steady_shear_remaps_without_drift() {
    // Strain 100 (strain 1000 is in scripts/extremes).
    let r = run("shear-100", FLUID_SHEAR, &["time.t_end=100.0"]);
    assert_ok(&r);
    assert_binding(&r, "CFL");
    assert_eq!(summary(&r, "remaps"), 100.0);
    assert!(summary(&r, "momentum_drift") < 1e-10);
    let t = column(&r.out.join("thermo.csv"), "kinetic_temperature");
    assert!(t.iter().all(|&x| (0.5..2.0).contains(&x)), "{t:?}");
}

#[test]
fn sustained_extension_stops_when_no_remap_can_help() {
    // Planar extension at rate 1 thins the 8-wide box below 2 h = 6 at Hencky strain
    // ln(8/6) = 0.288 (checked each 0.0134 step: 0.294).
    let extension =
        NETWORK_SHEAR.replace("shear_rate = 0.1", "gradient = [[1.0, 0.0], [0.0, -1.0]]");
    let r = run("extension", &extension, &["time.t_end=1.0"]);
    assert_stopped(
        &r,
        3,
        &[
            "thinner than twice the cutoff",
            "Hencky strain 0.29",
            "box.cells",
        ],
    );
    // A coupled film whose 7-wide micro boxes are stretched by the pull: the stop names the
    // macro particle whose micro simulation hit the limit.
    let r = run(
        "film-extension",
        common::NETWORK_FILM,
        &["box.cells=[7, 7]", "tensile.final_strain=1.0"],
    );
    assert_stopped(
        &r,
        3,
        &[
            "micro simulation of macro particle",
            "thinner than twice the cutoff",
        ],
    );
}
