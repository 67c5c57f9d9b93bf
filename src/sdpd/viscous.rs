//! Español–Revenga viscous friction: -[a v_ij + b (v_ij . e_ij) e_ij] F_ij / (d_i d_j).

/// Friction coefficients from the shear and bulk viscosities in D dimensions:
/// a = (D+2) eta / D - zeta, b = (D+2) (zeta + eta / D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Coefficient of the relative velocity [viscosity].
    pub a: f64,
    /// Coefficient of its projection on the pair direction [viscosity].
    pub b: f64,
}

impl Friction {
    /// Coefficients for shear viscosity `eta` and bulk viscosity `zeta` in `dim` dimensions.
    pub fn new(dim: usize, eta: f64, zeta: f64) -> Self {
        let d = dim as f64;
        Friction {
            a: (d + 2.0) * eta / d - zeta,
            b: (d + 2.0) * (zeta + eta / d),
        }
    }
}
