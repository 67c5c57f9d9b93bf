//! `lhmm`: the library behind `lhmm-mpi`, a Lagrangian Heterogeneous Multiscale Method
//! (LHMM) for pressure-sensitive adhesives.
//!
//! Layout (the layers, from the bottom; docs/design.md, section 2):
//! - [`error`], [`linalg`], [`units`], [`keys`], [`reference`](mod@reference): the one error
//!   type and its exit codes, small dense D x D algebra, the physical units of the model
//!   units (`[units]`) as plain conversions, the case-key schema traits that
//!   `#[derive(Keys)]` implements, the analytic reference solutions the validations compare
//!   against (channel series, Waters–King);
//! - [`geometry`]: vectors, matrices and the deforming periodic cell;
//! - [`state`]: the saved state of a micro simulation (checkpoint arrays);
//! - [`sdpd`]: kernels, neighbour search, pair forces, integrator — shared by both scales;
//! - [`micro`]: the micro models behind the `MicroModel` seam, the Irving–Kirkwood stress
//!   and the SAOS analysis (the deforming cell is [`geometry`]'s, re-exported);
//! - [`continuum`]: the macroscale SDPD with walls, its slab decomposition and operators;
//! - [`coupling`]: the scaling between the scales, placement of the micro simulations, the
//!   exchange of every interval;
//! - [`scene`]: the composition root: scene drivers (equilibrium, shear, saos, form,
//!   channel, tensile, calibrate), building models and boxes from a case, the coupled run;
//! - [`io`]: case parsing and validation, and the sinks (outputs, snapshots, checkpoints);
//! - [`parallel`]: MPI roles and transport.
//!
//! Case files are parsed into typed structs in [`io`] only; the physics modules never see
//! those structs, they take plain parameters built from them. The one other code that
//! handles TOML is `scene::calibrate::tensile_case`, which edits a tensile case's text with
//! `toml_edit` (keeping its comments) to write `calibrated-tensile.toml`, then loads it
//! back through [`io`].

// Structure-of-arrays loops index several parallel arrays by one index; an iterator zip of
// five arrays reads worse than the index.
#![allow(clippy::needless_range_loop)]

pub mod continuum;
pub mod coupling;
pub mod error;
pub mod geometry;
pub mod io;
pub mod keys;
pub mod linalg;
pub mod micro;
pub mod parallel;
pub mod reference;
pub mod scene;
pub mod sdpd;
pub mod state;
pub mod units;

pub use error::{Error, Result};
