//! Slab decomposition of the macroscale along axis 1 (the wall-normal / pull axis, never
//! periodic): rank k of P owns the particles with y in [y_k, y_k+1), y_k = lo + k (hi - lo)/P,
//! the first and last slabs open to -inf and +inf. lo and hi follow the walls normal to y (so
//! the slabs stretch with a pulled film and stay balanced) or, without such walls, the
//! initial extent of the fluid.
//!
//! Every step, after the drift, particles that left their slab migrate to the neighbour
//! (a step never carries one further: the CFL limit keeps moves far below a slab, which must be
//! at least a kernel radius thick) and every rank receives as ghosts its neighbours' particles
//! within h of the shared boundary: mass, position, velocity, density, polymer stress, the
//! micro broken-bond fraction and kind.
//! Pressures (and anything else derived per particle) are recomputed on the ghosts.

use crate::geometry::{Matrix, Vector};

/// The slab geometry along axis 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slabs {
    /// Lower end of the decomposed range [length].
    pub lo: f64,
    /// Upper end [length].
    pub hi: f64,
    /// Number of slabs (macro ranks).
    pub count: usize,
}

impl Slabs {
    /// Thickness of one slab [length].
    pub fn thickness(&self) -> f64 {
        (self.hi - self.lo) / self.count as f64
    }

    /// The slab that owns height `y`.
    pub fn owner(&self, y: f64) -> usize {
        if self.count == 1 {
            return 0;
        }
        let k = ((y - self.lo) / self.thickness()).floor();
        if k.is_nan() || k < 0.0 {
            0
        } else {
            (k as usize).min(self.count - 1)
        }
    }

    /// Lower boundary of slab k (-inf for the first).
    pub fn lower(&self, k: usize) -> f64 {
        if k == 0 {
            f64::NEG_INFINITY
        } else {
            self.lo + k as f64 * self.thickness()
        }
    }

    /// Upper boundary of slab k (+inf for the last).
    pub fn upper(&self, k: usize) -> f64 {
        if k + 1 == self.count {
            f64::INFINITY
        } else {
            self.lo + (k + 1) as f64 * self.thickness()
        }
    }
}

/// One particle as it travels between ranks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<const D: usize> {
    /// Global id.
    pub gid: u64,
    /// Wall index, or `None` for fluid.
    pub wall: Option<usize>,
    /// Mass [mass].
    pub mass: f64,
    /// Position [length].
    pub pos: Vector<D>,
    /// Velocity [length/time].
    pub vel: Vector<D>,
    /// Number density [1/length^D].
    pub density: f64,
    /// Polymer stress [pressure].
    pub polymer_stress: Matrix<D>,
    /// Solvent stress in stress form [pressure] (see `ContinuumSystem::solvent_viscosity`).
    pub solvent_stress: Matrix<D>,
    /// The polymer stress's implicit part [pressure] (see
    /// `ContinuumSystem::implicit_polymer`).
    pub implicit_stress: Matrix<D>,
    /// The same element driven as the micro box is, one gradient per interval [pressure]
    /// (see `ContinuumSystem::implicit_shadow`).
    pub implicit_shadow: Matrix<D>,
    /// Broken-bond fraction of the particle's micro simulation (0 without one).
    pub broken_fraction: f64,
}

impl<const D: usize> Record<D> {
    /// Number of f64 in a packed record.
    pub const LEN: usize = 5 + 2 * D + 4 * D * D;

    /// Append the packed record to `buf` (ids below 2^53 are exact in an f64).
    pub fn pack(&self, buf: &mut Vec<f64>) {
        buf.push(self.gid as f64);
        buf.push(self.wall.map_or(-1.0, |w| w as f64));
        buf.push(self.mass);
        buf.push(self.density);
        buf.extend(self.pos.iter());
        buf.extend(self.vel.iter());
        buf.extend(self.polymer_stress.iter());
        buf.extend(self.solvent_stress.iter());
        buf.extend(self.implicit_stress.iter());
        buf.extend(self.implicit_shadow.iter());
        buf.push(self.broken_fraction);
    }

    /// Unpack every record of `buf`.
    pub fn unpack_all(buf: &[f64]) -> Vec<Self> {
        buf.chunks_exact(Self::LEN)
            .map(|c| {
                let wall = if c[1] < 0.0 {
                    None
                } else {
                    Some(c[1] as usize)
                };
                Record {
                    gid: c[0] as u64,
                    wall,
                    mass: c[2],
                    density: c[3],
                    pos: Vector::<D>::from_column_slice(&c[4..4 + D]),
                    vel: Vector::<D>::from_column_slice(&c[4 + D..4 + 2 * D]),
                    polymer_stress: Matrix::<D>::from_column_slice(
                        &c[4 + 2 * D..4 + 2 * D + D * D],
                    ),
                    solvent_stress: Matrix::<D>::from_column_slice(
                        &c[4 + 2 * D + D * D..4 + 2 * D + 2 * D * D],
                    ),
                    implicit_stress: Matrix::<D>::from_column_slice(
                        &c[4 + 2 * D + 2 * D * D..4 + 2 * D + 3 * D * D],
                    ),
                    implicit_shadow: Matrix::<D>::from_column_slice(
                        &c[4 + 2 * D + 3 * D * D..4 + 2 * D + 4 * D * D],
                    ),
                    broken_fraction: c[4 + 2 * D + 4 * D * D],
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip() {
        let r = Record::<3> {
            gid: (1 << 40) + 7,
            wall: Some(1),
            mass: 0.3,
            pos: Vector::<3>::new(1.0, -2.0, 3.5),
            vel: Vector::<3>::new(0.1, 0.2, -0.3),
            density: 1.7,
            polymer_stress: Matrix::<3>::from_fn(|a, b| (a * 3 + b) as f64 - 4.0),
            solvent_stress: Matrix::<3>::from_fn(|a, b| (a + 2 * b) as f64 * 0.5),
            implicit_stress: Matrix::<3>::from_fn(|a, b| (2 * a + b) as f64 - 1.5),
            implicit_shadow: Matrix::<3>::from_fn(|a, b| (a + b) as f64 * 0.25),
            broken_fraction: 0.25,
        };
        let mut buf = Vec::new();
        r.pack(&mut buf);
        let f = Record { wall: None, ..r };
        f.pack(&mut buf);
        assert_eq!(buf.len(), 2 * Record::<3>::LEN);
        assert_eq!(Record::<3>::unpack_all(&buf), vec![r, f]);
    }

    #[test]
    fn slabs_cover_the_line() {
        let s = Slabs {
            lo: 0.0,
            hi: 4.0,
            count: 4,
        };
        assert_eq!(s.owner(-10.0), 0);
        assert_eq!(s.owner(0.99), 0);
        assert_eq!(s.owner(1.0), 1);
        assert_eq!(s.owner(3.5), 3);
        assert_eq!(s.owner(40.0), 3);
        assert_eq!(s.upper(1), 2.0);
        assert_eq!(s.lower(1), 1.0);
        assert!(s.lower(0).is_infinite() && s.upper(3).is_infinite());
    }
}
