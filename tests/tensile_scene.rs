//! Scene `tensile` through the binary: the contract columns of `tensile.csv`, VTK snapshots
//! at the requested strains (with `output.fields = "both"`; the HDF5 + XDMF snapshots are
//! checked in tests/fields.rs), the summary, and a clean numerical stop (exit 3, no NaN in the
//! outputs) when the film clumps without a remedy. The physics is judged in
//! tests/continuum_tensile.rs.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(sets: &[&str], tag: &str) -> (Output, PathBuf) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("tensile-scene-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"));
    cmd.arg(root.join("cases/validation/tensile-newtonian.toml"))
        .arg("--out")
        .arg(&out);
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    let o = cmd
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    (o, out)
}

#[test]
fn tensile_scene_writes_the_curve_snapshots_and_summary() {
    let (o, out) = run(
        &[
            "tensile.final_strain=0.3",
            "tensile.sample_strain=0.05",
            "tensile.snapshot_strains=[0.0, 0.3]",
            "output.fields=both",
        ],
        "short",
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("tensile.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("time,strain,stress,width_ratio,broken_bond_fraction,stress_mean")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 7, "strain 0, 0.05, ..., 0.3");
    assert!((rows[6][1] - 0.3).abs() < 1e-9 && rows[6][2] > 0.0);
    assert!(
        (rows[0][3] - 1.0).abs() < 1e-12,
        "d = d0 at strain 0: {}",
        rows[0][3]
    );
    for k in 0..2 {
        let vtk = std::fs::read_to_string(out.join(format!("fields-{k:04}.vtk"))).unwrap();
        assert!(out.join(format!("fields-{k:04}.h5")).exists());
        assert!(vtk.starts_with("# vtk DataFile Version 3.0"));
        for field in [
            "POINTS 460 double",
            "VECTORS velocity",
            "SCALARS density",
            "SCALARS pressure",
            "TENSORS polymer_stress",
            "SCALARS broken_bond_fraction",
        ] {
            assert!(vtk.contains(field), "fields-{k:04}.vtk lacks {field}");
        }
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["scene"], "tensile");
    assert_eq!(s["final"]["snapshots"].as_array().unwrap().len(), 2);
    assert!(s["final"]["steps"].as_u64().unwrap() > 0);
}

#[test]
fn tensile_scene_stops_cleanly_when_the_film_clumps() {
    let (o, out) = run(&["tensile.remedy=none"], "clump");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(3),
        "numerical stop expected:\n{stderr}"
    );
    assert!(
        stderr.contains("tensile.remedy") && !stderr.contains("panicked"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(out.join("tensile.csv")).unwrap();
    assert!(csv.lines().count() > 2 && !csv.to_lowercase().contains("nan"));
}

/// (strain, stress_mean) of `tensile.csv` and the planar-extension estimate of
/// `tensile-diagnostics.csv`, row by row.
fn mean_and_estimate(out: &Path) -> Vec<(f64, f64, f64)> {
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let (t, d) = (read("tensile.csv"), read("tensile-diagnostics.csv"));
    t.lines()
        .skip(1)
        .zip(d.lines().skip(1))
        .map(|(a, b)| {
            let a: Vec<f64> = a.split(',').map(|x| x.parse().unwrap()).collect();
            let b: Vec<f64> = b.split(',').map(|x| x.parse().unwrap()).collect();
            (a[1], a[5], b[2])
        })
        .collect()
}

#[test]
fn a_film_started_in_extension_has_no_start_up_transient() {
    // Started at rest the walls pull impulsively: at strain 0.01 the load-cell stress is
    // more than 1.5 x the Newtonian 4 eta (V/L)(d/d0). Started in the extension the walls
    // impose, it is within 5% of it from the first sample on.
    let sets = ["tensile.final_strain=0.2", "tensile.sample_strain=0.01"];
    let worst = |start: &str| {
        let mut s = sets.to_vec();
        let arg = format!("tensile.start={start}");
        s.push(&arg);
        let (o, out) = run(&s, start);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let rows = mean_and_estimate(&out);
        assert_eq!(rows.len(), 21, "samples at strain 0, 0.01, ..., 0.2");
        rows.iter()
            .filter(|r| r.0 > 0.005)
            .map(|r| (r.1 / r.2 - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (rest, extension) = (worst("rest"), worst("extension"));
    eprintln!("largest |stress_mean / estimate - 1|: rest {rest:.3}, extension {extension:.3}");
    assert!(rest > 0.5, "the impulsive start: {rest}");
    assert!(extension < 0.05, "started in extension: {extension}");
}

#[test]
fn a_coupled_film_takes_no_step_at_round_off_where_a_sample_meets_an_update() {
    // NETWORK_FILM sampled every 0.025 in strain (0.2 in time) and updated every 0.02: the
    // two clocks meet at every sample, where they differ by an ulp (measured: a step of
    // 1.1e-16 closed that gap). That step is not taken.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("tensile-scene-round-off");
    std::fs::create_dir_all(&dir).unwrap();
    let case = dir.join("network-film.toml");
    std::fs::write(&case, common::NETWORK_FILM).unwrap();
    let out = dir.join("out");
    let _ = std::fs::remove_dir_all(&out);
    common::run_single_ok(
        &case,
        &out,
        &["tensile.final_strain=0.1", "tensile.sample_strain=0.025"],
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let dt = &s["final"]["dt_range"];
    let (lo, hi) = (dt[0].as_f64().unwrap(), dt[1].as_f64().unwrap());
    assert!(lo > 1e-9 * hi, "smallest step {lo:e} of largest {hi:e}");
}
