//! The deforming periodic cell, defined in [`crate::geometry`] (below the SDPD engine, which
//! uses it at both scales) and re-exported here.

pub use crate::geometry::{expm, Cell, Matrix, Vector};
