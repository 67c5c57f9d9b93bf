//! SDPD engine shared by both scales: kernels, neighbour search, pair forces (each family in
//! its own file, fused in one loop), the integrator and the time-step limits.

pub mod bonds;
pub mod density;
pub mod eos;
pub mod fluid;
pub mod forces;
pub mod gauss;
pub mod kernel;
pub mod neighbor;
pub mod noise;
pub mod particles;
pub mod system;
pub mod timestep;
pub mod viscous;
