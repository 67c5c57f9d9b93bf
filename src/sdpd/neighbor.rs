//! Cell-list neighbour search in a (possibly skewed) periodic cell, producing a half pair
//! list (each interacting pair once, for Newton's third law).
//!
//! Bins are laid out in fractional coordinates with perpendicular widths >= h/reach, so
//! every pair closer than h lies within `reach` bins along each lattice direction, for any
//! cell shape. Each stencil offset is walked *unwrapped*: the wrapped target bin and its
//! lattice image follow from it, so a pair is found once per image and no minimum-image
//! convention is needed (and nothing breaks when a cell is only 2 cutoffs wide).

use crate::geometry::{Cell, Matrix, Vector};

/// Interacting pairs (r_ij < h) in structure-of-arrays form.
#[derive(Debug, Clone, Default)]
pub struct PairList<const D: usize> {
    /// First particle of each pair.
    pub i: Vec<u32>,
    /// Second particle of each pair.
    pub j: Vec<u32>,
    /// r_ij = r_i - r_j (with the right periodic image) [length].
    pub rij: Vec<Vector<D>>,
    /// |r_ij| [length].
    pub r: Vec<f64>,
}

impl<const D: usize> PairList<D> {
    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.i.len()
    }
    /// Whether the list is empty.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }
}

/// Candidate pairs closer than the list radius (cutoff + skin) at the last build, each with
/// the lattice image it was found at, so distances can be refreshed every step.
#[derive(Debug, Clone, Default)]
pub struct Candidates<const D: usize> {
    /// First particle.
    pub i: Vec<u32>,
    /// Second particle.
    pub j: Vec<u32>,
    /// Index into `images`.
    pub image: Vec<u16>,
    /// Distinct lattice images n (integer components): r_ij = r_i - r_j - H n.
    pub images: Vec<Vector<D>>,
}

impl<const D: usize> Candidates<D> {
    /// Number of candidate pairs.
    pub fn len(&self) -> usize {
        self.i.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }
    fn clear(&mut self) {
        self.i.clear();
        self.j.clear();
        self.image.clear();
        self.images.clear();
    }
    fn image_index(&mut self, n: &Vector<D>) -> u16 {
        match self.images.iter().position(|m| m == n) {
            Some(k) => k as u16,
            None => {
                self.images.push(*n);
                (self.images.len() - 1) as u16
            }
        }
    }

    /// Fill `pairs` with the candidates closer than `rc` at the current positions (which
    /// must not have been re-wrapped since the build) and cell.
    pub fn select(&self, cell: &Cell<D>, pos: &[Vector<D>], rc: f64, pairs: &mut PairList<D>) {
        let shifts: Vec<Vector<D>> = self.images.iter().map(|n| cell.matrix() * n).collect();
        let rc2 = rc * rc;
        let n = self.i.len();
        pairs.i.resize(n, 0);
        pairs.j.resize(n, 0);
        pairs.rij.resize(n, Vector::<D>::zeros());
        pairs.r.resize(n, 0.0);
        let Some(last) = n.checked_sub(1) else {
            return;
        };
        // Branch-free compaction: write every candidate, advance only past the close ones.
        // The candidates are zipped rather than indexed, which drops their bounds checks;
        // the kept pairs' slot is clamped to the last (a no-op: it never passes the
        // candidate's own index), which lets the compiler drop the four checks of the writes.
        let mut m = 0;
        let (pi, pj) = (&mut pairs.i[..n], &mut pairs.j[..n]);
        let (prij, pr) = (&mut pairs.rij[..n], &mut pairs.r[..n]);
        for ((&i, &j), &image) in self.i.iter().zip(&self.j).zip(&self.image) {
            let d = pos[i as usize] - pos[j as usize] - shifts[image as usize];
            let r2 = d.norm_squared();
            let slot = m.min(last);
            pi[slot] = i;
            pj[slot] = j;
            prij[slot] = d;
            pr[slot] = r2;
            m += usize::from(r2 < rc2);
        }
        pairs.i.truncate(m);
        pairs.j.truncate(m);
        pairs.rij.truncate(m);
        pairs.r.truncate(m);
        // The square roots in a loop of their own, over the kept pairs only (packed sqrtpd).
        for r in pairs.r.iter_mut() {
            *r = r.sqrt();
        }
    }
}

