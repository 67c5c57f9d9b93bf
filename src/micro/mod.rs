//! Microscale: the [`model::MicroModel`] seam and its models, the deforming periodic cell
//! and the Irving–Kirkwood stress.

pub mod cell;
pub mod model;
pub mod network;
pub mod registry;
pub mod stress;
