//! The SDPD medium: kernel, equation of state, friction and noise, built once from physical
//! parameters (never from TOML).

use super::eos::Tait;
use super::kernel::AnyKernel;
use super::noise::ThermalNoise;
use super::viscous::Friction;

/// Everything a pair interaction needs to know about the fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fluid {
    /// Smoothing kernel (its support is the cutoff).
    pub kernel: AnyKernel,
    /// Equation of state.
    pub eos: Tait,
    /// Español–Revenga friction coefficients.
    pub friction: Friction,
    /// Thermal-noise amplitudes (zero when kBT = 0).
    pub noise: ThermalNoise,
    /// Shear viscosity eta.
    pub eta: f64,
    /// Bulk viscosity zeta.
    pub zeta: f64,
    /// Thermal energy kBT.
    pub kbt: f64,
}

impl Fluid {
    /// A fluid in `dim` dimensions.
    pub fn new(dim: usize, kernel: AnyKernel, eos: Tait, eta: f64, zeta: f64, kbt: f64) -> Self {
        let friction = Friction::new(dim, eta, zeta);
        Fluid {
            kernel,
            eos,
            friction,
            noise: ThermalNoise::new(kbt, &friction),
            eta,
            zeta,
            kbt,
        }
    }
}