/// Reusable cell-list buffers.
#[derive(Debug, Clone)]
pub struct CellList<const D: usize> {
    reach: i64,
    nbins: [usize; D],
    start: Vec<u32>,
    order: Vec<u32>,
    bin_of: Vec<u32>,
    sorted: Vec<Vector<D>>,
    stencil: Vec<[i64; D]>,
}

impl<const D: usize> Default for CellList<D> {
    fn default() -> Self {
        Self::new(2)
    }
}

impl<const D: usize> CellList<D> {
    /// Bins of width >= h/reach (reach 2 checks ~40% fewer candidates than reach 1 in 3D).
    pub fn new(reach: usize) -> Self {
        let reach = reach.max(1) as i64;
        CellList {
            reach,
            nbins: [1; D],
            start: Vec::new(),
            order: Vec::new(),
            bin_of: Vec::new(),
            sorted: Vec::new(),
            stencil: half_stencil::<D>(reach),
        }
    }

    /// Bins along each lattice direction of the last build.
    pub fn bins(&self) -> [usize; D] {
        self.nbins
    }

    /// Particle indices sorted by bin (useful for reordering storage for locality).
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Rebuild `out` with every pair closer than `rc`. Positions must be wrapped.
    pub fn build(&mut self, cell: &Cell<D>, pos: &[Vector<D>], rc: f64, out: &mut Candidates<D>) {
        out.clear();
        let n = pos.len();
        let widths = cell.widths();
        let mut total = 1usize;
        for k in 0..D {
            let nb = ((widths[k] * self.reach as f64 / rc).floor() as usize).max(1);
            self.nbins[k] = nb;
            total *= nb;
        }
        // Bin every particle (counting sort).
        self.bin_of.resize(n, 0);
        self.start.clear();
        self.start.resize(total + 1, 0);
        let hinv = cell.inverse();
        for (b, r) in self.bin_of.iter_mut().zip(pos) {
            let s = hinv * r;
            let mut lin = 0usize;
            for k in (0..D).rev() {
                let nb = self.nbins[k];
                let i = ((s[k] * nb as f64).floor() as i64).clamp(0, nb as i64 - 1) as usize;
                lin = lin * nb + i;
            }
            *b = lin as u32;
            self.start[lin + 1] += 1;
        }
        for b in 0..total {
            self.start[b + 1] += self.start[b];
        }
        let mut fill: Vec<u32> = self.start[..total].to_vec();
        self.order.resize(n, 0);
        for (p, &b) in self.bin_of.iter().enumerate() {
            self.order[fill[b as usize] as usize] = p as u32;
            fill[b as usize] += 1;
        }
        self.sorted.clear();
        self.sorted
            .extend(self.order.iter().map(|&p| pos[p as usize]));

        let rc2 = rc * rc;
        let h = cell.matrix();
        let mut a = [0usize; D];
        for lin_a in 0..total {
            // multi-index of bin A (axis 0 fastest)
            let mut rem = lin_a;
            for k in 0..D {
                a[k] = rem % self.nbins[k];
                rem /= self.nbins[k];
            }
            let (a0, a1) = (self.start[lin_a] as usize, self.start[lin_a + 1] as usize);
            if a0 == a1 {
                continue;
            }
            for off in &self.stencil {
                let mut lin_b = 0usize;
                let mut image = Vector::<D>::zeros();
                for k in (0..D).rev() {
                    let nb = self.nbins[k] as i64;
                    let ub = a[k] as i64 + off[k];
                    lin_b = lin_b * nb as usize + ub.rem_euclid(nb) as usize;
                    image[k] = ub.div_euclid(nb) as f64;
                }
                let shift = h * image;
                let image_idx = out.image_index(&image);
                let (b0, b1) = (self.start[lin_b] as usize, self.start[lin_b + 1] as usize);
                let self_bin = off.iter().all(|&o| o == 0);
                for p in a0..a1 {
                    let xi = self.sorted[p] - shift;
                    let q0 = if self_bin { p + 1 } else { b0 };
                    for q in q0..b1 {
                        let d = xi - self.sorted[q];
                        let r2 = d.norm_squared();
                        if r2 < rc2 {
                            out.i.push(self.order[p]);
                            out.j.push(self.order[q]);
                            out.image.push(image_idx);
                        }
                    }
                }
            }
        }
    }
}

