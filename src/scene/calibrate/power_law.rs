//! The paper's power law G' = C K_s^a c_d^b at the top frequency (reported beside the fit).

use crate::{Error, Result};
use serde::Serialize;

/// G' = C K_s^a c_d^b at the top frequency, fitted in logs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerLaw {
    /// Prefactor C [stress / energy^a].
    pub c: f64,
    /// Exponent of K_s.
    pub a: f64,
    /// Exponent of c_d (None with a single c_d in the sweep).
    pub b: Option<f64>,
    /// Root-mean-square residual of ln G'.
    pub residual_rms_log: f64,
    /// Coefficient of determination of ln G'.
    pub r2: f64,
    /// Sweep points fitted.
    pub points: usize,
    /// The frequency [model units].
    pub omega: f64,
}

impl PowerLaw {
    /// Least squares of ln G' = ln C + a ln K_s + b ln c_d over `pts` = (K_s, c_d, G').
    pub fn fit(pts: &[(f64, usize, f64)], omega: f64) -> Result<Self> {
        let n = pts.len() as f64;
        let x1: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
        let x2: Vec<f64> = pts.iter().map(|p| (p.1 as f64).ln()).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.2.ln()).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
        let (m1, m2, my) = (mean(&x1), mean(&x2), mean(&y));
        let dot = |u: &[f64], mu: f64, v: &[f64], mv: f64| {
            u.iter()
                .zip(v)
                .map(|(a, b)| (a - mu) * (b - mv))
                .sum::<f64>()
        };
        let (s11, s12, s22) = (
            dot(&x1, m1, &x1, m1),
            dot(&x1, m1, &x2, m2),
            dot(&x2, m2, &x2, m2),
        );
        let (s1y, s2y) = (dot(&x1, m1, &y, my), dot(&x2, m2, &y, my));
        let distinct_k = s11 > 1e-12;
        if !distinct_k {
            return Err(Error::numerics(
                "the power law needs sweep points at 2 or more distinct K_s with G' > 0 at \
                 the top frequency",
            ));
        }
        let (a, b) = if s22 > 1e-12 {
            let det = s11 * s22 - s12 * s12;
            (
                (s1y * s22 - s2y * s12) / det,
                Some((s2y * s11 - s1y * s12) / det),
            )
        } else {
            (s1y / s11, None)
        };
        let ln_c = my - a * m1 - b.unwrap_or(0.0) * m2;
        let res: Vec<f64> = (0..pts.len())
            .map(|k| y[k] - ln_c - a * x1[k] - b.unwrap_or(0.0) * x2[k])
            .collect();
        let ss_res: f64 = res.iter().map(|r| r * r).sum();
        let ss_tot = dot(&y, my, &y, my);
        Ok(PowerLaw {
            c: ln_c.exp(),
            a,
            b,
            residual_rms_log: (ss_res / n).sqrt(),
            r2: if ss_tot > 0.0 {
                1.0 - ss_res / ss_tot
            } else {
                1.0
            },
            points: pts.len(),
            omega,
        })
    }

    /// G' at (K_s, c_d).
    pub fn g_storage(&self, k_s: f64, c_d: usize) -> f64 {
        self.c * k_s.powf(self.a) * (c_d as f64).powf(self.b.unwrap_or(0.0))
    }

    /// The K_s giving G' = `g` at c_d.
    pub fn k_s_for(&self, g: f64, c_d: usize) -> f64 {
        (g / (self.c * (c_d as f64).powf(self.b.unwrap_or(0.0)))).powf(1.0 / self.a)
    }
}
