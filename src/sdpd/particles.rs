//! Structure-of-arrays particle storage.

use crate::geometry::Vector;

/// SDPD particles, one array per attribute.
///
/// Velocities are *peculiar*: relative to the imposed affine flow L r (SLLOD form). Then
/// image velocities need no shifting when a particle crosses a deforming boundary, and the
/// kinetic temperature and the kinetic stress are read off directly.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles<const D: usize> {
    /// Positions r_i [length], wrapped into the cell.
    pub pos: Vec<Vector<D>>,
    /// Peculiar velocities u_i = v_i - L r_i [length/time].
    pub vel: Vec<Vector<D>>,
    /// Total forces f_i [mass length/time^2].
    pub force: Vec<Vector<D>>,
    /// Masses m_i [mass].
    pub mass: Vec<f64>,
    /// Number densities d_i = sum_j W(r_ij) [1/length^D].
    pub density: Vec<f64>,
    /// Pressures p_i [pressure].
    pub pressure: Vec<f64>,
}

impl<const D: usize> Particles<D> {
    /// Particles of mass `mass` at `pos`, at rest.
    pub fn new(pos: Vec<Vector<D>>, mass: f64) -> Self {
        let n = pos.len();
        Particles {
            pos,
            vel: vec![Vector::<D>::zeros(); n],
            force: vec![Vector::<D>::zeros(); n],
            mass: vec![mass; n],
            density: vec![0.0; n],
            pressure: vec![0.0; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Total momentum sum m_i u_i.
    pub fn momentum(&self) -> Vector<D> {
        self.vel
            .iter()
            .zip(&self.mass)
            .fold(Vector::<D>::zeros(), |p, (v, m)| p + v * *m)
    }

    /// Kinetic energy sum m u^2 / 2 of the peculiar motion.
    pub fn kinetic_energy(&self) -> f64 {
        self.vel
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum()
    }

    /// Kinetic temperature 2 KE / (D (N - 1)): total momentum is conserved, so D degrees
    /// of freedom are not thermal.
    pub fn kinetic_temperature(&self) -> f64 {
        let dof = (D * (self.len().max(2) - 1)) as f64;
        2.0 * self.kinetic_energy() / dof
    }
}

/// Particles on a simple square (2D) or cubic (3D) lattice, `cells[k]` sites of `spacing`
/// along axis k, offset by half a spacing from the origin.
pub fn lattice<const D: usize>(cells: &[usize; D], spacing: f64) -> Vec<Vector<D>> {
    let n: usize = cells.iter().product();
    (0..n)
        .map(|mut idx| {
            Vector::<D>::from_fn(|k, _| {
                let i = idx % cells[k];
                idx /= cells[k];
                (i as f64 + 0.5) * spacing
            })
        })
        .collect()
}
