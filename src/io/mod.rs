//! The input/output layer: case files (TOML -> typed structs), the key reference, outputs.

pub mod case;

pub use case::Case;
