//! Irving–Kirkwood stress of a periodic box: sigma = -(1/V) [sum_i m_i u_i (x) u_i +
//! sum_{i<j} f_ij (x) r_ij], tension positive, u the velocity relative to the imposed flow.
//! sigma_ab is the a-component of the force per area across a plane of normal b (traction
//! t = sigma . n); for simple shear v_x = gamma_dot y the shear stress is sigma_xy.
//! The contributions are kept apart for diagnostics.

use crate::geometry::Matrix;
use crate::sdpd::forces::PairVirial;

/// One stress sample split by contribution [pressure units].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressParts<const D: usize> {
    /// Kinetic: -(1/V) sum m u (x) u.
    pub kinetic: Matrix<D>,
    /// Pressure forces.
    pub pressure: Matrix<D>,
    /// Friction.
    pub viscous: Matrix<D>,
    /// Thermal noise.
    pub noise: Matrix<D>,
    /// Bonds.
    pub bond: Matrix<D>,
}

impl<const D: usize> StressParts<D> {
    /// All contributions zero.
    pub fn zero() -> Self {
        let z = Matrix::<D>::zeros();
        StressParts {
            kinetic: z,
            pressure: z,
            viscous: z,
            noise: z,
            bond: z,
        }
    }

    /// Stress from the kinetic tensor sum m u (x) u, the pair virial and the volume.
    pub fn new(kinetic: &Matrix<D>, virial: &PairVirial<D>, volume: f64) -> Self {
        let s = -1.0 / volume;
        StressParts {
            kinetic: kinetic * s,
            pressure: virial.pressure * s,
            viscous: virial.viscous * s,
            noise: virial.noise * s,
            bond: virial.bond * s,
        }
    }

    /// Total stress.
    pub fn total(&self) -> Matrix<D> {
        self.kinetic + self.pressure + self.viscous + self.noise + self.bond
    }

    fn add(&mut self, o: &Self, w: f64) {
        self.kinetic += o.kinetic * w;
        self.pressure += o.pressure * w;
        self.viscous += o.viscous * w;
        self.noise += o.noise * w;
        self.bond += o.bond * w;
    }
}

/// Deviatoric part sigma - tr(sigma)/D I (what the micro scale passes up).
pub fn deviatoric<const D: usize>(s: &Matrix<D>) -> Matrix<D> {
    s - Matrix::<D>::identity() * (s.trace() / D as f64)
}

/// Running mean of stress samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressMean<const D: usize> {
    sum: StressParts<D>,
    n: u64,
}

impl<const D: usize> Default for StressMean<D> {
    fn default() -> Self {
        StressMean {
            sum: StressParts::zero(),
            n: 0,
        }
    }
}

impl<const D: usize> StressMean<D> {
    /// Add one sample.
    pub fn push(&mut self, s: &StressParts<D>) {
        self.sum.add(s, 1.0);
        self.n += 1;
    }
    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.n
    }
    /// Mean of the samples so far (zero if none).
    pub fn mean(&self) -> StressParts<D> {
        let mut m = StressParts::zero();
        if self.n > 0 {
            m.add(&self.sum, 1.0 / self.n as f64);
        }
        m
    }
}

/// Mean and standard error of a scalar series from batch means (robust to correlation when
/// the batches are longer than the correlation time).
pub fn batch_mean_stderr(x: &[f64], batches: usize) -> (f64, f64) {
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let nb = batches.min(n).max(1);
    if nb < 2 {
        return (mean, f64::NAN);
    }
    let size = n / nb;
    let means: Vec<f64> = (0..nb)
        .map(|b| x[b * size..(b + 1) * size].iter().sum::<f64>() / size as f64)
        .collect();
    let mb = means.iter().sum::<f64>() / nb as f64;
    let var = means.iter().map(|m| (m - mb).powi(2)).sum::<f64>() / (nb - 1) as f64;
    (mean, (var / nb as f64).sqrt())
}
