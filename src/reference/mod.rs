//! Analytic reference solutions the validations compare against: closed forms that depend
//! on nothing in the crate, so a scene or a test can use them without reaching the physics.
//!
//! - [`newtonian`]: start-up Couette and Poiseuille channel flow of a Newtonian fluid
//!   (Fourier series), the reference of the `channel` validation;
//! - [`waters_king`]: start-up Poiseuille flow of an Oldroyd-B fluid (Waters & King), the
//!   reference of the coupled channel.

pub mod newtonian;
pub mod waters_king;
