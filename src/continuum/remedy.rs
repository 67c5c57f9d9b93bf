//! Tensile instability of the macroscale SPH: a remedy (artificial stress) and a guard that
//! stops a run when particles clump.
//!
//! # Why
//!
//! A stretched film carries tension: negative pressure, and a tensile polymer stress along
//! the pull. SPH with a stress tensor is unstable under tension (Swegle, Hicks & Attaway
//! 1995): the pair force (sigma_i/d_i^2 + sigma_j/d_j^2) . r_ij F_ij becomes attractive, and
//! where sigma W'' > 0 at the neighbour distance a small perturbation of a pair grows — the
//! particles clump into pairs and strings, leave holes, and the continuum falls apart with no
//! physical cause. With the continuity density nothing resists two lattice rows pairing up
//! (each row approaches one neighbour and leaves the other, so no density changes to first
//! order), and the stretched lattice has its rows more than dx apart, where the attraction
//! grows as they approach. Measured on the Newtonian validation film (Re = 0.25, nx = 10,
//! `tests/continuum_tensile.rs`): with no remedy the rows pair up and the guard stops the run
//! at strain ~0.3; viscosity slows the pairing but does not prevent it.
//!
//! # What: artificial stress (Monaghan 2000; Gray, Monaghan & Swift 2001)
//!
//! In the notation of [`super::system`] (number density d, F_ij = -W'(r)/r, r_ij = r_i - r_j)
//! every particle carries the total non-viscous stress sigma_i = -p_i I + pi_i (tension
//! positive). In its principal frame, sigma_i = Q diag(s_a) Q^T, the artificial stress is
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
//!
//! # What: particle shifting ([`Shifting`], the default in the tensile scene)
//!
//! Keeps the particle distribution isotropic, which removes both the pairing and the
//! anisotropic stretch of the lattice; measured to keep the validation film whole to strain 2
//! with the area, necking and stress within the tolerances. Cost: one more pass over the pairs
//! per step (reusing the W(r) of the evaluation). Caveat for the coupled scheme: a shifted
//! particle moves relative to the material by at most 0.05 dx per step, so the micro state it
//! carries is that of material a small distance away.
//!
//! Not offered: a background pressure (removes tension in the bulk but pushes a free
//! surface outward, so a film with free surfaces spreads).
//!
//! # Clumping guard
//!
//! [`ClumpGuard::check`](super::remedy_ops::ClumpGuard::check) (in [`super::remedy_ops`])
//! runs after each evaluation: the smallest distance of a pair with a fluid particle must
//! stay above `min_distance` x dx (default 0.3: a lattice under a uniform stretch lambda has
//! its closest pairs at dx/lambda, 0.33 dx at lambda = 3) and every fluid density within
//! [density_min, density_max] x d0 (default [0.5, 2]: the validation runs stay within 1%).
//! Otherwise the run stops with an [`crate::Error::numerics`] that says what, where
//! (particle position), when (time, strain) and what to change.

use crate::geometry::{Matrix, Vector};
use crate::linalg::symmetric_eigen;
use crate::sdpd::kernel::{AnyKernel, Kernel};

/// x^n by square-and-multiply, inlined: the same products in the same order as the runtime's
/// `__powidf2` behind [`f64::powi`] with an exponent only known at run time (so the same
/// bits), without the call in the pair loops.
#[inline(always)]
pub(super) fn powi(x: f64, n: i32) -> f64 {
    if n < 0 {
        return x.powi(n);
    }
    let (mut base, mut n, mut r) = (x, n as u32, 1.0);
    loop {
        if n & 1 != 0 {
            r *= base;
        }
        n >>= 1;
        if n == 0 {
            return r;
        }
        base *= base;
    }
}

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
}

/// The tensile-instability remedy of a [`ContinuumSystem`](super::system::ContinuumSystem).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Remedy {
    /// No remedy.
    #[default]
    None,
    /// Monaghan's artificial stress.
    ArtificialStress(ArtificialStress),
    /// Particle shifting after each step ([`Shifting`]); no pair force.
    Shifting(Shifting),
}

impl Remedy {
    /// Per-particle tensors R_i into `out` (left empty for [`Remedy::None`]).
    pub fn particle_terms<const D: usize>(
        &self,
        density: &[f64],
        pressure: &[f64],
        polymer_stress: &[Matrix<D>],
        out: &mut Vec<Matrix<D>>,
    ) {
        out.clear();
        if let Remedy::ArtificialStress(a) = self {
            out.extend(
                (0..density.len()).map(|i| a.tensor(density[i], pressure[i], &polymer_stress[i])),
            );
        }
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
        match self {
            Remedy::None | Remedy::Shifting(_) => Vector::<D>::zeros(),
            Remedy::ArtificialStress(a) => {
                let phi = kernel.w_f(r).0 / a.w_ref;
                let scale = f * powi(phi, a.exponent);
                (r_terms[i] + r_terms[j]) * rij * (-scale)
            }
        }
    }
}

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
    fn inline_powi_has_the_bits_of_f64_powi() {
        let mut x = 0.123_456_789_f64;
        for _ in 0..200 {
            x = (x * 3.7 + 0.31).fract() * 1.3;
            for n in -3..12 {
                // Through black_box so that powi sees a run-time exponent, as in the loops.
                let expect = std::hint::black_box(x).powi(std::hint::black_box(n));
                assert_eq!(powi(x, n).to_bits(), expect.to_bits(), "{x}^{n}");
            }
        }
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
        let remedy = Remedy::ArtificialStress(a);
        let mut terms = Vec::new();
        let pi = vec![Matrix::<2>::zeros(); 2];
        remedy.particle_terms(&[1.0, 1.0], &[-1.0, -1.0], &pi, &mut terms);
        let force = |r: f64| {
            let rij = Vector::<2>::new(r, 0.0);
            remedy.pair_force(&terms, 0, 1, &k, r, k.w_f(r).1, &rij)[0]
        };
        assert!(force(1.0) > 0.0, "pushes i away from j");
        assert!(force(0.5) > 4.0 * force(1.0));
        assert_eq!(
            Remedy::None.pair_force(&terms, 0, 1, &k, 1.0, 1.0, &Vector::<2>::new(1.0, 0.0)),
            Vector::<2>::zeros()
        );
    }
}
