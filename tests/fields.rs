//! Field output in HDF5 with an XDMF index (src/io/fields.rs): every `DataItem` of the XDMF
//! names a dataset that exists in the named HDF5 file with exactly the declared dimensions;
//! the same data give the same bytes; the tensile scene writes its snapshots this way (N
//! particles, increasing times, polymer stress N x 9), `h5dump -H` reads them, and a
//! coupled network film writes the requested micro boxes with valid bond indices.

mod common;

use lhmm::io::fields::{BoxSeries, FieldSeries};
use lhmm::io::output::VtkField;
use lhmm::micro::cell::{Matrix, Vector};
use lhmm::micro::model::BoxSnapshot;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh temporary directory for `tag`.
fn temp_dir(tag: &str) -> PathBuf {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fields-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One DataItem of an XDMF file: (h5 file, dataset, dimensions).
#[derive(Debug, Clone, PartialEq)]
struct Ref {
    file: String,
    dataset: String,
    dims: Vec<usize>,
}

/// What an XDMF file holds: its temporal steps (time of each) and every DataItem.
struct Xdmf {
    times: Vec<f64>,
    items: Vec<Ref>,
    /// (step index, grid name, attribute name, attribute type, dims) of every Attribute.
    attributes: Vec<(usize, String, String, String, Vec<usize>)>,
}

/// Parse `path` as XDMF 3 and check that every DataItem refers to an existing dataset of
/// the named HDF5 file (relative to the XDMF's folder) with exactly the declared dimensions,
/// type and precision.
fn check_xdmf(path: &Path) -> Xdmf {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "Xdmf");
    assert_eq!(root.attribute("Version"), Some("3.0"));
    let domain = root
        .children()
        .find(|n| n.has_tag_name("Domain"))
        .expect("Domain");
    let series = domain
        .children()
        .find(|n| n.has_tag_name("Grid"))
        .expect("the temporal collection");
    assert_eq!(series.attribute("GridType"), Some("Collection"));
    assert_eq!(series.attribute("CollectionType"), Some("Temporal"));
    let dir = path.parent().unwrap();
    let mut out = Xdmf {
        times: Vec::new(),
        items: Vec::new(),
        attributes: Vec::new(),
    };
    let steps: Vec<_> = series
        .children()
        .filter(|n| n.has_tag_name("Grid"))
        .collect();
    for (k, step) in steps.iter().enumerate() {
        let time = step
            .children()
            .find(|n| n.has_tag_name("Time"))
            .and_then(|t| t.attribute("Value"))
            .expect("every step has a Time")
            .parse::<f64>()
            .unwrap();
        out.times.push(time);
        // A uniform grid, or a spatial collection of uniform grids.
        let grids: Vec<_> = if step.attribute("GridType") == Some("Collection") {
            assert_eq!(step.attribute("CollectionType"), Some("Spatial"));
            step.children().filter(|n| n.has_tag_name("Grid")).collect()
        } else {
            vec![*step]
        };
        for g in grids {
            assert_eq!(g.attribute("GridType"), Some("Uniform"));
            let gname = g.attribute("Name").unwrap().to_string();
            let topo = g
                .children()
                .find(|n| n.has_tag_name("Topology"))
                .expect("Topology");
            let elements: usize = topo.attribute("NumberOfElements").unwrap().parse().unwrap();
            let per: usize = topo.attribute("NodesPerElement").unwrap().parse().unwrap();
            let geometry = g
                .children()
                .find(|n| n.has_tag_name("Geometry"))
                .expect("Geometry");
            assert_eq!(geometry.attribute("GeometryType"), Some("XYZ"));
            let item_of = |n: roxmltree::Node| -> Ref {
                let d = n
                    .children()
                    .find(|c| c.has_tag_name("DataItem"))
                    .expect("DataItem");
                assert_eq!(d.attribute("Format"), Some("HDF"));
                let dims: Vec<usize> = d
                    .attribute("Dimensions")
                    .unwrap()
                    .split_whitespace()
                    .map(|x| x.parse().unwrap())
                    .collect();
                let (file, dataset) = d.text().unwrap().trim().split_once(":/").unwrap();
                assert!(
                    !file.contains('/'),
                    "a relative path beside the XDMF: {file}"
                );
                let r = Ref {
                    file: file.to_string(),
                    dataset: dataset.to_string(),
                    dims,
                };
                // The dataset exists with exactly these dimensions and type.
                let h5 = hdf5::File::open(dir.join(file))
                    .unwrap_or_else(|e| panic!("cannot open {file}: {e}"));
                let ds = h5
                    .dataset(dataset)
                    .unwrap_or_else(|e| panic!("{file} lacks /{dataset}: {e}"));
                assert_eq!(ds.shape(), r.dims, "{file}:/{dataset}");
                let dtype = ds.dtype().unwrap();
                let precision: usize = d.attribute("Precision").unwrap().parse().unwrap();
                assert_eq!(dtype.size(), precision, "{file}:/{dataset}");
                match d.attribute("NumberType") {
                    Some("Float") => assert!(dtype.is::<f64>(), "{file}:/{dataset}"),
                    Some("Int") => assert!(dtype.is::<i32>(), "{file}:/{dataset}"),
                    other => panic!("NumberType {other:?}"),
                }
                r
            };
            let conn = item_of(topo);
            assert_eq!(conn.dims.iter().product::<usize>(), elements * per);
            let geo = item_of(geometry);
            assert_eq!(geo.dims.len(), 2);
            assert_eq!(geo.dims[1], 3);
            let n_points = geo.dims[0];
            out.items.push(conn);
            out.items.push(geo);
            for a in g.children().filter(|n| n.has_tag_name("Attribute")) {
                assert_eq!(a.attribute("Center"), Some("Node"));
                let kind = a.attribute("AttributeType").unwrap().to_string();
                let r = item_of(a);
                assert_eq!(r.dims[0], n_points, "one value per node");
                let width = r.dims.get(1).copied().unwrap_or(1);
                let expected = match kind.as_str() {
                    "Scalar" => 1,
                    "Vector" => 3,
                    "Tensor" => 9,
                    other => panic!("AttributeType {other}"),
                };
                assert_eq!(width, expected, "{kind} {:?}", r);
                out.attributes.push((
                    k,
                    gname.clone(),
                    a.attribute("Name").unwrap().to_string(),
                    kind,
                    r.dims.clone(),
                ));
                out.items.push(r);
            }
        }
    }
    out
}

