//! Español–Revenga viscous friction: -[a v_ij + b (v_ij . e_ij) e_ij] F_ij / (d_i d_j).
//!
//! For a smooth velocity field the pair sum tends to (a/2) lap v + b/(2(D+2)) (lap v +
//! 2 grad div v) per unit volume (using int F r r dV = I and the isotropic fourth moment of
//! e). Matching the Newtonian eta lap v + (zeta + eta (D-2)/D) grad div v gives
//! a = (D+2) eta / D - zeta and b = (D+2) (zeta + eta (D-2)/D).
//! In 3D this is Español & Revenga's b = 5 (zeta + eta/3). The paper's D-general
//! b = (D+2)(zeta + eta/D) agrees in 3D only: in 2D it gives a shear viscosity of 1.25 eta
//! (the viscosity test catches it); here the 2D b is 4 zeta.
//!
//! The stress a box reports. The a-term is not central, so its Irving–Kirkwood virial is
//! p L (p = eta - b-term share), not symmetric: in 2D at zeta = 0 (b = 0) it is eta L, which
//! carries the shear stress but only half of a Newtonian fluid's N1 in extension and responds
//! to rotation. It differs from a symmetric stress by p L^T, whose divergence p grad div v
//! vanishes in incompressible flow, so the dynamics cannot tell them apart. The box reports
//! the a-term's virial plus its transpose ([`newtonian_virial`]): eta (L + L^T) + an
//! isotropic part in any D, symmetric and objective, with sigma_xy unchanged. The a-part of
//! the noise is reported alike, scaled by 1/sqrt 2 so its covariance stays 2 kBT times the
//! reported response ([`crate::sdpd::noise::PairNoise::virial`]).

use crate::geometry::{Matrix, Vector};

/// Friction coefficients of the Español–Revenga pair friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Coefficient of the relative velocity [viscosity].
    pub a: f64,
    /// Coefficient of its projection on the pair direction [viscosity].
    pub b: f64,
}

impl Friction {
    /// Coefficients for shear viscosity `eta` and bulk viscosity `zeta` in `dim` dimensions.
    pub fn new(dim: usize, eta: f64, zeta: f64) -> Self {
        let d = dim as f64;
        Friction {
            a: (d + 2.0) * eta / d - zeta,
            b: (d + 2.0) * (zeta + eta * (d - 2.0) / d),
        }
    }
}

/// One pair's friction force on i split into its a-part -w a v_ij and its central b-part
/// -w b (v_ij . e) e, `w` = F_ij/(d_i d_j).
#[inline(always)]
pub fn pair_friction<const D: usize>(
    fr: &Friction,
    w: f64,
    vij: &Vector<D>,
    e: &Vector<D>,
) -> (Vector<D>, Vector<D>) {
    (vij * (-w * fr.a), e * (-w * fr.b * e.dot(vij)))
}

/// How an a-part force `fa` enters the reported virial: fa (x) r + r (x) fa, its virial plus
/// the transpose (module doc). The friction and the noise both go through here.
#[inline(always)]
pub fn a_part_virial<const D: usize>(fa: &Vector<D>, rij: &Vector<D>) -> Matrix<D> {
    let w = fa * rij.transpose();
    w + w.transpose()
}

