//! `oldroyd_b`: the upper-convected Maxwell (Oldroyd-B polymer) stress as a closed form.
//!
//! The conformation c obeys dc/dt = L c + c L^T - (c - I)/lambda and the polymer stress is
//! tau = G (c - I), G = eta_p/lambda (so tau + lambda tau_upper-convected = eta_p (L + L^T)).
//! For a constant L the equation is linear in c, so one span is integrated exactly: with
//! vec(c) of length D^2 the system is d vec(c)/dt = M vec(c) + vec(I)/lambda,
//! M = I (x) L + L (x) I - I/lambda, and the augmented state [vec(c); 1; int_0^t vec(c)]
//! obeys a homogeneous linear system of size 2 D^2 + 1. One matrix exponential of it gives
//! both the end state and the exact time integral, hence the exact span average.

use crate::geometry::Matrix;
use crate::micro::model::{MicroModel, ModelState, StressAverage};
use crate::micro::stress::deviatoric;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// The exact UCM propagator over a span `h` under the constant gradient `grad`: starting from
/// the conformation `c0`, returns (c(h), (1/h) int_0^h c dt). `h` must be positive.
///
/// With `c0 = 0` the end state is also the covariance of the Ornstein–Uhlenbeck process
/// dq = (L - I/(2 lambda)) q dt + lambda^{-1/2} dW after a time h (the Hookean dumbbell step).
pub fn ucm_propagate<const D: usize>(
    grad: &Matrix<D>,
    lambda: f64,
    c0: &Matrix<D>,
    h: f64,
) -> (Matrix<D>, Matrix<D>) {
    convected_propagate(grad, lambda, c0, h, &(Matrix::<D>::identity() / lambda))
}

/// The exact propagator of the upper-convected relaxation equation with a constant forcing
/// `f`, dx/dt = L x + x L^T - x/lambda + f, over a span `h` > 0 under the constant gradient
/// `grad`: starting from `x0`, returns (x(h), (1/h) int_0^h x dt). The conformation of
/// [`ucm_propagate`] is f = I/lambda; the polymer strain a = c - I of a Maxwell mode is
/// f = L + L^T, and with f = 0 its memory only convects and fades.
pub fn convected_propagate<const D: usize>(
    grad: &Matrix<D>,
    lambda: f64,
    x0: &Matrix<D>,
    h: f64,
    f: &Matrix<D>,
) -> (Matrix<D>, Matrix<D>) {
    let c0 = x0;
    let dd = D * D;
    let n = 2 * dd + 1;
    let idx = |i: usize, j: usize| i + D * j;
    let mut a = DMatrix::<f64>::zeros(n, n);
    for i in 0..D {
        for j in 0..D {
            let r = idx(i, j);
            for k in 0..D {
                // (L c)_ij = L_ik c_kj ; (c L^T)_ij = c_ik L_jk.
                a[(r, idx(k, j))] += grad[(i, k)];
                a[(r, idx(i, k))] += grad[(j, k)];
            }
            a[(r, r)] -= 1.0 / lambda;
            a[(r, dd)] = f[(i, j)];
            a[(dd + 1 + r, r)] = 1.0;
        }
    }
    let e = (a * h).exp();
    let mut y0 = DVector::<f64>::zeros(n);
    for i in 0..D {
        for j in 0..D {
            y0[idx(i, j)] = c0[(i, j)];
        }
    }
    y0[dd] = 1.0;
    let y = e * y0;
    let end = Matrix::<D>::from_fn(|i, j| y[idx(i, j)]);
    let mean = Matrix::<D>::from_fn(|i, j| y[dd + 1 + idx(i, j)] / h);
    // The exact solution is symmetric; remove round-off asymmetry.
    (
        (end + end.transpose()) * 0.5,
        (mean + mean.transpose()) * 0.5,
    )
}

/// Oldroyd-B polymer stress integrated in closed form.
#[derive(Debug, Clone, PartialEq)]
pub struct OldroydB<const D: usize> {
    eta_p: f64,
    lambda: f64,
    c: Matrix<D>,
    time: f64,
}

impl<const D: usize> OldroydB<D> {
    /// Polymer viscosity `eta_p` [viscosity] and relaxation time `lambda` > 0 [time], as
    /// the case has validated them, starting at rest (c = I, zero stress).
    pub fn new(eta_p: f64, lambda: f64) -> Self {
        OldroydB {
            eta_p,
            lambda,
            c: Matrix::<D>::identity(),
            time: 0.0,
        }
    }

    /// Modulus G = eta_p/lambda.
    pub fn modulus(&self) -> f64 {
        self.eta_p / self.lambda
    }

    /// Relaxation time.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Polymer viscosity.
    pub fn eta_p(&self) -> f64 {
        self.eta_p
    }

    /// Current conformation tensor c (I at rest).
    pub fn conformation(&self) -> &Matrix<D> {
        &self.c
    }

    /// Current full (not deviatoric) polymer stress G (c - I).
    pub fn stress(&self) -> Matrix<D> {
        (self.c - Matrix::<D>::identity()) * self.modulus()
    }
}

impl<const D: usize> MicroModel<D> for OldroydB<D> {
    fn name(&self) -> &'static str {
        "oldroyd_b"
    }

    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>> {
        if !(span.is_finite() && span > 0.0) {
            return Err(Error::numerics(format!(
                "model `oldroyd_b`: span must be finite and positive, got {span}"
            )));
        }
        if grad.iter().any(|g| !g.is_finite()) {
            return Err(Error::numerics(format!(
                "model `oldroyd_b`: non-finite velocity gradient {grad}"
            )));
        }
        let (end, mean) = ucm_propagate(grad, self.lambda, &self.c, span);
        if end.iter().chain(mean.iter()).any(|x| !x.is_finite()) {
            return Err(Error::numerics(format!(
                "model `oldroyd_b`: conformation overflowed at time {:.6e} (span {span:.3e}, \
                 gradient {grad}); the Oldroyd-B stress grows without bound when an \
                 extension rate exceeds 1/(2 lambda) = {:.4e}",
                self.time,
                0.5 / self.lambda
            )));
        }
        self.c = end;
        self.time += span;
        // dev(G (c - I)) = G dev(c).
        Ok(StressAverage::exact(deviatoric(&mean) * self.modulus()))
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
        ModelState {
            model: "oldroyd_b".into(),
            reals: vec![
                ("time".into(), vec![self.time]),
                ("conformation".into(), self.c.iter().copied().collect()),
                ("params".into(), vec![self.eta_p, self.lambda]),
            ],
            words: Vec::new(),
        }
    }

    fn restore(&mut self, state: &ModelState) -> Result<()> {
        state.expect_model("oldroyd_b")?;
        let t = state.real("time")?;
        let c = state.real("conformation")?;
        let p = state.real("params")?;
        if t.len() != 1 || c.len() != D * D || p.len() != 2 {
            return Err(Error::Io(format!(
                "model state `oldroyd_b`: wrong array lengths (time {}, conformation {}, \
                 params {}) for D = {D}",
                t.len(),
                c.len(),
                p.len()
            )));
        }
        if p[0] != self.eta_p || p[1] != self.lambda {
            return Err(Error::Io(format!(
                "model state `oldroyd_b` was saved with eta_p = {}, lambda = {} but this model \
                 has eta_p = {}, lambda = {}",
                p[0], p[1], self.eta_p, self.lambda
            )));
        }
        state.check_finite(&["time", "conformation"])?;
        self.time = t[0];
        self.c = Matrix::<D>::from_iterator(c.iter().copied());
        Ok(())
    }
}
