//! `lhmm`: the library behind `lhmm-mpi`, a Lagrangian Heterogeneous Multiscale Method
//! (LHMM) for pressure-sensitive adhesives.
//!
//! Layout (mirrors DESIGN.md §2):
//! - [`geometry`]: vectors, matrices and the deforming periodic cell;
//! - [`state`]: the saved state of a micro simulation (checkpoint arrays);
//! - [`sdpd`]: kernels, neighbour search, pair forces, integrator — shared by both scales;
//! - [`micro`]: the deforming periodic cell, the Irving–Kirkwood stress and the micro models
//!   behind the `MicroModel` seam;
//! - [`continuum`]: the macroscale SDPD with walls, its slab decomposition and operators;
//! - [`coupling`]: placement of the micro simulations, the exchange of every interval;
//! - [`io`]: case parsing and validation (the only place that sees TOML), outputs;
//! - [`scene`]: scene drivers (equilibrium, shear, saos, form, channel, ...);
//! - [`parallel`]: MPI roles and transport;
//! - [`units`]: the physical units of the model units (`[units]`), as plain conversions.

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
pub mod scene;
pub mod sdpd;
pub mod state;
pub mod units;

pub use error::{Error, Result};
