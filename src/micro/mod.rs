//! Microscale: the deforming periodic cell and the Irving–Kirkwood stress.

pub mod cell;
pub mod stress;
