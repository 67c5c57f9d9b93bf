//! Pair search for the macroscale whose pair order does not depend on the decomposition.
//!
//! Every rank bins its particles (owned and ghosts) on the same global grid: cells of side
//! at least h anchored at the origin on open axes, n = floor(L/h) cells on a periodic axis of
//! length L. Cells are visited in lexicographic order of their integer coordinates (last axis
//! most significant), particles inside a cell in order of their global id, and each base cell
//! is paired with itself and the half of its 3^D - 1 neighbours that come after it. The pairs
//! a rank finds are then the global sequence of pairs restricted to its particles, in the
//! same relative order, with the same orientation (i in the base cell), and r_ij = x_i - x_j
//! is taken from the positions themselves (plus the period where the neighbour cell lies
//! across a periodic boundary, a property of the global grid). So the
//! forces accumulated on a particle are the same floating-point sums on any number of
//! ranks: results are bit-identical between decompositions.

use crate::geometry::Vector;
use crate::sdpd::neighbor::PairList;
use crate::{Error, Result};

/// The global cell grid.
#[derive(Debug, Clone, Default)]
pub struct PairGrid<const D: usize> {
    order: Vec<u32>,
    start: Vec<usize>,
    coords: Vec<[i64; D]>,
    keys: Vec<usize>,
    spos: Vec<Vector<D>>,
    smask: Vec<u8>,
}

/// Mask bit: pairs with at least one such particle are wanted (e.g. the owned particles).
pub const WANTED: u8 = 1;
/// Mask bit: pairs of two such particles are skipped (e.g. two wall particles).
pub const SKIP_TOGETHER: u8 = 2;

