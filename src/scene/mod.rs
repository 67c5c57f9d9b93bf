//! Scene drivers.
