//! `scripts/plot` (figures of runs): small run directories made by the real binary (a
//! Newtonian tensile film to strain 0.3 with five field snapshots, two Oldroyd-B SAOS
//! sweeps, the demo fluid with two replicas, a dumbbell shear start-up) and synthetic ones
//! (a calibration sweep with its fit, tensile curves with a stress peak, a viscous decay and
//! a NaN). Every expected PNG and PDF must exist and be of a real size, and `figures.json`
//! must show that each figure plots the run's data: per series the number of points and the
//! sums of the plotted x and y, compared against the same sums computed here from the CSV
//! and HDF5 files, after the normalisation of `--normalise`. An empty directory must fail.
//!
//! The figures' report features are checked against numbers computed here: the smoothed
//! stress-strain curve against a running mean over 2 SMOOTH + 1 samples, its peak and failure
//! marks against summary.json (or, without one, the crate's `CurveFigures`), the mean and
//! min-max band of seeds (a label repeated in `--labels`) against their synthetic curves on
//! the common strain grid, the width figure's reference 1/(1 + strain), the stress fields'
//! colour limits against the smallest and largest pi_yy (times `[units] stress`), each
//! panel's crop against the film's extent, the axis labels naming eps* and no data under a
//! legend (calibration-cd, stress-strain, width).
//!
//! Skipped with a message when `.venv/bin/python` cannot import matplotlib and numpy
//! (`scripts/setup` makes the venv; CI runs it).

mod common;

use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Whether the project's .venv can plot; prints why not.
fn plotting_available() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let python = root().join(".venv/bin/python");
        let ok = Command::new(&python)
            .args(["-c", "import matplotlib, numpy"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if !ok {
            eprintln!(
                "skipped: {} cannot import matplotlib and numpy (run scripts/setup)",
                python.display()
            );
        }
        ok
    })
}

/// A fresh temporary directory for `tag`.
fn temp_dir(tag: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("plot-{}", std::process::id()))
        .join(tag);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run the binary (one rank) on `case` with `--set` overrides into `out`.
fn run_case(case: &str, sets: &[&str], out: &Path) {
    common::run_single_ok(&root().join(case), out, sets);
}

/// `scripts/plot ARGS` (through its shebang, as a user runs it).
fn plot(args: &[&str]) -> Output {
    Command::new(root().join("scripts/plot"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("could not start scripts/plot")
}

/// `scripts/plot ARGS`, which must succeed; returns (stdout, stderr).
fn plot_ok(args: &[&str]) -> (String, String) {
    let o = plot(args);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        o.status.success(),
        "scripts/plot {args:?} failed ({}):\n{out}\n{err}",
        o.status
    );
    (out, err)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A CSV file as columns by name.
/// The stress a tensile figure plots: the load-cell average `stress_mean` where the table
/// has it, else `stress`.
fn plotted_stress(t: &HashMap<String, Vec<f64>>) -> &Vec<f64> {
    t.get("stress_mean").unwrap_or(&t["stress"])
}

fn csv(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|h| h.trim().to_string())
        .collect();
    let mut cols: HashMap<String, Vec<f64>> =
        header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for line in lines.filter(|l| !l.trim().is_empty()) {
        for (h, v) in header.iter().zip(line.split(',')) {
            cols.get_mut(h)
                .unwrap()
                .push(v.trim().parse().unwrap_or(f64::NAN));
        }
    }
    cols
}

fn sum(v: &[f64]) -> f64 {
    v.iter().sum()
}

fn max(v: &[f64]) -> f64 {
    v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
}

fn min(v: &[f64]) -> f64 {
    v.iter().cloned().fold(f64::INFINITY, f64::min)
}

fn scaled(v: &[f64], by: f64) -> Vec<f64> {
    v.iter().map(|x| x / by).collect()
}

fn close(a: f64, b: f64, what: &str) {
    let tol = 1e-9 * (1.0 + a.abs().max(b.abs()));
    assert!((a - b).abs() <= tol, "{what}: plotted {a}, expected {b}");
}

/// The record of figure `name` in DIR/figures.json, after checking that its PNG and PDF
/// exist, start as PNG/PDF files do and are of a real size, and are listed as its files.
fn figure(dir: &Path, name: &str) -> Value {
    let png = dir.join(format!("{name}.png"));
    let pdf = dir.join(format!("{name}.pdf"));
    for (p, min, magic) in [(&png, 10_000, &b"\x89PNG"[..]), (&pdf, 5_000, &b"%PDF"[..])] {
        let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(
            bytes.len() > min,
            "{}: {} bytes, expected more than {min}",
            p.display(),
            bytes.len()
        );
        assert!(
            bytes.starts_with(magic),
            "{}: not a {magic:?} file",
            p.display()
        );
    }
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("figures.json")).unwrap()).unwrap();
    let f = j["figures"][name].clone();
    assert!(f.is_object(), "figures.json has no figure {name}: {j}");
    let files: Vec<&str> = f["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(files, [format!("{name}.png"), format!("{name}.pdf")]);
    f
}

/// The series of figure record `f` for (run, quantity), in order.
fn series<'a>(f: &'a Value, run: &str, quantity: &str) -> Vec<&'a Value> {
    f["series"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["run"] == run && s["quantity"] == quantity)
        .collect()
}

/// Check that figure `f` plots (x, y) for (run, quantity) as one series.
fn check_series(f: &Value, run: &str, quantity: &str, x: &[f64], y: &[f64]) {
    let ss = series(f, run, quantity);
    assert_eq!(ss.len(), 1, "one series {run}/{quantity} expected in {f}");
    let what = format!("{run} {quantity}");
    assert_eq!(
        ss[0]["n"].as_u64().unwrap() as usize,
        y.len(),
        "{what}: points"
    );
    close(
        ss[0]["sum_x"].as_f64().unwrap(),
        sum(x),
        &format!("{what} sum x"),
    );
    close(
        ss[0]["sum_y"].as_f64().unwrap(),
        sum(y),
        &format!("{what} sum y"),
    );
}

fn run_labels(f: &Value) -> Vec<String> {
    f["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["label"].as_str().unwrap().to_string())
        .collect()
}

/// Fluid particles' pi_yy, the strain and the file of every field snapshot of `dir`.
fn snapshots(dir: &Path) -> Vec<(String, f64, Vec<f64>)> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with("fields-") && n.ends_with(".h5"))
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|n| {
            let f = hdf5::File::open(dir.join(&n)).unwrap();
            let strain = f.attr("strain").unwrap().read_scalar::<f64>().unwrap();
            let ps = f
                .dataset("polymer_stress")
                .unwrap()
                .read_raw::<f64>()
                .unwrap();
            let kind = f.dataset("kind").unwrap().read_raw::<f64>().unwrap();
            assert_eq!(ps.len(), 9 * kind.len());
            let pyy = (0..kind.len())
                .filter(|&i| kind[i] == 0.0)
                .map(|i| ps[9 * i + 4])
                .collect();
            (n, strain, pyy)
        })
        .collect()
}

/// The fluid particles' extent [x0, x1, y0, y1] of field snapshot `path`, and the wall
/// particles' (x, y).
fn fluid_extent(path: &Path) -> ([f64; 4], Vec<(f64, f64)>) {
    let f = hdf5::File::open(path).unwrap();
    let pos = f.dataset("positions").unwrap().read_raw::<f64>().unwrap();
    let kind = f.dataset("kind").unwrap().read_raw::<f64>().unwrap();
    assert_eq!(pos.len(), 3 * kind.len());
    let mut e = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut walls = Vec::new();
    for (i, &k) in kind.iter().enumerate() {
        let (x, y) = (pos[3 * i], pos[3 * i + 1]);
        if k == 0.0 {
            e = [e[0].min(x), e[1].max(x), e[2].min(y), e[3].max(y)];
        } else {
            walls.push((x, y));
        }
    }
    (e, walls)
}

/// The running mean of src/continuum/curve.rs (the curve figures of summary.json): the rows
/// from the first at a strain above 0, each stress the mean of the 2 SMOOTH + 1 samples
/// centred on it, the window cut at the ends.
fn running_mean(strain: &[f64], stress: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let h = lhmm::continuum::curve::SMOOTH;
    let start = strain.iter().position(|&e| e > 0.0).unwrap();
    let (e, s) = (&strain[start..], &stress[start..]);
    let n = s.len();
    let m = (0..n)
        .map(|k| {
            let w = &s[k.saturating_sub(h)..(k + h + 1).min(n)];
            w.iter().sum::<f64>() / w.len() as f64
        })
        .collect();
    (e.to_vec(), m)
}

/// The curve figures (peak, failure) of DIR/tensile.csv by the crate's own code, with the
/// narrowest widths of DIR/tensile-diagnostics.csv where it is there (as scripts/plot reads
/// them).
fn curve_figures(dir: &Path) -> lhmm::continuum::curve::CurveFigures {
    let text = std::fs::read_to_string(dir.join("tensile.csv")).unwrap();
    let mut points = lhmm::continuum::curve::CurveFigures::parse_csv(&text).unwrap();
    let diag = dir.join("tensile-diagnostics.csv");
    if diag.exists() {
        if let Some(w) = csv(&diag)
            .remove("min_width_particles")
            .filter(|w| w.len() == points.len())
        {
            for (p, w) in points.iter_mut().zip(w) {
                p.narrowest = w;
            }
        }
    }
    lhmm::continuum::curve::CurveFigures::of(&points).unwrap()
}

