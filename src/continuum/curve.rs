//! The figures users read off a stress–strain curve (`tensile.csv`): the peak, the failure
//! and the narrowest width. The stress is first smoothed by a centred running mean over
//! 2 [`SMOOTH`] + 1 samples (the micro stresses are noisy), and the row at strain 0 is left
//! out: it is the walls' impulsive start against a fluid at rest, not a response of the
//! material.
//!
//! Failure is detected from the curve itself, on the load a Newtonian film would keep:
//! pulled at a constant speed V, an intact film thinning uniformly carries a viscous
//! engineering stress 4 eta V / (L0 (1 + eps)^2), so `eta_E ~ stress (1 + eps)^2` is its
//! apparent extensional viscosity up to the constant L0/V. Failure is the first strain after
//! the maximum of eta_E (sought from [`PEAK_FROM_STRAIN`] on, as the peak) from which it
//! stays at or below half that maximum to the end of the run. A flowing, liquid-like film
//! (whose stress falls by (L0/L)^2 without anything breaking) does not fail by this rule,
//! nor does one whose load dips to half and recovers (a network breaking up in a film that
//! flows on); a rupture, whose load goes to zero and stays there, does.
//!
//! What failed ([`FailureMode`]) is read off the state at the failure, in this order:
//! - the network, when the broken-bond fraction has jumped from the peak to the failure
//!   (the bonds saturate and break: the paper's brittle failure, the material's);
//! - else the neck, when the film's narrowest section is under [`NECK_PARTICLES`] particle
//!   spacings wide: the neck has thinned to the SPH resolution and parted (a pinch-off,
//!   whose strain moves out as the film is refined: the resolution's limit);
//! - else the SPH tensile instability: the load went with the network intact and the film
//!   at least [`NECK_PARTICLES`] wide everywhere, so the particles pulled apart inside it
//!   (pairs clumping, voids opening): numerical, cured by a remedy (`tensile.remedy`); the
//!   clumping guard usually stops such a run before.

/// Half-width of the running mean, in samples.
pub const SMOOTH: usize = 2;

/// Strain below which the peak is not sought: the start-up of the solvent's viscous load,
/// which is largest at the first instant of a pull (4 eta V / L0) and decays while the
/// polymer stress builds up, is not the material's peak.
pub const PEAK_FROM_STRAIN: f64 = 0.1;

/// A failure is the network's when the broken-bond fraction at failure exceeds that at the
/// peak by at least this (and is at least twice it).
pub const NETWORK_FAILURE_JUMP: f64 = 0.05;

/// Narrowest film width, in particle spacings dx, below which the neck is under-resolved: a
/// Newtonian film, which in the continuum thins without end, parts at about 3 dx
/// (`tests/failure_modes.rs`).
pub const NECK_PARTICLES: f64 = 4.0;

/// What carried a failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureMode {
    /// The broken-bond fraction jumped between the peak and the failure
    /// ([`NETWORK_FAILURE_JUMP`]): the load went with the network.
    Network,
    /// The load collapsed with the network intact and the neck under [`NECK_PARTICLES`]
    /// wide: the neck parted at the resolution (a pinch-off).
    Neck,
    /// The load collapsed with the network intact and the film at least [`NECK_PARTICLES`]
    /// wide everywhere: the particles pulled apart (the SPH tensile instability).
    TensileInstability,
}

impl FailureMode {
    /// What carried a failure: the network if its bonds `jumped`, else the neck or the
    /// tensile instability by the `narrowest` width at failure [dx] (NaN, unknown: the
    /// neck's).
    pub fn of(jumped: bool, narrowest: f64) -> Self {
        if jumped {
            FailureMode::Network
        } else if narrowest >= NECK_PARTICLES {
            FailureMode::TensileInstability
        } else {
            FailureMode::Neck
        }
    }
}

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
    /// Narrowest width of the film over its gauge, in particle spacings dx (NaN: not known,
    /// as for a measured curve).
    pub narrowest: f64,
}

/// The figures of a curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CurveFigures {
    /// Largest (smoothed) stress from [`PEAK_FROM_STRAIN`] on [pressure].
    pub peak_stress: f64,
    /// Strain at the largest (smoothed) stress.
    pub strain_at_peak: f64,
    /// First strain from which stress (1 + strain)^2 stays at or below half its maximum to
    /// the end of the run (`None`: no failure in the run).
    pub failure_strain: Option<f64>,
    /// What carried the failure (`None`: no failure).
    pub failure_mode: Option<FailureMode>,
    /// Broken-bond fraction at the peak (against `broken_at_failure`: the jump that goes
    /// with failure).
    pub broken_at_peak: f64,
    /// Broken-bond fraction at failure (or at the end without failure).
    pub broken_at_failure: f64,
    /// Smallest width ratio before failure (over the whole run without failure).
    pub min_width_ratio: f64,
    /// Narrowest width of the film at failure (or at the end without failure), in particle
    /// spacings dx (what tells a pinch-off from the tensile instability).
    pub narrowest_at_failure: f64,
    /// Lowest stress from [`PEAK_FROM_STRAIN`] to 80% of the failure strain (of the run without
    /// failure) over the peak: near 1 for a sustained level, small for a load that decays
    /// well before failure.
    pub level_ratio: f64,
}

