//! The PSA study at quick sizes (`cases/psa/`) for the four formulations of the paper, AD1
//! (blank), AD2 (+CTA), AD3 (+AMA) and AD4 (+CTA+AMA):
//! - the linear moduli by SAOS of their gel/sol networks: the paper's ordering at the top
//!   frequency, G'(AD3) > G'(AD1) > G'(AD4) > G'(AD2), and AD2 liquid-like (G'' > G' at low
//!   frequency), each judged beyond the standard errors of the realizations;
//! - the tensile signatures on the resolved film (12 x 24 macro particles, the semi-implicit
//!   coupling), read from each run's `tensile.csv` through the curve figures of
//!   `lhmm::continuum::curve` (failure detected from the curve, not by construction): the
//!   orderings that `docs/resolved-study.md` finds separated over seeds 1-4, on seed 1;
//!   and the figures of `scripts/plot` drawn from the four runs.

mod common;

use lhmm::continuum::curve::{CurveFigures, FailureMode, Point};
use std::path::{Path, PathBuf};

/// (omega, G', G'', stderr G', stderr G'') rows of a `saos.csv`.
fn moduli(out: &Path) -> Vec<[f64; 5]> {
    let text = std::fs::read_to_string(out.join("saos.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let cols = [
        col("omega"),
        col("g_storage"),
        col("g_loss"),
        col("g_storage_err"),
        col("g_loss_err"),
    ];
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            cols.map(|c| v[c])
        })
        .collect()
}

#[test]
fn linear_moduli_of_ad1_to_ad4_are_ordered_as_measured() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("lhmm-psa-{}", std::process::id()));
    let mut top = Vec::new();
    for s in ["ad1", "ad2", "ad3", "ad4"] {
        let out = tmp.join(s);
        let case = root.join(format!("cases/psa/{s}-saos.toml"));
        common::mpirun_ok(2, &case, &out, &[]);
        let m = moduli(&out);
        let last = *m.last().unwrap();
        eprintln!(
            "{s}: G'(omega = {}) = {:.3} +- {:.3}, G'' = {:.3}; lowest omega {}: G' {:.3}, G'' {:.3}",
            last[0], last[1], last[3], last[2], m[0][0], m[0][1], m[0][2]
        );
        top.push((s, last[1], last[3]));
        if s == "ad2" {
            assert!(
                m[0][2] - m[0][1] > 3.0 * (m[0][3] + m[0][4]),
                "AD2 liquid-like at omega {}: G'' {} vs G' {}",
                m[0][0],
                m[0][2],
                m[0][1]
            );
        }
    }
    let g = |s: &str| *top.iter().find(|t| t.0 == s).unwrap();
    for (hi, lo) in [("ad3", "ad1"), ("ad1", "ad4"), ("ad4", "ad2")] {
        let (a, b) = (g(hi), g(lo));
        assert!(
            a.1 - b.1 > 2.0 * (a.2 + b.2),
            "G'({hi}) = {} +- {} not above G'({lo}) = {} +- {}",
            a.1,
            a.2,
            b.1,
            b.2
        );
    }
}

/// The points and figures of a tensile run's `tensile.csv`.
fn tensile_curve(out: &Path) -> (Vec<Point>, CurveFigures) {
    let text = std::fs::read_to_string(out.join("tensile.csv")).unwrap();
    let points = CurveFigures::parse_csv(&text).expect("tensile.csv parses");
    let figures = CurveFigures::of(&points).expect("a curve beyond strain 0");
    (points, figures)
}

/// The load-cell average (not smoothed) at the sample nearest `strain`.
fn stress_at(points: &[Point], strain: f64) -> f64 {
    points
        .iter()
        .min_by(|a, b| {
            (a.strain - strain)
                .abs()
                .total_cmp(&(b.strain - strain).abs())
        })
        .unwrap()
        .stress
}

