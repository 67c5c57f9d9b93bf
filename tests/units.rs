//! Physical units (`[units]`): small real runs with and without the table. With it the
//! physical columns come after the model ones and are the model column times the unit as
//! written (frequencies: divided by the time unit), exactly, row by row; `summary.json`
//! carries the units and, for a tensile run, the peak in Pa; `--check` prints the film in
//! mm, mm/s, 1/s, s and Pa. Without it every output is as before: the same header and the
//! same model columns, bit for bit.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const LENGTH: f64 = 2.5e-4;
const TIME: f64 = 3.0e-3;
const STRESS: f64 = 1.7e4;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn out_dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("units-{}", std::process::id()))
        .join(tag);
    let _ = std::fs::remove_dir_all(&d);
    d
}

const ALL_UNITS: [&str; 3] = [
    "units.length=2.5e-4",
    "units.time=3.0e-3",
    "units.stress=1.7e4",
];

/// Run `case` with `sets` into a fresh `tag` directory.
fn run(case: &str, sets: &[&str], tag: &str) -> PathBuf {
    let out = out_dir(tag);
    common::run_single_ok(&root().join(case), &out, sets);
    out
}

/// (header, rows as the text of each field).
fn table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn num(s: &str) -> f64 {
    s.parse().unwrap()
}

/// A physical column, the model column it converts and the conversion.
type Physical<'a> = (&'a str, &'a str, &'a dyn Fn(f64) -> f64);

