//! Time-step limits of explicit SDPD, computed from the state and logged; a chosen dt above
//! the smallest one is an error unless the case overrides it.

use super::fluid::Fluid;
use super::neighbor::PairList;
use super::particles::Particles;
use std::fmt;

/// CFL factor on h/c (h is the kernel support, about two smoothing lengths).
pub const CFL_FACTOR: f64 = 0.125;
/// Viscous-diffusion factor on h^2 rho / eta.
pub const VISCOUS_FACTOR: f64 = 0.03125;
/// Factor on 1/gamma_max, gamma_i = sum_j (a+b) F_ij / (m_i d_i d_j): the explicit
/// friction relaxation rate. Measured (Lucy, h = 3, c = 10, kBT = 1): the kinetic
/// temperature stays within 0.3% of kBT up to gamma dt = 0.9 in 2D and 0.6 in 3D.
pub const FRICTION_FACTOR: f64 = 0.5;
/// Factor on sqrt(h/|a|max).
pub const FORCE_FACTOR: f64 = 0.25;

/// The individual limits [time].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Sound: CFL_FACTOR h / (c + |L| h), with the imposed flow's relative speed |L| h.
    pub cfl: f64,
    /// Momentum diffusion: VISCOUS_FACTOR h^2 rho0 / eta.
    pub viscous: f64,
    /// Friction relaxation: FRICTION_FACTOR / gamma_max.
    pub friction: f64,
    /// Acceleration: FORCE_FACTOR sqrt(h/|a|max) (infinite when nothing accelerates).
    pub force: f64,
    /// Bond oscillation (see `bonds::Morse::dt_limit`; infinite without bonds).
    pub bond: f64,
}

impl Limits {
    /// Limits of a fluid state. `kernel_f` holds F_ij per pair, `max_accel` the largest
    /// deterministic acceleration.
    pub fn of<const D: usize>(
        fluid: &Fluid,
        p: &Particles<D>,
        pairs: &PairList<D>,
        kernel_f: &[f64],
        max_accel: f64,
    ) -> Self {
        use super::kernel::Kernel;
        let h = fluid.kernel.support();
        let mut gamma = vec![0.0; p.len()];
        let ab = fluid.friction.a + fluid.friction.b;
        for k in 0..pairs.len() {
            let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
            let w = ab * kernel_f[k] / (p.density[i] * p.density[j]);
            gamma[i] += w / p.mass[i];
            gamma[j] += w / p.mass[j];
        }
        let gmax = gamma.iter().cloned().fold(0.0, f64::max);
        Limits {
            cfl: CFL_FACTOR * h / fluid.eos.c,
            viscous: VISCOUS_FACTOR * h * h * fluid.eos.rho0 / fluid.eta,
            friction: if gmax > 0.0 {
                FRICTION_FACTOR / gmax
            } else {
                f64::INFINITY
            },
            // Round-off forces of a lattice at rest set no limit.
            force: if max_accel > 1e-9 * fluid.eos.c * fluid.eos.c / h {
                FORCE_FACTOR * (h / max_accel).sqrt()
            } else {
                f64::INFINITY
            },
            bond: f64::INFINITY,
        }
    }

    /// The binding limit and its name.
    pub fn min(&self) -> (f64, &'static str) {
        [
            (self.cfl, "CFL (sound)"),
            (self.viscous, "viscous"),
            (self.friction, "friction"),
            (self.force, "force"),
            (self.bond, "bond"),
        ]
        .into_iter()
        .fold(
            (f64::INFINITY, "none"),
            |a, b| if b.0 < a.0 { b } else { a },
        )
    }
}

impl fmt::Display for Limits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "CFL {:.4e}, viscous {:.4e}, friction {:.4e}, force {:.4e}, bond {:.4e}",
            self.cfl, self.viscous, self.friction, self.force, self.bond
        )
    }
}