/// A Verlet list: candidates within h + skin, rebuilt only when a pair outside the list
/// could have come within h. Under a deforming cell the test includes the affine stretch:
/// with F the deformation and delta the largest non-affine displacement since the build, a
/// pair that was >= h + skin apart is still >= (1 - |F - I|)(h + skin) - 2 delta.
/// Positions must not be re-wrapped between builds (the stored images would go stale);
/// [`VerletList::needs_rebuild`] tells the owner when wrapping is allowed.
///
/// The list is part of the dynamic state: the order of its pairs is the order in which
/// forces and random numbers are summed, so a state that continues bit for bit carries the
/// list with it ([`VerletList::saved`], [`VerletList::restore`]: the positions and cell of
/// the last build, from which the same candidates are rebuilt in the same order), and a
/// micro box keeps its list from one coupling interval to the next.
#[derive(Debug, Clone)]
pub struct VerletList<const D: usize> {
    cells: CellList<D>,
    cand: Candidates<D>,
    skin: f64,
    valid: bool,
    /// What the candidates were built from and the motion since.
    state: ListState<D>,
}

/// What rebuilds a [`VerletList`] exactly as it was (see [`VerletList::saved`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ListState<const D: usize> {
    /// Cell matrix at the last build [length].
    pub built_cell: Matrix<D>,
    /// Wrapped positions at the last build [length].
    pub built_pos: Vec<Vector<D>>,
    /// Displacement of each particle since the build [length].
    pub disp: Vec<Vector<D>>,
    /// Cell deformation since the build.
    pub deform: Matrix<D>,
    /// The cell's remap count at the build.
    pub remaps: u64,
    /// Builds so far.
    pub builds: u64,
}

impl<const D: usize> VerletList<D> {
    /// A list with the given skin [length].
    pub fn new(skin: f64) -> Self {
        VerletList {
            cells: CellList::new(2),
            cand: Candidates::default(),
            skin,
            valid: false,
            state: ListState {
                built_cell: Matrix::<D>::identity(),
                built_pos: Vec::new(),
                disp: Vec::new(),
                deform: Matrix::<D>::identity(),
                remaps: 0,
                builds: 0,
            },
        }
    }

    /// The list's state (`None` when it is to be rebuilt anyway).
    pub fn saved(&self) -> Option<ListState<D>> {
        self.valid.then(|| self.state.clone())
    }

    /// Take a [`Self::saved`] state back: the candidates are built again from the same
    /// positions and cell with cutoff `rc`, so they come in the same order.
    pub fn restore(&mut self, st: ListState<D>, rc: f64) {
        let cell = Cell::from_matrix(st.built_cell);
        self.cells
            .build(&cell, &st.built_pos, rc + self.skin, &mut self.cand);
        self.state = st;
        self.valid = true;
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.state.builds
    }

    /// Force a rebuild at the next call.
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Record a drift step r <- E (r + dt u).
    pub fn note_drift(&mut self, vel: &[Vector<D>], dt: f64, e: &Matrix<D>) {
        let st = &mut self.state;
        st.deform = e * st.deform;
        for (d, u) in st.disp.iter_mut().zip(vel) {
            *d = e * (*d + u * dt);
        }
    }

    /// Whether the list must be rebuilt before it is used with cutoff `rc` in `cell`.
    pub fn needs_rebuild(&self, cell: &Cell<D>, rc: f64) -> bool {
        let st = &self.state;
        if !self.valid || cell.remaps() != st.remaps {
            return true;
        }
        let stretch = (st.deform - Matrix::<D>::identity()).norm();
        let delta = st
            .disp
            .iter()
            .map(|d| d.norm_squared())
            .fold(0.0, f64::max)
            .sqrt();
        (1.0 - stretch) * (rc + self.skin) - 2.0 * delta < rc
    }

