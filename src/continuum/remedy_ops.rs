//! The remedy steps that act on a whole [`ContinuumSystem`], above it: particle shifting
//! ([`Shifting::apply`]) and the clumping guard ([`ClumpGuard`]). The remedies themselves,
//! which the system holds, and their documentation are in [`super::remedy`].

use super::remedy::{powi, Shifting};
use super::system::ContinuumSystem;
use crate::geometry::{Matrix, Vector};
use crate::sdpd::kernel::Kernel;
use crate::{Error, Result};

impl Shifting {
    /// Shift the fluid particles of `s` after a step of `dt`; returns the largest shift in
    /// units of dx.
    // Negated comparisons on purpose: a NaN eigenvalue means "do not shift".
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn apply<const D: usize>(&self, s: &mut ContinuumSystem<D>, dt: f64) -> f64 {
        // The ghosts' velocities and densities are of the half step until refreshed.
        s.refresh_ghosts();
        let n = s.pos.len();
        let h = s.kernel().support();
        let volume: Vec<f64> = s.density.iter().map(|d| 1.0 / d).collect();
        let mut grad_c = vec![Vector::<D>::zeros(); n];
        let mut moment = vec![Matrix::<D>::zeros(); n];
        let mut outward = vec![Vector::<D>::zeros(); n];
        let mut gv = vec![Matrix::<D>::zeros(); n];
        {
            let (pairs, kf) = s.pairs();
            let kw = s.pair_kernel_w();
            for k in 0..pairs.len() {
                let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
                let f = kf[k];
                let rij = pairs.rij[k];
                let phi = kw[k] / self.w_ref;
                let c = (1.0 + self.anticlump * powi(phi, self.exponent)) * f;
                // grad_i W_ij = -F r_ij; grad_j W_ji = +F r_ij.
                grad_c[i] -= rij * (c * volume[j]);
                grad_c[j] += rij * (c * volume[i]);
                let m = rij * rij.transpose() * f;
                moment[i] += m * volume[j];
                moment[j] += m * volume[i];
                outward[i] += rij * (f * volume[j]);
                outward[j] -= rij * (f * volume[i]);
                let g = (s.vel[i] - s.vel[j]) * rij.transpose() * f;
                gv[i] += g * volume[j];
                gv[j] += g * volume[i];
            }
        }
        let fluid: Vec<usize> = s.owned_fluid().collect();
        let umax = s
            .comm()
            .max1(fluid.iter().map(|&i| s.vel[i].norm()).fold(0.0, f64::max));
        let diff = self.coefficient * h * umax * dt;
        let cap = self.max_shift * self.dx;
        let mut largest: f64 = 0.0;
        for i in fluid {
            let ev = crate::linalg::symmetric_eigenvalues(&moment[i]);
            let lambda = ev.iter().copied().fold(f64::INFINITY, f64::min);
            if !(lambda >= 0.25) {
                continue;
            }
            let mut dr = grad_c[i] * (-diff);
            if lambda < self.surface_lambda {
                let norm = outward[i].norm();
                if norm > 0.0 {
                    let nrm = outward[i] / norm;
                    dr -= nrm * nrm.dot(&dr);
                }
            }
            let len = dr.norm();
            if len > cap {
                dr *= cap / len;
            }
            largest = largest.max(dr.norm());
            let l = match moment[i].try_inverse() {
                Some(b) => gv[i] * b,
                None => gv[i],
            };
            s.vel[i] += l * dr;
            s.pos[i] += dr;
        }
        s.comm().max1(largest) / self.dx
    }
}

/// Thresholds of the clumping guard (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClumpGuard {
    /// Initial particle spacing dx [length].
    pub dx: f64,
    /// Smallest allowed pair distance, in units of dx.
    pub min_distance: f64,
    /// Smallest allowed fluid density, in units of the initial density d0.
    pub density_min: f64,
    /// Largest allowed fluid density, in units of d0.
    pub density_max: f64,
}