impl<const D: usize> PairGrid<D> {
    /// Find every pair closer than `h` among `pos`, in the decomposition-independent order
    /// described in the module documentation. `gid` orders particles within a cell;
    /// `periodic[k]` is the period of axis k (positions in [0, L)); `mask` selects pairs: a
    /// pair is kept when either particle has [`WANTED`] and not both have [`SKIP_TOGETHER`].
    pub fn pairs(
        &mut self,
        pos: &[Vector<D>],
        gid: &[u64],
        mask: &[u8],
        periodic: &[Option<f64>; D],
        h: f64,
        out: &mut PairList<D>,
    ) -> Result<()> {
        out.i.clear();
        out.j.clear();
        out.rij.clear();
        out.r.clear();
        let n = pos.len();
        if n == 0 {
            return Ok(());
        }
        let mut side = [h; D];
        let mut cells = [0i64; D];
        for k in 0..D {
            if let Some(l) = periodic[k] {
                let c = (l / h).floor();
                if c < 3.0 {
                    return Err(Error::numerics(format!(
                        "continuum: periodic length {l} along axis {k} is below three kernel \
                         radii {}; lengthen the periodic axis",
                        3.0 * h
                    )));
                }
                cells[k] = c as i64;
                side[k] = l / c;
            }
        }
        // Integer cell coordinates and the local bounding box of occupied cells.
        self.coords.clear();
        let mut lo = [i64::MAX; D];
        let mut hi = [i64::MIN; D];
        for x in pos {
            let mut c = [0i64; D];
            for k in 0..D {
                let v = (x[k] / side[k]).floor();
                if !v.is_finite() || v.abs() > 1e15 {
                    return Err(Error::numerics(format!(
                        "continuum: particle at {x:?} is outside any cell (non-finite or runaway \
                         position)"
                    )));
                }
                c[k] = v as i64;
                if periodic[k].is_some() {
                    c[k] = c[k].clamp(0, cells[k] - 1);
                }
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
            self.coords.push(c);
        }
        let mut dims = [0usize; D];
        for k in 0..D {
            if periodic[k].is_some() {
                lo[k] = 0;
                hi[k] = cells[k] - 1;
            }
            dims[k] = (hi[k] - lo[k] + 1) as usize;
        }
        let total: usize = dims.iter().product();
        if total > 64 * n + 1024 {
            return Err(Error::numerics(format!(
                "continuum: particles spread over {total} cells for {n} particles; the cloud \
                 has blown apart (check the time step and the pull speed)"
            )));
        }
        let linear = |c: &[i64; D]| {
            let mut idx = 0usize;
            for k in (0..D).rev() {
                idx = idx * dims[k] + (c[k] - lo[k]) as usize;
            }
            idx
        };
        // Counting sort by cell, then by global id inside each cell.
        self.keys.clear();
        self.keys.extend(self.coords.iter().map(linear));
        self.start.clear();
        self.start.resize(total + 1, 0);
        for &key in &self.keys {
            self.start[key + 1] += 1;
        }
        for c in 0..total {
            self.start[c + 1] += self.start[c];
        }
        self.order.clear();
        self.order.resize(n, 0);
        let mut fill = self.start.clone();
        for (i, &key) in self.keys.iter().enumerate() {
            self.order[fill[key]] = i as u32;
            fill[key] += 1;
        }
        for c in 0..total {
            self.order[self.start[c]..self.start[c + 1]].sort_unstable_by_key(|&i| gid[i as usize]);
        }
        // Cell-ordered copies for contiguous access in the inner loops.
        self.spos.clear();
        self.spos
            .extend(self.order.iter().map(|&i| pos[i as usize]));
        self.smask.clear();
        self.smask
            .extend(self.order.iter().map(|&i| mask[i as usize]));
        let offsets = half_stencil::<D>();
        let h2 = h * h;
        let (spos, smask, order) = (&self.spos, &self.smask, &self.order);
        let push = |ia: usize, ib: usize, shift: &Vector<D>, out: &mut PairList<D>| {
            try_pair(spos, smask, order, h2, ia, ib, shift, out)
        };
        let zero = Vector::<D>::zeros();
        let mut neighbours: Vec<(usize, Vector<D>)> = Vec::with_capacity(offsets.len());
        let mut c = lo;
        for base in 0..total {
            let (s0, s1) = (self.start[base], self.start[base + 1]);
            if s1 > s0 {
                // The neighbour cells after this one, with the periodic shift of r_ij.
                neighbours.clear();
                for o in &offsets {
                    let mut nb = [0i64; D];
                    let mut shift = zero;
                    let mut inside = true;
                    for k in 0..D {
                        nb[k] = c[k] + o[k];
                        if let Some(l) = periodic[k] {
                            if nb[k] >= cells[k] {
                                nb[k] -= cells[k];
                                shift[k] = -l;
                            } else if nb[k] < 0 {
                                nb[k] += cells[k];
                                shift[k] = l;
                            }
                        } else if nb[k] < lo[k] || nb[k] > hi[k] {
                            inside = false;
                        }
                    }
                    if inside {
                        neighbours.push((linear(&nb), shift));
                    }
                }
                for ia in s0..s1 {
                    for ib in ia + 1..s1 {
                        push(ia, ib, &zero, out);
                    }
                    for (key, shift) in &neighbours {
                        for ib in self.start[*key]..self.start[key + 1] {
                            push(ia, ib, shift, out);
                        }
                    }
                }
            }
            // Next cell coordinates (axis 0 fastest).
            for k in 0..D {
                c[k] += 1;
                if c[k] <= hi[k] {
                    break;
                }
                c[k] = lo[k];
            }
        }
        Ok(())
    }
}

/// Keep the pair of cell-ordered particles (ia, ib) if the masks want it and it is closer
/// than h (r^2 < h2).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn try_pair<const D: usize>(
    spos: &[Vector<D>],
    smask: &[u8],
    order: &[u32],
    h2: f64,
    ia: usize,
    ib: usize,
    shift: &Vector<D>,
    out: &mut PairList<D>,
) {
    let (ma, mb) = (smask[ia], smask[ib]);
    if (ma | mb) & WANTED == 0 || ma & mb & SKIP_TOGETHER != 0 {
        return;
    }
    let d = spos[ia] - spos[ib] + shift;
    let r2 = d.norm_squared();
    if r2 < h2 {
        out.i.push(order[ia]);
        out.j.push(order[ib]);
        out.rij.push(d);
        out.r.push(r2.sqrt());
    }
}