    /// Rebuild from wrapped positions.
    pub fn rebuild(&mut self, cell: &Cell<D>, pos: &[Vector<D>], rc: f64) {
        self.cells.build(cell, pos, rc + self.skin, &mut self.cand);
        self.valid = true;
        let st = &mut self.state;
        st.disp.clear();
        st.disp.resize(pos.len(), Vector::<D>::zeros());
        st.deform = Matrix::<D>::identity();
        st.remaps = cell.remaps();
        st.builds += 1;
        st.built_cell = *cell.matrix();
        st.built_pos.clear();
        st.built_pos.extend_from_slice(pos);
    }

    /// Pairs closer than `rc` now.
    pub fn select(&self, cell: &Cell<D>, pos: &[Vector<D>], rc: f64, pairs: &mut PairList<D>) {
        self.cand.select(cell, pos, rc, pairs);
    }
}

/// Offsets in {-reach..reach}^D that are zero or lexicographically positive (first nonzero
/// component > 0): exactly one of +o and -o for every o != 0.
fn half_stencil<const D: usize>(reach: i64) -> Vec<[i64; D]> {
    let side = (2 * reach + 1) as usize;
    let total = side.pow(D as u32);
    (0..total)
        .map(|mut idx| {
            let mut o = [0i64; D];
            for x in o.iter_mut() {
                *x = (idx % side) as i64 - reach;
                idx /= side;
            }
            o
        })
        .filter(|o| match o.iter().find(|&&x| x != 0) {
            None => true,
            Some(&x) => x > 0,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use std::collections::BTreeSet;

    /// All pairs (i<j, rounded displacement) by brute force over images.
    fn brute<const D: usize>(cell: &Cell<D>, pos: &[Vector<D>], rc: f64) -> BTreeSet<(u32, u32)> {
        let mut set = BTreeSet::new();
        let h = cell.matrix();
        let range: Vec<i64> = (-2..=2).collect();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let mut count = 0;
                let mut idx = vec![0usize; D];
                loop {
                    let m = Vector::<D>::from_fn(|k, _| range[idx[k]] as f64);
                    if (pos[i] - pos[j] - h * m).norm() < rc {
                        count += 1;
                    }
                    let mut k = 0;
                    while k < D {
                        idx[k] += 1;
                        if idx[k] < range.len() {
                            break;
                        }
                        idx[k] = 0;
                        k += 1;
                    }
                    if k == D {
                        break;
                    }
                }
                assert!(count <= 1, "two images within the cutoff");
                if count == 1 {
                    set.insert((i as u32, j as u32));
                }
            }
        }
        set
    }

    fn check<const D: usize>(h: Matrix<D>, rc: f64, n: usize, reach: usize) {
        let cell = Cell::from_matrix(h);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pos: Vec<Vector<D>> = (0..n)
            .map(|_| {
                let s = Vector::<D>::from_fn(|_, _| rng.random::<f64>());
                cell.matrix() * s
            })
            .collect();
        let mut cl = CellList::<D>::new(reach);
        let mut cand = Candidates::default();
        // Build with a skin, then select at the cutoff: the same pairs as brute force.
        cl.build(&cell, &pos, rc + 0.4, &mut cand);
        let mut pairs = PairList::default();
        cand.select(&cell, &pos, rc, &mut pairs);
        let got: BTreeSet<(u32, u32)> = pairs
            .i
            .iter()
            .zip(&pairs.j)
            .map(|(&a, &b)| (a.min(b), a.max(b)))
            .collect();
        assert_eq!(got.len(), pairs.len(), "a pair was listed twice");
        assert_eq!(got, brute(&cell, &pos, rc));
        for p in 0..pairs.len() {
            let (i, j) = (pairs.i[p] as usize, pairs.j[p] as usize);
            let d = cell.minimum_image(&(pos[i] - pos[j]));
            assert!((d - pairs.rij[p]).norm() < 1e-9);
        }
    }

    #[test]
    fn matches_brute_force_in_rectangular_and_skewed_cells() {
        for reach in [1, 2] {
            check::<2>(Matrix::<2>::new(10.0, 0.0, 0.0, 7.0), 3.0, 300, reach);
            check::<2>(Matrix::<2>::new(10.0, 4.9, 0.0, 6.1), 3.0, 300, reach);
            check::<3>(
                Matrix::<3>::new(9.0, 2.0, -1.0, 0.0, 7.0, 3.0, 0.0, 0.0, 6.5),
                3.0,
                400,
                reach,
            );
        }
    }
}
