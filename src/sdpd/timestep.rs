//! Time-step limits of explicit SDPD, computed from the state and logged; a chosen dt above
//! the smallest one is an error unless the case overrides it.

use super::fluid::Fluid;
use super::neighbor::PairList;
use super::particles::Particles;
use crate::{Error, Result};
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

/// Most time steps one run may take in one box (a replica, a realization, the macroscale),
/// 10^12: at a million steps per second, twelve days. A count above it is not a run but a
/// mistake, a time step near zero (a huge `sdpd.eta`, a tiny `time.dt`) or a run length
/// far beyond the intended one, and is refused before the run instead of running for ever.
pub const MAX_STEPS: u64 = 1_000_000_000_000;

/// A step count computed in f64 as an integer, if it is a count of at most [`MAX_STEPS`]
/// (None for more, a negative number, infinity or NaN).
pub fn step_count(steps: f64) -> Option<u64> {
    (steps >= 0.0 && steps <= MAX_STEPS as f64).then_some(steps as u64)
}

/// A time step and the case keys that set it, for the messages that refuse it.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOrigin {
    /// The time step [time].
    pub dt: f64,
    /// The key an error names first (`time.dt` when given, else the binding limit's).
    pub key: String,
    /// How the step was chosen, with every key that sets it.
    pub from: String,
}

impl StepOrigin {
    /// Refuse a step that is not a positive normal number (zero, denormal, infinite, NaN):
    /// the run could not advance.
    pub fn check(&self) -> Result<()> {
        if self.dt > 0.0 && self.dt.is_normal() {
            return Ok(());
        }
        Err(Error::case(
            &self.key,
            format!(
                "the time step dt = {:e} ({}) is not a positive normal number, so the run \
                 could not advance; change {}",
                self.dt, self.from, self.key
            ),
        ))
    }

    /// `steps` (computed in f64 from a run length set by the keys `run`) as a count of at
    /// most [`MAX_STEPS`], else an error naming the run's keys and the step's.
    pub fn count(&self, steps: f64, run: &str) -> Result<u64> {
        step_count(steps).ok_or_else(|| {
            Error::case(
                &self.key,
                format!(
                    "{run} needs {steps:.3e} steps of dt = {:.4e} ({}), above the limit of \
                     {MAX_STEPS} steps per run; raise the time step (change {}) or shorten \
                     the run",
                    self.dt, self.from, self.key
                ),
            )
        })
    }

    /// The whole steps that cover `time` (set by the keys `run`), checked as [`Self::count`].
    pub fn steps(&self, time: f64, run: &str) -> Result<u64> {
        self.count((time / self.dt).ceil(), run)
    }
}

/// The case keys that set the SDPD box limit called `which` (a name of [`Limits::min`]),
/// the first the one to change.
pub fn limit_keys(which: &str) -> &'static str {
    match which {
        "CFL (sound)" => "sdpd.c, sdpd.h",
        "viscous" => "sdpd.eta, sdpd.h, sdpd.rho0",
        "friction" => "sdpd.eta, sdpd.zeta, sdpd.h",
        "force" => "sdpd.c, sdpd.h",
        "bond" => "micro.network.k_s, sdpd.mass",
        _ => "time.dt_factor",
    }
}

/// The individual limits [time].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Sound at rest: CFL_FACTOR h / c. An imposed gradient L lowers it to CFL_FACTOR h /
    /// (c + |L| h) (`System::flow_cfl`), which a micro box takes per interval.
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
