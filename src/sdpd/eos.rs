//! Equation of state: Tait, p = c^2 rho0 / 7 [(rho/rho0)^7 - 1] + p_b.

/// Tait equation of state with an optional background pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tait {
    /// Artificial sound speed c [length/time].
    pub c: f64,
    /// Reference mass density rho0 [mass/length^D].
    pub rho0: f64,
    /// Background pressure p_b [pressure].
    pub p_background: f64,
}

impl Tait {
    /// Pressure at mass density `rho`.
    #[inline(always)]
    pub fn pressure(&self, rho: f64) -> f64 {
        let x = rho / self.rho0;
        let x2 = x * x;
        let x7 = x2 * x2 * x2 * x;
        self.c * self.c * self.rho0 / 7.0 * (x7 - 1.0) + self.p_background
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn sound_speed_is_c_at_rest_density() {
        let t = Tait {
            c: 10.0,
            rho0: 2.0,
            p_background: 0.5,
        };
        assert_eq!(t.pressure(2.0), 0.5);
        let e = 1e-6;
        let dpdrho = (t.pressure(2.0 + e) - t.pressure(2.0 - e)) / (2.0 * e);
        assert!((dpdrho - 100.0).abs() < 1e-5);
    }
}
