//! The LHMM coupling: macro particles that carry polymer each own one persistent micro
//! simulation, placed on a worker rank; every coupling interval the macro owners send each
//! micro simulation its velocity gradient and get back its averaged polymeric stress.
//!
//! - [`Scaling`]: grad v' = dev(grad v)/tau_m down, pi_p = alpha tau_m <pi'_p> up (DESIGN §3);
//! - [`placement`]: which worker holds which micro simulation (by estimated cost);
//! - [`batch`]: a worker's micro simulations and how it serves one interval;
//! - [`coupler`]: one rank's side: the macro exchange and the worker loop;
//! - [`transport`]: the messages of an interval, behind a trait (MPI in
//!   [`crate::parallel::coupling_comm`]);
//! - [`source`]: where the macroscale's polymer stress comes from (a constant viscosity or
//!   the micro simulations);
//! - [`driver`]: the one loop that steps a macroscale to its targets with its source.
//!
//! Scheme (synchronous, first order in t_coupling): at t_n the macro gradient L_n is frozen
//! and sent; each micro simulation advances over [t_n, t_n + dt_c] under L_n' and returns the
//! stress averaged over that span, which the macro then uses over the same span. The error
//! of freezing the gradient over the interval is O(dt_c |dL/dt|), first order in dt_c.

pub mod batch;
pub mod coupler;
pub mod driver;
pub mod placement;
pub mod source;
pub mod transport;

pub use crate::continuum::system::filter_step;
use crate::geometry::Matrix;

/// The scaling between the scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// Stress scale alpha (macro polymer viscosity / micro polymer viscosity).
    pub alpha: f64,
    /// Rate scale tau_m = gamma_dot_max / gamma_dot'_max (macro rates over micro rates).
    pub tau_m: f64,
}

impl Scaling {
    /// The micro gradient L' = dev(L)/tau_m.
    pub fn micro_gradient<const D: usize>(&self, l: &Matrix<D>) -> Matrix<D> {
        let dev = l - Matrix::<D>::identity() * (l.trace() / D as f64);
        dev / self.tau_m
    }

    /// The macro polymer stress alpha tau_m pi'.
    pub fn macro_stress<const D: usize>(&self, micro: &Matrix<D>) -> Matrix<D> {
        micro * (self.alpha * self.tau_m)
    }
}

/// Weight w = 1 - exp(-span/tau_f) of the exponential time filter on the coupled stress
/// (`coupling.filter_time` = tau_f; 1, no filtering, for tau_f = 0).
pub fn filter_weight(span: f64, tau_f: f64) -> f64 {
    if tau_f > 0.0 {
        1.0 - (-span / tau_f).exp()
    } else {
        1.0
    }
}

/// How far the filtered stress lags a steady ramp: span (1 - w)/w [time], which is
/// tau_f - span/2 + O(span^2/tau_f).
pub fn filter_lag(span: f64, w: f64) -> f64 {
    span * (1.0 - w) / w
}

/// Factor w/(2 - w) by which the filter reduces the variance of noise independent from
/// interval to interval.
pub fn filter_variance_factor(w: f64) -> f64 {
    w / (2.0 - w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_filter(w: f64, input: impl Iterator<Item = f64>) -> Vec<f64> {
        let mut f = None;
        input
            .map(|x| {
                let m = Matrix::<2>::from_element(x);
                let y = f.map_or(m, |old: Matrix<2>| filter_step(&old, &m, w));
                f = Some(y);
                y[(0, 1)]
            })
            .collect()
    }

    #[test]
    fn the_filter_reduces_white_noise_variance_by_w_over_2_minus_w() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 200_000;
        let noise: Vec<f64> = (0..n).map(|_| rng.random::<f64>() - 0.5).collect();
        for tau_f in [0.02, 0.05, 0.2] {
            let w = filter_weight(0.01, tau_f);
            let y = run_filter(w, noise.iter().copied());
            let var = |v: &[f64]| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64
            };
            let ratio = var(&y[1000..]) / var(&noise);
            let expect = filter_variance_factor(w);
            // Relative sampling error of a variance from n/(correlation length) samples.
            let tol = 5.0 * (2.0 * tau_f / 0.01 / n as f64).sqrt();
            assert!(
                (ratio / expect - 1.0).abs() < tol,
                "tau_f {tau_f}: variance ratio {ratio} against {expect}"
            );
        }
    }

    #[test]
    fn the_filter_lags_a_ramp_by_its_lag_and_is_exact_when_off() {
        let (span, tau_f) = (0.01, 0.05);
        let w = filter_weight(span, tau_f);
        let y = run_filter(w, (0..2000).map(|n| 3.0 * n as f64 * span));
        // Steady state: y_n = 3 (t_n - lag).
        let t = 1999.0 * span;
        let lag = t - y[1999] / 3.0;
        assert!((lag - filter_lag(span, w)).abs() < 1e-9, "lag {lag}");
        assert!((filter_lag(span, w) - (tau_f - span / 2.0)).abs() < span * span / tau_f);
        // Off: bit-identical to the input.
        let x: Vec<f64> = (0..10).map(|n| (n as f64).sin()).collect();
        assert_eq!(run_filter(filter_weight(span, 0.0), x.iter().copied()), x);
    }

    #[test]
    fn a_newtonian_micro_gives_alpha_times_its_viscosity() {
        // pi' = 2 eta' D' with D' the micro rate of strain: pi = alpha eta' 2 dev(D).
        let s = Scaling {
            alpha: 3.0,
            tau_m: 0.25,
        };
        let l = Matrix::<2>::new(0.3, 1.0, 0.2, 0.1);
        let lp = s.micro_gradient(&l);
        assert!((lp.trace()).abs() < 1e-15);
        let eta_micro = 2.0;
        let pi = s.macro_stress(&((lp + lp.transpose()) * eta_micro));
        let dev = l - Matrix::<2>::identity() * (l.trace() / 2.0);
        let expect = (dev + dev.transpose()) * (s.alpha * eta_micro);
        assert!((pi - expect).norm() < 1e-14);
    }
}
