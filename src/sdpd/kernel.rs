//! Smoothing kernels behind one small trait. Both are normalised in 2D and 3D; `h` is the
//! support radius (the interaction cutoff), not a smoothing length.

use std::f64::consts::PI;

/// Smoothing kernels, named in a case by `sdpd.kernel` and `macro.kernel`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, lhmm_derive::Choice,
)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Lucy (1977) quartic kernel, what the paper's authors use.
    Lucy,
    /// Wendland C2, robust against the pairing instability.
    WendlandC2,
}

/// A radial smoothing kernel with compact support `h`.
pub trait Kernel {
    /// Support radius h (pairs with r >= h do not interact) [length].
    fn support(&self) -> f64;
    /// W(r) and F(r) = -W'(r)/r >= 0 for 0 <= r < h (SDPD notation, F_ij).
    fn w_f(&self, r: f64) -> (f64, f64);
    /// W(0), the self contribution to the summation density.
    fn w0(&self) -> f64 {
        self.w_f(0.0).0
    }
}

/// Support radius and normalisation shared by the polynomial kernels: W = C w(r/h) with
/// C = c_D / h^D.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Support {
    h: f64,
    inv_h: f64,
    c: f64,
}

impl Support {
    /// `norm` = [c_2, c_3], the dimensionless normalisations in 2D and 3D.
    fn new(dim: usize, h: f64, norm: [f64; 2]) -> Self {
        let c = match dim {
            2 => norm[0] / (h * h),
            3 => norm[1] / (h * h * h),
            _ => panic!("kernel dimension must be 2 or 3"),
        };
        Support {
            h,
            inv_h: 1.0 / h,
            c,
        }
    }
}

/// Lucy (1977): W = C (1 + 3q)(1 - q)^3, q = r/h; C = 5/(pi h^2), 105/(16 pi h^3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lucy(Support);

impl Lucy {
    /// Lucy kernel of support `h` in `dim` dimensions.
    pub fn new(dim: usize, h: f64) -> Self {
        Lucy(Support::new(dim, h, [5.0 / PI, 105.0 / (16.0 * PI)]))
    }
}

impl Kernel for Lucy {
    fn support(&self) -> f64 {
        self.0.h
    }
    #[inline(always)]
    fn w_f(&self, r: f64) -> (f64, f64) {
        let Support { inv_h, c, .. } = self.0;
        let q = r * inv_h;
        let s = 1.0 - q;
        let s2 = s * s;
        // W' = -12 C q (1-q)^2 / h  =>  F = -W'/r = 12 C (1-q)^2 / h^2
        (c * (1.0 + 3.0 * q) * s2 * s, 12.0 * c * s2 * inv_h * inv_h)
    }
}

/// Wendland C2 (1995): W = C (1 - q)^4 (1 + 4q), q = r/h; C = 7/(pi h^2), 21/(2 pi h^3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WendlandC2(Support);

impl WendlandC2 {
    /// Wendland C2 kernel of support `h` in `dim` dimensions.
    pub fn new(dim: usize, h: f64) -> Self {
        WendlandC2(Support::new(dim, h, [7.0 / PI, 21.0 / (2.0 * PI)]))
    }
}

impl Kernel for WendlandC2 {
    fn support(&self) -> f64 {
        self.0.h
    }
    #[inline(always)]
    fn w_f(&self, r: f64) -> (f64, f64) {
        let Support { inv_h, c, .. } = self.0;
        let q = r * inv_h;
        let s = 1.0 - q;
        let s3 = s * s * s;
        // W' = -20 C q (1-q)^3 / h  =>  F = 20 C (1-q)^3 / h^2
        (c * s3 * s * (1.0 + 4.0 * q), 20.0 * c * s3 * inv_h * inv_h)
    }
}

/// A kernel chosen at run time (enum dispatch: one predictable branch per call).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyKernel {
    /// See [`Lucy`].
    Lucy(Lucy),
    /// See [`WendlandC2`].
    WendlandC2(WendlandC2),
}

impl AnyKernel {
    /// Build the kernel a case names. `dim` must be 2 or 3 (validated by the input layer).
    pub fn new(kind: KernelKind, dim: usize, h: f64) -> Self {
        match kind {
            KernelKind::Lucy => AnyKernel::Lucy(Lucy::new(dim, h)),
            KernelKind::WendlandC2 => AnyKernel::WendlandC2(WendlandC2::new(dim, h)),
        }
    }
}

impl Kernel for AnyKernel {
    fn support(&self) -> f64 {
        match self {
            AnyKernel::Lucy(k) => k.support(),
            AnyKernel::WendlandC2(k) => k.support(),
        }
    }
    #[inline(always)]
    fn w_f(&self, r: f64) -> (f64, f64) {
        match self {
            AnyKernel::Lucy(k) => k.w_f(r),
            AnyKernel::WendlandC2(k) => k.w_f(r),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Radial integral of W over the D-ball: 2 pi int W r dr (2D), 4 pi int W r^2 dr (3D).
    fn integral(k: &impl Kernel, dim: usize) -> f64 {
        let n = 200_000;
        let h = k.support();
        let dr = h / n as f64;
        (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                let shell = if dim == 2 {
                    2.0 * PI * r
                } else {
                    4.0 * PI * r * r
                };
                k.w_f(r).0 * shell * dr
            })
            .sum()
    }

    fn all(dim: usize, h: f64) -> Vec<AnyKernel> {
        vec![
            AnyKernel::new(KernelKind::Lucy, dim, h),
            AnyKernel::new(KernelKind::WendlandC2, dim, h),
        ]
    }

    #[test]
    fn normalised_in_2d_and_3d() {
        for dim in [2, 3] {
            for h in [1.0, 2.5] {
                for k in all(dim, h) {
                    let s = integral(&k, dim);
                    assert!((s - 1.0).abs() < 1e-6, "{k:?} dim {dim}: integral {s}");
                }
            }
        }
    }

    #[test]
    fn gradient_matches_finite_difference_and_vanishes_at_support() {
        for dim in [2, 3] {
            for k in all(dim, 3.0) {
                for i in 1..30 {
                    let r = 0.1 * i as f64 - 0.05;
                    let e = 1e-6;
                    let dw = (k.w_f(r + e).0 - k.w_f(r - e).0) / (2.0 * e);
                    let f = k.w_f(r).1;
                    assert!(f >= 0.0);
                    assert!(
                        (-dw / r - f).abs() < 1e-7 * (1.0 + f),
                        "{k:?} r {r}: -W'/r {} vs F {f}",
                        -dw / r
                    );
                }
                let (w, f) = k.w_f(3.0);
                assert!(w.abs() < 1e-15 && f.abs() < 1e-15);
            }
        }
    }

    #[test]
    fn gradient_integral_consistency() {
        // int grad W dV = 0 componentwise is trivial by symmetry; the first-moment identity
        // int r (x) grad W dV = -I is what SPH gradients rely on: -int F r^2 dV / D = 1.
        for dim in [2, 3] {
            for k in all(dim, 2.0) {
                let n = 200_000;
                let dr = 2.0 / n as f64;
                let m: f64 = (0..n)
                    .map(|i| {
                        let r = (i as f64 + 0.5) * dr;
                        let shell = if dim == 2 {
                            2.0 * PI * r
                        } else {
                            4.0 * PI * r * r
                        };
                        k.w_f(r).1 * r * r * shell * dr
                    })
                    .sum::<f64>()
                    / dim as f64;
                assert!((m - 1.0).abs() < 1e-6, "{k:?} dim {dim}: moment {m}");
            }
        }
    }
}
