//! The Newtonian tensile test of the macroscale SDPD (serial, 2D): a film of width d0 = 1 and
//! gauge length L0 = 4 d0 between a fixed and a pulled wall, free surfaces on the sides,
//! Re = rho V d0/(eta + eta_p) = 0.25, Mach V/c = 0.025. Most of the viscosity is the
//! constant polymer viscosity eta_p (polymer stress eta_p (L + L^T) from the corrected
//! gradient), so the polymer-stress path and the gradient carry the load.
//!
//! Checked against closed forms (nothing hard-coded from a run):
//! - area sum_i 1/d_i conserved within 1%;
//! - width at mid-height d/d0 = L0/L (incompressible uniform stretch) within 5% up to strain 1;
//! - stress F/d0 = 4 (eta + eta_p) (V/L)(d/d0) (planar extension with the measured width)
//!   within 10% from strain 0.1 (after the impulsive start) to 1.5 (beyond, the neck is 3-4
//!   particles across at nx = 10 and the error reaches ~8-11%, printed, not asserted);
//! - no clumping to strain 2 with a remedy on (particle shifting, the default, and the
//!   artificial stress, which here sees the tensile polymer stress); with no remedy the film
//!   clumps and the run stops with the guard's message, which names the remedy key.

use lhmm::continuum::comm::Comm;
use lhmm::continuum::tensile::{build, RemedyChoice, Sample, TensileParams};
use lhmm::coupling::source::NewtonianPolymer;
use lhmm::scene::film::{run_film, TensileRun};
use lhmm::Error;
use std::time::Instant;

fn params(remedy: RemedyChoice, final_strain: f64) -> TensileParams {
    TensileParams {
        width: 1.0,
        length: 4.0,
        nx: 10,
        eta: 0.1,
        // The friction is already a tenth of the viscosity (the stress form is eta_p).
        friction_share: 1.0,
        eta_p: 0.9,
        rho0: 1.0,
        c: 10.0,
        pull_speed: 0.25,
        remedy,
        final_strain,
        sample_strain: 0.02,
        progress_seconds: f64::INFINITY,
        ..TensileParams::default()
    }
}

/// The film of `p` built on one rank and run with its constant polymer viscosity.
fn run(p: &TensileParams) -> lhmm::Result<TensileRun> {
    let mut film = build::<2>(p, Comm::single())?;
    run_film(&mut film, &mut (), &mut NewtonianPolymer::default(), None)
}

fn shifting_run() -> TensileRun {
    let t = Instant::now();
    let r = run(&params(RemedyChoice::Shifting, 2.0)).expect("run to strain 2");
    eprintln!(
        "shifting, strain 2: {} steps, {:.1} s, closest pair {:.3} dx, density {:?}",
        r.steps,
        t.elapsed().as_secs_f64(),
        r.min_pair_distance,
        r.density_range
    );
    r
}