#[test]
fn tensile_signatures_of_ad1_to_ad4() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("lhmm-psa-tensile-{}", std::process::id()));
    let samples = ["ad1", "ad2", "ad3", "ad4"];
    // The four quick cases at once, one rank each (the 2 cores are shared; about 2 minutes
    // of one core each).
    std::thread::scope(|scope| {
        for s in samples {
            let (root, tmp) = (&root, &tmp);
            scope.spawn(move || {
                let case = root.join(format!("cases/psa/{s}-tensile.toml"));
                common::run_single_ok(&case, &tmp.join(s), &[]);
            });
        }
    });
    let curves: Vec<(Vec<Point>, CurveFigures)> = samples
        .iter()
        .map(|s| tensile_curve(&tmp.join(s)))
        .collect();
    for (s, (_, f)) in samples.iter().zip(&curves) {
        eprintln!("{s}: {f:?}");
    }
    let [ad1, ad2, ad3, ad4] = [&curves[0], &curves[1], &curves[2], &curves[3]];
    let index = |s: &str| samples.iter().position(|x| *x == s).unwrap();

    // The orderings of docs/resolved-study.md (seeds 1-4 of these cases), each of which the
    // seed spread separates there; here on seed 1.
    let ordered = |what: &str, figure: fn(&CurveFigures) -> f64, pairs: [[&str; 2]; 3]| {
        for [hi, lo] in pairs {
            let (a, b) = (figure(&curves[index(hi)].1), figure(&curves[index(lo)].1));
            assert!(a > b, "{what}: {hi} {a} not above {lo} {b}");
        }
    };
    // The peaks follow G' at the top frequency: AD3 > AD1 > AD4 > AD2 (study margins 163.8,
    // 7.3, 13.9 on peaks of 53-264).
    let peaks = [["ad3", "ad1"], ["ad1", "ad4"], ["ad4", "ad2"]];
    ordered("peak", |f| f.peak_stress, peaks);
    // AD3 has the highest onset stress: at strain 0.2 over 2.5x each other's (study: 2.9-3.1x
    // AD1's).
    let small = |c: &(Vec<Point>, CurveFigures)| stress_at(&c.0, 0.2);
    for (s, other) in [("ad1", ad1), ("ad2", ad2), ("ad4", ad4)] {
        assert!(
            small(ad3) > 2.5 * small(other),
            "AD3 at strain 0.2: {} vs {s} {}",
            small(ad3),
            small(other)
        );
    }
    // How much of its peak each keeps (the lowest smoothed stress after it over the peak):
    // AD1 the most sustained plateau, then AD4, AD3, AD2 (study margins 0.067, 0.105,
    // 0.067), and AD1 above half its peak.
    let plateaus = [["ad1", "ad4"], ["ad4", "ad3"], ["ad3", "ad2"]];
    ordered("level ratio", |f| f.level_ratio, plateaus);
    assert!(
        ad1.1.level_ratio > 0.5,
        "AD1 level ratio {}",
        ad1.1.level_ratio
    );
    // AD3's is the network that degrades: a quarter of its bonds broken by 1.5 (study
    // 0.24-0.25) against under 1% for AD1 and AD4; AD2's few bonds mostly break (0.74-0.77).
    // Its boxes lose their network stress in extension first of the four
    // (tests/network_extension.rs), but the film's load goes late if at all: nothing fails
    // before strain 1.4, and only AD3's failures are its network's (study, seeds 1-4: AD3 at
    // 1.425 and 1.45, by its network, AD1 once at 1.45 by its neck next to the pulled clamp;
    // here AD3 at 1.45). README, "What failure is in this model".
    let broken = |c: &(Vec<Point>, CurveFigures)| c.1.broken_at_failure;
    assert!(broken(ad3) > 0.15, "AD3's bonds broken: {}", broken(ad3));
    for (s, other) in [("ad1", ad1), ("ad4", ad4)] {
        assert!(
            broken(other) < 0.05,
            "{s}'s bonds broken at 1.5: {}",
            broken(other)
        );
    }
    assert!(
        broken(ad2) > 0.5,
        "AD2's bonds broken at 1.5: {}",
        broken(ad2)
    );
    for (s, (_, f)) in samples.iter().zip(&curves) {
        if let Some(at) = f.failure_strain {
            let network = f.failure_mode == Some(FailureMode::Network);
            assert!(at > 1.4 && network == (*s == "ad3"), "{s} fails: {f:?}");
        }
    }
    // The width is kinematic, whatever the material: the 2D film keeps its area (at Mach
    // <= 0.1 its density changes by under 3%), so each sample's mid-height width d/d0
    // stays within the neck's shape of L0/L = 1/(1 + strain) to strain 1 (study: 0.858-1.007
    // over its 16 runs). This is why the paper's "AD2 contracts most" is not a property of
    // this model (README, "The PSA study"): the four widths differ by less than their seed
    // scatter.
    for (s, (points, _)) in samples.iter().zip(&curves) {
        for p in points.iter().filter(|p| p.strain > 0.0 && p.strain <= 1.0) {
            let kinematic = p.width_ratio * (1.0 + p.strain);
            assert!(
                (0.82..1.04).contains(&kinematic),
                "{s}: d/d0 (1 + strain) = {kinematic} at strain {}",
                p.strain
            );
        }
    }

    // The figures of the four runs, normalised by AD1 as in the paper.
    let figs = tmp.join("figures");
    let mut plot = std::process::Command::new(root.join("scripts/plot"));
    plot.args(samples.map(|s| tmp.join(s)))
        .arg("--out")
        .arg(&figs)
        .args(["--labels", "AD1,AD2,AD3,AD4", "--normalise", "AD1"])
        .args(["--strain-star", "end"]);
    let o = plot.output().expect("scripts/plot runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["stress-strain", "width", "stress-fields"] {
        for ext in ["png", "pdf"] {
            let size = std::fs::metadata(figs.join(format!("{name}.{ext}")))
                .map(|m| m.len())
                .unwrap_or(0);
            assert!(size > 5_000, "{name}.{ext}: {size} bytes");
        }
    }
    // The plotted stress of AD3 is its tensile.csv column over AD1's peak.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(figs.join("figures.json")).unwrap()).unwrap();
    let series = &json["figures"]["stress-strain"]["series"];
    let ad3_series = series
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["run"] == "AD3")
        .expect("an AD3 series");
    let want: f64 = ad3.0.iter().map(|p| p.stress).sum::<f64>() / ad1.1.peak_stress;
    let got = ad3_series["sum_y"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-6 * want.abs(), "{got} vs {want}");
}
