//! The measured curve of a calibration as the fit sees it (the curve itself, read and
//! checked before anything is simulated, is [`crate::io::measured::Measured`]).

use super::fit::Curve;
pub use crate::io::measured::{Measured, SI_COLUMNS};

impl Measured {
    /// The curve as logs for the fit.
    pub fn curve(&self) -> Curve {
        let ln = |v: &[f64]| v.iter().map(|x| x.ln()).collect();
        Curve {
            ln_w: ln(&self.omega),
            ln_gs: ln(&self.g_storage),
            ln_gl: ln(&self.g_loss),
        }
    }
}
