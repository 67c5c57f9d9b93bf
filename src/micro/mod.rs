//! Microscale: the [`model::MicroModel`] seam and its models (one file each, registered in
//! `crate::scene::registry`), the deforming periodic cell, the Irving–Kirkwood stress and the SAOS
//! analysis.

pub mod adaptive;
pub mod cell;
pub mod dumbbell;
pub mod maxwell;
pub mod model;
pub mod network;
pub mod none;
pub mod oldroyd_b;
pub mod saos;
pub mod stress;
