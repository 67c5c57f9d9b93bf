//! The deforming periodic cell: lattice vectors H (columns) evolving as dH/dt = L H, with
//! lattice-reduction remapping so that steady shear runs to any strain (generalised
//! Lees–Edwards), and a loud stop when no remap keeps the cell wide enough (sustained
//! extension).

use crate::{Error, Result};
use nalgebra::{SMatrix, SVector};

/// A D-vector of f64.
pub type Vector<const D: usize> = SVector<f64, D>;
/// A D x D matrix of f64.
pub type Matrix<const D: usize> = SMatrix<f64, D, D>;

/// A periodic cell whose lattice vectors are the columns of `h`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell<const D: usize> {
    h: Matrix<D>,
    h_inv: Matrix<D>,
    /// Accumulated deformation gradient since the start (the remaps do not change it).
    deformation: Matrix<D>,
    remaps: u64,
}

impl<const D: usize> Cell<D> {
    /// A rectangular (orthorhombic) cell with the given edge lengths.
    pub fn orthorhombic(lengths: [f64; D]) -> Self {
        Self::from_matrix(Matrix::<D>::from_diagonal(&Vector::<D>::from(lengths)))
    }

    /// A cell from its lattice vectors (columns). The matrix must be invertible.
    pub fn from_matrix(h: Matrix<D>) -> Self {
        let h_inv = h.try_inverse().expect("cell matrix must be invertible");
        Cell {
            h,
            h_inv,
            deformation: Matrix::<D>::identity(),
            remaps: 0,
        }
    }

    /// A cell restored from saved parts (checkpoints, saved networks): lattice vectors,
    /// accumulated deformation and remap count. Refused unless both matrices are finite and
    /// invertible (a zero or degenerate cell has no periodic images).
    pub fn from_parts(h: Matrix<D>, deformation: Matrix<D>, remaps: u64) -> Result<Self> {
        for (name, m) in [("cell", &h), ("deformation", &deformation)] {
            let det = crate::linalg::determinant(m);
            if !(m.iter().all(|x| x.is_finite()) && det.is_normal()) {
                return Err(Error::Io(format!(
                    "saved `{name}` {:?} is not a finite invertible matrix (determinant {det:e})",
                    m.as_slice()
                )));
            }
        }
        let h_inv = h
            .try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .ok_or_else(|| Error::Io(format!("saved `cell` {:?} is singular", h.as_slice())))?;
        Ok(Cell {
            h,
            h_inv,
            deformation,
            remaps,
        })
    }

    /// Lattice vectors as columns [length].
    pub fn matrix(&self) -> &Matrix<D> {
        &self.h
    }

    /// Inverse of [`Cell::matrix`].
    pub fn inverse(&self) -> &Matrix<D> {
        &self.h_inv
    }

    /// Cell volume (area in 2D).
    pub fn volume(&self) -> f64 {
        crate::linalg::determinant(&self.h).abs()
    }

    /// Perpendicular widths: distance between opposite faces, 1/|row k of H^-1|.
    pub fn widths(&self) -> Vector<D> {
        Vector::<D>::from_fn(|k, _| 1.0 / self.h_inv.row(k).norm())
    }

    /// The thinnest perpendicular width.
    pub fn min_width(&self) -> f64 {
        self.widths().min()
    }

    /// Number of lattice-reduction remaps so far.
    pub fn remaps(&self) -> u64 {
        self.remaps
    }

    /// Deformation gradient accumulated since the start.
    pub fn deformation(&self) -> &Matrix<D> {
        &self.deformation
    }

    /// Hencky strain of the accumulated deformation: ln of its largest principal stretch.
    pub fn hencky_strain(&self) -> f64 {
        let c = self.deformation.transpose() * self.deformation;
        let lmax = crate::linalg::symmetric_eigenvalues(&c)
            .into_iter()
            .fold(f64::MIN, f64::max);
        0.5 * lmax.ln()
    }

    /// Fractional coordinates s = H^-1 r.
    #[inline]
    pub fn to_fractional(&self, r: &Vector<D>) -> Vector<D> {
        self.h_inv * r
    }

    /// Wrap a position into the cell (fractional coordinates in [0, 1)).
    #[inline]
    pub fn wrap(&self, r: &mut Vector<D>) {
        let s = self.h_inv * *r;
        let n = s.map(|x| x.floor());
        if n.iter().any(|&x| x != 0.0) {
            *r -= self.h * n;
        }
    }

    /// Minimum-image displacement; exact when the cell is at least twice as wide as |result|.
    #[inline]
    pub fn minimum_image(&self, d: &Vector<D>) -> Vector<D> {
        let s = self.h_inv * d;
        d - self.h * s.map(|x| x.round())
    }

    /// Deform the cell by `e` (H <- e H), then remap by lattice reduction if the cell has become
    /// more skewed than a reduced basis. Returns whether a remap happened.
    pub fn deform(&mut self, e: &Matrix<D>) -> bool {
        self.h = e * self.h;
        self.deformation = e * self.deformation;
        let remapped = self.reduce();
        self.h_inv = self
            .h
            .try_inverse()
            .expect("a volume-preserving deformation keeps the cell invertible");
        remapped
    }

