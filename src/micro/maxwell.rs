//! `maxwell`: a multi-mode upper-convected Maxwell model, the linear-viscoelastic surrogate
//! of a micro model fitted to that model's own SAOS curve ([`fit_spectrum`]).
//!
//! The stress is a Newtonian part and a sum of modes, tau = eta_s (L + L^T) + sum_k G_k a_k,
//! where each mode's polymer strain a_k = c_k - I obeys the upper-convected Maxwell equation
//! da_k/dt = L a_k + a_k L^T - a_k/lambda_k + (L + L^T). For a constant L over a span this
//! is linear in a_k, so every span is integrated exactly
//! ([`crate::micro::oldroyd_b::convected_propagate`]), end state and span average alike.
//! In SAOS, G'(omega) = sum_k G_k (omega lambda_k)^2/(1 + (omega lambda_k)^2) and
//! G''(omega) = eta_s omega + sum_k G_k omega lambda_k/(1 + (omega lambda_k)^2).
//!
//! [`Maxwell::fade`] switches the source (L + L^T) and the Newtonian part off: the modes then
//! carry only the memory of the strain seen so far, convected with the flow and relaxing,
//! the Boltzmann superposition of a history that another model continues (see
//! [`crate::micro::adaptive`]).

use crate::geometry::Matrix;
use crate::micro::model::{MicroModel, ModelState, StressAverage};
use crate::micro::oldroyd_b::convected_propagate;
use crate::micro::stress::deviatoric;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// A relaxation spectrum: a Newtonian part and Maxwell modes (micro units).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Spectrum {
    /// Instantaneous (Newtonian) viscosity eta_s [viscosity].
    pub eta_s: f64,
    /// Moduli G_k [stress] and relaxation times lambda_k [time] of the modes.
    pub modes: Vec<(f64, f64)>,
}

impl Spectrum {
    /// Storage and loss moduli (G', G'') at angular frequency `omega` [1/time].
    pub fn moduli(&self, omega: f64) -> (f64, f64) {
        self.modes
            .iter()
            .fold((0.0, self.eta_s * omega), |(gs, gl), &(g, lambda)| {
                let wl = omega * lambda;
                let den = 1.0 + wl * wl;
                (gs + g * wl * wl / den, gl + g * wl / den)
            })
    }

    /// Zero-shear viscosity eta_s + sum_k G_k lambda_k [viscosity].
    pub fn eta_0(&self) -> f64 {
        self.eta_s + self.modes.iter().map(|(g, l)| g * l).sum::<f64>()
    }

    /// Longest relaxation time (0 without modes) [time].
    pub fn lambda_max(&self) -> f64 {
        self.modes.iter().map(|m| m.1).fold(0.0, f64::max)
    }

