//! The figures users read off a stress–strain curve (`tensile.csv`): the peak, the failure
//! and the narrowest width. Failure is detected from the curve itself: the first strain
//! after the peak at which the stress has fallen to half the peak or below. The row at
//! strain 0 is left out: it is the walls' impulsive start against a fluid at rest, not a
//! response of the material.

/// One row of a tensile curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Engineering strain.
    pub strain: f64,
    /// Tensile stress (the average over the sample interval where known) [pressure].
    pub stress: f64,
    /// Width at mid-height over the initial width.
    pub width_ratio: f64,
    /// Mean broken-bond fraction of the micro simulations.
    pub broken_bond_fraction: f64,
}

/// The figures of a curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CurveFigures {
    /// Largest stress [pressure].
    pub peak_stress: f64,
    /// Strain at the largest stress.
    pub strain_at_peak: f64,
    /// First strain after the peak with stress <= peak / 2 (`None`: no failure in the run).
    pub failure_strain: Option<f64>,
    /// Broken-bond fraction at the peak and at failure (the jump that goes with failure).
    pub broken_at_peak: f64,
    /// Broken-bond fraction at failure (or at the end without failure).
    pub broken_at_failure: f64,
    /// Smallest width ratio before failure (over the whole run without failure).
    pub min_width_ratio: f64,
    /// Mean stress from strain 0 to the peak over the peak: near 1 for a sustained level,
    /// small for a curve that rises steeply to its peak.
    pub plateau_ratio: f64,
}

impl CurveFigures {
    /// The figures of `points` (in strain order; at least one beyond strain 0).
    pub fn of(points: &[Point]) -> Option<Self> {
        let start = points.iter().position(|p| p.strain > 0.0)?;
        let points = &points[start..];
        let (k_peak, peak) = points
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.stress.total_cmp(&b.1.stress))?;
        let fail = points[k_peak..]
            .iter()
            .position(|p| p.stress <= 0.5 * peak.stress)
            .map(|k| k + k_peak);
        let until = fail.unwrap_or(points.len() - 1);
        let mean_to_peak =
            points[..=k_peak].iter().map(|p| p.stress).sum::<f64>() / (k_peak + 1) as f64;
        Some(CurveFigures {
            peak_stress: peak.stress,
            strain_at_peak: peak.strain,
            failure_strain: fail.map(|k| points[k].strain),
            broken_at_peak: peak.broken_bond_fraction,
            broken_at_failure: points[until].broken_bond_fraction,
            min_width_ratio: points[..=until]
                .iter()
                .map(|p| p.width_ratio)
                .fold(f64::INFINITY, f64::min),
            plateau_ratio: mean_to_peak / peak.stress,
        })
    }

    /// The points of a `tensile.csv` text (columns found by name; the stress is
    /// `stress_mean`, the load-cell average over each sample interval, where the table has
    /// it).
    pub fn parse_csv(text: &str) -> Option<Vec<Point>> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next()?.split(',').collect();
        let col = |name: &str| header.iter().position(|h| h.trim() == name);
        let (s, t, w, b) = (
            col("strain")?,
            col("stress_mean").or_else(|| col("stress"))?,
            col("width_ratio")?,
            col("broken_bond_fraction")?,
        );
        lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let v: Vec<f64> = l
                    .split(',')
                    .map(|x| x.trim().parse().ok())
                    .collect::<Option<_>>()?;
                Some(Point {
                    strain: *v.get(s)?,
                    stress: *v.get(t)?,
                    width_ratio: *v.get(w)?,
                    broken_bond_fraction: *v.get(b)?,
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(stress: &[f64]) -> Vec<Point> {
        stress
            .iter()
            .enumerate()
            .map(|(k, &s)| Point {
                strain: 0.1 * k as f64,
                stress: s,
                width_ratio: 1.0 - 0.05 * k as f64,
                broken_bond_fraction: if s < 1.0 { 0.5 } else { 0.01 * k as f64 },
            })
            .collect()
    }

    #[test]
    fn peak_and_failure_from_the_curve() {
        // The start-up spike at strain 0 is not the peak.
        let f = CurveFigures::of(&curve(&[9.0, 2.0, 4.0, 3.0, 1.9, 0.5])).unwrap();
        assert_eq!(f.peak_stress, 4.0);
        assert!((f.strain_at_peak - 0.2).abs() < 1e-12);
        assert!((f.failure_strain.unwrap() - 0.4).abs() < 1e-12);
        assert!((f.min_width_ratio - 0.8).abs() < 1e-12);
        assert_eq!(f.broken_at_failure, 0.04);
        assert!((f.plateau_ratio - 0.75).abs() < 1e-12);
        // Without a drop to half the peak there is no failure.
        let g = CurveFigures::of(&curve(&[0.0, 2.0, 4.0, 3.0, 2.5])).unwrap();
        assert_eq!(g.failure_strain, None);
        assert!((g.min_width_ratio - 0.8).abs() < 1e-12);
    }

    #[test]
    fn reads_tensile_csv_by_column_name() {
        let text =
            "time,strain,stress,width_ratio,broken_bond_fraction\n0,0,0,1,0\n1,0.1,2,0.9,0.1\n";
        let p = CurveFigures::parse_csv(text).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].stress, 2.0);
        assert_eq!(p[1].width_ratio, 0.9);
        assert!(CurveFigures::parse_csv("a,b\n1,2\n").is_none());
    }
}
