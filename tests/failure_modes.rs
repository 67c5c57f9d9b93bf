//! What failure is in this model, told apart on films 12 particles across (the resolved
//! film's width): the load's collapse (`src/continuum/curve.rs`: stress (1 + strain)^2 at or
//! below half its maximum to the end) carried by one of three things, each made here on
//! purpose and each read back as its own `failure_mode` in summary.json:
//!
//! - `neck`: a Newtonian film (no network) with particle shifting thins without end, as the
//!   continuum says, until its narrowest section is under 2 particle spacings wide, and parts
//!   there. The strain of that pinch-off is set by the resolution: it moves out when the film
//!   is refined (nx 12 -> 16), while the narrowest width at it stays 1-4 spacings.
//! - `tensile_instability`: the same film without a remedy (and the clumping guard relaxed
//!   so that it runs on) loses its load at a small strain while still 4 or more spacings wide
//!   everywhere, its closest pairs having come within half a spacing: the particles clump
//!   and tear apart inside the film. By default the guard stops such a run (exit 3,
//!   `tests/continuum_tensile.rs`).
//! - `network` (the broken-bond fraction jumping with the load) is told from the other two
//!   by the bonds alone (`src/continuum/curve.rs`'s unit tests; the quick AD3 film of
//!   `tests/psa.rs` fails so). No network film 12 across that we could run here collapses
//!   by the rule: the networks soften (README, "What failure is in this model").

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn out(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("failure_modes")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The curve figures of summary.json (`final.curve`) of a run of `case` with `sets`.
fn curve(name: &str, case: &str, sets: &[&str]) -> Value {
    let dir = out(name);
    let mut all = vec!["checkpoint.at_end=false", "tensile.snapshot_strains=[]"];
    all.extend_from_slice(sets);
    common::run_single_ok(Path::new(case), &dir, &all);
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    eprintln!("{name}: {}", v["final"]["curve"]);
    v["final"]["curve"].clone()
}

fn f(c: &Value, key: &str) -> f64 {
    c[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {c}"))
}

const NEWTONIAN: &str = "cases/validation/tensile-newtonian.toml";

/// The Newtonian film, 2 long and `nx` across, pulled to `strain`.
fn newtonian(name: &str, nx: usize, strain: f64, extra: &[&str]) -> Value {
    let (nx, strain) = (
        format!("tensile.nx={nx}"),
        format!("tensile.final_strain={strain}"),
    );
    let mut sets = vec![nx.as_str(), strain.as_str(), "tensile.length=2"];
    sets.extend_from_slice(extra);
    curve(name, NEWTONIAN, &sets)
}

#[test]
fn a_newtonian_neck_parts_at_the_resolution_and_a_film_without_remedy_tears_wide() {
    // Measured: nx 12 parts at strain 2.26 (narrowest 1.8 dx), nx 16 at 2.98 (1.5 dx). (The
    // scan with the mid window stretched with the film, which averaged the neck over
    // 3 rows x (1 + strain), read 3.0 and 3.3.)
    let coarse = newtonian("neck-12", 12, 2.7, &[]);
    let fine = newtonian("neck-16", 16, 3.4, &["tensile.sample_strain=0.02"]);
    for c in [&coarse, &fine] {
        assert_eq!(c["failure_mode"], "neck", "{c}");
        let w = f(c, "narrowest_at_failure");
        assert!((1.0..4.0).contains(&w), "narrowest at the pinch-off {w} dx");
    }
    let (e12, e16) = (f(&coarse, "failure_strain"), f(&fine, "failure_strain"));
    assert!(
        e16 > e12 + 0.3,
        "the pinch-off moves out with the resolution: {e12} (nx 12) -> {e16} (nx 16)"
    );
    // Measured: the load gone at strain 0.24, the film 9.1 dx wide, pairs at 0.40 dx.
    let relaxed = [
        "tensile.remedy=none",
        "tensile.min_distance=0.001",
        "tensile.density_min=0.01",
        "tensile.density_max=100",
    ];
    let torn = newtonian("torn-12", 12, 0.6, &relaxed);
    assert_eq!(torn["failure_mode"], "tensile_instability", "{torn}");
    assert!(f(&torn, "narrowest_at_failure") >= 4.0);
    assert!(
        f(&torn, "failure_strain") < 0.5 * e12,
        "the tear comes long before the neck would part"
    );
}