/// (strain at peak, peak stress, failure (strain, mode)) of DIR/summary.json final.curve.
fn summary_curve(dir: &Path) -> (f64, f64, Option<(f64, String)>) {
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let c = &j["final"]["curve"];
    (
        c["strain_at_peak"].as_f64().unwrap(),
        c["peak_stress"].as_f64().unwrap(),
        c["failure_strain"]
            .as_f64()
            .map(|e| (e, c["failure_mode"].as_str().unwrap().to_string())),
    )
}

/// The failure (strain, mode as summary.json names it) of curve figures.
fn failure_of(c: &lhmm::continuum::curve::CurveFigures) -> Option<(f64, String)> {
    c.failure_strain.map(|e| {
        let mode = serde_json::to_value(c.failure_mode.unwrap()).unwrap();
        (e, mode.as_str().unwrap().to_string())
    })
}

/// The record of `run` (and directory `dir` when given) in the list `key` of figure `f`.
fn entry<'a>(f: &'a Value, key: &str, run: &str, dir: Option<&Path>) -> &'a Value {
    let all: Vec<&Value> = f[key]
        .as_array()
        .unwrap_or_else(|| panic!("no {key} in {f}"))
        .iter()
        .filter(|m| m["run"] == run && dir.is_none_or(|d| m["dir"] == s(d)))
        .collect();
    assert_eq!(all.len(), 1, "one {key} entry for {run} {dir:?} in {f}");
    all[0]
}

/// Check the smoothed curve of `run` in figure `f` against the running mean of (x, y)
/// (already scaled as plotted).
fn check_smoothed(f: &Value, run: &str, dir: Option<&Path>, x: &[f64], y: &[f64]) {
    let (e, m) = running_mean(x, y);
    let sm = entry(f, "smoothed", run, dir);
    assert_eq!(sm["window"], 5);
    assert_eq!(
        sm["n"].as_u64().unwrap() as usize,
        m.len(),
        "{run} smoothed n"
    );
    close(
        sm["sum_x"].as_f64().unwrap(),
        sum(&e),
        &format!("{run} smoothed x"),
    );
    close(
        sm["sum_y"].as_f64().unwrap(),
        sum(&m),
        &format!("{run} smoothed y"),
    );
}

/// Check the peak and failure marks of `run` in figure `f`: the peak (strain, stress), the
/// failure strain and mode (None: no failure) and where they come from, scaled by
/// (strain, stress); the failure drawn on the running mean of (x, y) (as plotted).
#[allow(clippy::too_many_arguments)]
fn check_marks(
    f: &Value,
    run: &str,
    dir: Option<&Path>,
    from: &str,
    peak: (f64, f64),
    failure: Option<(f64, &str)>,
    by: (f64, f64),
    plotted: (&[f64], &[f64]),
) {
    let m = entry(f, "marks", run, dir);
    assert_eq!(m["from"], from, "{run} marks from");
    close(
        m["peak_strain"].as_f64().unwrap(),
        peak.0 / by.0,
        &format!("{run} peak strain"),
    );
    close(
        m["peak_stress"].as_f64().unwrap(),
        peak.1 / by.1,
        &format!("{run} peak stress"),
    );
    match failure {
        None => {
            assert_eq!(m["failure_strain"], Value::Null, "{run}: no failure");
            assert_eq!(m["failure_mode"], Value::Null, "{run}: no failure mode");
        }
        Some((e, mode)) => {
            let fe = m["failure_strain"].as_f64().unwrap();
            close(fe, e / by.0, &format!("{run} failure strain"));
            assert_eq!(m["failure_mode"], mode, "{run} failure mode");
            let (xs, ys) = running_mean(plotted.0, plotted.1);
            close(
                m["failure_stress"].as_f64().unwrap(),
                interp(&xs, &ys, fe),
                &format!("{run} failure on the smoothed curve"),
            );
        }
    }
}

/// Check the width figure's reference 1/(1 + strain): `n` true strains evenly from 0 to the
/// largest plotted strain `top`, x scaled by eps*.
fn check_width_reference(f: &Value, top: f64, e_star: f64) {
    let r = &f["reference"];
    assert_eq!(r["formula"], "1/(1 + strain)", "{f}");
    let n = r["n"].as_u64().unwrap() as usize;
    assert!(n >= 50, "{r}");
    close(
        r["strain_range"][0].as_f64().unwrap(),
        0.0,
        "reference from 0",
    );
    close(
        r["strain_range"][1].as_f64().unwrap(),
        top,
        "reference to the largest strain",
    );
    let e: Vec<f64> = (0..n).map(|i| top * i as f64 / (n - 1) as f64).collect();
    close(
        r["sum_x"].as_f64().unwrap(),
        sum(&e) / e_star,
        "reference x",
    );
    let y: Vec<f64> = e.iter().map(|e| 1.0 / (1.0 + e)).collect();
    close(
        r["sum_y"].as_f64().unwrap(),
        sum(&y),
        "reference 1/(1 + strain)",
    );
}

/// Write a tensile.csv with these (strain, stress, width, broken-bond fraction) rows into
/// a fresh directory; strains written with three decimals.
fn synthetic_tensile_broken(tag: &str, rows: &[(f64, f64, f64, f64)]) -> PathBuf {
    let d = temp_dir(tag);
    let mut t = String::from("time,strain,stress,width_ratio,broken_bond_fraction\n");
    for (i, (e, s, w, b)) in rows.iter().enumerate() {
        t += &format!("{},{e:.3},{s},{w},{b}\n", i as f64 * 0.1);
    }
    std::fs::write(d.join("tensile.csv"), t).unwrap();
    d
}