fn read(dir: &Path, file: &str, dataset: &str) -> Vec<f64> {
    let f = hdf5::File::open(dir.join(file)).unwrap();
    f.dataset(dataset).unwrap().read_raw::<f64>().unwrap()
}

fn attr(dir: &Path, file: &str, name: &str) -> f64 {
    let f = hdf5::File::open(dir.join(file)).unwrap();
    f.attr(name).unwrap().read_scalar::<f64>().unwrap()
}

/// Write a small series of 5 points over 3 snapshots into `dir`.
fn small_series(dir: &Path) {
    let mut s = FieldSeries::new(dir, "fields");
    for k in 0..3 {
        let n = 5;
        let points: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, k as f64, 0.0]).collect();
        let rho: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
        let vel: Vec<[f64; 3]> = (0..n).map(|i| [0.0, i as f64, 0.0]).collect();
        let pi: Vec<[f64; 9]> = (0..n).map(|i| [i as f64; 9]).collect();
        let name = s
            .write(
                0.5 * k as f64,
                &[("strain", 0.1 * k as f64)],
                &points,
                &[
                    VtkField::Vector("velocity", &vel),
                    VtkField::Scalar("density", &rho),
                    VtkField::Tensor("polymer_stress", &pi),
                ],
            )
            .unwrap();
        assert_eq!(name, format!("fields-{k:04}.h5"));
    }
    assert_eq!(s.len(), 3);
}

