//! Tensile instability of the macroscale SPH: two remedies and a guard that stops a run when
//! particles clump.
//!
//! - [`artificial_stress`]: Monaghan's short-range repulsion along tensile directions, a pair
//!   force the system's evaluation adds ([`ContinuumSystem::artificial_stress`]);
//! - [`shifting`]: particle shifting between steps (the default of the tensile scene);
//! - [`clump_guard`]: the check after every step that stops a run whose particles clump.
//!
//! # Why
//!
//! A stretched film carries tension: negative pressure, and a tensile polymer stress along
//! the pull. SPH with a stress tensor is unstable under tension (Swegle, Hicks & Attaway
//! 1995): the pair force (sigma_i/d_i^2 + sigma_j/d_j^2) . r_ij F_ij becomes attractive, and
//! where sigma W'' > 0 at the neighbour distance a small perturbation of a pair grows — the
//! particles clump into pairs and strings, leave holes, and the continuum falls apart with no
//! physical cause. With the continuity density nothing resists two lattice rows pairing up
//! (each row approaches one neighbour and leaves the other, so no density changes to first
//! order), and the stretched lattice has its rows more than dx apart, where the attraction
//! grows as they approach. Measured on the Newtonian validation film (Re = 0.25, nx = 10,
//! `tests/continuum_tensile.rs`): with no remedy the rows pair up and the guard stops the run
//! at strain ~0.3; viscosity slows the pairing but does not prevent it.
//!
//! Not offered: a background pressure (removes tension in the bulk but pushes a free
//! surface outward, so a film with free surfaces spreads).
//!
//! [`ContinuumSystem::artificial_stress`]: super::system::ContinuumSystem::artificial_stress

pub mod artificial_stress;
pub mod clump_guard;
pub mod shifting;

pub use artificial_stress::ArtificialStress;
pub use clump_guard::{ClumpGuard, ClumpStats};
pub use shifting::Shifting;

/// x^n by square-and-multiply, inlined: the same products in the same order as the runtime's
/// `__powidf2` behind [`f64::powi`] with an exponent only known at run time (so the same
/// bits), without the call in the pair loops.
#[inline(always)]
fn powi(x: f64, n: i32) -> f64 {
    if n < 0 {
        return x.powi(n);
    }
    let (mut base, mut n, mut r) = (x, n as u32, 1.0);
    loop {
        if n & 1 != 0 {
            r *= base;
        }
        n >>= 1;
        if n == 0 {
            return r;
        }
        base *= base;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_powi_has_the_bits_of_f64_powi() {
        let mut x = 0.123_456_789_f64;
        for _ in 0..200 {
            x = (x * 3.7 + 0.31).fract() * 1.3;
            for n in -3..12 {
                // Through black_box so that powi sees a run-time exponent, as in the loops.
                let expect = std::hint::black_box(x).powi(std::hint::black_box(n));
                assert_eq!(powi(x, n).to_bits(), expect.to_bits(), "{x}^{n}");
            }
        }
    }
}
