//! Scene `channel` through the binary: start-up Couette and Poiseuille profiles against the
//! analytic series (the resolution study is in tests/continuum_channel.rs).

use std::path::Path;
use std::process::Command;

fn run(case: &str, tag: &str) -> serde_json::Value {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("channel-scene-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_lhmm-mpi"))
        .arg(root.join(case))
        .arg("--out")
        .arg(&out)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    assert!(csv.starts_with("time,y,vx,vx_exact\n"));
    assert_eq!(
        csv.lines().count(),
        1 + 3 * 16,
        "three profiles of 16 layers"
    );
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn errors(s: &serde_json::Value) -> Vec<f64> {
    s["final"]["max_relative_error"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_f64().unwrap())
        .collect()
}

#[test]
fn couette_profiles_follow_the_series() {
    let s = run("cases/validation/channel-couette.toml", "couette");
    let e = errors(&s);
    assert!(e.iter().all(|&x| x < 0.01), "{e:?}");
    // Steady shear stress eta U / H on each wall, opposite signs, per unit length Lx.
    let wf = &s["final"]["wall_force"];
    let (bottom, top) = (wf[0][0].as_f64().unwrap(), wf[1][0].as_f64().unwrap());
    assert!(bottom > 0.0 && top < 0.0 && ((bottom + top) / bottom).abs() < 0.02);
}

#[test]
fn poiseuille_profiles_follow_the_series() {
    let e = errors(&run(
        "cases/validation/channel-poiseuille.toml",
        "poiseuille",
    ));
    assert!(e.iter().all(|&x| x < 0.02), "{e:?}");
}