/// `with` has the header and the model fields of `without`, bit for bit, followed by exactly
/// `extra` physical columns; each physical column equals `convert` of its model column.
fn check_physical(without: &Path, with: &Path, extra: &[Physical]) {
    let (h0, r0) = table(without);
    let (h1, r1) = table(with);
    let n = h0.len();
    assert_eq!(h1[..n], h0[..], "{}: model columns first", with.display());
    let names: Vec<&str> = extra.iter().map(|e| e.0).collect();
    assert_eq!(h1[n..], names[..], "{}: physical columns", with.display());
    assert_eq!(r0.len(), r1.len(), "{}: rows", with.display());
    assert!(!r0.is_empty(), "{}: no rows", with.display());
    for (a, b) in r0.iter().zip(&r1) {
        assert_eq!(b[..n], a[..], "model fields bit for bit");
        for (name, model, convert) in extra {
            let m = num(&b[col(&h1, model)]);
            let p = num(&b[col(&h1, name)]);
            assert_eq!(p, convert(m), "{name} = f({model} = {m})");
        }
    }
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

const TENSILE: &str = "cases/validation/tensile-newtonian.toml";
const SHORT: &str = "tensile.final_strain=0.1";

#[test]
fn tensile_physical_columns_are_the_model_ones_times_the_unit() {
    let plain = run(TENSILE, &[SHORT], "tensile-plain");
    let mut sets = vec![SHORT];
    sets.extend(ALL_UNITS);
    let si = run(TENSILE, &sets, "tensile-si");
    let stress = |x: f64| x * STRESS;
    let time = |t: f64| t * TIME;
    check_physical(
        &plain.join("tensile.csv"),
        &si.join("tensile.csv"),
        &[
            ("time_s", "time", &time),
            ("stress_pa", "stress", &stress),
            ("stress_mean_pa", "stress_mean", &stress),
        ],
    );
    // The diagnostics are untouched.
    assert_eq!(
        std::fs::read(plain.join("tensile-diagnostics.csv")).unwrap(),
        std::fs::read(si.join("tensile-diagnostics.csv")).unwrap()
    );
    // summary.json: the units and the peak in Pa at its time in s; nothing without.
    let s0 = summary(&plain);
    let s1 = summary(&si);
    assert!(s0.get("units").is_none(), "{s0}");
    assert!(s0["final"].get("physical").is_none());
    assert_eq!(
        s1["units"],
        serde_json::json!({"length": LENGTH, "time": TIME, "stress": STRESS})
    );
    let curve = &s1["final"]["curve"];
    assert_eq!(curve, &s0["final"]["curve"], "the same curve figures");
    let ph = &s1["final"]["physical"];
    assert_eq!(
        ph["peak_stress_pa"].as_f64().unwrap(),
        curve["peak_stress"].as_f64().unwrap() * STRESS
    );
    let (h, rows) = table(&si.join("tensile.csv"));
    let peak_row = rows
        .iter()
        .find(|r| num(&r[col(&h, "strain")]) == curve["strain_at_peak"].as_f64().unwrap())
        .expect("the peak is a sample");
    assert_eq!(
        ph["time_at_peak_s"].as_f64().unwrap(),
        num(&peak_row[col(&h, "time_s")])
    );
    let last = rows.last().unwrap();
    assert_eq!(
        ph["final_stress_pa"].as_f64().unwrap(),
        num(&last[col(&h, "stress_pa")])
    );
    assert_eq!(
        ph["final_time_s"].as_f64().unwrap(),
        num(&last[col(&h, "time_s")])
    );
    // The resolved case carries the table.
    let case = std::fs::read_to_string(si.join("case.toml")).unwrap();
    assert!(case.contains("[units]"), "{case}");
    let case = std::fs::read_to_string(plain.join("case.toml")).unwrap();
    assert!(!case.contains("[units]"), "{case}");
}

#[test]
fn a_unit_alone_adds_only_its_columns() {
    // Only a length: no tensile column needs it alone.
    let plain = run(TENSILE, &[SHORT], "tensile-plain-2");
    let length = run(TENSILE, &[SHORT, "units.length=1e-3"], "tensile-length");
    let none: [Physical; 0] = [];
    check_physical(
        &plain.join("tensile.csv"),
        &length.join("tensile.csv"),
        &none,
    );
    assert_eq!(
        summary(&length)["units"],
        serde_json::json!({"length": 1e-3})
    );
    // Only a stress unit: stress_pa and stress_mean_pa, no time_s.
    let stress = run(TENSILE, &[SHORT, "units.stress=1.7e4"], "tensile-stress");
    let pa = |x: f64| x * STRESS;
    check_physical(
        &plain.join("tensile.csv"),
        &stress.join("tensile.csv"),
        &[
            ("stress_pa", "stress", &pa),
            ("stress_mean_pa", "stress_mean", &pa),
        ],
    );
    let ph = &summary(&stress)["final"]["physical"];
    assert!(ph["time_at_peak_s"].is_null(), "{ph}");
}

#[test]
fn saos_physical_columns_are_the_model_ones_in_rad_s_and_pa() {
    let case = "cases/micro/saos-oldroyd-b.toml";
    let few = "saos.n_omega=3";
    let plain = run(case, &[few], "saos-plain");
    let mut sets = vec![few];
    sets.extend(ALL_UNITS);
    let si = run(case, &sets, "saos-si");
    let rad_s = |w: f64| w / TIME;
    let pa = |g: f64| g * STRESS;
    check_physical(
        &plain.join("saos.csv"),
        &si.join("saos.csv"),
        &[
            ("omega_rad_s", "omega", &rad_s),
            ("g_storage_pa", "g_storage", &pa),
            ("g_loss_pa", "g_loss", &pa),
            ("g_storage_err_pa", "g_storage_err", &pa),
            ("g_loss_err_pa", "g_loss_err", &pa),
        ],
    );
    assert!(summary(&plain).get("units").is_none());
    assert_eq!(summary(&si)["units"]["time"].as_f64(), Some(TIME));
}

#[test]
fn shear_stress_gains_time_s_and_sxy_pa() {
    // A micro model's shear start-up and the SDPD fluid's shear.
    let dumbbell = "cases/micro/shear-dumbbell.toml";
    let short = ["time.t_end=0.6", "time.t_average_from=0.3"];
    let plain = run(dumbbell, &short, "dumbbell-plain");
    let mut sets = short.to_vec();
    sets.extend(ALL_UNITS);
    let si = run(dumbbell, &sets, "dumbbell-si");
    let s = |t: f64| t * TIME;
    let pa = |x: f64| x * STRESS;
    let extra: [Physical; 2] = [("time_s", "time", &s), ("sxy_pa", "sxy", &pa)];
    check_physical(&plain.join("stress.csv"), &si.join("stress.csv"), &extra);
    let fluid = "cases/validation/shear-2d.toml";
    let short = [
        "time.t_end=0.3",
        "time.t_average_from=0",
        "run.replicas=1",
        "box.cells=[16,16]",
        "output.stress_every=5",
    ];
    let plain = run(fluid, &short, "fluid-plain");
    let mut sets = short.to_vec();
    sets.extend(ALL_UNITS);
    let si = run(fluid, &sets, "fluid-si");
    check_physical(&plain.join("stress.csv"), &si.join("stress.csv"), &extra);
    assert_eq!(
        std::fs::read(plain.join("thermo.csv")).unwrap(),
        std::fs::read(si.join("thermo.csv")).unwrap()
    );
}

#[test]
fn check_prints_the_physical_film() {
    let o = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"))
        .current_dir(root())
        .arg(TENSILE)
        .arg("--check")
        .args(ALL_UNITS.iter().flat_map(|s| ["--set", s]))
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    // d0 = 1, L0 = 4, V = 0.25, final strain 2: t = 32 model time units.
    let line = |key: &str| -> String {
        text.lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("no line {key}:\n{text}"))[key.len()..]
            .trim()
            .to_string()
    };
    let d: Vec<f64> = line("film d0, L0 [mm]").split(", ").map(num).collect();
    assert_eq!(d, [0.25, 1.0]);
    let v = num(&line("pull speed V [mm/s]"));
    assert!((v - 0.25 * LENGTH / TIME * 1e3).abs() < 1e-6, "{v}");
    let rate = num(&line("nominal strain rate V/L0 [1/s]"));
    assert!((rate / (0.25 / 4.0 / TIME) - 1.0).abs() < 1e-6, "{rate}");
    let t = num(&line("time to strain 2 [s]"));
    assert!((t / (32.0 * TIME) - 1.0).abs() < 1e-6, "{t}");
    assert_eq!(num(&line("stress unit [Pa]")), STRESS);
    // Without [units] none of these lines.
    let o = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"))
        .current_dir(root())
        .args([TENSILE, "--check"])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success());
    assert!(!text.contains("[mm]") && !text.contains("[Pa]"), "{text}");
}

