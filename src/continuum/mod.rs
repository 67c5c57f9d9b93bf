//! Macroscale (continuum) SPH operators: the pieces the macroscale SDPD needs on top of the
//! shared pair machinery in [`crate::sdpd`].
//!
//! - [`gradient`]: the velocity gradient L_ab = dv_a/dx_b at every particle, plain SPH
//!   estimate or Bonet–Lok corrected where the correction is well conditioned (DESIGN §3);
//! - [`density`]: the continuity-equation rate of the number density (paper eq. rhoevo),
//!   used at the macroscale where the film has free surfaces and summation density fails;
//! - [`system`]: the macroscale SDPD system with walls, distributed in slabs ([`decomp`]) over
//!   the macro ranks through [`comm::MacroComm`], with a pair search ([`grid`]) whose order
//!   does not depend on the decomposition (bit-identical results on any number of ranks);
//! - [`channel`]: the start-up Couette/Poiseuille validation (its series are in
//!   [`crate::reference`]);
//! - [`remedy`]: the tensile-instability remedies (artificial stress, particle shifting) and
//!   the clumping guard, one file each;
//! - [`tensile`]: the tensile film between a fixed and a pulled wall (scene `tensile`);
//!
//! Conventions (DESIGN §8): r_ij = r_i - r_j, v_ij = v_i - v_j, F_ij = -W'(r_ij)/r_ij >= 0,
//! so grad_i W_ij = -F_ij r_ij. Pair lists are half lists (each pair once).

pub mod channel;
pub mod comm;
pub mod compare;
pub mod curve;
pub mod decomp;
pub mod density;
pub mod gradient;
pub mod grid;
pub mod remedy;
pub mod system;
pub mod tensile;