    /// Check every value: eta_s >= 0, G_k >= 0 and lambda_k > 0, all finite. `key` names the
    /// case key the spectrum came from.
    pub fn check(&self, key: &str) -> Result<()> {
        if !(self.eta_s.is_finite() && self.eta_s >= 0.0) {
            return Err(Error::case(
                key,
                format!("eta_s must be finite and >= 0, got {}", self.eta_s),
            ));
        }
        for (k, &(g, l)) in self.modes.iter().enumerate() {
            if !(g.is_finite() && g >= 0.0 && l.is_finite() && l > 0.0) {
                return Err(Error::case(
                    key,
                    format!(
                        "mode {k}: needs G >= 0 and lambda > 0 (finite), got G = {g}, lambda = {l}"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Relaxation times per decade of the fit.
pub const MODES_PER_DECADE: f64 = 2.0;

/// Fit a spectrum to measured moduli `(omega, G', G'')` (omega > 0, G', G'' > 0): non-negative
/// least squares of the relative residuals (G'_fit/G' - 1, G''_fit/G'' - 1) over a Newtonian
/// part and modes with relaxation times log-spaced at [`MODES_PER_DECADE`] from
/// 1/omega_max to 1/omega_min (both included; a single frequency gives one mode at
/// 1/omega). The modes the data do not need come out with G_k = 0 and are dropped.
pub fn fit_spectrum(points: &[(f64, f64, f64)]) -> Result<Spectrum> {
    if points.is_empty() {
        return Err(Error::case("micro.maxwell", "no SAOS points to fit"));
    }
    for &(w, gs, gl) in points {
        if !(w.is_finite() && w > 0.0 && gs.is_finite() && gs > 0.0 && gl.is_finite() && gl > 0.0) {
            return Err(Error::case(
                "micro.maxwell.saos",
                format!(
                    "every SAOS point needs omega, G', G'' finite and > 0, got omega = {w}, \
                     G' = {gs}, G'' = {gl}"
                ),
            ));
        }
    }
    let w_min = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let w_max = points.iter().map(|p| p.0).fold(0.0, f64::max);
    let decades = (w_max / w_min).log10();
    let n = ((decades * MODES_PER_DECADE).round() as usize).max(1) + 1;
    let lambdas: Vec<f64> = (0..n)
        .map(|k| {
            let f = if n > 1 {
                k as f64 / (n - 1) as f64
            } else {
                0.0
            };
            (1.0 / w_max) * (w_max / w_min).powf(f)
        })
        .collect();
    // Columns: eta_s, then the modes; rows: G' then G'' of each point, relative.
    let mut a = DMatrix::<f64>::zeros(2 * points.len(), n + 1);
    let mut b = DVector::<f64>::zeros(2 * points.len());
    for (i, &(w, gs, gl)) in points.iter().enumerate() {
        a[(2 * i + 1, 0)] = w / gl;
        for (k, &l) in lambdas.iter().enumerate() {
            let wl = w * l;
            let den = 1.0 + wl * wl;
            a[(2 * i, k + 1)] = wl * wl / den / gs;
            a[(2 * i + 1, k + 1)] = wl / den / gl;
        }
        b[2 * i] = 1.0;
        b[2 * i + 1] = 1.0;
    }
    let x = nnls(&a, &b);
    Ok(Spectrum {
        eta_s: x[0],
        modes: lambdas
            .iter()
            .enumerate()
            .filter(|&(k, _)| x[k + 1] > 0.0)
            .map(|(k, &l)| (x[k + 1], l))
            .collect(),
    })
}

/// Non-negative least squares min |A x - b|, x >= 0 (Lawson & Hanson's active-set method).
pub fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let n = a.ncols();
    let mut x = DVector::<f64>::zeros(n);
    let mut passive = vec![false; n];
    let tol = 1e-12 * a.norm() * b.norm().max(1.0);
    // The unconstrained least-squares solution over the passive set (zeros elsewhere).
    let solve = |passive: &[bool]| -> DVector<f64> {
        let cols: Vec<usize> = (0..n).filter(|&j| passive[j]).collect();
        let sub = DMatrix::<f64>::from_fn(a.nrows(), cols.len(), |i, j| a[(i, cols[j])]);
        let z = sub
            .svd(true, true)
            .solve(b, 1e-14)
            .unwrap_or_else(|_| DVector::zeros(cols.len()));
        let mut full = DVector::<f64>::zeros(n);
        for (j, &c) in cols.iter().enumerate() {
            full[c] = z[j];
        }
        full
    };
    for _ in 0..3 * n + 10 {
        let w = a.transpose() * (b - a * &x);
        let Some(j) = (0..n)
            .filter(|&j| !passive[j] && w[j] > tol)
            .max_by(|&p, &q| w[p].total_cmp(&w[q]))
        else {
            break;
        };
        passive[j] = true;
        loop {
            let z = solve(&passive);
            if (0..n).all(|k| !passive[k] || z[k] > 0.0) {
                x = z;
                break;
            }
            // Step towards z until the first passive component reaches zero.
            let alpha = (0..n)
                .filter(|&k| passive[k] && z[k] <= 0.0)
                .map(|k| x[k] / (x[k] - z[k]))
                .fold(f64::INFINITY, f64::min);
            x = &x + (z - &x) * alpha;
            for k in 0..n {
                if passive[k] && x[k] <= 1e-15 {
                    passive[k] = false;
                    x[k] = 0.0;
                }
            }
        }
    }
    x
}

/// The multi-mode UCM model.
#[derive(Debug, Clone, PartialEq)]
pub struct Maxwell<const D: usize> {
    spectrum: Spectrum,
    /// Polymer strain a_k = c_k - I of each mode.
    a: Vec<Matrix<D>>,
    /// Whether the source is on (off after [`Maxwell::fade`]).
    source: bool,
    time: f64,
}

impl<const D: usize> Maxwell<D> {
    /// The model of `spectrum` at rest.
    pub fn new(spectrum: Spectrum) -> Result<Self> {
        spectrum.check("micro.maxwell")?;
        Ok(Maxwell {
            a: vec![Matrix::<D>::zeros(); spectrum.modes.len()],
            spectrum,
            source: true,
            time: 0.0,
        })
    }

    /// The spectrum.
    pub fn spectrum(&self) -> &Spectrum {
        &self.spectrum
    }

    /// Switch the source and the Newtonian part off: from now on the stress is the fading
    /// memory of the strain seen so far.
    pub fn fade(&mut self) {
        self.source = false;
    }

    /// Whether the model only fades ([`Self::fade`]).
    pub fn fading(&self) -> bool {
        !self.source
    }

    /// The current polymer stress sum_k G_k a_k (full, without the Newtonian part).
    pub fn stress(&self) -> Matrix<D> {
        self.spectrum
            .modes
            .iter()
            .zip(&self.a)
            .fold(Matrix::<D>::zeros(), |s, (&(g, _), a)| s + a * g)
    }
}

impl<const D: usize> MicroModel<D> for Maxwell<D> {
    fn name(&self) -> &'static str {
        "maxwell"
    }

    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>> {
        if !(span.is_finite() && span > 0.0) || grad.iter().any(|g| !g.is_finite()) {
            return Err(Error::numerics(format!(
                "model `maxwell`: needs a finite positive span and a finite gradient, got span \
                 {span}, gradient {grad}"
            )));
        }
        let d2 = grad + grad.transpose();
        let f = if self.source {
            d2
        } else {
            Matrix::<D>::zeros()
        };
        let mut mean = if self.source {
            d2 * self.spectrum.eta_s
        } else {
            Matrix::<D>::zeros()
        };
        for (a, &(g, lambda)) in self.a.iter_mut().zip(&self.spectrum.modes) {
            let (end, avg) = convected_propagate(grad, lambda, a, span, &f);
            *a = end;
            mean += avg * g;
        }
        if mean
            .iter()
            .chain(self.a.iter().flatten())
            .any(|x| !x.is_finite())
        {
            return Err(Error::numerics(format!(
                "model `maxwell`: stress overflowed at time {:.6e} (gradient {grad}); a UCM \
                 mode grows without bound when an extension rate exceeds 1/(2 lambda) = {:.4e}",
                self.time,
                0.5 / self.spectrum.lambda_max()
            )));
        }
        self.time += span;
        Ok(StressAverage::exact(deviatoric(&mean)))
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn cost(&self) -> u64 {
        0
    }

    fn dt(&self) -> f64 {
        f64::INFINITY
    }

    fn save(&self) -> ModelState {
        let mut params = vec![self.spectrum.eta_s];
        params.extend(self.spectrum.modes.iter().flat_map(|&(g, l)| [g, l]));
        ModelState {
            model: "maxwell".into(),
            reals: vec![
                ("time".into(), vec![self.time]),
                ("params".into(), params),
                (
                    "strain".into(),
                    self.a.iter().flat_map(|a| a.iter().copied()).collect(),
                ),
            ],
            words: vec![("source".into(), vec![self.source as u64])],
        }
    }

    fn restore(&mut self, state: &ModelState) -> Result<()> {
        state.expect_model("maxwell")?;
        let t = state.real("time")?;
        let p = state.real("params")?;
        let a = state.real("strain")?;
        let source = state.word("source")?;
        let m = self.spectrum.modes.len();
        if t.len() != 1 || p.len() != 1 + 2 * m || a.len() != m * D * D || source.len() != 1 {
            return Err(Error::Io(format!(
                "model state `maxwell`: wrong array lengths (time {}, params {}, strain {}) \
                 for {m} modes and D = {D}",
                t.len(),
                p.len(),
                a.len()
            )));
        }
        if p != self.save().real("params")? {
            return Err(Error::Io(
                "model state `maxwell` was saved with another spectrum".into(),
            ));
        }
        state.check_finite(&["time", "strain"])?;
        self.time = t[0];
        self.source = source[0] != 0;
        self.a = a
            .chunks_exact(D * D)
            .map(Matrix::<D>::from_column_slice)
            .collect();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::micro::saos::oscillate;

    fn known() -> Spectrum {
        Spectrum {
            eta_s: 2.0,
            modes: vec![(30.0, 0.01), (8.0, 0.1), (2.0, 1.0)],
        }
    }

    #[test]
    fn the_fit_recovers_a_known_spectrum() {
        let s = known();
        // Frequencies at the fit's own relaxation times' decades: 1 to 100.
        let points: Vec<_> = (0..9)
            .map(|k| {
                let w = 10f64.powf(k as f64 / 4.0);
                let (gs, gl) = s.moduli(w);
                (w, gs, gl)
            })
            .collect();
        let fit = fit_spectrum(&points).unwrap();
        for &(w, gs, gl) in &points {
            let (fs, fl) = fit.moduli(w);
            assert!((fs / gs - 1.0).abs() < 1e-6, "G' at {w}: {fs} vs {gs}");
            assert!((fl / gl - 1.0).abs() < 1e-6, "G'' at {w}: {fl} vs {gl}");
        }
        assert!((fit.eta_s - 2.0).abs() < 1e-6, "{fit:?}");
        let big: Vec<_> = fit.modes.iter().filter(|m| m.0 > 1e-6).collect();
        assert_eq!(big.len(), 3, "{fit:?}");
        for (&(g, l), &&(fg, fl)) in s.modes.iter().zip(&big) {
            assert!(
                (fl / l - 1.0).abs() < 1e-9 && (fg / g - 1.0).abs() < 1e-6,
                "{fit:?}"
            );
        }
    }

    #[test]
    fn saos_of_the_model_matches_the_closed_form() {
        let s = known();
        for w in [0.5, 5.0, 50.0] {
            let mut m = Maxwell::<2>::new(s.clone()).unwrap();
            let p = oscillate(&mut m, 0.01, w, 20, 2, 200).unwrap();
            let (gs, gl) = s.moduli(w);
            assert!(
                (p.g_storage / gs - 1.0).abs() < 1e-3,
                "G' {} vs {gs}",
                p.g_storage
            );
            assert!(
                (p.g_loss / gl - 1.0).abs() < 1e-3,
                "G'' {} vs {gl}",
                p.g_loss
            );
        }
    }

    #[test]
    fn start_up_shear_matches_the_closed_form() {
        // tau_xy(t) = eta_s g + sum_k G_k lambda_k g (1 - exp(-t/lambda_k)), N1 = sum_k
        // 2 G_k lambda_k^2 g^2 (1 - (1 + t/lambda_k) exp(-t/lambda_k)).
        let s = known();
        let mut m = Maxwell::<2>::new(s.clone()).unwrap();
        let rate = 0.7;
        let l = Matrix::<2>::new(0.0, rate, 0.0, 0.0);
        let h = 0.05;
        for step in 1..=40 {
            m.advance(&l, h).unwrap();
            let t = step as f64 * h;
            let tau = m.stress();
            let (xy, n1) = s.modes.iter().fold((0.0, 0.0), |(xy, n1), &(g, lam)| {
                let e = (-t / lam).exp();
                (
                    xy + g * lam * rate * (1.0 - e),
                    n1 + 2.0 * g * lam * lam * rate * rate * (1.0 - (1.0 + t / lam) * e),
                )
            });
            assert!((tau[(0, 1)] - xy).abs() < 1e-10 * xy.abs().max(1.0));
            assert!((tau[(0, 0)] - tau[(1, 1)] - n1).abs() < 1e-10 * n1.abs().max(1.0));
        }
    }

    #[test]
    fn save_restore_continues_bit_for_bit_and_fading_relaxes() {
        let mut m = Maxwell::<2>::new(known()).unwrap();
        let l = Matrix::<2>::new(0.3, 0.5, 0.1, -0.3);
        m.advance(&l, 0.1).unwrap();
        let mut copy = Maxwell::<2>::new(known()).unwrap();
        copy.restore(&ModelState::from_bytes(&m.save().to_bytes()).unwrap())
            .unwrap();
        m.fade();
        copy.fade();
        let a = m.advance(&l, 0.2).unwrap();
        let b = copy.advance(&l, 0.2).unwrap();
        assert_eq!(a, b);
        // Fading at rest: each mode decays by exp(-t/lambda).
        let before = m.stress();
        m.advance(&Matrix::<2>::zeros(), 1.0).unwrap();
        assert!(m.stress().norm() < before.norm() * (-1.0f64).exp());
        assert!(copy
            .restore(&Maxwell::<2>::new(Spectrum::default()).unwrap().save())
            .is_err());
    }
}
