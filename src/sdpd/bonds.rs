//! Breakable Morse bonds between particles (the gel network's connectivity):
//! F(r) = 2 K_s [exp(-2(r - r0)) - exp(-(r - r0))] along e_ij (repulsive below r0), removed
//! irreversibly when r > r_break. The exponent has an implicit unit length, so r0 and
//! r_break are in the micro length unit. Stiffness at r0 is 2 K_s.

use crate::geometry::{Cell, Matrix, Vector};
use crate::{Error, Result};

/// Morse bond parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Morse {
    /// Bond strength K_s [energy]; the force peaks at r - r0 = ln 2 with |F| = K_s/2.
    pub k_s: f64,
    /// Equilibrium length r0 [length].
    pub r0: f64,
    /// Breaking length r_c r0 [length]: a bond longer than this is removed.
    pub r_break: f64,
}

impl Morse {
    /// Force magnitude along e_ij (positive = repulsive).
    #[inline(always)]
    pub fn force(&self, r: f64) -> f64 {
        let x = (-(r - self.r0)).exp();
        2.0 * self.k_s * (x * x - x)
    }

    /// Potential energy above the minimum at r0: K_s [1 - exp(-(r-r0))]^2 [energy].
    pub fn energy_above_minimum(&self, r: f64) -> f64 {
        let y = 1.0 - (-(r - self.r0)).exp();
        self.k_s * y * y
    }

    /// Largest stable time step for a bond between two particles of mass `m`: the bond
    /// oscillates at omega = sqrt(2 * 2 K_s / m) (stiffness 2 K_s, reduced mass m/2), and
    /// velocity Verlet resolves it well for omega dt <= BOND_FACTOR.
    pub fn dt_limit(&self, m: f64) -> f64 {
        BOND_FACTOR / (4.0 * self.k_s / m).sqrt()
    }
}

/// omega dt allowed for a bond oscillation (Verlet is stable below 2).
pub const BOND_FACTOR: f64 = 0.2;

/// A set of bonds with per-particle bookkeeping.
#[derive(Debug, Clone, PartialEq)]
pub struct Bonds {
    /// The potential.
    pub morse: Morse,
    /// First particle of each bond.
    pub i: Vec<u32>,
    /// Second particle of each bond.
    pub j: Vec<u32>,
    /// Bond partners of each particle (at most c_d each).
    pub partners: Vec<Vec<u32>>,
    /// Bonds formed so far.
    pub formed: u64,
    /// Bonds broken so far.
    pub broken: u64,
}

impl Bonds {
    /// No bonds among `n` particles.
    pub fn new(morse: Morse, n: usize) -> Self {
        Bonds {
            morse,
            i: Vec::new(),
            j: Vec::new(),
            partners: vec![Vec::new(); n],
            formed: 0,
            broken: 0,
        }
    }

    /// The bonds of a saved state (checkpoints, saved networks) among `n` particles: the
    /// ends `i`, `j` (equally long, each index below `n`, two distinct particles, no bond
    /// twice) and the tally `[formed, broken]` (neither below the bonds present). Anything
    /// else is refused, naming the first bad entry.
    pub fn from_saved(morse: Morse, n: usize, i: &[u64], j: &[u64], tally: &[u64]) -> Result<Self> {
        let bad = |what: String| Error::Io(format!("saved bonds: {what}"));
        if i.len() != j.len() {
            return Err(bad(format!(
                "`bond_i` has {} entries, `bond_j` {}; they list the two ends of the same bonds",
                i.len(),
                j.len()
            )));
        }
        let &[formed, broken] = tally else {
            return Err(bad(format!(
                "`bond_tally` has {} entries, expected 2 (formed, broken)",
                tally.len()
            )));
        };
        let index = |x: u64| u32::try_from(x).ok().filter(|&x| (x as usize) < n);
        let mut b = Bonds::new(morse, n);
        for (k, (&x, &y)) in i.iter().zip(j).enumerate() {
            let (Some(a), Some(c)) = (index(x), index(y)) else {
                return Err(bad(format!(
                    "bond {k} joins particles {x} and {y}, but there are only {n} (0..{n})"
                )));
            };
            if a == c || b.bonded(a, c) {
                return Err(bad(format!(
                    "bond {k} ({x}-{y}) joins a particle to itself or repeats a bond"
                )));
            }
            b.add(a, c);
        }
        let len = b.len() as u64;
        if formed < len || broken > formed {
            return Err(bad(format!(
                "`bond_tally` formed {formed}, broken {broken} does not fit {len} intact bonds"
            )));
        }
        (b.formed, b.broken) = (formed, broken);
        Ok(b)
    }

