//! The fused SDPD pair loop: pressure, friction and noise per pair in one pass (each term's
//! physics lives in its own file), forces applied with Newton's third law, and the pair
//! virial for the Irving–Kirkwood stress.

use super::fluid::Fluid;
use super::gauss::Ziggurat;
use super::neighbor::PairList;
use super::noise::{Stream, MAX_NORMALS_PER_PAIR};
use super::particles::Particles;
use super::viscous::{newtonian_virial, pair_friction};
use crate::geometry::{Matrix, Vector};

/// Pair virial sum_{i<j} f_ij (x) r_ij by force family [energy]: element (a, b) is
/// f_a r_b, so the stress -(1/V) W has the force component first and the plane normal
/// second (traction t = sigma . n), the convention of the macro momentum equation
/// (pi . r_ij). The Español–Revenga friction is not central; its a-part enters as the
/// Newtonian-equivalent X + X^T (`super::viscous`), so the friction and noise parts are
/// symmetric in the isotropic average.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairVirial<const D: usize> {
    /// Pressure (conservative) part.
    pub pressure: Matrix<D>,
    /// Friction part.
    pub viscous: Matrix<D>,
    /// Thermal-noise part.
    pub noise: Matrix<D>,
    /// Bond part (Morse bonds; zero without bonds).
    pub bond: Matrix<D>,
}

impl<const D: usize> Default for PairVirial<D> {
    fn default() -> Self {
        PairVirial {
            pressure: Matrix::<D>::zeros(),
            viscous: Matrix::<D>::zeros(),
            noise: Matrix::<D>::zeros(),
            bond: Matrix::<D>::zeros(),
        }
    }
}

impl<const D: usize> PairVirial<D> {
    /// Sum of the families.
    pub fn total(&self) -> Matrix<D> {
        self.pressure + self.viscous + self.noise + self.bond
    }
}

/// Pairs whose normals are drawn at a time: 256 x (D + 1) normals, 8 KiB in 3D, stay in L1.
const NOISE_BLOCK: usize = 256;

/// Pressures from the summation densities.
pub fn pressures<const D: usize>(fluid: &Fluid, p: &mut Particles<D>) {
    for ((pr, d), m) in p.pressure.iter_mut().zip(&p.density).zip(&p.mass) {
        *pr = fluid.eos.pressure(d * m);
    }
}

/// Overwrite `p.force` with the SDPD pair forces. `grad` is the imposed velocity gradient
/// (velocities are peculiar, so v_ij = u_ij + L r_ij); `rng` = None switches the noise off.
#[allow(clippy::too_many_arguments)]
pub fn pair_forces<const D: usize>(
    fluid: &Fluid,
    pairs: &PairList<D>,
    kernel_f: &[f64],
    p: &mut Particles<D>,
    grad: &Matrix<D>,
    dt: f64,
    mut rng: Option<&mut Stream>,
    mut virial: Option<&mut PairVirial<D>>,
) {
    if let Some(v) = virial.as_deref_mut() {
        *v = PairVirial::default();
    }
    if fluid.noise.is_off() {
        rng = None;
    }
    let inv_sqrt_dt = 1.0 / dt.sqrt();
    let shear_free = grad.iter().all(|&x| x == 0.0);
    let mut side = PairSide::of(p);
    let gauss = Ziggurat::get();
    // The normals of a block of pairs are drawn in a loop of their own
    // ([`Ziggurat::fill`]), in the order the pairs would draw them: the same numbers.
    let per_pair = fluid.noise.normals_per_pair(D);
    let mut normals = [0.0; NOISE_BLOCK * MAX_NORMALS_PER_PAIR];
    for start in (0..pairs.len()).step_by(NOISE_BLOCK) {
        let end = (start + NOISE_BLOCK).min(pairs.len());
        let noisy = rng
            .as_deref_mut()
            .map(|g| gauss.fill(g, &mut normals[..(end - start) * per_pair]));
        // The pair arrays are zipped rather than indexed, which drops their bounds checks.
        let geometry = pairs.i[start..end].iter().zip(&pairs.j[start..end]);
        let geometry = geometry
            .zip(&pairs.rij[start..end])
            .zip(&pairs.r[start..end]);
        let per_pair_data = geometry.zip(&kernel_f[start..end]);
        for (((((&i, &j), &rij), &r), &f), z) in per_pair_data.zip(normals.chunks_exact(per_pair)) {
            let (i, j) = (i as usize, j as usize);
            let e = if r > 0.0 {
                rij * (1.0 / r)
            } else {
                Vector::<D>::zeros()
            };

            let (a, b) = (&side[i], &side[j]);
            let fp = rij * ((a.p_d2 + b.p_d2) * f);

            let mut vij = a.vel - b.vel;
            if !shear_free {
                vij += grad * rij;
            }
            let w = f * a.inv_d * b.inv_d;
            let (fa, fb) = pair_friction(&fluid.friction, w, &vij, &e);

            let mut total = fp + fa + fb;
            let fr = noisy.map(|()| fluid.noise.pair_force_from(w, inv_sqrt_dt, &e, z));
            if let Some(fr) = &fr {
                total += fr.total();
            }
            side[i].force += total;
            side[j].force -= total;
            if let Some(v) = virial.as_deref_mut() {
                v.pressure += fp * rij.transpose();
                v.viscous += newtonian_virial(&fa, &fb, &rij);
                if let Some(fr) = &fr {
                    v.noise += fr.virial(&rij);
                }
            }
        }
    }
    for (force, s) in p.force.iter_mut().zip(&side) {
        *force = s.force;
    }
}

/// What the pair loop reads and writes of one particle, in one 64-byte record (a cache
/// line): a pair touches two lines instead of the eight of separate velocity, p/d^2, 1/d
/// and force arrays, and checks four bounds instead of eight. The forces are summed in the
/// same order as before, so the results are the same bits.
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
struct PairSide<const D: usize> {
    /// Peculiar velocity u [length/time].
    vel: Vector<D>,
    /// p/d^2, so the pair loop multiplies instead of dividing.
    p_d2: f64,
    /// 1/d.
    inv_d: f64,
    /// Sum of the pair forces on the particle so far.
    force: Vector<D>,
}

impl<const D: usize> PairSide<D> {
    /// The records of all particles, forces zero.
    fn of(p: &Particles<D>) -> Vec<Self> {
        let per_particle = p.vel.iter().zip(&p.pressure).zip(&p.density);
        per_particle
            .map(|((&vel, pr), d)| PairSide {
                vel,
                p_d2: pr / (d * d),
                inv_d: 1.0 / d,
                force: Vector::<D>::zeros(),
            })
            .collect()
    }
}
