//! SDPD engine shared by both scales: kernels, neighbour search, pair forces (each family in
//! its own file), the integrator and the time-step limits.

pub mod kernel;
pub mod neighbor;
pub mod particles;