impl CurveFigures {
    /// The figures of `points` (in strain order; at least one beyond strain 0).
    pub fn of(points: &[Point]) -> Option<Self> {
        let start = points.iter().position(|p| p.strain > 0.0)?;
        let points = &points[start..];
        let n = points.len();
        let stress: Vec<f64> = (0..n)
            .map(|k| {
                let w = &points[k.saturating_sub(SMOOTH)..(k + SMOOTH + 1).min(n)];
                w.iter().map(|p| p.stress).sum::<f64>() / w.len() as f64
            })
            .collect();
        // The first of equal maxima.
        let argmax =
            |v: &[f64]| (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b]).then(b.cmp(&a)));
        let from = points
            .iter()
            .position(|p| p.strain >= PEAK_FROM_STRAIN)
            .unwrap_or(0);
        let k_peak = from + argmax(&stress[from..])?;
        let eta_e: Vec<f64> = (0..n)
            .map(|k| stress[k] * (1.0 + points[k].strain).powi(2))
            .collect();
        // Sought from PEAK_FROM_STRAIN as the peak: the viscous start-up's spike is not the
        // load a film can lose.
        let k_eta = from + argmax(&eta_e[from..])?;
        // The first sample from which eta_E stays at or below half its maximum: a film that
        // has separated does not regain its load, a dip that recovers is no failure.
        let mut fail = None;
        for k in (k_eta + 1..n).rev() {
            if eta_e[k] > 0.5 * eta_e[k_eta] {
                break;
            }
            fail = Some(k);
        }
        let until = fail.unwrap_or(n - 1);
        let level_to = 0.8 * points[until].strain;
        let level = (0..until)
            .filter(|&k| points[k].strain >= PEAK_FROM_STRAIN && points[k].strain <= level_to)
            .map(|k| stress[k])
            .fold(f64::INFINITY, f64::min);
        let (broken_at_peak, broken_at_failure) = (
            points[k_peak].broken_bond_fraction,
            points[until].broken_bond_fraction,
        );
        let jumped = broken_at_failure >= broken_at_peak + NETWORK_FAILURE_JUMP
            && broken_at_failure >= 2.0 * broken_at_peak;
        Some(CurveFigures {
            peak_stress: stress[k_peak],
            strain_at_peak: points[k_peak].strain,
            failure_strain: fail.map(|k| points[k].strain),
            failure_mode: fail.map(|_| FailureMode::of(jumped, points[until].narrowest)),
            broken_at_peak,
            broken_at_failure,
            min_width_ratio: points[..=until]
                .iter()
                .map(|p| p.width_ratio)
                .fold(f64::INFINITY, f64::min),
            narrowest_at_failure: points[until].narrowest,
            level_ratio: if level.is_finite() {
                level / stress[k_peak]
            } else {
                1.0
            },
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
                    narrowest: f64::NAN,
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
                narrowest: 12.0 - k as f64,
            })
            .collect()
    }

    #[test]
    fn smoothed_peak_and_failure_from_the_curve() {
        // The start-up spike at strain 0 is not the peak. Smoothed (+-2 samples) stresses
        // from strain 0.1: 4, 4, 4, 3.4, 2.6, 1.8, 1.2, 0.4, 0.25, 1/3.
        let s = [9.0, 4.0, 4.0, 4.0, 4.0, 4.0, 1.0, 0.0, 0.0, 1.0, 0.0];
        let f = CurveFigures::of(&curve(&s)).unwrap();
        assert_eq!(f.peak_stress, 4.0);
        assert!((f.strain_at_peak - 0.1).abs() < 1e-12);
        // stress (1 + strain)^2: 4.84, 5.76, 6.76 (the maximum), 6.66, 5.85, 4.61, 3.47,
        // 1.30: below 6.76 / 2 first at strain 0.8.
        assert!((f.failure_strain.unwrap() - 0.8).abs() < 1e-12);
        assert!((f.min_width_ratio - 0.6).abs() < 1e-12);
        assert_eq!(f.broken_at_failure, 0.5);
        assert_eq!(f.failure_mode, Some(FailureMode::Network));
        // Lowest smoothed stress over strains 0.1 to 0.64: 1.8 (at 0.6).
        assert!(
            (f.level_ratio - 1.8 / 4.0).abs() < 1e-12,
            "{}",
            f.level_ratio
        );
    }

    #[test]
    fn a_viscous_decay_is_not_failure() {
        // A Newtonian film's load 1/(1 + strain)^2 falls to a quarter by strain 1 and is
        // intact; the same film with its load gone at strain 1 has failed there.
        let newtonian: Vec<f64> = (0..=10)
            .map(|k| 1.0 / (1.0 + 0.1 * k as f64).powi(2))
            .collect();
        let f = CurveFigures::of(&curve(&newtonian)).unwrap();
        assert_eq!(f.failure_strain, None);
        assert!(f.level_ratio < 0.6, "{}", f.level_ratio);
        let mut broken = newtonian.clone();
        broken.extend([0.0; 6]);
        let g = CurveFigures::of(&curve(&broken)).unwrap();
        assert!(
            (g.failure_strain.unwrap() - 1.1).abs() < 1e-12,
            "{:?}",
            g.failure_strain
        );
        assert_eq!(f.failure_mode, None);
    }

    #[test]
    fn a_viscous_start_up_spike_is_not_the_load_a_film_loses() {
        // A Newtonian film sampled every 0.01 in strain: eta_E = stress (1 + strain)^2 is 1
        // at every sample but the first two (3 and 2, the walls' start-up). Sought from strain
        // 0, half the spike's maximum is above the steady load and the film would "fail" at
        // 0.04 (measured on tests/plot.rs's 0.3-strain validation film); from 0.1, it does not.
        let pts: Vec<Point> = (0..31)
            .map(|k| {
                let e = 0.01 * k as f64;
                let eta = [1.0, 3.0, 2.0].get(k).copied().unwrap_or(1.0);
                Point {
                    strain: e,
                    stress: eta / (1.0 + e).powi(2),
                    width_ratio: 1.0 / (1.0 + e),
                    broken_bond_fraction: 0.0,
                    narrowest: 10.0,
                }
            })
            .collect();
        let f = CurveFigures::of(&pts).unwrap();
        assert_eq!(f.failure_strain, None, "{f:?}");
    }

    #[test]
    fn a_dip_that_recovers_is_not_failure() {
        // eta_E = stress (1 + strain)^2 at 4, dipping to 0.2 over strains 0.5-0.8 and back at
        // 3 (0.75 of it) to the end. Smoothed, it falls to 0.65 of a maximum 3.78 and recovers:
        // no failure (the first-crossing rule would say 0.6). The same dip with the load gone
        // from strain 1.3 fails where it stays below half: at 1.3 (1.38 < 1.89).
        let eta = |k: usize| match k {
            5..=8 => 0.2,
            0..=4 => 4.0,
            _ => 3.0,
        };
        let stress = |eta: &dyn Fn(usize) -> f64| -> Vec<f64> {
            (0..18)
                .map(|k| eta(k) / (1.0 + 0.1 * k as f64).powi(2))
                .collect()
        };
        let f = CurveFigures::of(&curve(&stress(&eta))).unwrap();
        assert_eq!(f.failure_strain, None, "{f:?}");
        let gone = |k: usize| if k < 13 { eta(k) } else { 0.0 };
        let g = CurveFigures::of(&curve(&stress(&gone))).unwrap();
        assert!(
            (g.failure_strain.unwrap() - 1.3).abs() < 1e-9,
            "{:?}",
            g.failure_strain
        );
    }

    #[test]
    fn a_load_lost_with_the_network_intact_is_a_pinch_off_or_the_tensile_instability() {
        // The same collapse as above (failure at strain 0.8), with the bonds breaking from
        // 0.02 at the peak to 0.2, or to 0.06 (a jump below NETWORK_FAILURE_JUMP) with the
        // film 3.9 or 4 particle spacings wide at its narrowest at failure.
        let s = [9.0, 4.0, 4.0, 4.0, 4.0, 4.0, 1.0, 0.0, 0.0, 1.0, 0.0];
        let with = |after: f64, narrowest: f64| -> Vec<Point> {
            curve(&s)
                .into_iter()
                .map(|mut p| {
                    p.broken_bond_fraction = if p.strain > 0.55 { after } else { 0.02 };
                    p.narrowest = if p.strain > 0.75 { narrowest } else { 8.0 };
                    p
                })
                .collect()
        };
        let network = CurveFigures::of(&with(0.2, 3.9)).unwrap();
        assert_eq!(network.failure_mode, Some(FailureMode::Network));
        let neck = CurveFigures::of(&with(0.06, 3.9)).unwrap();
        assert_eq!(neck.failure_strain, network.failure_strain);
        assert_eq!(neck.failure_mode, Some(FailureMode::Neck));
        assert_eq!(neck.narrowest_at_failure, 3.9);
        let torn = CurveFigures::of(&with(0.06, NECK_PARTICLES)).unwrap();
        assert_eq!(torn.failure_mode, Some(FailureMode::TensileInstability));
        // Unknown width (a measured curve): the neck's.
        let unknown = CurveFigures::of(&with(0.06, f64::NAN)).unwrap();
        assert_eq!(unknown.failure_mode, Some(FailureMode::Neck));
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
