//! Micro models by region (`[[micro.regions]]`) on the small network film of
//! `cases/validation/tensile-network.toml` (72 fluid particles, 12 rows of 6; rows 0-2 are
//! y < 0.5, rows 9-11 y > 1.5): the bottom clamp rows on `none`, the top ones on the Maxwell
//! surrogate, the gauge section on the network. Checked: cheap particles never create a
//! simulation and `none` ones carry no polymer stress; a `maxwell` region is exactly the
//! `maxwell` model alone; 1 and 2 ranks give the same bits; a restart continues bit for
//! bit; bad regions exit 2 naming the key.

mod common;

use std::path::{Path, PathBuf};

const CASE: &str = "cases/validation/tensile-network.toml";
const MAXWELL: &str = "\n[micro.maxwell]\ng = [5.0]\nlambda = [0.2]\neta_s = 1.0\n";
const CLAMPS: &str = "\n[[micro.regions]]\nmodel = \"none\"\ny_min = 0.0\ny_max = 0.5\n\
                      [[micro.regions]]\nmodel = \"maxwell\"\ny_min = 1.5\ny_max = 2.0\n";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhmm-regions-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn base() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(CASE)).unwrap()
}

/// `text` as a case file `name.toml` in the scratch area.
fn case_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lhmm-regions-{}-cases", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The polymer stress (9 per point, id order, fluid first) of snapshot `file`.
fn polymer_stress(out: &Path, file: &str) -> Vec<f64> {
    let f = hdf5::File::open(out.join(file)).unwrap();
    f.dataset("polymer_stress")
        .unwrap()
        .read_raw::<f64>()
        .unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// `micro.csv` rows: (id, region, model).
fn models(out: &Path) -> Vec<(usize, i64, String)> {
    common::micro_csv(out)
        .into_iter()
        .map(|v| (v[0].parse().unwrap(), v[4].parse().unwrap(), v[5].clone()))
        .collect()
}

fn same_files(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let same = std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap();
        assert!(
            same,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn clamp_regions_run_cheap_models_on_any_ranks_and_restart_bit_for_bit() {
    let case = case_file("clamps", &(base() + MAXWELL + CLAMPS));
    let two = scratch("two");
    common::mpirun_ok(2, &case, &two, &[]);
    let rows = models(&two);
    assert_eq!(rows.len(), 72);
    for (id, region, model) in &rows {
        let row = id % 12;
        let expect = match row {
            0..=2 => (0, "none"),
            9..=11 => (1, "maxwell"),
            _ => (-1, "network"),
        };
        assert_eq!(
            (*region, model.as_str()),
            expect,
            "particle {id} (row {row})"
        );
    }
    let micro = &summary(&two)["final"]["micro"];
    assert_eq!(micro["micro_simulations_created"], 36, "{micro}");
    assert_eq!(micro["regions"][0]["particles"], 18, "{micro}");
    assert_eq!(micro["regions"][1]["model"], "maxwell", "{micro}");
    assert_eq!(micro["outside_regions"], 36, "{micro}");
    for file in ["fields-0000.h5", "fields-0001.h5"] {
        let pi = polymer_stress(&two, file);
        for (id, region, _) in &rows {
            let p = &pi[9 * id..9 * id + 9];
            let zero = p.iter().all(|&x| x == 0.0);
            assert_eq!(
                zero,
                *region == 0,
                "{file}: particle {id} (region {region}): {p:?}"
            );
        }
    }

    // One rank: the same bits.
    let one = scratch("one");
    common::mpirun_ok(1, &case, &one, &[]);
    same_files(
        &two,
        &one,
        &["tensile.csv", "tensile-diagnostics.csv", "micro.csv"],
    );
    for file in ["fields-0000.h5", "fields-0001.h5"] {
        assert!(
            polymer_stress(&two, file) == polymer_stress(&one, file),
            "{file}"
        );
    }

    // Stop halfway, continue in the same directory: the same bits as the whole run.
    let d = scratch("restart");
    common::mpirun_ok(2, &case, &d, &["--set", "tensile.final_strain=0.1"]);
    let log = common::mpirun_ok_in(2, &case, &d, &["--restart", "latest"]);
    assert!(log.contains("restarted from"), "{log}");
    same_files(
        &two,
        &d,
        &["tensile.csv", "tensile-diagnostics.csv", "micro.csv"],
    );
    for dir in [two, one, d] {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn a_maxwell_region_is_the_maxwell_model_alone() {
    // The whole film in one `maxwell` region of the network case, against micro.model =
    // "maxwell" (the network table removed): particle by particle the same stress.
    let text = base();
    let region = "\n[[micro.regions]]\nmodel = \"maxwell\"\ny_min = -1.0\ny_max = 3.0\n";
    let by_region = case_file("all-maxwell-region", &(text.clone() + MAXWELL + region));
    let start = text.find("[micro.network]").unwrap();
    let end = text.find("[coupling]").unwrap();
    let alone = text[..start].replace("model = \"network\"", "model = \"maxwell\"")
        + &text[end..]
        + MAXWELL;
    let alone = case_file("maxwell-alone", &alone);
    let (a, b) = (scratch("by-region"), scratch("alone"));
    common::mpirun_ok(2, &by_region, &a, &[]);
    common::mpirun_ok(2, &alone, &b, &[]);
    assert_eq!(
        summary(&a)["final"]["micro"]["micro_simulations_created"],
        0
    );
    same_files(&a, &b, &["tensile.csv"]);
    for file in ["fields-0000.h5", "fields-0001.h5"] {
        let (pa, pb) = (polymer_stress(&a, file), polymer_stress(&b, file));
        assert!(pa.iter().any(|&x| x != 0.0), "{file}: no polymer stress");
        assert!(
            pa == pb,
            "{file}: the region's stress differs from the model's"
        );
    }
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

#[test]
fn bad_regions_exit_2_naming_the_key() {
    let check = |name: &str, text: String, needles: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"))
            .arg(case_file(name, &text))
            .arg("--check")
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: `{n}` not in\n{err}");
        }
    };
    let region = |body: &str| format!("{}\n[[micro.regions]]\n{body}\n", base());
    check(
        "unordered",
        region("model = \"none\"\ny_min = 1.0\ny_max = 0.5"),
        &["micro.regions[0].y_max", "y_min = 1"],
    );
    check(
        "unordered-x",
        region("model = \"none\"\ny_min = 0.0\ny_max = 0.5\nx_min = 0.6\nx_max = 0.2"),
        &["micro.regions[0].x_max"],
    );
    check(
        "unknown",
        region("model = \"gel\"\ny_min = 0.0\ny_max = 0.5"),
        &["micro.regions[0].model", "oldroyd_b"],
    );
    check(
        "missing-table",
        region("model = \"oldroyd_b\"\ny_min = 0.0\ny_max = 0.5"),
        &["micro.oldroyd_b", "micro.regions[0].model"],
    );
    let channel = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/validation/channel-oldroyd-b.toml"),
    )
    .unwrap();
    check(
        "channel",
        channel + "\n[[micro.regions]]\nmodel = \"none\"\ny_min = 0.0\ny_max = 0.5\n",
        &["micro.regions: only scene tensile"],
    );
}