/// What [`ClumpGuard::check`] measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClumpStats {
    /// Smallest distance of a pair with a fluid particle, in units of dx.
    pub min_distance: f64,
    /// Where that pair is (its midpoint) [length].
    pub min_distance_at: [f64; 3],
    /// Smallest and largest fluid density, in units of d0.
    pub density_range: [f64; 2],
}

fn xyz<const D: usize>(x: &Vector<D>) -> [f64; 3] {
    std::array::from_fn(|k| if k < D { x[k] } else { 0.0 })
}

impl ClumpGuard {
    /// Measure the closest pair and the density range of `s` (pair list of the last
    /// evaluation) and stop with a numerical error when a threshold is crossed. `when`
    /// describes the moment (time, strain), `advice` what the user can change.
    // Negated comparisons on purpose: a NaN distance or density is a failure, not a pass.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn check<const D: usize>(
        &self,
        s: &ContinuumSystem<D>,
        when: &str,
        advice: &str,
    ) -> Result<ClumpStats> {
        let (pairs, _) = s.pairs();
        let mut best = (f64::INFINITY, Vector::<D>::zeros());
        for k in 0..pairs.len() {
            let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
            let r = pairs.r[k];
            if r < best.0 {
                let fluid = if s.is_wall(i) { j } else { i };
                best = (
                    r,
                    s.pos[fluid] - pairs.rij[k] * 0.5 * if fluid == i { 1.0 } else { -1.0 },
                );
            }
        }
        let mut lo = (f64::INFINITY, 0usize);
        let mut hi = (f64::NEG_INFINITY, 0usize);
        for i in s.owned_fluid() {
            let d = s.density[i] / s.d0;
            if !(d >= lo.0) {
                lo = (d, i);
            }
            if !(d <= hi.0) {
                hi = (d, i);
            }
        }
        // Global extremes (NaN-propagating: a NaN becomes the worst value).
        let nan_worst = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
        let mut m = [
            nan_worst(-best.0 / self.dx),
            nan_worst(-lo.0),
            nan_worst(hi.0),
        ];
        s.comm().max(&mut m);
        let stats = ClumpStats {
            min_distance: -m[0],
            min_distance_at: xyz(&best.1),
            density_range: [-m[1], m[2]],
        };
        let fmt = |x: &[f64; 3]| {
            let v: Vec<String> = x[..D].iter().map(|c| format!("{c:.4}")).collect();
            format!("({})", v.join(", "))
        };
        // Every rank sees the same global verdict; the rank holding the worst value says
        // where.
        let mine = |local: f64, global: f64| local == global || local.is_nan();
        let distance_bad = !(stats.min_distance >= self.min_distance);
        let density_bad = !(stats.density_range[0] >= self.density_min)
            || !(stats.density_range[1] <= self.density_max);
        let local = if distance_bad && mine(best.0 / self.dx, stats.min_distance) {
            Err(Error::numerics(format!(
                "tensile instability: two particles came within {:.3} dx of each other \
                 (allowed >= {} dx, dx = {}) near x = {} at {when}; the particles are \
                 clumping. {advice}",
                stats.min_distance,
                self.min_distance,
                self.dx,
                fmt(&stats.min_distance_at)
            )))
        } else if density_bad {
            let worst = [(lo, stats.density_range[0]), (hi, stats.density_range[1])]
                .into_iter()
                .find(|((d, _), g)| {
                    mine(*d, *g) && !(*d >= self.density_min && *d <= self.density_max)
                });
            match worst {
                Some(((d, i), _)) => Err(Error::numerics(format!(
                    "tensile instability: fluid density {d:.4} d0 outside the allowed range \
                     [{}, {}] d0 at particle {}, x = {}, at {when}. {advice}",
                    self.density_min,
                    self.density_max,
                    s.gid[i],
                    fmt(&xyz(&s.pos[i]))
                ))),
                None => Ok(()),
            }
        } else {
            Ok(())
        };
        s.agree(local)?;
        if distance_bad || density_bad {
            return Err(Error::numerics(format!(
                "tensile instability at {when} (found on another macro rank). {advice}"
            )));
        }
        Ok(stats)
    }
}
