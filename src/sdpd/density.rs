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
    kernel_f.clear();
    kernel_f.reserve(pairs.len());
    for ((&i, &j), &r) in pairs.i.iter().zip(&pairs.j).zip(&pairs.r) {
        let (w, f) = kernel.w_f(r);
        density[i as usize] += w;
        density[j as usize] += w;
        kernel_f.push(f);
    }
}
