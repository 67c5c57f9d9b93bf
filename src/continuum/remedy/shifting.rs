//! Particle shifting, the default remedy of the tensile scene: keeps the particle
//! distribution isotropic, which removes both the pairing and the anisotropic stretch of the
//! lattice; measured to keep the validation film whole to strain 2 with the area, necking and
//! stress within the tolerances. Cost: one more pass over the pairs per step (reusing the
//! W(r) of the evaluation). Caveat for the coupled scheme: a shifted particle moves relative
//! to the material by at most 0.05 dx per step, so the micro state it carries is that of
//! material a small distance away.

use super::powi;
use crate::continuum::system::ContinuumSystem;
use crate::geometry::{Matrix, Vector};
use crate::sdpd::kernel::{AnyKernel, Kernel};

/// Particle shifting (Lind et al. 2012; Sun et al. 2017, delta+-SPH), applied after each
/// step from the pair list of the step's evaluation:
///
///   dr_i = -A h U dt sum_j V_j [1 + R phi_ij^n] grad_i W_ij,   phi_ij = W(r_ij)/W(dx),
///
/// U the largest fluid speed, A = 2 the delta+-SPH value (their CFL Ma (2 h_s)^2 with
/// h = 2 h_s), R = 0.2, n = 4 (the anti-clumping term), |dr_i| capped at `max_shift` dx.
/// Near a free surface (smallest eigenvalue of the moment matrix M_i = sum_j V_j F_ij
/// r_ij (x) r_ij below `surface_lambda`; M = I in the bulk, ~I/2 at a flat surface) only the
/// component tangential to the surface is kept, n_i = sum_j V_j F_ij r_ij / |..| (outward), so
/// the surface does not move by shifting; particles with lambda_min < 0.25 (nearly isolated)
/// are not shifted. Wall particles never move. The velocity is carried to the new position
/// to first order, v_i += L_i dr_i (L_i the corrected gradient), the density is kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shifting {
    /// Coefficient A of the shift.
    pub coefficient: f64,
    /// Anti-clumping strength R.
    pub anticlump: f64,
    /// Exponent n of phi.
    pub exponent: i32,
    /// W(dx).
    pub w_ref: f64,
    /// Initial spacing dx [length].
    pub dx: f64,
    /// Largest shift per step in units of dx.
    pub max_shift: f64,
    /// Free-surface threshold on lambda_min(M_i).
    pub surface_lambda: f64,
}

impl Shifting {
    /// Shifting with the delta+-SPH defaults for `kernel` and initial spacing `dx`.
    pub fn new(coefficient: f64, kernel: &AnyKernel, dx: f64) -> Self {
        Shifting {
            coefficient,
            anticlump: 0.2,
            exponent: 4,
            w_ref: kernel.w_f(dx).0,
            dx,
            max_shift: 0.05,
            surface_lambda: 0.85,
        }
    }

    /// Shift the fluid particles of `s` after a step of `dt`; returns the largest shift in
    /// units of dx.
    // Negated comparisons on purpose: a NaN eigenvalue means "do not shift".
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn apply<const D: usize>(&self, s: &mut ContinuumSystem<D>, dt: f64) -> f64 {
        // The ghosts' velocities and densities are of the half step until refreshed.
        s.refresh_ghosts();
        let n = s.pos.len();
        let h = s.kernel().support();
        let volume: Vec<f64> = s.density.iter().map(|d| 1.0 / d).collect();
        let mut grad_c = vec![Vector::<D>::zeros(); n];
        let mut moment = vec![Matrix::<D>::zeros(); n];
        let mut outward = vec![Vector::<D>::zeros(); n];
        let mut gv = vec![Matrix::<D>::zeros(); n];
        {
            let (pairs, kf) = s.pairs();
            let kw = s.pair_kernel_w();
            for k in 0..pairs.len() {
                let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
                let f = kf[k];
                let rij = pairs.rij[k];
                let phi = kw[k] / self.w_ref;
                let c = (1.0 + self.anticlump * powi(phi, self.exponent)) * f;
                // grad_i W_ij = -F r_ij; grad_j W_ji = +F r_ij.
                grad_c[i] -= rij * (c * volume[j]);
                grad_c[j] += rij * (c * volume[i]);
                let m = rij * rij.transpose() * f;
                moment[i] += m * volume[j];
                moment[j] += m * volume[i];
                outward[i] += rij * (f * volume[j]);
                outward[j] -= rij * (f * volume[i]);
                let g = (s.vel[i] - s.vel[j]) * rij.transpose() * f;
                gv[i] += g * volume[j];
                gv[j] += g * volume[i];
            }
        }
        let fluid: Vec<usize> = s.owned_fluid().collect();
        let umax = s
            .comm()
            .max1(fluid.iter().map(|&i| s.vel[i].norm()).fold(0.0, f64::max));
        let diff = self.coefficient * h * umax * dt;
        let cap = self.max_shift * self.dx;
        let mut largest: f64 = 0.0;
        for i in fluid {
            let ev = crate::linalg::symmetric_eigenvalues(&moment[i]);
            let lambda = ev.iter().copied().fold(f64::INFINITY, f64::min);
            if !(lambda >= 0.25) {
                continue;
            }
            let mut dr = grad_c[i] * (-diff);
            if lambda < self.surface_lambda {
                let norm = outward[i].norm();
                if norm > 0.0 {
                    let nrm = outward[i] / norm;
                    dr -= nrm * nrm.dot(&dr);
                }
            }
            let len = dr.norm();
            if len > cap {
                dr *= cap / len;
            }
            largest = largest.max(dr.norm());
            let l = match moment[i].try_inverse() {
                Some(b) => gv[i] * b,
                None => gv[i],
            };
            s.vel[i] += l * dr;
            s.pos[i] += dr;
        }
        s.comm().max1(largest) / self.dx
    }
}
