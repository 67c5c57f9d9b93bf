//! Microscale: the [`model::MicroModel`] seam and its models, the deforming periodic cell
//! and the Irving–Kirkwood stress.

pub mod cell;
pub mod dumbbell;
pub mod model;
pub mod none;
pub mod oldroyd_b;
pub mod saos;
pub mod stress;