    /// Pairwise size reduction of the lattice basis (Lagrange–Gauss in 2D): replace b_k by
    /// b_k - round(b_k.b_i/b_i.b_i) b_i while that shortens it. The lattice, hence the
    /// periodic system, is unchanged; only its description is.
    fn reduce(&mut self) -> bool {
        let mut any = false;
        loop {
            let mut changed = false;
            for i in 0..D {
                for k in 0..D {
                    if i == k {
                        continue;
                    }
                    let bi: Vector<D> = self.h.column(i).into();
                    let bk: Vector<D> = self.h.column(k).into();
                    let t = bk.dot(&bi) / bi.dot(&bi);
                    if t.abs() > 0.5 + 1e-9 {
                        let new = bk - t.round() * bi;
                        self.h.set_column(k, &new);
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
            any = true;
            self.remaps += 1;
        }
        any
    }

    /// Stop loudly if the cell is thinner than twice the cutoff `rc` (then a particle would
    /// see two images of a neighbour): no remap can help any more.
    pub fn check_width(&self, rc: f64, time: f64) -> Result<()> {
        let w = self.min_width();
        if w < 2.0 * rc {
            return Err(Error::numerics(format!(
                "periodic cell thinner than twice the cutoff: thinnest width {w:.4} < 2 h = {:.4} \
                 at time {time:.4}, Hencky strain {:.4} ({} remaps so far); no lattice remap can \
                 widen it (sustained extension). Use a larger box (box.cells), a lower strain \
                 rate (flow.*, or tensile.pull_speed / coupling.tau_m for coupled boxes) or a \
                 shorter run",
                2.0 * rc,
                self.hencky_strain(),
                self.remaps
            )));
        }
        Ok(())
    }
}

/// exp(A) for a small matrix by scaling and squaring with a Taylor series (exact to
/// round-off for the nilpotent gradients of simple shear).
pub fn expm<const D: usize>(a: &Matrix<D>) -> Matrix<D> {
    let norm = a.abs().max();
    let mut s = 0;
    let mut scaled = *a;
    while norm / f64::from(1u32 << s.min(30)) > 0.25 && s < 60 {
        s += 1;
    }
    scaled /= 2f64.powi(s);
    let mut term = Matrix::<D>::identity();
    let mut sum = Matrix::<D>::identity();
    for n in 1..=12 {
        term = term * scaled / n as f64;
        sum += term;
    }
    for _ in 0..s {
        sum = sum * sum;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_shear_remaps_like_lees_edwards() {
        let mut c = Cell::<2>::orthorhombic([10.0, 10.0]);
        let l = Matrix::<2>::new(0.0, 1.0, 0.0, 0.0);
        let dt = 0.01;
        let e = expm(&(l * dt));
        for _ in 0..10_000 {
            c.deform(&e);
            // Tilt of the second vector stays within half a box length.
            assert!(c.matrix()[(0, 1)].abs() <= 5.0 + 1e-9);
            assert!((c.volume() - 100.0).abs() < 1e-8);
        }
        assert_eq!(c.remaps(), 100);
        assert!(c.min_width() > 8.9);
    }

    #[test]
    fn planar_extension_thins_until_error() {
        let mut c = Cell::<2>::orthorhombic([10.0, 10.0]);
        let l = Matrix::<2>::new(1.0, 0.0, 0.0, -1.0);
        let e = expm(&(l * 0.01));
        let mut t = 0.0;
        let err = loop {
            c.deform(&e);
            t += 0.01;
            if let Err(e) = c.check_width(3.0, t) {
                break e;
            }
        };
        // The width 10 e^-t drops below 6 just after t = ln(10/6) = 0.5108.
        assert!(
            (t - (10.0f64 / 6.0).ln()).abs() <= 0.01 + 1e-9,
            "stopped at {t}"
        );
        let msg = err.to_string();
        assert!(msg.contains("Hencky strain 0.52"), "{msg}");
    }

    #[test]
    fn expm_matches_closed_forms() {
        let l = Matrix::<3>::new(0.3, 0.0, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0, -0.2);
        let e = expm(&l);
        assert!((e[(0, 0)] - 0.3f64.exp()).abs() < 1e-14);
        assert!((crate::linalg::determinant(&e) - 1.0).abs() < 1e-14);
        let rot = Matrix::<2>::new(0.0, -1.0, 1.0, 0.0);
        let r = expm(&rot);
        assert!((r[(0, 0)] - 1f64.cos()).abs() < 1e-14 && (r[(1, 0)] - 1f64.sin()).abs() < 1e-14);
    }

    #[test]
    fn wrap_and_minimum_image_in_a_skewed_cell() {
        let c = Cell::<2>::from_matrix(Matrix::<2>::new(10.0, 4.0, 0.0, 10.0));
        let mut r = Vector::<2>::new(-3.0, 12.0);
        c.wrap(&mut r);
        let s = c.to_fractional(&r);
        assert!(s.iter().all(|&x| (0.0..1.0).contains(&x)));
        let d = c.minimum_image(&Vector::<2>::new(9.0, 0.5));
        assert!((d - Vector::<2>::new(-1.0, 0.5)).norm() < 1e-12);
    }
}