/// The mean, min and max over the curves (x, y) on their common grid (the union of their
/// x inside the range all cover), each interpolated linearly: (grid, mean, min, max).
type Band = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);
fn band(curves: &[(Vec<f64>, Vec<f64>)]) -> Band {
    let lo = curves
        .iter()
        .map(|c| c.0[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let hi = curves
        .iter()
        .map(|c| *c.0.last().unwrap())
        .fold(f64::INFINITY, f64::min);
    let mut grid: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.0.iter().cloned().filter(|&x| x >= lo && x <= hi))
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let at: Vec<Vec<f64>> = curves
        .iter()
        .map(|c| grid.iter().map(|&x| interp(&c.0, &c.1, x)).collect())
        .collect();
    let k = curves.len() as f64;
    let mean = (0..grid.len())
        .map(|i| at.iter().map(|v| v[i]).sum::<f64>() / k)
        .collect();
    let min = (0..grid.len())
        .map(|i| at.iter().map(|v| v[i]).fold(f64::INFINITY, f64::min))
        .collect();
    let max = (0..grid.len())
        .map(|i| at.iter().map(|v| v[i]).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    (grid, mean, min, max)
}

/// Check the group record `g` against the band `b` of its seeds.
fn check_band(g: &Value, b: &Band, what: &str) {
    assert_eq!(g["band"], "min-max", "{what}");
    assert_eq!(g["n"].as_u64().unwrap() as usize, b.0.len(), "{what} grid");
    let checks = [
        (&g["strain_range"][0], b.0[0], "from"),
        (&g["strain_range"][1], *b.0.last().unwrap(), "to"),
        (&g["sum_x"], sum(&b.0), "grid sum"),
        (&g["sum_mean"], sum(&b.1), "mean"),
        (&g["sum_min"], sum(&b.2), "min"),
        (&g["sum_max"], sum(&b.3), "max"),
    ];
    for (got, want, label) in checks {
        close(got.as_f64().unwrap(), want, &format!("{what} {label}"));
    }
}

/// Check a mean/min/max record against the values v.
fn check_spread(r: &Value, v: &[f64], what: &str) {
    assert_eq!(r["n"].as_u64().unwrap() as usize, v.len(), "{what} n");
    close(
        r["mean"].as_f64().unwrap(),
        sum(v) / v.len() as f64,
        &format!("{what} mean"),
    );
    close(
        r["min"].as_f64().unwrap(),
        v.iter().cloned().fold(f64::INFINITY, f64::min),
        &format!("{what} min"),
    );
    close(r["max"].as_f64().unwrap(), max(v), &format!("{what} max"));
}

/// Write a tensile.csv with these (strain, stress, width) rows into a fresh directory.
fn synthetic_tensile(tag: &str, rows: &[(f64, f64, f64)]) -> PathBuf {
    let d = temp_dir(tag);
    let mut t = String::from("time,strain,stress,width_ratio,broken_bond_fraction\n");
    for (i, (e, s, w)) in rows.iter().enumerate() {
        t += &format!("{},{e},{s},{w},0\n", i as f64 * 0.1);
    }
    std::fs::write(d.join("tensile.csv"), t).unwrap();
    d
}

/// The run directories, made once for all tests.
struct Runs {
    tensile_a: PathBuf,
    tensile_b: PathBuf,
    saos_a: PathBuf,
    saos_b: PathBuf,
    fluid: PathBuf,
    shear: PathBuf,
    calibration: PathBuf,
}

/// The synthetic calibration sweep: G' = C K_s^a c_d^b (w/30)^0.3 (1 + small bumps).
const FIT: (f64, f64, f64) = (0.2, 1.0, 1.4);
const KS: [f64; 4] = [25.0, 50.0, 100.0, 200.0];
const CD: [f64; 3] = [2.0, 3.0, 4.0];
const OMEGA: [f64; 3] = [1.0, 10.0, 30.0];

fn g_cal(k: f64, c: f64, w: f64) -> f64 {
    let (cc, a, b) = FIT;
    cc * k.powf(a) * c.powf(b) * (w / 30.0).powf(0.3) * (1.0 + 0.01 * ((k + c) % 3.0))
}

fn runs() -> &'static Runs {
    static RUNS: OnceLock<Runs> = OnceLock::new();
    RUNS.get_or_init(|| {
        let tensile = "cases/validation/tensile-newtonian.toml";
        let short = [
            "tensile.final_strain=0.3",
            "tensile.snapshot_strains=[0.05,0.1,0.15,0.2,0.25]",
        ];
        let tensile_a = temp_dir("tensile-a");
        run_case(tensile, &short, &tensile_a);
        let tensile_b = temp_dir("tensile-b");
        run_case(tensile, &[short[0], short[1], "tensile.eta_p=0.5"], &tensile_b);
        let saos = "cases/micro/saos-oldroyd-b.toml";
        let saos_a = temp_dir("saos-a");
        run_case(saos, &[], &saos_a);
        let saos_b = temp_dir("saos-b");
        run_case(saos, &["micro.oldroyd_b.lambda=0.3"], &saos_b);
        let fluid = temp_dir("fluid");
        run_case("cases/demo.toml", &["time.t_end=2"], &fluid);
        let shear = temp_dir("shear");
        run_case(
            "cases/micro/shear-dumbbell.toml",
            &["time.t_end=3", "time.t_average_from=1"],
            &shear,
        );
        let calibration = temp_dir("calibration");
        let mut t = String::from("k_s,c_d,omega,g_storage,g_loss,g_storage_err,g_loss_err\n");
        for k in KS {
            for c in CD {
                for w in OMEGA {
                    let g = g_cal(k, c, w);
                    t += &format!("{k},{c},{w},{g},{},{},{}\n", 0.1 * g, 0.02 * g, 0.002 * g);
                }
            }
        }
        std::fs::write(calibration.join("calibration.csv"), t).unwrap();
        let (cc, a, b) = FIT;
        std::fs::write(
            calibration.join("calibration.json"),
            format!(
                r#"{{"fit": {{"c": {cc}, "a": {a}, "b": {b}}}, "chosen": {{"k_s": 80.0, "c_d": 3}}}}"#
            ),
        )
        .unwrap();
        Runs {
            tensile_a,
            tensile_b,
            saos_a,
            saos_b,
            fluid,
            shear,
            calibration,
        }
    })
}

#[test]
fn a_tensile_run_gets_stress_strain_width_and_stress_field_figures() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    let (out, _) = plot_ok(&[s(&r.tensile_a)]);
    for name in ["stress-strain", "width", "stress-fields"] {
        for ext in ["png", "pdf"] {
            let p = r.tensile_a.join(format!("{name}.{ext}"));
            assert!(
                out.lines().any(|l| Path::new(l) == p),
                "{} not printed:\n{out}",
                p.display()
            );
        }
    }
    for absent in ["thermo", "stress", "moduli"] {
        assert!(!r.tensile_a.join(format!("{absent}.png")).exists());
    }
    let t = csv(&r.tensile_a.join("tensile.csv"));
    let f = figure(&r.tensile_a, "stress-strain");
    assert_eq!(run_labels(&f), ["tensile-a"]);
    assert_eq!(f["non_finite"], 0);
    check_series(&f, "tensile-a", "stress", &t["strain"], plotted_stress(&t));
    // The smoothed curve is summary.json's running mean; the peak and the failure are
    // summary.json's, the failure drawn on the smoothed curve.
    check_smoothed(&f, "tensile-a", None, &t["strain"], plotted_stress(&t));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(r.tensile_a.join("summary.json")).unwrap())
            .unwrap();
    let c = &summary["final"]["curve"];
    let failure = c["failure_strain"]
        .as_f64()
        .map(|e| (e, c["failure_mode"].as_str().unwrap()));
    check_marks(
        &f,
        "tensile-a",
        None,
        "summary.json",
        (
            c["strain_at_peak"].as_f64().unwrap(),
            c["peak_stress"].as_f64().unwrap(),
        ),
        failure,
        (1.0, 1.0),
        (&t["strain"], plotted_stress(&t)),
    );
    assert_eq!(f["legend_covers"], 0, "the legend covers data");
    assert_eq!(f["xlabel"], r"strain $\varepsilon$");
    assert!(f["ylabel"].as_str().unwrap().contains("[model units]"));
    let f = figure(&r.tensile_a, "width");
    check_series(
        &f,
        "tensile-a",
        "width_ratio",
        &t["strain"],
        &t["width_ratio"],
    );
    check_width_reference(&f, max(&t["strain"]), 1.0);
    assert_eq!(f["legend_covers"], 0, "the legend covers data");

    // Five snapshots at 0.05..0.25: all five, in order, pi_yy by the run's own maximum.
    let snaps = snapshots(&r.tensile_a);
    assert_eq!(snaps.len(), 5);
    let top = max(&snaps.iter().flat_map(|s| s.2.clone()).collect::<Vec<_>>());
    assert!(top > 0.0);
    let f = figure(&r.tensile_a, "stress-fields");
    let ss = series(&f, "tensile-a", "pi_yy");
    assert_eq!(ss.len(), 5);
    for (s, (file, strain, pyy)) in ss.iter().zip(&snaps) {
        assert_eq!(s["file"], file.as_str());
        close(s["strain"].as_f64().unwrap(), *strain, "snapshot strain");
        assert_eq!(s["n"].as_u64().unwrap() as usize, pyy.len());
        close(
            s["sum_y"].as_f64().unwrap(),
            sum(pyy) / top,
            &format!("{file} pi_yy"),
        );
    }
    close(
        f["scales"]["pi_yy"]["tensile-a"].as_f64().unwrap(),
        top,
        "pi_yy scale",
    );
    // Colours in absolute pi_yy (model units: the case has no [units]), from the smallest
    // to the largest value shown.
    let all: Vec<f64> = snaps.iter().flat_map(|s| s.2.clone()).collect();
    let colour = &f["colour"][0];
    assert_eq!(colour["unit"], "model units");
    close(colour["vmin"].as_f64().unwrap(), min(&all), "vmin");
    close(colour["vmax"].as_f64().unwrap(), top, "vmax");
    assert!(colour["bar"].as_str().unwrap().contains("[model units]"));
    for (s, (file, _, pyy)) in ss.iter().zip(&snaps) {
        close(
            s["sum_colour"].as_f64().unwrap(),
            sum(pyy),
            &format!("{file} colours"),
        );
    }
    // Each panel is cropped to its film: the fluid inside, a pad under a tenth of the film's
    // length, and wall particles left outside.
    let panels = f["snapshots"]["tensile-a"].as_array().unwrap();
    assert_eq!(panels.len(), 5);
    for (p, (file, _, _)) in panels.iter().zip(&snaps) {
        let (e, walls) = fluid_extent(&r.tensile_a.join(file));
        let l: Vec<f64> = p["limits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let length = e[3] - e[2];
        assert!(
            l[0] < e[0] && l[1] > e[1] && l[2] < e[2] && l[3] > e[3],
            "{file}: {l:?} {e:?}"
        );
        assert!(
            e[2] - l[2] < 0.1 * length && l[3] - e[3] < 0.1 * length,
            "{file}: {l:?} not cropped to {e:?}"
        );
        assert!(
            walls.iter().any(|&(_, y)| y < l[2]) && walls.iter().any(|&(_, y)| y > l[3]),
            "{file}: the walls are not cut"
        );
    }
}

#[test]
fn a_saos_run_gets_the_moduli_figure() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    plot_ok(&[s(&r.saos_a)]);
    let t = csv(&r.saos_a.join("saos.csv"));
    assert_eq!(t["omega"].len(), 7);
    let f = figure(&r.saos_a, "moduli");
    assert_eq!(f["normalise"], Value::Null);
    check_series(&f, "saos-a", "g_storage", &t["omega"], &t["g_storage"]);
    check_series(&f, "saos-a", "g_loss", &t["omega"], &t["g_loss"]);
    assert_eq!(f["n_points"], 14);
}

#[test]
fn a_fluid_run_gets_thermo_and_a_shear_run_the_stress_figure() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    // The demo fluid: thermo.csv and thermo-r1.csv (two replicas), no stress.csv.
    plot_ok(&[s(&r.fluid)]);
    let f = figure(&r.fluid, "thermo");
    for file in ["thermo.csv", "thermo-r1.csv"] {
        let t = csv(&r.fluid.join(file));
        let ss: Vec<_> = series(&f, "fluid", "kinetic_temperature")
            .into_iter()
            .filter(|s| s["file"] == file)
            .collect();
        assert_eq!(ss.len(), 1, "{file}");
        assert_eq!(ss[0]["n"].as_u64().unwrap() as usize, t["time"].len());
        close(ss[0]["sum_x"].as_f64().unwrap(), sum(&t["time"]), file);
        close(
            ss[0]["sum_y"].as_f64().unwrap(),
            sum(&t["kinetic_temperature"]),
            file,
        );
    }
    assert!(!r.fluid.join("stress.png").exists());

    plot_ok(&[s(&r.shear)]);
    let t = csv(&r.shear.join("stress.csv"));
    let f = figure(&r.shear, "stress");
    for q in ["sxx", "syy", "sxy"] {
        check_series(&f, "shear", q, &t["time"], &t[q]);
    }
    assert_eq!(f["series"].as_array().unwrap().len(), 3);
}

