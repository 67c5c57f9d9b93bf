//! SPH velocity gradient L_ab = dv_a/dx_b at every particle.
//!
//! With grad_i W_ij = -F_ij r_ij the plain (first-order consistent, "difference") estimate is
//!
//!   G_i = - sum_j V_j v_ij (x) grad_i W_ij = sum_j V_j F_ij v_ij (x) r_ij,
//!
//! and the Bonet–Lok (1999) corrected estimate right-multiplies it by B_i = M_i^-1 with
//!
//!   M_i = - sum_j V_j r_ij (x) grad_i W_ij = sum_j V_j F_ij r_ij (x) r_ij.
//!
//! For a linear field v = A x, v_ij = A r_ij, so G_i = A M_i exactly and L_i = G_i M_i^-1 = A
//! wherever M_i is invertible, in the bulk and at free surfaces alike. In the bulk of a
//! uniform distribution M_i -> I (normalised kernel), so the plain estimate is A M_i, off by
//! the lattice sum error inside and by O(1) at a free surface, where half the support is empty.
//!
//! Because the kernel is radial, M_i is symmetric positive semi-definite, so its condition
//! number is lambda_max / lambda_min of its eigenvalues. The correction is applied where
//! lambda_min > 0 and lambda_max / lambda_min <= [`GradientOptions::max_condition`]; elsewhere
//! (isolated particles, a particle whose neighbours lie on a line or a plane) the plain
//! estimate is kept and the particle is counted as a fallback. The condition number is
//! scale free (M_i ~ I in the bulk whatever h and spacing), so one threshold fits all cases.
//!
//! Both i and j of a pair receive the same tensor F_ij v_ij (x) r_ij (it is even under
//! i <-> j), weighted by the volume of the other particle.

use crate::geometry::{Matrix, Vector};
use crate::linalg::symmetric_eigenvalues;
use crate::sdpd::neighbor::PairList;

/// How the velocity gradient is estimated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientOptions {
    /// Apply the Bonet–Lok correction where it is well conditioned (false: plain estimate
    /// everywhere, as the authors' code does).
    pub correct: bool,
    /// Largest condition number lambda_max / lambda_min of M_i for which the correction is
    /// applied (M_i ~ I, condition 1, in the bulk; at most 1.9-2.7 at the faces, edges and
    /// corners of a lattice with h = 3 spacings, Lucy or Wendland C2, 2D or 3D).
    pub max_condition: f64,
}

impl Default for GradientOptions {
    fn default() -> Self {
        GradientOptions {
            correct: true,
            max_condition: 1e3,
        }
    }
}

impl GradientOptions {
    /// The plain estimate everywhere.
    pub fn plain() -> Self {
        GradientOptions {
            correct: false,
            ..Self::default()
        }
    }
}

/// What [`velocity_gradients`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GradientStats {
    /// Particles that received the corrected estimate.
    pub corrected: usize,
    /// Particles where the correction was requested but M_i was singular or too badly
    /// conditioned, so the plain estimate was kept.
    pub fallbacks: usize,
    /// The indices of the fallback particles, ascending (empty, and not allocated, when
    /// there are none).
    pub fallback_ids: Vec<u32>,
}

/// Condition number lambda_max / lambda_min of a symmetric positive semi-definite matrix
/// (infinite when singular or indefinite, or not finite).
pub fn spd_condition<const D: usize>(m: &Matrix<D>) -> f64 {
    let ev = symmetric_eigenvalues(m);
    let lo = ev.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ev.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo > 0.0 && hi.is_finite() {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Velocity gradient at every particle into `out` (resized to `vel.len()`), from the half
/// pair list `pairs`, `kernel_f[k]` = F of pair k, particle volumes `volume` (m_j/rho_j, or
/// 1/d_j with the number density) and velocities `vel`.
pub fn velocity_gradients<const D: usize>(
    pairs: &PairList<D>,
    kernel_f: &[f64],
    volume: &[f64],
    vel: &[Vector<D>],
    opts: &GradientOptions,
    out: &mut Vec<Matrix<D>>,
) -> GradientStats {
    let n = vel.len();
    assert_eq!(kernel_f.len(), pairs.len(), "one kernel F per pair");
    assert_eq!(volume.len(), n, "one volume per particle");
    out.clear();
    out.resize(n, Matrix::<D>::zeros());
    let mut moment = if opts.correct {
        vec![Matrix::<D>::zeros(); n]
    } else {
        Vec::new()
    };
    for k in 0..pairs.len() {
        let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
        let fr = kernel_f[k] * pairs.rij[k];
        let g = (vel[i] - vel[j]) * fr.transpose();
        out[i] += volume[j] * g;
        out[j] += volume[i] * g;
        if opts.correct {
            let m = pairs.rij[k] * fr.transpose();
            moment[i] += volume[j] * m;
            moment[j] += volume[i] * m;
        }
    }
    if !opts.correct {
        return GradientStats::default();
    }
    apply_correction(out, &moment, opts)
}

/// Right-multiply each plain estimate `g[i]` by the inverse of its moment matrix `moment[i]`
/// where that is well conditioned (see the module documentation); count the fallbacks.
pub fn apply_correction<const D: usize>(
    g: &mut [Matrix<D>],
    moment: &[Matrix<D>],
    opts: &GradientOptions,
) -> GradientStats {
    let mut stats = GradientStats::default();
    for (i, (gi, m)) in g.iter_mut().zip(moment).enumerate() {
        let b = if spd_condition(m) <= opts.max_condition {
            m.try_inverse()
        } else {
            None
        };
        match b {
            Some(b) => {
                *gi *= b;
                stats.corrected += 1;
            }
            None => {
                stats.fallbacks += 1;
                stats.fallback_ids.push(i as u32);
            }
        }
    }
    stats
}
