//! Continuity equation for the number density d_i (paper eq. rhoevo).
//!
//! With d_i = sum_j W(r_ij) the time derivative along the motion is exactly
//!
//!   dd_i/dt = sum_j grad_i W_ij . v_ij = - sum_j F_ij r_ij . v_ij,
//!
//! the SPH form of dd/dt = -d div v. Two remarks on the paper's eq. rhoevo, which reads
//! `m_I dd_I/dt = + sum_J F_IJ r_IJ . v_IJ`:
//! - the sign: with F_IJ = -W'/r >= 0 and r_IJ = r_I - r_J (both as the paper defines them)
//!   the right-hand side is +d div v, i.e. expansion would *raise* the density; the minus
//!   sign here is the one that agrees with differentiating the summation density (tested);
//! - the mass: d is a number density [1/length^D] and sum_J F r.v has units of
//!   [1/(length^D time)] = [dd/dt], so the m_I on the left is dimensionally inconsistent
//!   (it would be right for the mass density rho = m d with equal masses). We evolve d.
//!
//! Each pair contributes the same amount, -F_ij r_ij . v_ij, to both i and j (r_ij . v_ij is
//! symmetric under i <-> j), so the rate of the summation density is reproduced exactly,
//! pair by pair.

use crate::geometry::Vector;
use crate::sdpd::neighbor::PairList;

/// Fill `out` (one entry per particle) with dd_i/dt = - sum_j F_ij r_ij . v_ij over the half
/// pair list `pairs`, with `kernel_f[k]` = F of pair k.
pub fn continuity_rate<const D: usize>(
    pairs: &PairList<D>,
    kernel_f: &[f64],
    vel: &[Vector<D>],
    out: &mut [f64],
) {
    assert_eq!(kernel_f.len(), pairs.len(), "one kernel F per pair");
    out.fill(0.0);
    for k in 0..pairs.len() {
        let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
        let rate = -kernel_f[k] * pairs.rij[k].dot(&(vel[i] - vel[j]));
        out[i] += rate;
        out[j] += rate;
    }
}
