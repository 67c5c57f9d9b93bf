//! `dumbbell`: an ensemble of Brownian dumbbells (Hookean, FENE-P or FENE springs), the
//! classic HMM micro model; Hookean dumbbells must reproduce Oldroyd-B.
//!
//! Physics: connector Q, spring force F(Q), friction zeta per bead, number density n,
//! dQ = [L Q - (2/zeta) F(Q)] dt + sqrt(4 kBT/zeta) dW, Kramers stress
//! tau = n (<Q (x) F(Q)> - kBT I). Springs: Hookean F = H Q; FENE-P (Peterlin)
//! F = H Q/(1 - <Q^2>/Q0^2); FENE F = H Q/(1 - Q^2/Q0^2), with b = H Q0^2/kBT.
//!
//! The user gives eta_p and lambda (the Hookean values lambda = zeta/(4H),
//! eta_p = n kBT lambda) and kBT; we take the length unit sqrt(kBT/H) = 1, so H = kBT,
//! zeta = 4 H lambda, n = eta_p/(kBT lambda) and Q0^2 = b. In that unit the SDE is
//! dq = [L q - f(q)/(2 lambda)] dt + lambda^{-1/2} dW and tau = G (<q (x) f(q)> - I),
//! G = eta_p/lambda, with f(q) = q, q/(1 - <q^2>/b) or q/(1 - q^2/b). For FENE springs,
//! eta_p and lambda are the Hookean parameters of the same spring constant (the zero-shear
//! FENE-P viscosity is eta_p b/(b + D) with this Peterlin closure).
//!
//! Integrators (the gradient is constant over a span, and each span is split into
//! ceil(span/dt) equal steps h <= dt):
//! - Hookean: the exact Ornstein–Uhlenbeck step q <- e^{A h} q + chol(S_h) g with
//!   A = L - I/(2 lambda) and S_h the exact step covariance (the UCM propagator from zero,
//!   [`crate::micro::oldroyd_b::ucm_propagate`]); exact in law for any h.
//! - FENE and FENE-P: Öttinger's semi-implicit predictor–corrector (Öttinger 1996,
//!   "Stochastic processes in polymeric fluids", §4.3): explicit Euler predictor q*, then
//!   q' + h/(4 lambda) f(q') = q + h/2 (L q* + L q) - h/(4 lambda) f(q) + sqrt(h/lambda) g.
//!   For FENE the corrector is the cubic l^3 - R l^2 - b (1 + h/(4 lambda)) l + b R = 0 for
//!   the length l = |q'| along R, whose root in [0, sqrt b) is unique: a dumbbell never
//!   reaches Q0. For FENE-P all dumbbells share the Peterlin factor, solved for from the
//!   ensemble mean of |R|^2 (a monotone scalar equation), so <q'^2> < b always.
//!
//! Variance reduction (optional, [`DumbbellParams::control_variate`]): a parallel ensemble
//! without flow, started from the same configurations and driven by the same normals, is
//! subtracted. Its deviatoric stress has zero expectation exactly (the scheme is isotropic),
//! so the estimate stays unbiased, while the noise the ensembles share cancels: the stress
//! noise drops roughly in proportion to the Weissenberg number at low rates.
//!
//! Stress is sampled at every step end; the span average uses the trapezoidal rule in
//! time (second order in h). The standard error comes from batch means over dumbbells:
//! each dumbbell's own span average is one sample, and dumbbells are independent (for
//! FENE-P up to the shared O(N^-1/2) Peterlin factor), so it is honest also in transients,
//! where a time-batch error would be inflated by the trend.

use crate::geometry::{expm, Matrix, Vector};
use crate::micro::model::{MicroModel, ModelState, StressAverage};
use crate::micro::oldroyd_b::ucm_propagate;
use crate::micro::stress::{batch_mean_stderr, deviatoric};
use crate::sdpd::gauss::Ziggurat;
use crate::sdpd::noise::{stream, stream_from_state, stream_state, Stream};
use crate::{Error, Result};
use rand::Rng;

