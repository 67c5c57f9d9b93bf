//! The clumping guard: [`ClumpGuard::check`] runs after each step: the smallest distance of
//! a pair with a fluid particle must stay above `min_distance` x dx (default 0.3: a lattice
//! under a uniform stretch lambda has its closest pairs at dx/lambda, 0.33 dx at lambda = 3)
//! and every fluid density within [density_min, density_max] x d0 (default [0.5, 2]: the
//! validation runs stay within 1%). Otherwise the run stops with an
//! [`crate::Error::numerics`] that says what, where (particle position), when (time, strain)
//! and what to change.

use crate::continuum::system::ContinuumSystem;
use crate::geometry::Vector;
use crate::{Error, Result};

/// Thresholds of the clumping guard.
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