#[test]
fn a_small_series_is_consistent_between_xdmf_and_hdf5() {
    let dir = temp_dir("small");
    small_series(&dir);
    let x = check_xdmf(&dir.join("fields.xdmf"));
    assert_eq!(x.times, vec![0.0, 0.5, 1.0]);
    // 3 steps x (vertices, positions, velocity, density, polymer_stress).
    assert_eq!(x.items.len(), 15);
    let pi: Vec<_> = x
        .attributes
        .iter()
        .filter(|a| a.2 == "polymer_stress")
        .collect();
    assert_eq!(pi.len(), 3);
    assert!(pi.iter().all(|a| a.3 == "Tensor" && a.4 == vec![5, 9]));
    assert_eq!(attr(&dir, "fields-0002.h5", "time"), 1.0);
    assert_eq!(attr(&dir, "fields-0002.h5", "strain"), 0.2);
    assert_eq!(
        read(&dir, "fields-0001.h5", "density"),
        vec![1.0, 1.1, 1.2, 1.3, 1.4]
    );
    assert_eq!(
        read(&dir, "fields-0001.h5", "positions")[3..6],
        [1.0, 1.0, 0.0]
    );
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
    // The same data give the same bytes (no modification times in the files).
    let again = temp_dir("small-again");
    small_series(&again);
    for f in ["fields-0000.h5", "fields-0002.h5", "fields.xdmf"] {
        let a = std::fs::read(dir.join(f)).unwrap();
        let b = std::fs::read(again.join(f)).unwrap();
        assert!(a == b, "{f} differs between two writes of the same data");
    }
}

#[test]
fn a_non_finite_value_is_refused() {
    let dir = temp_dir("nan");
    let mut s = FieldSeries::new(&dir, "fields");
    let e = s
        .write(
            0.0,
            &[],
            &[[0.0; 3]],
            &[VtkField::Scalar("pressure", &[f64::NAN])],
        )
        .unwrap_err();
    assert!(e.to_string().contains("pressure"), "{e}");
    assert!(!dir.join("fields-0000.h5").exists());
}

#[test]
fn a_box_series_has_particles_and_bonds_on_one_geometry() {
    let dir = temp_dir("box");
    let mut s = BoxSeries::new(&dir, 7);
    let snap = BoxSnapshot::<2> {
        time: 0.25,
        cell: Matrix::<2>::new(4.0, 0.5, 0.0, 4.0),
        positions: (0..4).map(|i| Vector::<2>::new(i as f64, 1.0)).collect(),
        velocity: vec![Vector::<2>::zeros(); 4],
        kind: vec![1.0, 1.0, 0.0, 1.0],
        bonds: vec![[0, 1], [1, 3]],
    };
    assert_eq!(s.write(0.25, &snap).unwrap(), "micro-7-0000.h5");
    let no_bonds = BoxSnapshot {
        bonds: Vec::new(),
        ..snap.clone()
    };
    s.write(0.5, &no_bonds).unwrap();
    let x = check_xdmf(&dir.join("micro-7.xdmf"));
    assert_eq!(x.times, vec![0.25, 0.5]);
    assert!(x
        .items
        .iter()
        .any(|r| r.file == "micro-7-0000.h5" && r.dataset == "bonds" && r.dims == vec![2, 2]));
    let f = hdf5::File::open(dir.join("micro-7-0000.h5")).unwrap();
    let cell = f.attr("cell").unwrap().read_raw::<f64>().unwrap();
    assert_eq!(cell, vec![4.0, 0.5, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0]);
    let bonds = f.dataset("bonds").unwrap().read_raw::<i32>().unwrap();
    assert_eq!(bonds, vec![0, 1, 1, 3]);
    // Without bonds the dataset is 0 x 2 and the step has no bond grid.
    let f = hdf5::File::open(dir.join("micro-7-0001.h5")).unwrap();
    assert_eq!(f.dataset("bonds").unwrap().shape(), vec![0, 2]);
    assert!(!x
        .items
        .iter()
        .any(|r| r.file == "micro-7-0001.h5" && r.dataset == "bonds"));
}

/// Run the binary (one rank, no mpirun) on `case` with `--set` overrides into a fresh dir.
fn run(case: &Path, sets: &[&str], tag: &str) -> PathBuf {
    let out = temp_dir(tag);
    common::run_single_ok(case, &out, sets);
    out
}

fn file_size(path: &Path) -> u64 {
    std::fs::metadata(path).unwrap().len()
}