/// The spring law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spring {
    /// F = H Q.
    Hookean,
    /// Peterlin closure F = H Q/(1 - <Q^2>/Q0^2), b = H Q0^2/kBT.
    FeneP {
        /// Finite extensibility b = H Q0^2/kBT (> D + 2).
        b: f64,
    },
    /// F = H Q/(1 - Q^2/Q0^2), b = H Q0^2/kBT.
    Fene {
        /// Finite extensibility b = H Q0^2/kBT (> D + 2).
        b: f64,
    },
}

impl Spring {
    fn b(&self) -> f64 {
        match *self {
            Spring::Hookean => f64::INFINITY,
            Spring::FeneP { b } | Spring::Fene { b } => b,
        }
    }
    fn code(&self) -> f64 {
        match self {
            Spring::Hookean => 0.0,
            Spring::FeneP { .. } => 1.0,
            Spring::Fene { .. } => 2.0,
        }
    }
}

/// Parameters of a dumbbell ensemble, in the user's terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DumbbellParams {
    /// Number of dumbbells in the ensemble (>= 2).
    pub count: usize,
    /// Polymer viscosity eta_p = n kBT lambda (Hookean value) [viscosity].
    pub eta_p: f64,
    /// Relaxation time lambda = zeta/(4 H) [time].
    pub lambda: f64,
    /// Thermal energy kBT [energy].
    pub kbt: f64,
    /// Spring law.
    pub spring: Spring,
    /// Largest internal time step (< lambda/2) [time].
    pub dt: f64,
    /// Variance reduction by a control variate: a second, equilibrium ensemble (no flow)
    /// started from the same configurations and driven by the same noise; its deviatoric
    /// stress has zero mean exactly (the scheme is isotropic, so the discrete equilibrium
    /// is too, at any dt), and subtracting it removes the noise the two ensembles share,
    /// most of it at low Weissenberg number. Doubles the cost; the estimate stays unbiased
    /// and its standard error is measured on the differences.
    pub control_variate: bool,
}

impl DumbbellParams {
    /// The parameters as numbers, saved with a state so a restore can refuse a mismatch.
    fn fingerprint(&self) -> Vec<f64> {
        vec![
            self.count as f64,
            self.eta_p,
            self.lambda,
            self.kbt,
            self.spring.code(),
            self.spring.b(),
            self.dt,
            f64::from(u8::from(self.control_variate)),
        ]
    }

    /// Parameters without the control variate.
    pub fn new(count: usize, eta_p: f64, lambda: f64, kbt: f64, spring: Spring, dt: f64) -> Self {
        DumbbellParams {
            count,
            eta_p,
            lambda,
            kbt,
            spring,
            dt,
            control_variate: false,
        }
    }

    /// Spring constant H (the length unit is sqrt(kBT/H) = 1, so H = kBT).
    pub fn spring_constant(&self) -> f64 {
        self.kbt
    }
    /// Bead friction zeta = 4 H lambda.
    pub fn friction(&self) -> f64 {
        4.0 * self.spring_constant() * self.lambda
    }
    /// Number density n = eta_p/(kBT lambda).
    pub fn number_density(&self) -> f64 {
        self.eta_p / (self.kbt * self.lambda)
    }
    /// Modulus G = n kBT = eta_p/lambda.
    pub fn modulus(&self) -> f64 {
        self.eta_p / self.lambda
    }
}

/// An ensemble of Brownian dumbbells with its own random stream.
#[derive(Debug, Clone)]
pub struct Dumbbells<const D: usize> {
    params: DumbbellParams,
    /// Connectors in the unit sqrt(kBT/H).
    q: Vec<Vector<D>>,
    /// The control-variate equilibrium ensemble (empty when off).
    q_eq: Vec<Vector<D>>,
    /// Scratch: this step's standard normals, one D-vector per dumbbell.
    noise: Vec<Vector<D>>,
    rng: Stream,
    time: f64,
    steps: u64,
    max_extension: f64,
}

/// Standard-normal D-vector.
#[inline(always)]
fn normals<const D: usize>(z: &Ziggurat, rng: &mut Stream) -> Vector<D> {
    Vector::<D>::from_fn(|_, _| z.sample(rng))
}