/// `tensile.measured`: a run compared with its own curve in Pa is 0 away; with that curve
/// x 1.25 its L2 distance is 0.25/1.25 = 0.2 and its peak 1/1.25 - 1 = -0.2 off exactly
/// (the smoothing and the interpolation are linear); a Pa curve without units.stress is
/// refused, naming the key.
#[test]
fn a_tensile_run_reports_its_distance_to_a_measured_curve() {
    let plain = run(TENSILE, &[SHORT], "compare-plain");
    let (h, rows) = table(&plain.join("tensile.csv"));
    let (e, s) = (col(&h, "strain"), col(&h, "stress_mean"));
    let write = |name: &str, factor: f64| {
        let mut text = String::from("# the run's own curve\nstrain,stress_pa\n");
        for r in &rows {
            text.push_str(&format!("{},{}\n", r[e], num(&r[s]) * STRESS * factor));
        }
        let path = out_dir(name).join("measured.csv");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
        path
    };
    for (tag, factor, l2, peak) in [
        ("compare-same", 1.0, 0.0, 0.0),
        ("compare-high", 1.25, 0.2, -0.2),
    ] {
        let m = format!(
            "tensile.measured=\"{}\"",
            write(&format!("{tag}-data"), factor).display()
        );
        let mut sets = vec![SHORT, &m];
        sets.extend(ALL_UNITS);
        let j = summary(&run(TENSILE, &sets, tag));
        let c = &j["final"]["measured_comparison"];
        eprintln!("{tag}: {c}");
        let got = |k: &str| c["comparison"][k].as_f64().unwrap();
        assert!((got("l2") - l2).abs() < 1e-9, "{tag}: {c}");
        assert!((got("peak_stress_error") - peak).abs() < 1e-9, "{tag}: {c}");
        assert!((got("strain_at_peak") - got("measured_strain_at_peak")).abs() < 1e-9);
        let pa = c["peak_stress_pa"].as_f64().unwrap();
        assert!((pa / (got("peak_stress") * STRESS) - 1.0).abs() < 1e-12);
    }
    // In Pa without units.stress: refused before the run.
    let m = format!(
        "tensile.measured=\"{}\"",
        write("compare-nounits-data", 1.0).display()
    );
    let out = lhmm_check(TENSILE, &[SHORT, &m]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("tensile.measured") && stderr.contains("units.stress"),
        "{stderr}"
    );
}

/// `lhmm-mpi CASE --check` with `--set`s.
fn lhmm_check(case: &str, sets: &[&str]) -> std::process::Output {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"));
    cmd.arg(root().join(case)).arg("--check");
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    cmd.output().unwrap()
}

/// The film given as an experiment states it (mm, mm/s, or a strain rate in 1/s) is the
/// film given in model numbers: the resolved case and the stress curve agree.
#[test]
fn a_film_in_mm_and_mm_per_s_is_the_film_in_model_numbers() {
    // One model length 0.5 mm, one model time 2 s: d0 = 1 -> 0.5 mm, L0 = 4 -> 2 mm,
    // V = 0.25 -> 0.0625 mm/s, V/L0 = 0.03125 1/s.
    let units = ["units.length=5e-4", "units.time=2.0", SHORT];
    let model = run(TENSILE, &units, "film-model");
    for (tag, pull) in [("mm-s", "\"0.0625 mm/s\""), ("rate", "\"0.03125 1/s\"")] {
        let mut sets = units.to_vec();
        let speed = format!("tensile.pull_speed={pull}");
        sets.extend(["tensile.width=\"0.5 mm\"", "tensile.length=\"2mm\"", &speed]);
        let physical = run(TENSILE, &sets, &format!("film-{tag}"));
        let resolved = |d: &Path| -> toml::Table {
            std::fs::read_to_string(d.join("case.toml"))
                .unwrap()
                .parse()
                .unwrap()
        };
        let (a, b) = (resolved(&model), resolved(&physical));
        for key in ["width", "length", "pull_speed"] {
            let (x, y) = (a["tensile"][key].as_float(), b["tensile"][key].as_float());
            let (x, y) = (x.unwrap(), y.unwrap());
            assert!(
                (x - y).abs() <= 1e-12 * x,
                "{tag}: tensile.{key} {x} against {y}"
            );
        }
        let (h, rows_a) = table(&model.join("tensile.csv"));
        let (_, rows_b) = table(&physical.join("tensile.csv"));
        assert_eq!(rows_a.len(), rows_b.len(), "{tag}: samples");
        let k = col(&h, "stress");
        for (ra, rb) in rows_a.iter().zip(&rows_b) {
            let (x, y) = (num(&ra[k]), num(&rb[k]));
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(1e-9),
                "{tag}: stress {x} against {y}"
            );
        }
    }
}
