//! `scripts/demo` as a newcomer runs it (with the suite's binary, no set-up or build): a
//! coupled multiscale tensile film on two ranks, past its peak, with its figures and its
//! report. Checks that the run is really multiscale (a network micro simulation per film
//! particle, micro particle-steps done), that it went past the peak, that the figures are
//! written and that the report's numbers are those of summary.json, in Pa.
//!
//! Skipped with a message when the project's `.venv` cannot plot (`scripts/setup` makes it).

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_demo_is_a_coupled_tensile_film_with_its_figures() {
    let venv_ok = Command::new(root().join(".venv/bin/python"))
        .args(["-c", "import matplotlib, numpy, h5py"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !venv_ok {
        eprintln!("skipped: .venv cannot import matplotlib, numpy, h5py (run scripts/setup)");
        return;
    }
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(root().join("scripts/demo"))
        .current_dir(root())
        .env("DEMO_NO_BUILD", "1")
        .env("DEMO_OUT", &out)
        .env("LHMM_BINARY", env!("CARGO_BIN_EXE_lhmm-mpi"))
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("run scripts/demo");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success(),
        "scripts/demo failed\n{stdout}\n{stderr}"
    );

    let case: toml::Table = std::fs::read_to_string(out.join("case.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(case["scene"].as_str(), Some("tensile"));
    assert_eq!(case["micro"]["model"].as_str(), Some("network"));
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let f = &s["final"];
    assert_eq!(s["ranks"].as_u64(), Some(2));
    let film = f["particles"][0].as_u64().unwrap();
    assert_eq!(
        f["micro"]["micro_simulations"].as_u64(),
        Some(film),
        "a box per film particle"
    );
    assert!(f["coupling"]["micro_particle_steps"].as_f64().unwrap() > 1e6);
    let c = &f["curve"];
    let (peak, at) = (
        c["peak_stress"].as_f64().unwrap(),
        c["strain_at_peak"].as_f64().unwrap(),
    );
    let end = f["final_strain"].as_f64().unwrap();
    assert!(end >= 2.0 * at, "past the peak: end {end}, peak at {at}");
    // Past the peak the load has fallen (an elastic-dominated film would keep rising).
    assert!(f["final_stress"].as_f64().unwrap() < peak, "{f}");

    for fig in ["stress-strain", "width", "stress-fields"] {
        for ext in ["png", "pdf"] {
            let p = out.join(format!("{fig}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 5000, "{} missing or empty ({len} bytes)", p.display());
        }
    }
    // The report states the peak in Pa: the summary's figure times [units] stress.
    let unit = s["units"]["stress"].as_f64().unwrap();
    let line = stdout
        .lines()
        .find(|l| l.starts_with("Peak stress"))
        .unwrap_or_else(|| panic!("no peak line in\n{stdout}"));
    let pa: f64 = line.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(
        (pa / (peak * unit) - 1.0).abs() < 1e-3,
        "{line} against {}",
        peak * unit
    );
    assert!(line.contains(" Pa at strain "), "{line}");
    assert!(stdout.contains("paraview "), "{stdout}");
    let _ = std::fs::remove_dir_all(&out);
}