/// The virial one pair's friction contributes to the reported stress: fa (x) r + r (x) fa +
/// fb (x) r (module doc: the Newtonian-equivalent of the a-term).
#[inline(always)]
pub fn newtonian_virial<const D: usize>(
    fa: &Vector<D>,
    fb: &Vector<D>,
    rij: &Vector<D>,
) -> Matrix<D> {
    a_part_virial(fa, rij) + fb * rij.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdpd::kernel::KernelKind;
    use crate::sdpd::kernel::{AnyKernel, Kernel};
    use std::f64::consts::PI;

    /// Continuum friction stress of the affine field v = L r at unit number density:
    /// sigma = (1/2) int F [a L r (x) r + b (e.L e) r^2 e (x) e] dV, by quadrature over
    /// angles and radius. Shear must give eta, planar extension 2 eta per unit strain rate
    /// difference, and a dilation zeta. `newtonian`: the a-part as reported (plus its
    /// transpose).
    fn continuum_stress(
        dim: usize,
        fr: &Friction,
        l: [[f64; 3]; 3],
        newtonian: bool,
    ) -> [[f64; 3]; 3] {
        let k = AnyKernel::new(KernelKind::Lucy, dim, 2.0);
        let nr = 400;
        let na = if dim == 2 { 720 } else { 180 };
        let mut s = [[0.0; 3]; 3];
        for ir in 0..nr {
            let r = (ir as f64 + 0.5) * 2.0 / nr as f64;
            let f = k.w_f(r).1;
            let dr = 2.0 / nr as f64;
            let dirs: Vec<([f64; 3], f64)> = if dim == 2 {
                (0..na)
                    .map(|ia| {
                        let t = (ia as f64 + 0.5) * 2.0 * PI / na as f64;
                        ([t.cos(), t.sin(), 0.0], r * dr * 2.0 * PI / na as f64)
                    })
                    .collect()
            } else {
                (0..na)
                    .flat_map(|it| {
                        let th = (it as f64 + 0.5) * PI / na as f64;
                        (0..2 * na).map(move |ip| {
                            let ph = (ip as f64 + 0.5) * PI / na as f64;
                            let w = r * r * dr * th.sin() * (PI / na as f64).powi(2);
                            ([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()], w)
                        })
                    })
                    .collect()
            };
            for (e, dv) in dirs {
                let le: Vec<f64> = (0..3)
                    .map(|a| (0..3).map(|b| l[a][b] * e[b]).sum())
                    .collect();
                let ele: f64 = (0..3).map(|a| e[a] * le[a]).sum();
                for a in 0..dim {
                    for b in 0..dim {
                        let a_part = if newtonian {
                            le[a] * e[b] + e[a] * le[b]
                        } else {
                            le[a] * e[b]
                        };
                        s[a][b] +=
                            0.5 * f * r * r * (fr.a * a_part + fr.b * ele * e[a] * e[b]) * dv;
                    }
                }
            }
        }
        s
    }

    #[test]
    fn continuum_shear_stress_is_eta_in_2d_and_3d() {
        for dim in [2, 3] {
            for (eta, zeta) in [(1.7, 0.0), (1.7, 0.6)] {
                let fr = Friction::new(dim, eta, zeta);
                let mut shear = [[0.0; 3]; 3];
                shear[0][1] = 1.0;
                let s = continuum_stress(dim, &fr, shear, false);
                assert!(
                    (s[0][1] - eta).abs() < 1e-3 * eta,
                    "D={dim}: sigma_xy {}",
                    s[0][1]
                );
            }
        }
        // The paper's b = (D+2)(zeta + eta/D) would give 1.25 eta in 2D.
        let paper = Friction { a: 2.0, b: 2.0 };
        let mut shear = [[0.0; 3]; 3];
        shear[0][1] = 1.0;
        assert!((continuum_stress(2, &paper, shear, false)[0][1] - 1.25).abs() < 2e-3);
    }

    /// The reported stress is a Newtonian fluid's: eta (L + L^T) plus an isotropic part in
    /// shear, planar extension and rotation, in 2D and 3D; the raw a-term virial is not.
    #[test]
    fn reported_friction_stress_is_newtonian() {
        let l = |entries: &[(usize, usize, f64)]| {
            let mut m = [[0.0; 3]; 3];
            for &(a, b, x) in entries {
                m[a][b] = x;
            }
            m
        };
        let shear = l(&[(0, 1, 1.0)]);
        let extension = l(&[(0, 0, 1.0), (1, 1, -1.0)]);
        let rotation = l(&[(0, 1, 1.0), (1, 0, -1.0)]);
        for dim in [2, 3] {
            for (eta, zeta) in [(1.7, 0.0), (1.7, 0.6)] {
                let fr = Friction::new(dim, eta, zeta);
                let tol = 1e-3 * eta;
                let s = continuum_stress(dim, &fr, shear, true);
                assert!((s[0][1] - eta).abs() < tol, "D={dim}: sigma_xy {}", s[0][1]);
                assert!((s[1][0] - eta).abs() < tol, "D={dim}: sigma_yx {}", s[1][0]);
                let s = continuum_stress(dim, &fr, extension, true);
                let n1 = s[0][0] - s[1][1];
                assert!((n1 - 4.0 * eta).abs() < 4.0 * tol, "D={dim}: N1 {n1}");
                let s = continuum_stress(dim, &fr, rotation, true);
                assert!(s.iter().flatten().all(|x| x.abs() < tol), "D={dim}: {s:?}");
                // The raw virial: half the N1 in 2D at zeta = 0, and a rotation stress.
                let raw = continuum_stress(dim, &fr, extension, false);
                let raw_n1 = raw[0][0] - raw[1][1];
                assert!(raw_n1 < 0.8 * 4.0 * eta, "D={dim}: raw N1 {raw_n1}");
                let raw = continuum_stress(dim, &fr, rotation, false);
                assert!(raw[0][1].abs() > 0.1 * eta, "D={dim}: raw rotation {raw:?}");
            }
        }
    }

    #[test]
    fn force_coefficients_match_navier_stokes() {
        // The pair friction acting on a smooth field is (a/2 + b/(2(D+2))) lap v +
        // b/(D+2) grad div v; Navier–Stokes needs eta and zeta + eta (D-2)/D.
        for dim in [2usize, 3] {
            let (eta, zeta) = (0.8, 0.3);
            let fr = Friction::new(dim, eta, zeta);
            let d = dim as f64;
            assert!((fr.a / 2.0 + fr.b / (2.0 * (d + 2.0)) - eta).abs() < 1e-14);
            assert!((fr.b / (d + 2.0) - (zeta + eta * (d - 2.0) / d)).abs() < 1e-14);
        }
    }
}