#[test]
fn a_calibration_run_gets_g_against_k_s_and_c_d_with_its_fit() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    let (out, _) = plot_ok(&[s(&r.calibration)]);
    assert!(out.contains("calibration-ks.png") && out.contains("calibration-cd.pdf"));
    let top = |k: f64, c: f64| g_cal(k, c, 30.0);
    let f = figure(&r.calibration, "calibration-ks");
    for c in CD {
        let ss: Vec<_> = series(&f, "calibration", "g_storage")
            .into_iter()
            .filter(|s| s["c_d"].as_f64() == Some(c))
            .collect();
        assert_eq!(ss.len(), 1, "one line for c_d = {c}");
        assert_eq!(ss[0]["n"], 4);
        close(ss[0]["sum_x"].as_f64().unwrap(), sum(&KS), "sum K_s");
        let y: Vec<f64> = KS.iter().map(|&k| top(k, c)).collect();
        close(
            ss[0]["sum_y"].as_f64().unwrap(),
            sum(&y),
            &format!("G' at c_d {c}"),
        );
    }
    let fit = &f["calibration"]["calibration"];
    assert_eq!(fit["omega_top"], 30.0);
    assert_eq!(fit["fit"]["b"], FIT.2);
    assert_eq!(fit["chosen"]["k_s"], 80.0);
    let f = figure(&r.calibration, "calibration-cd");
    // Its legend lies beside the axes, over none of the lines and points.
    assert_eq!(
        f["legend_covers"], 0,
        "the calibration-cd legend covers data"
    );
    for k in KS {
        let ss: Vec<_> = series(&f, "calibration", "g_storage")
            .into_iter()
            .filter(|s| s["k_s"].as_f64() == Some(k))
            .collect();
        assert_eq!(ss.len(), 1, "one line for K_s = {k}");
        let y: Vec<f64> = CD.iter().map(|&c| top(k, c)).collect();
        close(ss[0]["sum_x"].as_f64().unwrap(), sum(&CD), "sum c_d");
        close(
            ss[0]["sum_y"].as_f64().unwrap(),
            sum(&y),
            &format!("G' at K_s {k}"),
        );
    }
}