#[test]
fn tensile_scene_writes_hdf5_snapshots_with_an_xdmf_index() {
    let case =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/tensile-newtonian.toml");
    let out = run(
        &case,
        &[
            "tensile.final_strain=0.2",
            "tensile.sample_strain=0.05",
            "tensile.snapshot_strains=[0.0, 0.1, 0.2]",
        ],
        "tensile",
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let particles: usize = summary["final"]["particles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_u64().unwrap() as usize)
        .sum();
    assert_eq!(particles, 460, "10 x 40 fluid + 2 x 30 wall");
    let x = check_xdmf(&out.join("fields.xdmf"));
    assert_eq!(x.times.len(), 3);
    assert!(x.times.windows(2).all(|w| w[1] > w[0]), "{:?}", x.times);
    assert_eq!(x.times[0], 0.0);
    // strain 0.2 of L0 = 4 at V = 0.25: t = 3.2.
    assert!((x.times[2] - 3.2).abs() < 1e-9, "{:?}", x.times);
    for k in 0..3 {
        let names: Vec<&str> = x
            .attributes
            .iter()
            .filter(|a| a.0 == k)
            .map(|a| a.2.as_str())
            .collect();
        assert_eq!(
            names,
            [
                "velocity",
                "density",
                "pressure",
                "polymer_stress",
                "kind",
                "broken_bond_fraction",
                "strain",
                "id"
            ]
        );
        let pi = x
            .attributes
            .iter()
            .find(|a| a.0 == k && a.2 == "polymer_stress")
            .unwrap();
        assert_eq!(pi.4, vec![particles, 9]);
        let file = format!("fields-{k:04}.h5");
        let strain = attr(&out, &file, "strain");
        assert!((strain - [0.0, 0.1, 0.2][k]).abs() < 1e-9, "{strain}");
        // The same strain on every point, for ParaView's colour and threshold filters.
        let field = read(&out, &file, "strain");
        assert_eq!(field.len(), particles);
        assert!(field.iter().all(|&e| e == strain), "{file}: strain field");
        // Points in id order: the id field is 0, 1, 2, ... (the micro boxes' <id>).
        let ids = read(&out, &file, "id");
        assert!(
            ids.iter().enumerate().all(|(i, &v)| v == i as f64),
            "{file}: id field"
        );
        assert_eq!(attr(&out, &file, "time"), x.times[k]);
        // 2D: z = 0, and the tensor's third row and column are zero.
        let pos = read(&out, &file, "positions");
        assert!(pos.chunks(3).all(|p| p[2] == 0.0));
        let pi = read(&out, &file, "polymer_stress");
        assert!(pi
            .chunks(9)
            .all(|t| t[2] == 0.0 && t[5] == 0.0 && t[6..].iter().all(|&v| v == 0.0)));
        // Newtonian: no micro simulations, so no broken bonds; the kinds 0, 1, 2.
        assert!(read(&out, &file, "broken_bond_fraction")
            .iter()
            .all(|&b| b == 0.0));
        let kind = read(&out, &file, "kind");
        assert_eq!(kind.iter().filter(|&&v| v == 0.0).count(), 400);
        eprintln!("{file}: {} bytes", file_size(&out.join(&file)));
    }
    // A polymer stress is there once the film moves (eta_p = 0.9).
    assert!(read(&out, "fields-0002.h5", "polymer_stress")
        .iter()
        .any(|&v| v != 0.0));
    assert!(!out.join("fields-0000.vtk").exists(), "VTK only on request");
    let snaps = summary["final"]["snapshots"].as_array().unwrap();
    assert_eq!(snaps.len(), 3);
    assert_eq!(snaps[1]["file"], "fields-0001.h5");
}

#[test]
fn output_fields_selects_vtk_or_both() {
    let case =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/tensile-newtonian.toml");
    let short = [
        "tensile.final_strain=0.02",
        "tensile.snapshot_strains=[0.02]",
    ];
    let vtk = run(&case, &[short[0], short[1], "output.fields=\"vtk\""], "vtk");
    assert!(vtk.join("fields-0000.vtk").exists());
    assert!(!vtk.join("fields-0000.h5").exists() && !vtk.join("fields.xdmf").exists());
    let text = std::fs::read_to_string(vtk.join("fields-0000.vtk")).unwrap();
    assert!(text.contains("SCALARS broken_bond_fraction double 1"));
    assert!(text.contains("SCALARS strain double 1"));
    let both = run(&case, &[short[0], short[1], "output.fields=both"], "both");
    for f in ["fields-0000.vtk", "fields-0000.h5", "fields.xdmf"] {
        assert!(both.join(f).exists(), "{f} missing");
    }
}

#[test]
fn h5dump_reads_a_written_file() {
    if Command::new("h5dump").arg("--version").output().is_err() {
        eprintln!("h5dump not found (package hdf5-tools, installed by scripts/setup): skipped");
        return;
    }
    let dir = temp_dir("h5dump");
    small_series(&dir);
    let o = Command::new("h5dump")
        .arg("-H")
        .arg(dir.join("fields-0001.h5"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for needle in [
        "DATASET \"positions\"",
        "SIMPLE { ( 5, 3 ) / ( 5, 3 ) }",
        "DATASET \"polymer_stress\"",
        "SIMPLE { ( 5, 9 ) / ( 5, 9 ) }",
        "ATTRIBUTE \"strain\"",
        "ATTRIBUTE \"time\"",
    ] {
        assert!(text.contains(needle), "h5dump -H lacks `{needle}`:\n{text}");
    }
}

#[test]
fn a_coupled_network_film_writes_the_requested_micro_boxes() {
    let dir = temp_dir("network-case");
    let case = dir.join("network-film.toml");
    std::fs::write(&case, common::NETWORK_FILM).unwrap();
    let out = run(&case, &[], "network");
    let x = check_xdmf(&out.join("micro-0.xdmf"));
    // Every 0.1 up to t = 0.4.
    assert_eq!(x.times.len(), 4, "{:?}", x.times);
    for (k, t) in x.times.iter().enumerate() {
        assert!((t - 0.1 * (k + 1) as f64).abs() < 1e-9, "{:?}", x.times);
    }
    for k in 0..4 {
        let file = format!("micro-0-{k:04}.h5");
        let f = hdf5::File::open(out.join(&file)).unwrap();
        let n = f.dataset("positions").unwrap().shape()[0];
        assert_eq!(n, 144);
        let bonds = f.dataset("bonds").unwrap();
        let shape = bonds.shape();
        assert_eq!(shape[1], 2);
        assert!(shape[0] > 50, "a formed network: {shape:?}");
        let idx = bonds.read_raw::<i32>().unwrap();
        assert!(idx.iter().all(|&i| i >= 0 && (i as usize) < n));
        let kind = f.dataset("kind").unwrap().read_raw::<f64>().unwrap();
        assert_eq!(
            kind.iter().filter(|&&g| g == 1.0).count(),
            99,
            "phi_gel 144"
        );
        // Only gel particles are bonded.
        assert!(idx.iter().all(|&i| kind[i as usize] == 1.0));
        let cell = f.attr("cell").unwrap().read_raw::<f64>().unwrap();
        assert!(
            (cell[0] - 12.0).abs() < 0.5 && (cell[4] - 12.0).abs() < 0.5,
            "{cell:?}"
        );
        eprintln!(
            "{file}: {} bytes, {} bonds",
            file_size(&out.join(&file)),
            shape[0]
        );
    }
    // Only the listed box.
    assert!(!out.join("micro-1.xdmf").exists());
    // The film's fields carry each fluid particle's broken-bond fraction (in [0, 1]; 0 for
    // the walls).
    check_xdmf(&out.join("fields.xdmf"));
    let broken = read(&out, "fields-0000.h5", "broken_bond_fraction");
    let kind = read(&out, "fields-0000.h5", "kind");
    assert_eq!(broken.len(), 56);
    assert!(broken.iter().all(|&b| (0.0..=1.0).contains(&b)));
    assert!(broken
        .iter()
        .zip(&kind)
        .all(|(&b, &k)| k == 0.0 || b == 0.0));
    let fluid: Vec<f64> = broken[..32].to_vec();
    assert!(kind[..32].iter().all(|&k| k == 0.0), "fluid ids come first");
    assert!(
        fluid.iter().any(|&b| b > 0.0) && fluid.iter().any(|&b| b != fluid[0]),
        "each particle has its own micro simulation: {fluid:?}"
    );
    // Their mean (in id order) is the film's broken_bond_fraction of the last row.
    let csv = std::fs::read_to_string(out.join("tensile.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let mean = fluid.iter().sum::<f64>() / 32.0;
    assert!((last[4] - mean).abs() < 1e-12, "{} vs {mean}", last[4]);
    eprintln!("broken bond fraction: mean {mean:.4} over the fluid");
}