fn worst(
    samples: &[Sample],
    keep: impl Fn(&Sample) -> bool,
    err: impl Fn(&Sample) -> f64,
) -> (f64, f64) {
    samples
        .iter()
        .filter(|s| keep(s))
        .map(|s| (err(s).abs(), s.strain))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn newtonian_film_conserves_area_necks_and_carries_the_planar_extension_stress() {
    let r = shifting_run();
    let last = r.samples.last().unwrap();
    assert!(
        (last.strain - 2.0).abs() < 1e-9,
        "ends at strain 2: {}",
        last.strain
    );
    assert!(r.samples.iter().all(|s| s.broken_bond_fraction == 0.0));
    let (area, at_a) = worst(&r.samples, |_| true, |s| s.area_volume - 1.0);
    let (neck, at_n) = worst(
        &r.samples,
        |s| s.strain <= 1.0 + 1e-9,
        |s| s.width_ratio * (1.0 + s.strain) - 1.0,
    );
    let (local, at_l) = worst(
        &r.samples,
        |s| s.strain <= 1.0 + 1e-9,
        |s| s.width_ratio * s.mid_stretch - 1.0,
    );
    let (stress, at_s) = worst(
        &r.samples,
        |s| s.strain >= 0.1 - 1e-9 && s.strain <= 1.5 + 1e-9,
        |s| s.stress / s.stress_estimate - 1.0,
    );
    let (stress_2, at_2) = worst(
        &r.samples,
        |s| s.strain >= 0.1 - 1e-9,
        |s| s.stress / s.stress_estimate - 1.0,
    );
    eprintln!("max |area/A0 - 1| = {area:.2e} (strain {at_a:.2})");
    eprintln!("max |(d/d0)/(L0/L) - 1| to strain 1 = {neck:.4} (strain {at_n:.2})");
    eprintln!("max |(d/d0) lambda_mid - 1| to strain 1 = {local:.4} (strain {at_l:.2})");
    eprintln!("max |stress/estimate - 1| strain 0.1-1.5 = {stress:.4} (strain {at_s:.2})");
    eprintln!("max |stress/estimate - 1| strain 0.1-2 = {stress_2:.4} (strain {at_2:.2})");
    for s in r.samples.iter().step_by(10) {
        eprintln!(
            "  strain {:.2}: stress {:.5} estimate {:.5}, d/d0 {:.4} L0/L {:.4}",
            s.strain,
            s.stress,
            s.stress_estimate,
            s.width_ratio,
            1.0 / (1.0 + s.strain)
        );
    }
    assert!(area < 0.01, "area changed by {area} at strain {at_a}");
    assert!(neck < 0.05, "necking off L0/L by {neck} at strain {at_n}");
    assert!(
        stress < 0.10,
        "stress off the estimate by {stress} at strain {at_s}"
    );
    // The film stays in one piece: clumping guard passed, stress still tensile at the end.
    assert!(r.min_pair_distance >= 0.3);
    assert!(last.width_ratio > 0.2);
}

fn clumping_message(remedy: RemedyChoice) -> String {
    let t = Instant::now();
    match run(&params(remedy, 2.0)) {
        Err(Error::Numerics(m)) => {
            eprintln!(
                "{remedy:?}: stopped after {:.1} s: {m}",
                t.elapsed().as_secs_f64()
            );
            m
        }
        Err(e) => panic!("{remedy:?}: unexpected error {e}"),
        Ok(r) => panic!(
            "{remedy:?}: no clumping to strain 2 (closest pair {:.3} dx); the test expects \
             the film to clump",
            r.min_pair_distance
        ),
    }
}

#[test]
fn without_a_remedy_the_film_clumps_and_stops_with_a_clear_message() {
    let m = clumping_message(RemedyChoice::None);
    for needle in [
        "tensile instability",
        "tensile.remedy",
        "strain",
        "x = (",
        "tensile.pull_speed",
        "tensile.nx",
    ] {
        assert!(m.contains(needle), "message lacks `{needle}`: {m}");
    }
}

#[test]
fn artificial_stress_keeps_the_guard_quiet_but_not_the_film_whole() {
    // Monaghan's artificial stress acts on the tensile principal directions of -p I + pi;
    // here the polymer stress is tensile along the pull, so it repels the rows that would
    // pair up and the clumping guard never fires. But it does not keep the film whole: the
    // stress falls far below the estimate (the film separates), so it is not the default
    // remedy. (With the viscosity in the pair friction, sdpd.eta, it does not see the tension
    // along the pull and the film clumps by strain ~0.3-0.4.) Measured and printed; only the
    // guard is asserted.
    let t = Instant::now();
    let r = run(&params(RemedyChoice::ArtificialStress, 2.0)).expect("no clumping");
    let (neck, _) = worst(
        &r.samples,
        |s| s.strain <= 1.0 + 1e-9,
        |s| s.width_ratio * (1.0 + s.strain) - 1.0,
    );
    let (stress, _) = worst(
        &r.samples,
        |s| s.strain >= 0.1 - 1e-9 && s.strain <= 1.5 + 1e-9,
        |s| s.stress / s.stress_estimate - 1.0,
    );
    let fails = r
        .samples
        .iter()
        .find(|s| s.strain > 0.1 && s.stress < 0.5 * s.stress_estimate)
        .map(|s| s.strain);
    eprintln!(
        "artificial stress, strain 2: {} steps, {:.1} s, closest pair {:.3} dx, necking error \
         {neck:.4}, stress error {stress:.4}, stress below half the estimate from strain \
         {fails:?}",
        r.steps,
        t.elapsed().as_secs_f64(),
        r.min_pair_distance
    );
    assert!(r.min_pair_distance >= 0.3);
}

#[test]
fn the_stress_gradient_and_viscous_limits_include_the_polymer_stress() {
    let p = params(RemedyChoice::Shifting, 0.1);
    let mut film = build::<2>(&p, Comm::single()).unwrap();
    let before = film.system.limits();
    assert!(before.polymer.is_infinite(), "no polymer stress at rest");
    // eta + eta_p in the viscous limit: 0.03125 h^2 rho0/(eta + eta_p).
    let h = 3.0 * p.width / p.nx as f64;
    assert!((before.viscous - 0.03125 * h * h * p.rho0 / (p.eta + p.eta_p)).abs() < 1e-15);
    run_film(&mut film, &mut (), &mut NewtonianPolymer::default(), None).unwrap();
    let after = film.system.limits();
    assert!(
        after.polymer.is_finite() && after.polymer > 0.0,
        "{after:?}"
    );
}

/// A solvent-only film (eta = 1, no polymer stress) with the default friction share: 90% of
/// its viscosity in the stress form eta (L + L^T) of the corrected gradient, whose traction
/// at the free surfaces is the Newtonian one. It carries the planar-extension stress
/// 4 eta (V/L)(d/d0) within 5% from strain 0.1 to 1 at two resolutions (measured 1.001-1.029
/// at nx = 10, 0.997-1.031 at nx = 20) and necks as an incompressible film does.
#[test]
fn a_solvent_only_film_carries_the_newtonian_stress_at_two_resolutions() {
    for nx in [10, 20] {
        let p = TensileParams {
            eta: 1.0,
            eta_p: 0.0,
            nx,
            friction_share: lhmm::continuum::tensile::FRICTION_SHARE,
            sample_strain: 0.05,
            ..params(RemedyChoice::Shifting, 1.0)
        };
        // The stress form's viscosity is in the viscous step limit: eta in all.
        let film = build::<2>(&p, Comm::single()).unwrap();
        let h = 3.0 * p.width / nx as f64;
        let viscous = 0.03125 * h * h * p.rho0 / p.eta;
        assert!((film.system.limits().viscous - viscous).abs() < 1e-12 * viscous);
        let r = run(&p).expect("run to strain 1");
        let (lo, hi) = stress_ratio_range(&r, &format!("nx = {nx}"));
        assert!(lo > 0.95 && hi < 1.05, "nx = {nx}: ratio {lo} - {hi}");
    }
}

/// The film with all its viscosity in the pair friction (eta = 1, no polymer stress,
/// tensile.friction_share = 1), as the PSA films' solvent (macro.eta = 100) was. The a-term
/// friction's stress is (a/2) L, not 2 eta D: inside the film the two have the same divergence, but the free surfaces see
/// less traction, and the film carries about two thirds of the Newtonian planar-extension
/// stress while necking as incompressibly as the stress-form film (README, "Physics notes").
/// Characterised here so that a change of the macro viscous form shows: the ratio to the
/// estimate stays in [0.55, 0.8] from strain 0.1 to 1 (measured 0.62-0.72).
#[test]
fn a_film_whose_viscosity_is_all_pair_friction_carries_two_thirds_of_the_newtonian_stress() {
    let p = TensileParams {
        eta: 1.0,
        friction_share: 1.0,
        eta_p: 0.0,
        sample_strain: 0.05,
        ..params(RemedyChoice::Shifting, 1.0)
    };
    let r = run(&p).expect("run to strain 1");
    let (lo, hi) = stress_ratio_range(&r, "all friction");
    assert!(lo > 0.55 && hi < 0.8, "ratio {lo} - {hi}");
}

/// The range of stress / (4 eta (V/L)(d/d0)) from strain 0.1 to the end of a run to strain
/// 1 (at least 18 samples), after checking that the film necked as an incompressible one
/// does (d/d0 within 5% of 1/lambda_mid).
fn stress_ratio_range(r: &TensileRun, label: &str) -> (f64, f64) {
    let ratios: Vec<f64> = r
        .samples
        .iter()
        .filter(|s| s.strain >= 0.1 - 1e-9)
        .map(|s| s.stress / s.stress_estimate)
        .collect();
    assert!(ratios.len() >= 18, "{label}: {} samples", ratios.len());
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    eprintln!("{label}: stress / estimate from strain 0.1 to 1: {lo:.3} - {hi:.3}");
    let (neck, at) = worst(
        &r.samples,
        |_| true,
        |s| s.width_ratio * s.mid_stretch - 1.0,
    );
    assert!(
        neck < 0.05,
        "{label}: necking off 1/lambda_mid by {neck} at strain {at}"
    );
    (lo, hi)
}
