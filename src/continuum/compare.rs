//! A simulated tensile curve against a measured one (`tensile.measured`): the relative L2
//! distance of the stresses over the measured strains the run covers, and the peak and
//! failure of each read off by the same rule ([`CurveFigures`]), so that a user sees in
//! `summary.json` how far a prediction is from the experiment.

use super::curve::{CurveFigures, Point};
use serde::Serialize;

/// How a simulated curve compares with a measured one (both in the same stress unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// Measured points compared (strain above 0, inside the simulated strains).
    pub points: usize,
    /// sqrt(sum (sim - meas)^2 / sum meas^2) over those points, the simulated stress
    /// interpolated linearly in strain.
    pub l2: f64,
    /// Peak stress of the simulated curve (smoothed, from strain 0.1) [pressure].
    pub peak_stress: f64,
    /// The same of the measured curve [pressure].
    pub measured_peak_stress: f64,
    /// peak_stress / measured_peak_stress - 1.
    pub peak_stress_error: f64,
    /// Strain at the simulated peak.
    pub strain_at_peak: f64,
    /// Strain at the measured peak.
    pub measured_strain_at_peak: f64,
    /// Failure strain of the simulated curve (None: it did not fail in the run).
    pub failure_strain: Option<f64>,
    /// Failure strain of the measured curve by the same rule (None: no failure in it).
    pub measured_failure_strain: Option<f64>,
    /// failure_strain - measured_failure_strain, when both failed.
    pub failure_strain_error: Option<f64>,
}

/// Linear interpolation of the simulated stress at `strain` (None outside its strains).
fn stress_at(sim: &[Point], strain: f64) -> Option<f64> {
    let j = sim.partition_point(|p| p.strain < strain);
    if j == sim.len() {
        return None;
    }
    if sim[j].strain == strain {
        return Some(sim[j].stress);
    }
    let a = sim.get(j.checked_sub(1)?)?;
    let b = &sim[j];
    let t = (strain - a.strain) / (b.strain - a.strain);
    Some(a.stress + t * (b.stress - a.stress))
}

/// Compare `sim` (in strain order, as `tensile.csv`) with `measured` (strain, stress) rows
/// in strain order; None when no measured point lies inside the simulated strains or
/// either curve has no figures.
pub fn compare(sim: &[Point], measured: &[(f64, f64)]) -> Option<Comparison> {
    // The row at strain 0 is the walls' impulsive start, not the material.
    let start = sim.iter().position(|p| p.strain > 0.0)?;
    let sim = &sim[start..];
    let pairs: Vec<(f64, f64)> = measured
        .iter()
        .filter(|m| m.0 > 0.0)
        .filter_map(|&(e, s)| stress_at(sim, e).map(|x| (x, s)))
        .collect();
    let den: f64 = pairs.iter().map(|p| p.1 * p.1).sum();
    if pairs.is_empty() || den <= 0.0 {
        return None;
    }
    let num: f64 = pairs.iter().map(|p| (p.0 - p.1).powi(2)).sum();
    let as_points: Vec<Point> = measured
        .iter()
        .map(|&(strain, stress)| Point {
            strain,
            stress,
            width_ratio: 1.0,
            broken_bond_fraction: 0.0,
            narrowest: f64::NAN,
        })
        .collect();
    let (a, b) = (CurveFigures::of(sim)?, CurveFigures::of(&as_points)?);
    Some(Comparison {
        points: pairs.len(),
        l2: (num / den).sqrt(),
        peak_stress: a.peak_stress,
        measured_peak_stress: b.peak_stress,
        peak_stress_error: a.peak_stress / b.peak_stress - 1.0,
        strain_at_peak: a.strain_at_peak,
        measured_strain_at_peak: b.strain_at_peak,
        failure_strain: a.failure_strain,
        measured_failure_strain: b.failure_strain,
        failure_strain_error: a.failure_strain.zip(b.failure_strain).map(|(x, y)| x - y),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(f: &dyn Fn(f64) -> f64, n: usize) -> Vec<Point> {
        (0..=n)
            .map(|k| {
                let strain = 0.05 * k as f64;
                Point {
                    strain,
                    stress: f(strain),
                    width_ratio: 1.0,
                    broken_bond_fraction: 0.0,
                    narrowest: f64::NAN,
                }
            })
            .collect()
    }

    #[test]
    fn a_curve_10_percent_high_is_10_percent_off_with_the_same_peak_and_failure() {
        // A curve that rises, peaks at strain 0.5 and collapses at 1.2.
        let f = |e: f64| if e < 1.2 { e * (1.0 - e) + 0.3 } else { 0.0 };
        let sim = points(&|e| 1.1 * f(e), 40);
        // Measured between the simulated strains, and past the run's end (2.0).
        let meas: Vec<(f64, f64)> = (1..=50)
            .map(|k| 0.05 * k as f64 - 0.025)
            .map(|e| (e, f(e)))
            .collect();
        let c = compare(&sim, &meas).unwrap();
        // 0.075 .. 1.975: the simulated row at strain 0 is left out, so 0.025 is outside.
        assert_eq!(c.points, 39);
        // Both peaks are read off the smoothed curves (5-sample running mean), the measured
        // one at strains shifted by half a sample: 10% within the smoothing's 0.5%.
        assert!((c.peak_stress_error - 0.1).abs() < 0.005, "{c:?}");
        assert!(
            (c.strain_at_peak - c.measured_strain_at_peak).abs() <= 0.025 + 1e-9,
            "{c:?}"
        );
        // Both collapse at 1.2, read to within the sampling (and the smoothing) of each.
        let (a, b) = (
            c.failure_strain.unwrap(),
            c.measured_failure_strain.unwrap(),
        );
        assert!(
            (a - 1.2).abs() <= 0.05 + 1e-9 && (b - 1.2).abs() <= 0.1 + 1e-9,
            "{c:?}"
        );
        assert!((c.failure_strain_error.unwrap() - (a - b)).abs() < 1e-12);
        // Before the collapse the only error beyond the 10% is the linear interpolation of
        // the parabola between samples: (0.05^2 / 8) |f''| = 6e-4, against stresses >= 0.3.
        let before: Vec<(f64, f64)> = meas.iter().copied().filter(|m| m.0 < 1.15).collect();
        let c = compare(&sim, &before).unwrap();
        assert!((c.l2 - 0.1).abs() < 0.005, "{}", c.l2);
        assert!(compare(&points(&f, 40), &before).unwrap().l2 < 0.003);
    }

    #[test]
    fn no_overlap_gives_nothing() {
        let sim = points(&|e| e, 4);
        assert!(compare(&sim, &[(5.0, 1.0), (6.0, 1.0)]).is_none());
    }
}
