//! Summation density d_i = sum_j W(r_ij) (self term included), used at the microscale where
//! there are no free surfaces.

use super::kernel::Kernel;
use super::neighbor::PairList;

/// Fill `density` with the summation density over `pairs`, and `kernel_f` with F_ij per
/// pair for the force pass.
pub fn summation<const D: usize>(
    kernel: &impl Kernel,
    pairs: &PairList<D>,
    density: &mut [f64],
    kernel_f: &mut Vec<f64>,
) {
    density.fill(kernel.w0());
    kernel_f.resize(pairs.len(), 0.0);
    let per_pair = pairs.i.iter().zip(&pairs.j).zip(&pairs.r);
    for (((&i, &j), &r), f_ij) in per_pair.zip(kernel_f.iter_mut()) {
        let (w, f) = kernel.w_f(r);
        density[i as usize] += w;
        density[j as usize] += w;
        *f_ij = f;
    }
}