#[test]
fn several_saos_runs_and_measured_curves_normalised_by_a_reference() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    let out = temp_dir("combined-moduli");
    // Measured curves in other units (Pa, rad/s): normalised by the measured AD1.
    let m1 = out.join("ad1-measured.csv");
    let m2 = out.join("ad2-measured.csv");
    std::fs::write(
        &m1,
        "omega,g_storage,g_loss\n1,1000,3000\n10,5000,4000\n100,8000,2000\n",
    )
    .unwrap();
    std::fs::write(
        &m2,
        "omega,g_storage,g_loss\n1,500,1000\n10,2000,3000\n100,4000,2500\n",
    )
    .unwrap();
    let m1a = format!("AD1={}", s(&m1));
    let m2a = format!("AD2={}", s(&m2));
    plot_ok(&[
        s(&r.saos_a),
        s(&r.saos_b),
        "--labels",
        "AD1,AD2",
        "--normalise",
        "AD1",
        "--measured",
        &m1a,
        "--measured",
        &m2a,
        "--out",
        s(&out),
    ]);
    let a = csv(&r.saos_a.join("saos.csv"));
    let b = csv(&r.saos_b.join("saos.csv"));
    let (g0, w0) = (max(&a["g_storage"]), max(&a["omega"]));
    let f = figure(&out, "moduli");
    assert_eq!(run_labels(&f), ["AD1", "AD2"]);
    assert_eq!(f["normalise"], "AD1");
    close(f["scales"]["g"].as_f64().unwrap(), g0, "G scale");
    for (label, t) in [("AD1", &a), ("AD2", &b)] {
        for q in ["g_storage", "g_loss"] {
            check_series(&f, label, q, &scaled(&t["omega"], w0), &scaled(&t[q], g0));
        }
    }
    for (label, m) in [("AD1", &m1), ("AD2", &m2)] {
        let t = csv(m);
        let w = scaled(&t["omega"], 100.0);
        check_series(
            &f,
            &format!("measured {label}"),
            "g_storage",
            &w,
            &scaled(&t["g_storage"], 8000.0),
        );
        check_series(
            &f,
            &format!("measured {label}"),
            "g_loss",
            &w,
            &scaled(&t["g_loss"], 8000.0),
        );
    }
    // Several runs need --out; the reference must be one of the labels.
    let o = plot(&[s(&r.saos_a), s(&r.saos_b)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out"));
    let o = plot(&[
        s(&r.saos_a),
        s(&r.saos_b),
        "--out",
        s(&out),
        "--normalise",
        "AD9",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("AD9"));
}

#[test]
fn several_tensile_runs_normalised_by_a_reference() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    let a = csv(&r.tensile_a.join("tensile.csv"));
    let b = csv(&r.tensile_b.join("tensile.csv"));

    // A reference with a stress peak: strain by its strain at the peak (0.4), stress by
    // the peak (2.5); width ratios unscaled.
    let peak = synthetic_tensile(
        "ref-peak",
        &[
            (0.0, 0.0, 1.0),
            (0.2, 1.5, 0.9),
            (0.4, 2.5, 0.8),
            (0.6, 2.0, 0.7),
            (0.8, 0.5, 0.6),
        ],
    );
    let out = temp_dir("combined-tensile");
    // Measured curves in their own units: by the measured REF's peak (10 at strain 2).
    let m_ref = out.join("ref-measured.csv");
    let m_a = out.join("a-measured.csv");
    std::fs::write(&m_ref, "strain,stress\n0,0\n1,5\n2,10\n3,4\n").unwrap();
    std::fs::write(&m_a, "strain,stress\n0,0\n1,8\n2,6\n").unwrap();
    let (m_ref_arg, m_a_arg) = (format!("REF={}", s(&m_ref)), format!("A={}", s(&m_a)));
    plot_ok(&[
        s(&peak),
        s(&r.tensile_a),
        s(&r.tensile_b),
        "--labels",
        "REF,A,B",
        "--normalise",
        "REF",
        "--figure",
        "stress-strain,width",
        "--measured",
        &m_ref_arg,
        "--measured",
        &m_a_arg,
        "--out",
        s(&out),
    ]);
    let f = figure(&out, "stress-strain");
    assert_eq!(run_labels(&f), ["REF", "A", "B"]);
    assert_eq!(f["scales"]["strain"], 0.4);
    assert_eq!(f["scales"]["stress"], 2.5);
    assert_eq!(f["scales"]["strain_star"], "peak");
    for (label, t) in [("A", &a), ("B", &b)] {
        check_series(
            &f,
            label,
            "stress",
            &scaled(&t["strain"], 0.4),
            &scaled(plotted_stress(t), 2.5),
        );
    }
    check_series(
        &f,
        "measured REF",
        "stress",
        &[0.0, 0.5, 1.0, 1.5],
        &[0.0, 0.5, 1.0, 0.4],
    );
    // The x axis names eps*; the marks scale as the curves: A's from its summary.json,
    // REF's (no summary.json) computed from its tensile.csv by the crate's rules.
    assert!(
        f["xlabel"]
            .as_str()
            .unwrap()
            .ends_with("= 0.4: strain at REF's peak stress"),
        "{}",
        f["xlabel"]
    );
    assert!(f["ylabel"].as_str().unwrap().contains("REF's peak stress"));
    let sa = summary_curve(&r.tensile_a);
    check_marks(
        &f,
        "A",
        None,
        "summary.json",
        (sa.0, sa.1),
        sa.2.as_ref().map(|(e, m)| (*e, m.as_str())),
        (0.4, 2.5),
        (&scaled(&a["strain"], 0.4), &scaled(plotted_stress(&a), 2.5)),
    );
    let p = csv(&peak.join("tensile.csv"));
    let cf = curve_figures(&peak);
    let mode = failure_of(&cf);
    check_marks(
        &f,
        "REF",
        None,
        "tensile.csv",
        (cf.strain_at_peak, cf.peak_stress),
        mode.as_ref().map(|(e, m)| (*e, m.as_str())),
        (0.4, 2.5),
        (&scaled(&p["strain"], 0.4), &scaled(&p["stress"], 2.5)),
    );
    check_smoothed(
        &f,
        "B",
        None,
        &scaled(&b["strain"], 0.4),
        &scaled(plotted_stress(&b), 2.5),
    );
    check_series(
        &f,
        "measured A",
        "stress",
        &[0.0, 0.5, 1.0],
        &[0.0, 0.8, 0.6],
    );
    let f = figure(&out, "width");
    assert!(
        series(&f, "measured A", "width_ratio").is_empty(),
        "no measured width given"
    );
    check_series(
        &f,
        "B",
        "width_ratio",
        &scaled(&b["strain"], 0.4),
        &b["width_ratio"],
    );
    // The reference 1/(1 + strain) in the true strain (to REF's 0.8), drawn at eps/eps*.
    check_width_reference(&f, 0.8, 0.4);
    assert!(f["xlabel"]
        .as_str()
        .unwrap()
        .ends_with("= 0.4: strain at REF's peak stress"));
    assert!(!out.join("stress-fields.png").exists(), "not asked for");

    // The same reference cannot normalise the stress fields (it has none): refused.
    let o = plot(&[
        s(&peak),
        s(&r.tensile_a),
        "--normalise",
        "ref-peak",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("fields"),
        "{o:?}"
    );

    // A viscous reference whose stress peaks at its first sample after the start (the
    // start-up row at strain 0, 5.0 here, is no material response and left out of the
    // scales): eps* = its largest strain, the stress scale that first sample's 3.0.
    let viscous = synthetic_tensile(
        "ref-viscous",
        &[
            (0.0, 5.0, 1.0),
            (0.25, 3.0, 0.9),
            (0.5, 2.0, 0.8),
            (1.0, 1.0, 0.6),
        ],
    );
    let out2 = temp_dir("combined-viscous");
    let (_, err) = plot_ok(&[
        s(&viscous),
        s(&r.tensile_a),
        "--normalise",
        "ref-viscous",
        "--figure",
        "stress-strain",
        "--out",
        s(&out2),
    ]);
    assert!(err.contains("first sample"), "{err}");
    let f = figure(&out2, "stress-strain");
    assert!(
        f["xlabel"]
            .as_str()
            .unwrap()
            .ends_with("= 1: ref-viscous's largest strain (its stress peaks at the first sample)"),
        "{}",
        f["xlabel"]
    );
    assert_eq!(f["scales"]["strain"], 1.0);
    assert_eq!(f["scales"]["stress"], 3.0);
    check_series(
        &f,
        "tensile-a",
        "stress",
        &a["strain"],
        &scaled(plotted_stress(&a), 3.0),
    );

    // Two real films: stress-fields rows per run, colours by A's maximum pi_yy.
    let out3 = temp_dir("combined-fields");
    plot_ok(&[
        s(&r.tensile_a),
        s(&r.tensile_b),
        "--normalise",
        "tensile-a",
        "--out",
        s(&out3),
    ]);
    let sa = snapshots(&r.tensile_a);
    let sb = snapshots(&r.tensile_b);
    let top = max(&sa.iter().flat_map(|s| s.2.clone()).collect::<Vec<_>>());
    let f = figure(&out3, "stress-fields");
    assert_eq!(run_labels(&f), ["tensile-a", "tensile-b"]);
    let ss = series(&f, "tensile-b", "pi_yy");
    assert_eq!(ss.len(), 5);
    for (s, (file, _, pyy)) in ss.iter().zip(&sb) {
        assert_eq!(s["file"], file.as_str());
        close(
            s["sum_y"].as_f64().unwrap(),
            sum(pyy) / top,
            &format!("B {file}"),
        );
        close(
            s["sum_colour"].as_f64().unwrap(),
            sum(pyy) / top,
            &format!("B {file} colours"),
        );
    }
    // One normalised colour scale over both rows, its bar stating A's largest pi_yy.
    let shown: Vec<f64> = sa.iter().chain(&sb).flat_map(|s| s.2.clone()).collect();
    for c in f["colour"].as_array().unwrap() {
        assert_eq!(c["unit"], "normalised");
        close(
            c["vmin"].as_f64().unwrap(),
            min(&shown) / top,
            "normalised vmin",
        );
        close(
            c["vmax"].as_f64().unwrap(),
            max(&shown) / top,
            "normalised vmax",
        );
        close(
            c["reference_max"].as_f64().unwrap(),
            top,
            "the bar's reference maximum",
        );
        assert_eq!(c["reference_unit"], "model units");
        assert!(c["bar"].as_str().unwrap().contains("tensile-a's largest"));
    }
    let f = figure(&out3, "stress-strain");
    // The reference's scales are its summary.json curve figures (the smoothed peak), the
    // plotted stress its load-cell average.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(r.tensile_a.join("summary.json")).unwrap())
            .unwrap();
    let curve = &summary["final"]["curve"];
    let (s_max, e_star) = (
        curve["peak_stress"].as_f64().unwrap(),
        curve["strain_at_peak"].as_f64().unwrap(),
    );
    assert_eq!(f["scales"]["stress"].as_f64(), Some(s_max));
    assert_eq!(f["scales"]["strain"].as_f64(), Some(e_star));
    check_series(
        &f,
        "tensile-b",
        "stress",
        &scaled(&b["strain"], e_star),
        &scaled(plotted_stress(&b), s_max),
    );
    // tensile-a's own marks sit at its scales: (1, 1).
    let m = entry(&f, "marks", "tensile-a", None);
    close(
        m["peak_strain"].as_f64().unwrap(),
        1.0,
        "reference peak at eps*",
    );
    close(
        m["peak_stress"].as_f64().unwrap(),
        1.0,
        "reference peak at its stress",
    );
    let sb_ = summary_curve(&r.tensile_b);
    check_marks(
        &f,
        "tensile-b",
        None,
        "summary.json",
        (sb_.0, sb_.1),
        sb_.2.as_ref().map(|(e, m)| (*e, m.as_str())),
        (e_star, s_max),
        (
            &scaled(&b["strain"], e_star),
            &scaled(plotted_stress(&b), s_max),
        ),
    );
    figure(&out3, "width");
}

#[test]
fn a_nan_is_reported_and_left_out() {
    if !plotting_available() {
        return;
    }
    let d = synthetic_tensile(
        "nan",
        &[
            (0.0, 1.0, 1.0),
            (0.1, 2.0, 0.9),
            (0.2, f64::NAN, 0.8),
            (0.3, 1.5, 0.7),
        ],
    );
    let (_, err) = plot_ok(&[s(&d)]);
    assert!(
        err.contains("non-finite") && err.contains("stress (line 4)"),
        "{err}"
    );
    let f = figure(&d, "stress-strain");
    assert_eq!(f["non_finite"], 1);
    check_series(&f, "nan", "stress", &[0.0, 0.1, 0.3], &[1.0, 2.0, 1.5]);
    // Smoothed over the finite rows.
    check_smoothed(&f, "nan", None, &[0.0, 0.1, 0.3], &[1.0, 2.0, 1.5]);
    let f = figure(&d, "width");
    assert_eq!(f["non_finite"], 0);
    assert_eq!(f["n_points"], 4);
}

#[test]
fn a_directory_without_outputs_is_an_error() {
    if !plotting_available() {
        return;
    }
    let d = temp_dir("empty");
    let o = plot(&[s(&d)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no output scripts/plot can draw"), "{err}");
    assert!(!d.join("figures.json").exists());
    let o = plot(&[s(&d.join("missing"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no such directory"));
    // A header without data rows (a run stopped before its first sample) is no figure.
    std::fs::write(d.join("saos.csv"), "omega,g_storage,g_loss\n").unwrap();
    let o = plot(&[s(&d)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no data") && err.contains("nothing to plot"),
        "{err}"
    );
    assert!(!d.join("moduli.png").exists());
}

/// Physical units: runs whose case has [units] are plotted in Pa and rad/s from their
/// physical columns, and a measured curve must be in the same units as the runs (its header
/// names them): Pa against a run without [units], or model units against one with, exits 2
/// naming the file; with --normalise both kinds are allowed.
#[test]
fn measured_curves_in_pa_need_runs_with_units() {
    if !plotting_available() {
        return;
    }
    let r = runs();
    let units = ["units.time=0.01", "units.stress=2.0e4"];
    let tensile_si = temp_dir("tensile-si");
    run_case(
        "cases/validation/tensile-newtonian.toml",
        &[
            "tensile.final_strain=0.2",
            "tensile.snapshot_strains=[0.05,0.1,0.15]",
            units[0],
            units[1],
        ],
        &tensile_si,
    );
    let saos_si = temp_dir("saos-si");
    run_case(
        "cases/micro/saos-oldroyd-b.toml",
        &["saos.n_omega=4", units[0], units[1]],
        &saos_si,
    );
    let out = temp_dir("units-measured");
    let tensile_pa = out.join("tensile-pa.csv");
    std::fs::write(
        &tensile_pa,
        "strain,stress_pa\n0.05,9000\n0.1,9500\n0.2,8000\n",
    )
    .unwrap();
    let tensile_model = out.join("tensile-model.csv");
    std::fs::write(&tensile_model, "strain,stress\n0.05,0.4\n0.1,0.45\n").unwrap();
    let moduli_pa = out.join("moduli-pa.csv");
    std::fs::write(
        &moduli_pa,
        "omega_rad_s,g_storage_pa,g_loss_pa\n10,300,2000\n100,10000,10000\n1000,19000,2000\n",
    )
    .unwrap();
    let arg = |label: &str, p: &Path| format!("{label}={}", s(p));

    // Pa against runs without [units]: exit 2, the file and the remedy named.
    for (run, label, m) in [
        (&r.tensile_a, "tensile-a", &tensile_pa),
        (&r.saos_a, "saos-a", &moduli_pa),
    ] {
        let o = plot(&[s(run), "--measured", &arg(label, m)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(s(m)) && err.contains("[units]") && err.contains("physical units"),
            "{err}"
        );
    }
    // Model units against a run with [units]: exit 2 as well.
    let o = plot(&[
        s(&tensile_si),
        "--measured",
        &arg("tensile-si", &tensile_model),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(s(&tensile_model)) && err.contains("model units"),
        "{err}"
    );

    // Pa against Pa: plotted from the physical columns.
    plot_ok(&[
        s(&tensile_si),
        "--measured",
        &arg("tensile-si", &tensile_pa),
    ]);
    let t = csv(&tensile_si.join("tensile.csv"));
    for (model, pa) in [("stress", "stress_pa"), ("stress_mean", "stress_mean_pa")] {
        let expect: Vec<f64> = t[model].iter().map(|x| x * 2.0e4).collect();
        assert_eq!(t[pa], expect, "{pa} = {model} x units.stress");
    }
    let f = figure(&tensile_si, "stress-strain");
    assert_eq!(f["units"], "physical");
    check_series(
        &f,
        "tensile-si",
        "stress",
        &t["strain"],
        &t["stress_mean_pa"],
    );
    assert_eq!(
        series(&f, "tensile-si", "stress")[0]["column"],
        "stress_mean_pa"
    );
    // The marks in Pa: summary.json's (model units) times units.stress.
    let sc = summary_curve(&tensile_si);
    check_marks(
        &f,
        "tensile-si",
        None,
        "summary.json",
        (sc.0, sc.1 * 2.0e4),
        sc.2.as_ref().map(|(e, m)| (*e, m.as_str())),
        (1.0, 1.0),
        (&t["strain"], &t["stress_mean_pa"]),
    );
    assert!(f["ylabel"].as_str().unwrap().contains("[Pa]"));
    // The stress fields' colours in Pa: pi_yy times units.stress, limits the smallest and
    // largest shown.
    let snaps = snapshots(&tensile_si);
    assert_eq!(snaps.len(), 3);
    let fields = figure(&tensile_si, "stress-fields");
    let all: Vec<f64> = snaps.iter().flat_map(|s| s.2.clone()).collect();
    let c = &fields["colour"][0];
    assert_eq!(c["unit"], "Pa");
    assert!(c["bar"].as_str().unwrap().contains("[Pa]"));
    close(c["vmin"].as_f64().unwrap(), min(&all) * 2.0e4, "vmin in Pa");
    close(c["vmax"].as_f64().unwrap(), max(&all) * 2.0e4, "vmax in Pa");
    for (s, (file, _, pyy)) in series(&fields, "tensile-si", "pi_yy").iter().zip(&snaps) {
        close(
            s["sum_colour"].as_f64().unwrap(),
            sum(pyy) * 2.0e4,
            &format!("{file} colours in Pa"),
        );
    }
    let m = csv(&tensile_pa);
    check_series(
        &f,
        "measured tensile-si",
        "stress",
        &m["strain"],
        &m["stress_pa"],
    );
    plot_ok(&[s(&saos_si), "--measured", &arg("saos-si", &moduli_pa)]);
    let t = csv(&saos_si.join("saos.csv"));
    let f = figure(&saos_si, "moduli");
    assert_eq!(f["units"], "physical");
    for q in ["g_storage", "g_loss"] {
        let pa = format!("{q}_pa");
        check_series(&f, "saos-si", q, &t["omega_rad_s"], &t[&pa]);
        let m = csv(&moduli_pa);
        check_series(&f, "measured saos-si", q, &m["omega_rad_s"], &m[&pa]);
    }
    let w: Vec<f64> = t["omega"].iter().map(|w| w / 0.01).collect();
    assert_eq!(t["omega_rad_s"], w, "omega_rad_s = omega / units.time");
    // A run without [units] stays in model units.
    plot_ok(&[s(&r.saos_a)]);
    assert_eq!(figure(&r.saos_a, "moduli")["units"], "model");

    // --normalise: dimensionless, both kinds at once, each by its own reference.
    let moduli_model = out.join("moduli-model.csv");
    std::fs::write(
        &moduli_model,
        "omega,g_storage,g_loss\n0.1,0.01,0.1\n1,0.5,0.5\n10,1.0,0.1\n",
    )
    .unwrap();
    let both = temp_dir("units-normalised");
    let labelled = |reference: &str, measured: &[(&str, &Path)]| -> Vec<String> {
        let mut a: Vec<String> = [s(&r.saos_a), s(&saos_si), "--labels", "A,B", "--normalise"]
            .iter()
            .map(|x| x.to_string())
            .collect();
        a.push(reference.to_string());
        for (label, m) in measured {
            a.push("--measured".into());
            a.push(arg(label, m));
        }
        a.extend(["--out".to_string(), s(&both).to_string()]);
        a
    };
    let args = labelled("B", &[("A", &moduli_model), ("B", &moduli_pa)]);
    plot_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let f = figure(&both, "moduli");
    assert_eq!(f["units"], "normalised");
    let a = csv(&r.saos_a.join("saos.csv"));
    let (g0, w0) = (max(&t["g_storage"]), max(&t["omega"]));
    // The runs by B's model columns...
    check_series(
        &f,
        "A",
        "g_storage",
        &scaled(&a["omega"], w0),
        &scaled(&a["g_storage"], g0),
    );
    // ... the measured B (Pa) by itself, the measured A (model units, no measured B in
    // model units) by the simulated B's scales.
    let mp = csv(&moduli_pa);
    check_series(
        &f,
        "measured B",
        "g_storage",
        &scaled(&mp["omega_rad_s"], max(&mp["omega_rad_s"])),
        &scaled(&mp["g_storage_pa"], max(&mp["g_storage_pa"])),
    );
    let mm = csv(&moduli_model);
    check_series(
        &f,
        "measured A",
        "g_storage",
        &scaled(&mm["omega"], w0),
        &scaled(&mm["g_storage"], g0),
    );
    // A curve in Pa without a measured reference in Pa goes by the simulated reference's
    // scales in Pa and rad/s, which need its [units]: A has none, an error...
    let args = labelled("A", &[("B", &moduli_pa)]);
    let o = plot(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("[units]") && err.contains(s(&moduli_pa)),
        "{err}"
    );
    // ... B has them: its scales times units.stress, over units.time.
    let args = labelled("B", &[("A", &moduli_pa)]);
    plot_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let f = figure(&both, "moduli");
    check_series(
        &f,
        "measured A",
        "g_storage",
        &scaled(&mp["omega_rad_s"], w0 / 0.01),
        &scaled(&mp["g_storage_pa"], g0 * 2.0e4),
    );
}

/// A synthetic calibration.json of the scene `calibrate` (points, chosen, families with a
/// K_s profile, warnings) over the synthetic sweep, with `fit` as given (may be null).
/// Point 0 lies outside the simulated window (its fits and residuals null).
fn calibration_json(fit: Value) -> Value {
    let omega = [0.05, 0.1, 0.2, 0.5, 1.0];
    let gs = [0.2, 0.3, 0.45, 0.7, 1.0];
    let gl = [0.8, 1.1, 1.7, 3.0, 4.5];
    let points: Vec<Value> = (0..omega.len())
        .map(|i| {
            let inside = i > 0;
            let (fs, fl) = (gs[i] * (1.0 + 0.02 * i as f64), gl[i] * (1.0 - 0.01 * i as f64));
            serde_json::json!({
                "omega": omega[i], "g_storage": gs[i], "g_loss": gl[i],
                "omega_model": 30.0 * omega[i], "inside": inside,
                "g_storage_fit": if inside { Value::from(fs) } else { Value::Null },
                "g_loss_fit": if inside { Value::from(fl) } else { Value::Null },
                "residual_storage": if inside { Value::from((fs / gs[i]).ln()) } else { Value::Null },
                "residual_loss": if inside { Value::from((fl / gl[i]).ln()) } else { Value::Null },
            })
        })
        .collect();
    let profile = |c: f64| -> Vec<Value> {
        [25.0, 40.0, 60.0, 80.0, 100.0]
            .iter()
            .map(|k: &f64| serde_json::json!({"k_s": k, "error": 0.05 + c * (k / 60.0f64).ln().powi(2)}))
            .collect()
    };
    serde_json::json!({
        "max_error": 0.2,
        "chosen": {"k_s": 62.5, "c_d": 3, "phi_gel": 0.69, "eta": 5.0, "omega_scale": 30.0,
                   "g_scale": 17.5, "error": 0.07, "covered": 4, "points": 5,
                   "k_s_rel_err": 0.06, "k_s_range": [52.0, 74.0], "eta_p_micro": 15.0},
        "units": {"time": 30.0, "micro_stress": 1.0 / 17.5, "note": "..."},
        "warnings": ["one point outside the window", "K_s poorly determined"],
        "points": points,
        "families": [
            {"c_d": 2, "phi_gel": 0.69, "eta": 5.0, "k_s": 50.0, "error": 0.4, "covered": 4,
             "profile": profile(2.0)},
            {"c_d": 3, "phi_gel": 0.69, "eta": 5.0, "k_s": 62.5, "error": 0.07, "covered": 4,
             "profile": profile(1.0)},
        ],
        "fit": fit,
        "measured": {"file": "measured.csv", "omega": omega, "g_storage": gs, "g_loss": gl},
        "omegas": [3.0, 30.0],
    })
}

/// The synthetic sweep as a calibration.csv with the new phi_gel, eta columns.
fn calibration_csv_with_families() -> String {
    let mut t =
        String::from("k_s,c_d,omega,g_storage,g_loss,g_storage_err,g_loss_err,phi_gel,eta\n");
    for k in KS {
        for c in CD {
            for w in OMEGA {
                let g = g_cal(k, c, w);
                t += &format!(
                    "{k},{c},{w},{g},{},{},{},0.69,5\n",
                    0.1 * g,
                    0.02 * g,
                    0.002 * g
                );
            }
        }
    }
    t
}

/// Values of `key` over the points of `j` (inside or outside the window), null left out.
fn point_values(j: &Value, key: &str, inside: bool) -> Vec<f64> {
    j["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["inside"].as_bool() == Some(inside))
        .filter_map(|p| p[key].as_f64())
        .collect()
}

#[test]
fn a_calibration_json_with_points_gets_the_calibration_fit_figure() {
    if !plotting_available() {
        return;
    }
    let d = temp_dir("cal-fit");
    std::fs::write(d.join("calibration.csv"), calibration_csv_with_families()).unwrap();
    let (cc, a, b) = FIT;
    let j = calibration_json(serde_json::json!({"c": cc, "a": a, "b": b}));
    std::fs::write(d.join("calibration.json"), j.to_string()).unwrap();
    let (out, _) = plot_ok(&[s(&d)]);
    assert!(out.contains("calibration-fit.png"), "{out}");
    let f = figure(&d, "calibration-fit");
    assert_eq!(f["non_finite"], 0);
    for inside in [true, false] {
        let w = point_values(&j, "omega", inside);
        for q in ["g_storage", "g_loss"] {
            let name = if inside {
                q.to_string()
            } else {
                format!("{q}_outside")
            };
            check_series(&f, "cal-fit", &name, &w, &point_values(&j, q, inside));
        }
    }
    let w_in = point_values(&j, "omega", true);
    assert_eq!(w_in.len(), 4);
    for q in [
        "g_storage_fit",
        "g_loss_fit",
        "residual_storage",
        "residual_loss",
    ] {
        check_series(&f, "cal-fit", q, &w_in, &point_values(&j, q, true));
    }
    // The chosen family's (c_d = 3) K_s profile.
    let prof = j["families"][1]["profile"].as_array().unwrap();
    let pk: Vec<f64> = prof.iter().map(|p| p["k_s"].as_f64().unwrap()).collect();
    let pe: Vec<f64> = prof.iter().map(|p| p["error"].as_f64().unwrap()).collect();
    check_series(&f, "cal-fit", "profile", &pk, &pe);
    assert_eq!(series(&f, "cal-fit", "profile")[0]["c_d"], 3);
    let info = &f["calibration_fit"]["cal-fit"];
    assert_eq!(info["warnings"], 2);
    assert_eq!(info["inside"], 4);
    assert_eq!(info["points"], 5);
    assert_eq!(info["k_s"], 62.5);
    assert_eq!(info["max_error"], 0.2);
    close(info["window"][0].as_f64().unwrap(), 0.1, "window low");
    close(info["window"][1].as_f64().unwrap(), 1.0, "window high");
    // Without units.measured_omega / measured_stress: measured units, not Pa.
    assert_eq!(f["units"], "measured");
    assert_eq!(info["measured_units"]["g"], Value::Null);
    // The older calibration figures still come from the same run.
    let k = figure(&d, "calibration-ks");
    assert_eq!(
        k["calibration"]["cal-fit"]["fit_lines"].as_u64(),
        Some(CD.len() as u64)
    );
    let ss = series(&k, "cal-fit", "g_storage");
    assert_eq!(ss.len(), CD.len());
    assert!(ss.iter().all(|s| s["phi_gel"] == 0.69 && s["eta"] == 5.0));
    figure(&d, "calibration-cd");

    // Named units: the axes (and figures.json) say so.
    let mut j2 = j.clone();
    j2["units"]["measured_omega"] = "rad/s".into();
    j2["units"]["measured_stress"] = "Pa".into();
    std::fs::write(d.join("calibration.json"), j2.to_string()).unwrap();
    plot_ok(&[s(&d), "--figure", "calibration-fit"]);
    let f = figure(&d, "calibration-fit");
    assert_eq!(f["units"], "named");
    assert_eq!(f["calibration_fit"]["cal-fit"]["measured_units"]["g"], "Pa");
}

#[test]
fn a_calibration_without_a_power_law_draws_no_fit_line() {
    if !plotting_available() {
        return;
    }
    let d = temp_dir("cal-nofit");
    std::fs::write(d.join("calibration.csv"), calibration_csv_with_families()).unwrap();
    std::fs::write(
        d.join("calibration.json"),
        calibration_json(Value::Null).to_string(),
    )
    .unwrap();
    let (_, err) = plot_ok(&[s(&d), "--figure", "calibration"]);
    assert!(err.contains("fit is null"), "{err}");
    let f = figure(&d, "calibration-ks");
    let cal = &f["calibration"]["cal-nofit"];
    assert_eq!(cal["fit"], Value::Null);
    assert_eq!(cal["fit_lines"], 0);
    // The chosen star on the sweep's own G'(K_s) at c_d = 3 (linear in ln K_s).
    assert_eq!(cal["chosen"]["from"], "sweep");
    let (k, k0, k1) = (62.5f64, 50.0f64, 100.0f64);
    let (g0, g1) = (g_cal(k0, 3.0, 30.0), g_cal(k1, 3.0, 30.0));
    let expect = g0 + (g1 - g0) * (k / k0).ln() / (k1 / k0).ln();
    close(cal["chosen"]["g_storage"].as_f64().unwrap(), expect, "star");
    for c in CD {
        let ss: Vec<_> = series(&f, "cal-nofit", "g_storage")
            .into_iter()
            .filter(|s| s["c_d"].as_f64() == Some(c))
            .collect();
        assert_eq!(ss.len(), 1);
    }
    assert_eq!(
        figure(&d, "calibration-cd")["calibration"]["cal-nofit"]["fit_lines"],
        0
    );
    figure(&d, "calibration-fit");
}

/// Linear interpolation of (xs, ys) (xs increasing) at x.
fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.iter().position(|&v| v >= x).unwrap();
    if xs[i] == x {
        return ys[i];
    }
    ys[i - 1] + (ys[i] - ys[i - 1]) * (x - xs[i - 1]) / (xs[i] - xs[i - 1])
}

#[test]
fn a_measured_tensile_curve_of_the_runs_label_is_compared() {
    if !plotting_available() {
        return;
    }
    // Simulated = 1.1 x measured on the simulated range: a relative L2 distance of 10%,
    // peak stress +10% at the same strain. The row at strain 0 (9.0, the impulsive start)
    // is left out; the measured point at 0.5 is beyond the simulated strains.
    let f_meas = |e: f64| interp(&[0.1, 0.2, 0.3, 0.4, 0.5], &[1.0, 2.0, 3.0, 2.5, 1.0], e);
    let strains = [0.0, 0.1, 0.2, 0.3, 0.4];
    let rows: Vec<(f64, f64, f64)> = strains
        .iter()
        .map(|&e| (e, if e == 0.0 { 9.0 } else { 1.1 * f_meas(e) }, 1.0))
        .collect();
    let d = synthetic_tensile("cmp", &rows);
    let me = [0.1, 0.15, 0.2, 0.3, 0.35, 0.5];
    let ms: Vec<f64> = me.iter().map(|&e| f_meas(e)).collect();
    let m = d.join("measured.csv");
    let mut text = String::from("strain,stress\n");
    for (e, s) in me.iter().zip(&ms) {
        text += &format!("{e},{s}\n");
    }
    std::fs::write(&m, text).unwrap();
    let (_, err) = plot_ok(&[
        s(&d),
        "--figure",
        "stress-strain",
        "--measured",
        &format!("cmp={}", s(&m)),
    ]);
    assert!(err.contains("relative L2 distance 10.0%"), "{err}");
    let f = figure(&d, "stress-strain");
    let c = &f["comparisons"].as_array().unwrap()[0];
    assert_eq!(c["run"], "cmp");
    assert_eq!(c["units"], "model");
    assert_eq!(c["column"], "stress");
    // Independently: the simulated curve (strain > 0) at the measured strains inside it.
    let (sx, sy): (Vec<f64>, Vec<f64>) = rows[1..].iter().map(|r| (r.0, r.1)).unzip();
    let inside: Vec<usize> = (0..me.len()).filter(|&i| me[i] <= 0.4).collect();
    assert_eq!(c["points"].as_u64(), Some(inside.len() as u64));
    let num: f64 = inside
        .iter()
        .map(|&i| (interp(&sx, &sy, me[i]) - ms[i]).powi(2))
        .sum();
    let den: f64 = inside.iter().map(|&i| ms[i].powi(2)).sum();
    let l2 = (num / den).sqrt();
    close(c["relative_l2"].as_f64().unwrap(), l2, "relative L2");
    assert!((l2 - 0.1).abs() < 1e-12, "closed form: {l2}");
    close(
        c["simulated"]["peak_stress"].as_f64().unwrap(),
        3.3,
        "sim peak",
    );
    close(
        c["simulated"]["strain_at_peak"].as_f64().unwrap(),
        0.3,
        "sim eps",
    );
    close(c["measured"]["peak_stress"].as_f64().unwrap(), 3.0, "peak");
    close(
        c["measured"]["strain_at_peak"].as_f64().unwrap(),
        0.3,
        "eps",
    );
    close(
        c["peak_stress_rel_diff"].as_f64().unwrap(),
        0.1,
        "peak diff",
    );
    close(
        c["strain_at_peak_rel_diff"].as_f64().unwrap(),
        0.0,
        "eps diff",
    );
    // A measured curve of another label is drawn, not compared.
    plot_ok(&[
        s(&d),
        "--figure",
        "stress-strain",
        "--measured",
        &format!("other={}", s(&m)),
    ]);
    assert!(figure(&d, "stress-strain").get("comparisons").is_none());
}

/// The synthetic seed k (1-3) of sample S: a start-up spike at strain 0, a peak near 0.3
/// with a little noise, the load gone from `drop` on (seed 1 with its bonds broken there,
/// seed 2 without; seed 3 does not fail); seeds 1 and 2 sampled every 0.05 to 1.0, seed 3
/// every 0.1 to 0.8 (so the common strain range is 0.1-0.8 and seed 3 is interpolated).
fn seed_rows(k: usize) -> Vec<(f64, f64, f64, f64)> {
    let (a, drop, step, n) = match k {
        1 => (2.0, Some(0.7), 0.05, 20),
        2 => (2.4, Some(0.55), 0.05, 20),
        _ => (1.8, None, 0.1, 8),
    };
    (0..=n)
        .map(|i| {
            let e = (i as f64 * step * 1000.0).round() / 1000.0;
            let gone = drop.is_some_and(|d| e >= d);
            let noise = 0.05 * (((7 * i + k) % 3) as f64 - 1.0);
            let s = if e == 0.0 {
                6.0
            } else if gone {
                0.01
            } else {
                a * (e / 0.3) * (1.0 - e / 0.3).exp() + noise
            };
            let b = if gone && k == 1 { 0.3 } else { 0.01 };
            (e, s, 1.0 / (1.0 + e) + 0.01 * k as f64 * e, b)
        })
        .collect()
}

#[test]
fn seeds_of_one_sample_are_drawn_as_their_mean_and_min_max_band() {
    if !plotting_available() {
        return;
    }
    let seeds: Vec<PathBuf> = (1..=3)
        .map(|k| synthetic_tensile_broken(&format!("seed-{k}"), &seed_rows(k)))
        .collect();
    // T: one run whose summary.json figures differ from its curve's: they are the marks.
    let t_dir = synthetic_tensile_broken("single-t", &seed_rows(2));
    std::fs::write(
        t_dir.join("summary.json"),
        r#"{"final": {"curve": {"peak_stress": 2.2, "strain_at_peak": 0.35,
            "failure_strain": 0.9, "failure_mode": "network", "min_width_ratio": 0.6}}}"#,
    )
    .unwrap();
    let out = temp_dir("seeds");
    let mut args: Vec<&str> = seeds.iter().map(|d| s(d)).collect();
    args.extend([s(&t_dir), "--labels", "S,S,S,T", "--out", s(&out)]);
    plot_ok(&args);

    let tables: Vec<_> = seeds.iter().map(|d| csv(&d.join("tensile.csv"))).collect();
    let figs: Vec<_> = seeds.iter().map(|d| curve_figures(d)).collect();
    // The data are made so: seeds 1 and 2 fail (1 by its network, 2 by the neck), 3 not.
    let fails: Vec<_> = figs.iter().map(failure_of).collect();
    assert_eq!(fails[0].as_ref().map(|f| f.1.as_str()), Some("network"));
    assert_eq!(fails[1].as_ref().map(|f| f.1.as_str()), Some("neck"));
    assert!(fails[2].is_none());

    let f = figure(&out, "stress-strain");
    assert_eq!(run_labels(&f), ["S", "S", "S", "T"]);
    assert_eq!(f["legend_covers"], 0);
    // Every seed's samples, smoothed curve and marks (computed as the crate does: no
    // summary.json) ...
    for (k, (d, t)) in seeds.iter().zip(&tables).enumerate() {
        let ss: Vec<_> = series(&f, "S", "stress")
            .into_iter()
            .filter(|x| x["dir"] == s(d))
            .collect();
        assert_eq!(ss.len(), 1, "seed {}", k + 1);
        assert_eq!(ss[0]["n"].as_u64().unwrap() as usize, t["stress"].len());
        close(
            ss[0]["sum_y"].as_f64().unwrap(),
            sum(&t["stress"]),
            "seed samples",
        );
        check_smoothed(&f, "S", Some(d), &t["strain"], &t["stress"]);
        check_marks(
            &f,
            "S",
            Some(d),
            "tensile.csv",
            (figs[k].strain_at_peak, figs[k].peak_stress),
            fails[k].as_ref().map(|(e, m)| (*e, m.as_str())),
            (1.0, 1.0),
            (&t["strain"], &t["stress"]),
        );
    }
    // ... their mean and min-max band over the common range, on the union of their strains.
    let smooth: Vec<_> = tables
        .iter()
        .map(|t| running_mean(&t["strain"], &t["stress"]))
        .collect();
    let b = band(&smooth);
    assert_eq!(b.0.len(), 15, "0.1, 0.15, ..., 0.8: {:?}", b.0);
    let g = &f["groups"]["S"];
    assert_eq!(g["seeds"], 3);
    check_band(g, &b, "stress band");
    // The group's peak: the mean (and min, max) of the seeds' peaks; its failure: of the
    // two seeds that failed, each on its smoothed curve.
    let pe: Vec<f64> = figs.iter().map(|c| c.strain_at_peak).collect();
    let ps: Vec<f64> = figs.iter().map(|c| c.peak_stress).collect();
    check_spread(&g["peak"]["strain"], &pe, "peak strain");
    check_spread(&g["peak"]["stress"], &ps, "peak stress");
    let fe: Vec<f64> = fails.iter().flatten().map(|f| f.0).collect();
    let fs: Vec<f64> = fails
        .iter()
        .zip(&smooth)
        .filter_map(|(f, (x, y))| f.as_ref().map(|f| interp(x, y, f.0)))
        .collect();
    assert_eq!(g["failure"]["failed"], 2);
    assert_eq!(g["failure"]["seeds"], 3);
    assert_eq!(
        g["failure"]["modes"],
        serde_json::json!({"network": 1, "neck": 1})
    );
    check_spread(&g["failure"]["strain"], &fe, "failure strain");
    check_spread(&g["failure"]["stress"], &fs, "failure stress");
    // T alone: its summary.json's marks, not its curve's.
    let tt = csv(&t_dir.join("tensile.csv"));
    check_marks(
        &f,
        "T",
        None,
        "summary.json",
        (0.35, 2.2),
        Some((0.9, "network")),
        (1.0, 1.0),
        (&tt["strain"], &tt["stress"]),
    );
    assert!(f["groups"].get("T").is_none(), "one run is no group");

    // The widths: the mean and band of the samples (strain 0 included).
    let f = figure(&out, "width");
    let raw: Vec<_> = tables
        .iter()
        .map(|t| (t["strain"].clone(), t["width_ratio"].clone()))
        .collect();
    let b = band(&raw);
    assert_eq!(b.0.len(), 17, "0, 0.05, ..., 0.8: {:?}", b.0);
    check_band(&f["groups"]["S"], &b, "width band");
    check_width_reference(&f, 1.0, 1.0);

    // Normalised by the seeds: eps* and the stress scale are the means of the seeds' own
    // (without summary.json: each one's largest sample beyond strain 0 and its strain).
    plot_ok(&[
        s(&seeds[0]),
        s(&seeds[1]),
        s(&seeds[2]),
        s(&t_dir),
        "--labels",
        "S,S,S,T",
        "--normalise",
        "S",
        "--figure",
        "stress-strain",
        "--out",
        s(&out),
    ]);
    let f = figure(&out, "stress-strain");
    let own: Vec<(f64, f64)> = tables
        .iter()
        .map(|t| {
            let i = (1..t["stress"].len())
                .max_by(|&a, &b| t["stress"][a].total_cmp(&t["stress"][b]).then(b.cmp(&a)))
                .unwrap();
            (t["strain"][i], t["stress"][i])
        })
        .collect();
    let (e_star, s_star) = (
        own.iter().map(|o| o.0).sum::<f64>() / 3.0,
        own.iter().map(|o| o.1).sum::<f64>() / 3.0,
    );
    close(f["scales"]["strain"].as_f64().unwrap(), e_star, "mean eps*");
    close(f["scales"]["stress"].as_f64().unwrap(), s_star, "mean peak");
    assert_eq!(f["scales"]["reference_seeds"], 3);
    assert!(
        f["xlabel"]
            .as_str()
            .unwrap()
            .ends_with("strain at S's peak stress (mean of 3 seeds)"),
        "{}",
        f["xlabel"]
    );
    let g = &f["groups"]["S"];
    check_spread(
        &g["peak"]["strain"],
        &scaled(&pe, e_star),
        "normalised peak strain",
    );
    check_spread(
        &g["peak"]["stress"],
        &scaled(&ps, s_star),
        "normalised peak stress",
    );
    let scaled_smooth: Vec<_> = smooth
        .iter()
        .map(|(x, y)| (scaled(x, e_star), scaled(y, s_star)))
        .collect();
    check_band(g, &band(&scaled_smooth), "normalised stress band");
    check_marks(
        &f,
        "T",
        None,
        "summary.json",
        (0.35, 2.2),
        Some((0.9, "network")),
        (e_star, s_star),
        (
            &scaled(&tt["strain"], e_star),
            &scaled(&tt["stress"], s_star),
        ),
    );
}