/// Lower Cholesky factor of a symmetric positive semi-definite matrix (zero pivots give
/// zero columns).
fn cholesky<const D: usize>(s: &Matrix<D>) -> Matrix<D> {
    let mut l = Matrix::<D>::zeros();
    for j in 0..D {
        let mut d = s[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        let d = d.max(0.0).sqrt();
        l[(j, j)] = d;
        for i in j + 1..D {
            let mut v = s[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = if d > 0.0 { v / d } else { 0.0 };
        }
    }
    l
}

/// Root in [0, sqrt b) of l^3 - r l^2 - b (1 + eps) l + b r = 0 (Öttinger's FENE corrector).
fn fene_length(r: f64, b: f64, eps: f64) -> f64 {
    let p = |l: f64| ((l - r) * l - b * (1.0 + eps)) * l + b * r;
    let (mut lo, mut hi) = (0.0, b.sqrt());
    // p(lo) >= 0 > p(hi); safeguarded Newton from the explicit-factor guess (or the
    // bracket middle near full extension). p has round-off ~1e-16 b r, so the length is
    // converged to ~1e-12 relative.
    let x = r * r / b;
    let mut l = if x < 0.81 {
        r / (1.0 + eps / (1.0 - x))
    } else {
        0.5 * (lo + hi)
    };
    for _ in 0..100 {
        let v = p(l);
        if v > 0.0 {
            lo = l;
        } else {
            hi = l;
        }
        let dp = (3.0 * l - 2.0 * r) * l - b * (1.0 + eps);
        let mut next = if dp != 0.0 { l - v / dp } else { f64::NAN };
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - l).abs() <= 1e-12 * l {
            l = next;
            break;
        }
        l = next;
    }
    l
}

/// Peterlin factor y = 1 + eps s' of the FENE-P corrector: the root of
/// y - 1 - eps b y^2/(b y^2 - m) = 0 on y > sqrt(m/b), monotone increasing there.
fn fene_p_factor(m: f64, b: f64, eps: f64) -> f64 {
    let g = |y: f64| y - 1.0 - eps * b * y * y / (b * y * y - m);
    let mut lo = (m / b).sqrt();
    let mut hi = lo.max(1.0) + 1.0 + eps;
    while g(hi) <= 0.0 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

impl<const D: usize> Dumbbells<D> {
    /// An ensemble in equilibrium drawn from stream `stream(seed, id)`.
    pub fn new(params: DumbbellParams, seed: u64, id: u64) -> Self {
        let mut rng = stream(seed, id);
        let z = Ziggurat::get();
        let b = params.spring.b();
        let mut q = Vec::with_capacity(params.count);
        for _ in 0..params.count {
            let v = match params.spring {
                // Equilibrium: Gaussian with <q q> = I.
                Spring::Hookean => normals::<D>(z, &mut rng),
                // Gaussian with <q q> = v I, v = b/(b + D) (so s <q q> = I).
                Spring::FeneP { b } => normals::<D>(z, &mut rng) * (b / (b + D as f64)).sqrt(),
                // Density ~ (1 - q^2/b)^(b/2) <= exp(-q^2/2): rejection from the Gaussian.
                Spring::Fene { .. } => loop {
                    let g = normals::<D>(z, &mut rng);
                    let x = g.norm_squared();
                    if x < b {
                        let accept = (0.5 * b * (1.0 - x / b).ln() + 0.5 * x).exp();
                        let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
                        if u < accept {
                            break g;
                        }
                    }
                },
            };
            q.push(v);
        }
        let q_eq = if params.control_variate {
            q.clone()
        } else {
            Vec::new()
        };
        let mut me = Dumbbells {
            params,
            noise: vec![Vector::<D>::zeros(); q.len()],
            q,
            q_eq,
            rng,
            time: 0.0,
            steps: 0,
            max_extension: 0.0,
        };
        me.max_extension = me.current_extension();
        me
    }

    /// The parameters.
    pub fn params(&self) -> &DumbbellParams {
        &self.params
    }

    /// Connector vectors in units of sqrt(kBT/H).
    pub fn configurations(&self) -> &[Vector<D>] {
        &self.q
    }

    /// Largest Q^2/Q0^2 over all dumbbells and step ends so far (0 for Hookean springs). For
    /// FENE-P the ensemble mean <Q^2>/Q0^2 is tracked instead (the closure's constraint).
    pub fn max_extension(&self) -> f64 {
        self.max_extension
    }

    /// Internal steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn current_extension(&self) -> f64 {
        let b = self.params.spring.b();
        match self.params.spring {
            Spring::Hookean => 0.0,
            Spring::FeneP { .. } => mean_q2(&self.q) / b,
            Spring::Fene { .. } => self.q.iter().map(|q| q.norm_squared()).fold(0.0, f64::max) / b,
        }
    }

    /// One step of length `h` under `grad` for both ensembles, with the same noise; `ou`
    /// and `ou_eq` are the Hookean (propagator, noise factor) pairs.
    fn step(&mut self, grad: &Matrix<D>, h: f64, ou: &Option<[(Matrix<D>, Matrix<D>); 2]>) {
        let z = Ziggurat::get();
        for g in self.noise.iter_mut() {
            *g = normals::<D>(z, &mut self.rng);
        }
        let (spring, lambda) = (self.params.spring, self.params.lambda);
        let ou_main = ou.as_ref().map(|o| &o[0]);
        step_ensemble(spring, lambda, &mut self.q, &self.noise, grad, h, ou_main);
        if !self.q_eq.is_empty() {
            let zero = Matrix::<D>::zeros();
            let ou_eq = ou.as_ref().map(|o| &o[1]);
            step_ensemble(spring, lambda, &mut self.q_eq, &self.noise, &zero, h, ou_eq);
        }
        self.steps += 1;
        let x = self.current_extension();
        if x > self.max_extension {
            self.max_extension = x;
        }
    }

    /// Add `weight` (q (x) f(q) - [control] q_eq (x) f(q_eq)) of every dumbbell to its
    /// accumulator.
    fn sample(&self, acc: &mut [Matrix<D>], weight: f64) {
        sample_into(self.params.spring, &self.q, acc, weight);
        if !self.q_eq.is_empty() {
            sample_into(self.params.spring, &self.q_eq, acc, -weight);
        }
    }
}

fn mean_q2<const D: usize>(q: &[Vector<D>]) -> f64 {
    q.iter().map(|q| q.norm_squared()).sum::<f64>() / q.len() as f64
}

/// The FENE-P spring factor s = 1/(1 - <q^2>/b) of an ensemble.
fn peterlin<const D: usize>(q: &[Vector<D>], b: f64) -> f64 {
    1.0 / (1.0 - mean_q2(q) / b)
}

/// Add `weight` q (x) f(q) of every dumbbell of `q` to its accumulator.
fn sample_into<const D: usize>(
    spring: Spring,
    q: &[Vector<D>],
    acc: &mut [Matrix<D>],
    weight: f64,
) {
    match spring {
        Spring::Hookean => {
            for (a, q) in acc.iter_mut().zip(q) {
                *a += q * q.transpose() * weight;
            }
        }
        Spring::FeneP { b } => {
            let w = peterlin(q, b) * weight;
            for (a, q) in acc.iter_mut().zip(q) {
                *a += q * q.transpose() * w;
            }
        }
        Spring::Fene { b } => {
            for (a, q) in acc.iter_mut().zip(q) {
                *a += q * q.transpose() * (weight / (1.0 - q.norm_squared() / b));
            }
        }
    }
}

/// One step of one ensemble with the standard normals `noise` (one D-vector per dumbbell).
fn step_ensemble<const D: usize>(
    spring: Spring,
    lambda: f64,
    q: &mut [Vector<D>],
    noise: &[Vector<D>],
    grad: &Matrix<D>,
    h: f64,
    ou: Option<&(Matrix<D>, Matrix<D>)>,
) {
    let eps = h / (4.0 * lambda);
    let amp = (h / lambda).sqrt();
    match spring {
        Spring::Hookean => {
            let (e, c) = ou.expect("Hookean step needs its propagator");
            for (q, g) in q.iter_mut().zip(noise) {
                *q = e * *q + c * g;
            }
        }
        Spring::Fene { b } => {
            for (q, g) in q.iter_mut().zip(noise) {
                let g = g * amp;
                let f = *q / (1.0 - q.norm_squared() / b);
                let lq = grad * *q;
                let pred = *q + (lq - f * (0.5 / lambda)) * h + g;
                let r = *q + (grad * pred + lq) * (0.5 * h) - f * eps + g;
                let rn = r.norm();
                *q = if rn > 0.0 {
                    r * (fene_length(rn, b, eps) / rn)
                } else {
                    r
                };
            }
        }
        Spring::FeneP { b } => {
            let s = peterlin(q, b);
            let n = q.len() as f64;
            let mut m = 0.0;
            for (q, g) in q.iter_mut().zip(noise) {
                let g = g * amp;
                let f = *q * s;
                let lq = grad * *q;
                let pred = *q + (lq - f * (0.5 / lambda)) * h + g;
                let r = *q + (grad * pred + lq) * (0.5 * h) - f * eps + g;
                m += r.norm_squared();
                *q = r;
            }
            let inv = 1.0 / fene_p_factor(m / n, b, eps);
            for q in q.iter_mut() {
                *q *= inv;
            }
        }
    }
}

impl<const D: usize> MicroModel<D> for Dumbbells<D> {
    fn name(&self) -> &'static str {
        "dumbbell"
    }

    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>> {
        if !(span.is_finite() && span > 0.0) {
            return Err(Error::numerics(format!(
                "model `dumbbell`: span must be finite and positive, got {span}"
            )));
        }
        if grad.iter().any(|g| !g.is_finite()) {
            return Err(Error::numerics(format!(
                "model `dumbbell`: non-finite velocity gradient {grad}"
            )));
        }
        let steps = (span / self.params.dt).ceil();
        let n = crate::sdpd::timestep::step_count(steps).ok_or_else(|| {
            Error::numerics(format!(
                "model `dumbbell`: a span of {span:.4e} needs {steps:.3e} steps of dt = {:.4e}, \
                 above the limit of {} steps",
                self.params.dt,
                crate::sdpd::timestep::MAX_STEPS
            ))
        })?;
        let n = (n as usize).max(1);
        let h = span / n as f64;
        let lambda = self.params.lambda;
        let ou = match self.params.spring {
            Spring::Hookean => {
                let exact = |l: &Matrix<D>| {
                    let a = l - Matrix::<D>::identity() * (0.5 / lambda);
                    let (cov, _) = ucm_propagate(l, lambda, &Matrix::<D>::zeros(), h);
                    (expm(&(a * h)), cholesky(&cov))
                };
                Some([exact(grad), exact(&Matrix::<D>::zeros())])
            }
            _ => None,
        };
        let count = self.q.len();
        let mut acc = vec![Matrix::<D>::zeros(); count];
        self.sample(&mut acc, 0.5);
        for k in 0..n {
            self.step(grad, h, &ou);
            self.sample(&mut acc, if k + 1 == n { 0.5 } else { 1.0 });
        }
        self.time += span;
        let g = self.params.modulus();
        let scale = g / n as f64;
        // Per-dumbbell deviatoric span averages (the isotropic -G I drops out).
        let per: Vec<Matrix<D>> = acc.iter().map(|a| deviatoric(a) * scale).collect();
        if per.iter().any(|m| m.iter().any(|x| !x.is_finite())) {
            return Err(Error::numerics(format!(
                "model `dumbbell`: non-finite stress at time {:.6e} under gradient {grad}",
                self.time
            )));
        }
        let mut mean = Matrix::<D>::zeros();
        let mut stderr = Matrix::<D>::zeros();
        let mut x = vec![0.0; count];
        for a in 0..D {
            for b in a..D {
                for (xi, m) in x.iter_mut().zip(&per) {
                    *xi = m[(a, b)];
                }
                let (mu, se) = batch_mean_stderr(&x, count);
                mean[(a, b)] = mu;
                mean[(b, a)] = mu;
                stderr[(a, b)] = se;
                stderr[(b, a)] = se;
            }
        }
        Ok(StressAverage {
            mean,
            stderr,
            samples: n,
            parts: Vec::new(),
        })
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn cost(&self) -> u64 {
        self.steps * (self.q.len() + self.q_eq.len()) as u64
    }

    fn dt(&self) -> f64 {
        self.params.dt
    }

    fn save(&self) -> ModelState {
        let p = &self.params;
        ModelState {
            model: "dumbbell".into(),
            reals: vec![
                ("time".into(), vec![self.time]),
                ("max_extension".into(), vec![self.max_extension]),
                (
                    "q".into(),
                    self.q.iter().flat_map(|q| q.iter().copied()).collect(),
                ),
                (
                    "q_eq".into(),
                    self.q_eq.iter().flat_map(|q| q.iter().copied()).collect(),
                ),
                ("params".into(), p.fingerprint()),
            ],
            words: vec![
                ("rng".into(), stream_state(&self.rng).to_vec()),
                ("steps".into(), vec![self.steps]),
            ],
        }
    }

    fn restore(&mut self, state: &ModelState) -> Result<()> {
        state.expect_model("dumbbell")?;
        let p = &self.params;
        let expect = p.fingerprint();
        let saved = state.real("params")?;
        if saved != expect {
            return Err(Error::Io(format!(
                "model state `dumbbell` was saved with parameters {saved:?} (count, eta_p, \
                 lambda, kbt, spring, b, dt, control_variate) but this model has {expect:?}"
            )));
        }
        let t = state.real("time")?;
        let x = state.real("max_extension")?;
        let q = state.real("q")?;
        let q_eq = state.real("q_eq")?;
        let n_eq = if p.control_variate { q.len() } else { 0 };
        let rng = state.word("rng")?;
        let steps = state.word("steps")?;
        if t.len() != 1
            || x.len() != 1
            || q.len() != D * p.count
            || q_eq.len() != n_eq
            || rng.len() != 4
            || steps.len() != 1
        {
            return Err(Error::Io(format!(
                "model state `dumbbell`: wrong array lengths (time {}, max_extension {}, q {}, \
                 q_eq {} for {} dumbbells in D = {D}, rng {}, steps {})",
                t.len(),
                x.len(),
                q.len(),
                q_eq.len(),
                p.count,
                rng.len(),
                steps.len()
            )));
        }
        state.check_finite(&["time", "max_extension", "q", "q_eq"])?;
        if rng.iter().all(|&w| w == 0) {
            return Err(Error::Io(
                "model state `dumbbell`: `rng` is all zero, not a random stream".into(),
            ));
        }
        self.time = t[0];
        self.max_extension = x[0];
        self.q = q
            .chunks_exact(D)
            .map(Vector::<D>::from_column_slice)
            .collect();
        self.q_eq = q_eq
            .chunks_exact(D)
            .map(Vector::<D>::from_column_slice)
            .collect();
        self.rng = stream_from_state([rng[0], rng[1], rng[2], rng[3]]);
        self.steps = steps[0];
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fene_corrector_root_is_inside_q0() {
        for &(r, b, eps) in &[(0.1, 10.0, 0.01), (3.0, 10.0, 0.05), (100.0, 50.0, 0.2)] {
            let l = fene_length(r, b, eps);
            assert!(l >= 0.0 && l < b.sqrt());
            let resid = l * (1.0 + eps / (1.0 - l * l / b)) - r;
            assert!(resid.abs() < 1e-9 * (1.0 + r), "r={r} l={l} resid={resid}");
        }
    }

    #[test]
    fn fene_p_factor_solves_its_equation() {
        for &(m, b, eps) in &[(3.0, 50.0, 0.01), (40.0, 20.0, 0.05), (1e3, 50.0, 0.1)] {
            let y = fene_p_factor(m, b, eps);
            let s = 1.0 / (1.0 - m / (b * y * y));
            assert!(s > 0.0 && m / (y * y) < b);
            assert!((y - 1.0 - eps * s).abs() < 1e-9 * y);
        }
    }

    #[test]
    fn cholesky_reconstructs() {
        let s = Matrix::<3>::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let l = cholesky(&s);
        assert!((l * l.transpose() - s).abs().max() < 1e-14);
    }
}