    /// Number of intact bonds.
    pub fn len(&self) -> usize {
        self.i.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Bonds of particle `a`.
    pub fn count(&self, a: usize) -> usize {
        self.partners[a].len()
    }

    /// Whether `a` and `b` are bonded.
    pub fn bonded(&self, a: u32, b: u32) -> bool {
        self.partners[a as usize].contains(&b)
    }

    /// Add a bond.
    pub fn add(&mut self, a: u32, b: u32) {
        self.i.push(a);
        self.j.push(b);
        self.partners[a as usize].push(b);
        self.partners[b as usize].push(a);
        self.formed += 1;
    }

    /// Remove every bond longer than the breaking length; returns how many broke.
    pub fn break_stretched<const D: usize>(&mut self, cell: &Cell<D>, pos: &[Vector<D>]) -> usize {
        let rb2 = self.morse.r_break * self.morse.r_break;
        let mut k = 0;
        let mut broke = 0;
        while k < self.i.len() {
            let (a, b) = (self.i[k] as usize, self.j[k] as usize);
            let d = cell.minimum_image(&(pos[a] - pos[b]));
            if d.norm_squared() > rb2 {
                self.partners[a].retain(|&x| x as usize != b);
                self.partners[b].retain(|&x| x as usize != a);
                self.i.swap_remove(k);
                self.j.swap_remove(k);
                broke += 1;
            } else {
                k += 1;
            }
        }
        self.broken += broke as u64;
        broke
    }

    /// Add the bond forces to `force` and, if asked, the bond virial sum f (x) r.
    pub fn add_forces<const D: usize>(
        &self,
        cell: &Cell<D>,
        pos: &[Vector<D>],
        force: &mut [Vector<D>],
        mut virial: Option<&mut Matrix<D>>,
    ) {
        for k in 0..self.i.len() {
            let (a, b) = (self.i[k] as usize, self.j[k] as usize);
            let d = cell.minimum_image(&(pos[a] - pos[b]));
            let r = d.norm();
            let f = d * (self.morse.force(r) / r);
            force[a] += f;
            force[b] -= f;
            if let Some(v) = virial.as_deref_mut() {
                *v += f * d.transpose();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morse_force_is_minus_the_derivative_of_its_potential() {
        // U = K_s [exp(-2x) - 2 exp(-x)], x = r - r0, so F = -dU/dr as written.
        let m = Morse {
            k_s: 50.0,
            r0: 1.0,
            r_break: 1.8,
        };
        let u = |r: f64| m.k_s * ((-2.0 * (r - 1.0)).exp() - 2.0 * (-(r - 1.0)).exp());
        for r in [0.7, 1.0, 1.3, 1.0 + 2f64.ln(), 1.79] {
            let e = 1e-6;
            let f = -(u(r + e) - u(r - e)) / (2.0 * e);
            assert!((f - m.force(r)).abs() < 1e-6 * m.k_s, "r {r}");
        }
        assert_eq!(m.force(1.0), 0.0);
        // Peak attraction K_s/2 at r0 + ln 2.
        assert!((m.force(1.0 + 2f64.ln()) + 25.0).abs() < 1e-12);
    }

    #[test]
    fn bonds_break_beyond_r_break_and_counts_follow() {
        let cell = Cell::<2>::orthorhombic([10.0, 10.0]);
        let pos = vec![
            Vector::<2>::new(0.5, 0.5),
            Vector::<2>::new(1.5, 0.5),
            Vector::<2>::new(9.8, 0.5), // 0.7 from particle 0 through the boundary
            Vector::<2>::new(0.5, 2.6),
        ];
        let mut b = Bonds::new(
            Morse {
                k_s: 10.0,
                r0: 1.0,
                r_break: 1.8,
            },
            4,
        );
        b.add(0, 1);
        b.add(0, 2);
        b.add(0, 3);
        assert_eq!(b.break_stretched(&cell, &pos), 1);
        assert_eq!((b.len(), b.count(0), b.count(3), b.broken), (2, 2, 0, 1));
        assert!(b.bonded(2, 0) && !b.bonded(0, 3));
        let mut f = vec![Vector::<2>::zeros(); 4];
        let mut w = Matrix::<2>::zeros();
        b.add_forces(&cell, &pos, &mut f, Some(&mut w));
        let total: Vector<2> = f.iter().sum();
        assert!(total.norm() < 1e-12);
        // The image bond (0.7 < r0) pushes 0 to +x, the unit bond is at rest.
        assert!(f[0][0] > 0.0 && f[1].norm() < 1e-12);
    }
}
