//! Small-amplitude oscillatory shear (SAOS) of any micro model, and the fit of G', G''.
//!
//! The strain is gamma(t) = gamma0 sin(omega t) (t from the start of the oscillation), so
//! L_xy(t) = gamma0 omega cos(omega t). A cycle is split into `spans_per_cycle` equal spans
//! and each span gets the exact span average of that gradient (so the strain at every span
//! end is exact). After the transient cycles, the span-averaged shear stress s_xy of each
//! measured cycle is fitted by least squares to gamma0 [G' sin(omega t) + G'' cos(omega t)],
//! with the exact span averages of sin and cos as the regressors (the model returns span
//! averages, so regressor and response are the same kind of quantity), and divided by the
//! fundamental-harmonic factor sinc^2(pi/n) of the piecewise-linear strain actually imposed.
//! The reported moduli are the means of the per-cycle values and their standard errors over
//! cycles.

use crate::geometry::Matrix;
use crate::micro::model::MicroModel;
use crate::micro::stress::batch_mean_stderr;
use crate::{Error, Result};
use std::f64::consts::PI;

/// One frequency of an oscillatory-shear measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaosPoint {
    /// Angular frequency [1/time].
    pub omega: f64,
    /// Storage modulus G' [stress].
    pub g_storage: f64,
    /// Loss modulus G'' [stress].
    pub g_loss: f64,
    /// Standard error of G' over the measured cycles (batches of two cycles from 8 cycles
    /// on; 0 for a single cycle).
    pub g_storage_err: f64,
    /// Standard error of G'' over the measured cycles (0 for a single cycle).
    pub g_loss_err: f64,
    /// Number of measured cycles.
    pub cycles: usize,
}

/// Mean of the per-cycle values and its standard error: from batches of two consecutive
/// cycles when there are at least 8 (successive cycles of a stochastic model share slow
/// fluctuations: for Hookean dumbbells at omega lambda = 2 the lag-one correlation of the
/// per-cycle G'' is about 0.1, which plain per-cycle errors would ignore), else from the
/// cycles themselves; zero for one cycle.
fn mean_stderr(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, 0.0);
    }
    let batches = if n >= 8 { n / 2 } else { n };
    let (_, se) = batch_mean_stderr(x, batches);
    (m, se)
}

/// Drive `model` in oscillatory shear gamma0 sin(omega t) and fit G', G''.
pub fn oscillate<const D: usize>(
    model: &mut dyn MicroModel<D>,
    gamma0: f64,
    omega: f64,
    transient_cycles: usize,
    cycles: usize,
    spans_per_cycle: usize,
) -> Result<SaosPoint> {
    if D < 2 {
        return Err(Error::case("saos", "oscillatory shear needs D >= 2"));
    }
    let period = 2.0 * PI / omega;
    let n = spans_per_cycle;
    let dt_span = period / n as f64;
    // Span boundaries within a cycle, and the exact span averages of sin and cos.
    let t: Vec<f64> = (0..=n).map(|k| period * k as f64 / n as f64).collect();
    let sin_avg: Vec<f64> = (0..n)
        .map(|k| ((omega * t[k]).cos() - (omega * t[k + 1]).cos()) / (omega * dt_span))
        .collect();
    let cos_avg: Vec<f64> = (0..n)
        .map(|k| ((omega * t[k + 1]).sin() - (omega * t[k]).sin()) / (omega * dt_span))
        .collect();
    // Normal equations of the two-regressor fit (the same every cycle).
    let (mut sss, mut ssc, mut scc) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let (s, c) = (gamma0 * sin_avg[k], gamma0 * cos_avg[k]);
        sss += s * s;
        ssc += s * c;
        scc += c * c;
    }
    let det = sss * scc - ssc * ssc;
    let mut gs = Vec::with_capacity(cycles);
    let mut gl = Vec::with_capacity(cycles);
    for cycle in 0..transient_cycles + cycles {
        let (mut sy, mut cy) = (0.0, 0.0);
        for k in 0..n {
            let mut grad = Matrix::<D>::zeros();
            grad[(0, 1)] = gamma0 * omega * cos_avg[k];
            let avg = model.advance(&grad, dt_span)?;
            let y = avg.mean[(0, 1)];
            sy += gamma0 * sin_avg[k] * y;
            cy += gamma0 * cos_avg[k] * y;
        }
        if cycle >= transient_cycles {
            gs.push((scc * sy - ssc * cy) / det);
            gl.push((sss * cy - ssc * sy) / det);
        }
    }
    // The imposed strain is piecewise linear through the exact values gamma0 sin(omega t_k)
    // (piecewise-constant rate): its fundamental harmonic is gamma0 sinc^2(pi/n) sin(omega t),
    // in phase, so the modulus per unit imposed fundamental strain is the fit divided by
    // sinc^2(pi/n) (a 3.2e-3 correction at 32 spans per cycle; what remains is O(n^-4)).
    let x = PI / n as f64;
    let hold = (x.sin() / x).powi(2);
    let gs: Vec<f64> = gs.iter().map(|g| g / hold).collect();
    let gl: Vec<f64> = gl.iter().map(|g| g / hold).collect();
    let (g_storage, g_storage_err) = mean_stderr(&gs);
    let (g_loss, g_loss_err) = mean_stderr(&gl);
    Ok(SaosPoint {
        omega,
        g_storage,
        g_loss,
        g_storage_err,
        g_loss_err,
        cycles,
    })
}

/// `n` angular frequencies spaced evenly in log from `omega_min` to `omega_max` (inclusive).
pub fn log_frequencies(omega_min: f64, omega_max: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![omega_min],
        _ => {
            let (a, b) = (omega_min.ln(), omega_max.ln());
            (0..n)
                .map(|k| {
                    if k == 0 {
                        omega_min
                    } else if k + 1 == n {
                        omega_max
                    } else {
                        (a + (b - a) * k as f64 / (n - 1) as f64).exp()
                    }
                })
                .collect()
        }
    }
}

/// Result of an amplitude sweep at one frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct AmplitudeSweep {
    /// (gamma0, measurement) in the order run.
    pub points: Vec<(f64, SaosPoint)>,
    /// max_k |G'_k - G'_0| / |G'_0|, relative to the first amplitude.
    pub max_relative_change: f64,
    /// Whether `max_relative_change` is within the tolerance.
    pub linear: bool,
}

/// Linearity check: run [`oscillate`] at each amplitude of `gamma0s` in turn (each run has
/// its own transient cycles, on the same persistent model) and report the largest relative
/// change of G' from the first amplitude; `linear` if it is within `tolerance`.
#[allow(clippy::too_many_arguments)]
pub fn amplitude_sweep<const D: usize>(
    model: &mut dyn MicroModel<D>,
    gamma0s: &[f64],
    omega: f64,
    transient_cycles: usize,
    cycles: usize,
    spans_per_cycle: usize,
    tolerance: f64,
) -> Result<AmplitudeSweep> {
    if gamma0s.is_empty() {
        return Err(Error::case(
            "saos.amplitudes",
            "need at least one amplitude",
        ));
    }
    let mut points = Vec::with_capacity(gamma0s.len());
    for &g0 in gamma0s {
        let p = oscillate(model, g0, omega, transient_cycles, cycles, spans_per_cycle)?;
        points.push((g0, p));
    }
    let g_ref = points[0].1.g_storage;
    let max_relative_change = points
        .iter()
        .map(|(_, p)| ((p.g_storage - g_ref) / g_ref).abs())
        .fold(0.0, f64::max);
    Ok(AmplitudeSweep {
        points,
        max_relative_change,
        linear: max_relative_change <= tolerance,
    })
}