/// The neighbour offsets after (0, ..., 0) in lexicographic order, last axis most significant.
fn half_stencil<const D: usize>() -> Vec<[i64; D]> {
    let mut all = Vec::new();
    let count = 3usize.pow(D as u32);
    for m in 0..count {
        let mut o = [0i64; D];
        let mut r = m;
        for ok in o.iter_mut() {
            *ok = (r % 3) as i64 - 1;
            r /= 3;
        }
        // Lexicographically positive: the most significant non-zero component is +1.
        if let Some(k) = (0..D).rev().find(|&k| o[k] != 0) {
            if o[k] > 0 {
                all.push(o);
            }
        }
    }
    all.sort_by(|a, b| a.iter().rev().cmp(b.iter().rev()));
    all
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute<const D: usize>(pos: &[Vector<D>], per: &[Option<f64>; D], h: f64) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let mut d = pos[i] - pos[j];
                for k in 0..D {
                    if let Some(l) = per[k] {
                        d[k] -= l * (d[k] / l).round();
                    }
                }
                if d.norm() < h {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    fn check<const D: usize>(per: [Option<f64>; D]) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let h = 1.0;
        let pos: Vec<Vector<D>> = (0..400)
            .map(|_| {
                let mut x = Vector::<D>::zeros();
                for k in 0..D {
                    x[k] = match per[k] {
                        Some(l) => rng.random_range(0.0..l),
                        None => rng.random_range(-2.3..4.1),
                    };
                }
                x
            })
            .collect();
        let gid: Vec<u64> = (0..pos.len() as u64).rev().collect();
        let mut grid = PairGrid::default();
        let mut out = PairList::default();
        grid.pairs(&pos, &gid, &vec![WANTED; pos.len()], &per, h, &mut out)
            .unwrap();
        let mut found: Vec<(u32, u32)> = out
            .i
            .iter()
            .zip(&out.j)
            .map(|(&a, &b)| (a.min(b), a.max(b)))
            .collect();
        found.sort_unstable();
        let n = found.len();
        found.dedup();
        assert_eq!(found.len(), n, "duplicate pairs");
        assert_eq!(found, brute(&pos, &per, h));
        for k in 0..out.len() {
            let (a, b) = (out.i[k] as usize, out.j[k] as usize);
            assert!((out.rij[k].norm() - out.r[k]).abs() < 1e-15);
            let mut d = pos[a] - pos[b] - out.rij[k];
            for q in 0..D {
                if let Some(l) = per[q] {
                    d[q] -= l * (d[q] / l).round();
                }
            }
            assert!(d.norm() < 1e-12);
        }
    }

    #[test]
    fn finds_exactly_the_pairs_within_h() {
        check::<2>([None, None]);
        check::<2>([Some(5.5), None]);
        check::<3>([Some(3.2), None, Some(4.0)]);
        check::<3>([None, None, None]);
    }

    #[test]
    fn order_restricted_to_a_subset_is_the_same() {
        // A rank holding only part of the particles sees the global pair sequence restricted
        // to them, in the same order and orientation.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let per = [Some(6.0), None];
        let pos: Vec<Vector<2>> = (0..300)
            .map(|_| Vector::<2>::new(rng.random_range(0.0..6.0), rng.random_range(0.0..8.0)))
            .collect();
        let gid: Vec<u64> = (0..300).collect();
        let mut grid = PairGrid::default();
        let mut all = PairList::default();
        grid.pairs(&pos, &gid, &[WANTED; 300], &per, 1.0, &mut all)
            .unwrap();
        // The subset y > 3, shuffled in storage.
        let mut sub: Vec<usize> = (0..300).filter(|&i| pos[i][1] > 3.0).collect();
        sub.reverse();
        let spos: Vec<Vector<2>> = sub.iter().map(|&i| pos[i]).collect();
        let sgid: Vec<u64> = sub.iter().map(|&i| gid[i]).collect();
        let mut part = PairList::default();
        grid.pairs(
            &spos,
            &sgid,
            &vec![WANTED; spos.len()],
            &per,
            1.0,
            &mut part,
        )
        .unwrap();
        let global: Vec<(u64, u64)> = (0..part.len())
            .map(|k| (sgid[part.i[k] as usize], sgid[part.j[k] as usize]))
            .collect();
        let expect: Vec<(u64, u64)> = (0..all.len())
            .map(|k| (gid[all.i[k] as usize], gid[all.j[k] as usize]))
            .filter(|(a, b)| pos[*a as usize][1] > 3.0 && pos[*b as usize][1] > 3.0)
            .collect();
        assert_eq!(global, expect);
    }
}
