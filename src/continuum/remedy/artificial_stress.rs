//! Monaghan's artificial stress (Monaghan 2000; Gray, Monaghan & Swift 2001): a short-range
//! repulsion along tensile principal directions, added as a pair force by the system's
//! evaluation.
//!
//! In the notation of [`crate::continuum::system`] (number density d, F_ij = -W'(r)/r,
//! r_ij = r_i - r_j) every particle carries the total non-viscous stress
//! sigma_i = -p_i I + pi_i (tension positive). In its principal frame,
//! sigma_i = Q diag(s_a) Q^T, the artificial stress is
//!
//!   R_i = Q diag(r_a) Q^T,   r_a = -epsilon s_a / d_i^2 if s_a > 0 (tension), else 0,
//!
//! and each pair gets the extra force (on i; minus it on j)
//!
//!   f_ij = -(R_i + R_j) . r_ij F_ij phi_ij^n,   phi_ij = W(r_ij) / W(dx),
//!
//! with dx the initial particle spacing. It has the form of the stress term with R in place
//! of sigma/d^2, so it is repulsive along tensile principal directions; phi^n (n = 4 usually)
//! makes it a short-range repulsion that is small at the lattice distance (phi = 1 for
//! nearest neighbours, phi^4 << 1 beyond) and grows steeply when a pair comes closer than dx,
//! which is exactly the clumping motion. Monaghan found epsilon ~ 0.2 for fluids, Gray et al.
//! 0.3 for elastic solids; defaults here are epsilon = 0.2 and n = 4. The pair force is
//! antisymmetric, so momentum is conserved, and it acts between any pair with a fluid
//! particle; a wall particle mirrors the fluid particle's R (like p/d^2 and pi/d^2).
//!
//! R_i is computed from the particle's own density, pressure and polymer stress only, so a
//! domain-decomposed run can recompute it on ghost particles from the exchanged fields.
//!
//! Cost: one kernel evaluation W(r) per pair. Measured on the validation film: when the
//! tension is in the pair friction (sdpd.eta) R sees only -p and the film still clumps (strain
//! ~0.3-0.4, also with epsilon = 0.5 and 1); when it is in the polymer stress (eta_p) the guard
//! stays quiet but the film separates (stress below half the estimate from strain ~0.28): the
//! repulsion acts on the lateral neighbours of the anisotropically stretched lattice
//! (dx/lambda across) and resists the contraction. So it is offered, not the default.

use super::powi;
use crate::geometry::{Matrix, Vector};
use crate::linalg::symmetric_eigen;
use crate::sdpd::kernel::{AnyKernel, Kernel};

/// Monaghan's artificial stress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArtificialStress {
    /// Strength epsilon (0.2 for fluids after Monaghan 2000, 0.3 for solids after Gray et
    /// al. 2001).
    pub epsilon: f64,
    /// Exponent n of phi = W(r)/W(dx) (4 usually).
    pub exponent: i32,
    /// W(dx), the kernel at the initial particle spacing.
    pub w_ref: f64,
}

impl ArtificialStress {
    /// The artificial stress with strength `epsilon`, exponent `n`, for `kernel` and initial
    /// spacing `dx`.
    pub fn new(epsilon: f64, exponent: i32, kernel: &AnyKernel, dx: f64) -> Self {
        ArtificialStress {
            epsilon,
            exponent,
            w_ref: kernel.w_f(dx).0,
        }
    }

    /// R = -epsilon sigma_+ / d^2 for sigma = -p I + pi (sigma_+ its tensile part).
    pub fn tensor<const D: usize>(&self, d: f64, p: f64, pi: &Matrix<D>) -> Matrix<D> {
        let sigma = pi - Matrix::<D>::identity() * p;
        let (ev, q) = symmetric_eigen(&sigma);
        if ev.iter().all(|&s| s <= 0.0) {
            return Matrix::<D>::zeros();
        }
        let mut diag = Matrix::<D>::zeros();
        for a in 0..D {
            if ev[a] > 0.0 {
                diag[(a, a)] = -self.epsilon * ev[a] / (d * d);
            }
        }
        q * diag * q.transpose()
    }

    /// Per-particle tensors R_i into `out`.
    pub fn particle_terms<const D: usize>(
        &self,
        density: &[f64],
        pressure: &[f64],
        polymer_stress: &[Matrix<D>],
        out: &mut Vec<Matrix<D>>,
    ) {
        out.clear();
        out.extend(
            (0..density.len()).map(|i| self.tensor(density[i], pressure[i], &polymer_stress[i])),
        );
    }

    /// Artificial-stress force on i from j (`r_terms` from [`Self::particle_terms`]; `j` is
    /// the index whose R is used for the second particle), `r` = |r_ij|, `f` = F_ij.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn pair_force<const D: usize>(
        &self,
        r_terms: &[Matrix<D>],
        i: usize,
        j: usize,
        kernel: &AnyKernel,
        r: f64,
        f: f64,
        rij: &Vector<D>,
    ) -> Vector<D> {
        let phi = kernel.w_f(r).0 / self.w_ref;
        let scale = f * powi(phi, self.exponent);
        (r_terms[i] + r_terms[j]) * rij * (-scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdpd::kernel::KernelKind;

    fn stress() -> ArtificialStress {
        let k = AnyKernel::new(KernelKind::WendlandC2, 2, 3.0);
        ArtificialStress::new(0.2, 4, &k, 1.0)
    }

    #[test]
    fn artificial_stress_acts_on_tensile_principal_directions_only() {
        let a = stress();
        // Compression: nothing.
        assert_eq!(
            a.tensor(1.0, 1.0, &Matrix::<2>::zeros()),
            Matrix::<2>::zeros()
        );
        // Negative pressure: isotropic, -eps |p| / d^2.
        let r = a.tensor(2.0, -1.0, &Matrix::<2>::zeros());
        assert!((r - Matrix::<2>::identity() * (-0.2 / 4.0)).norm() < 1e-14);
        // Uniaxial tension along a rotated axis n: R = -eps s n n^T.
        let n = Vector::<2>::new(0.6, 0.8);
        let pi = n * n.transpose() * 3.0 - Matrix::<2>::identity() * 0.5;
        let r = a.tensor(1.0, 0.0, &pi);
        let expect = n * n.transpose() * (-0.2 * 2.5);
        assert!((r - expect).norm() < 1e-12, "{r}");
    }

    #[test]
    fn pair_force_is_repulsive_under_tension_and_grows_at_short_range() {
        let a = stress();
        let k = AnyKernel::new(KernelKind::WendlandC2, 2, 3.0);
        let mut terms = Vec::new();
        let pi = vec![Matrix::<2>::zeros(); 2];
        a.particle_terms(&[1.0, 1.0], &[-1.0, -1.0], &pi, &mut terms);
        let force = |r: f64| {
            let rij = Vector::<2>::new(r, 0.0);
            a.pair_force(&terms, 0, 1, &k, r, k.w_f(r).1, &rij)[0]
        };
        assert!(force(1.0) > 0.0, "pushes i away from j");
        assert!(force(0.5) > 4.0 * force(1.0));
    }
}
