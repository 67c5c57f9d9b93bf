//! The `channel` validation scene (2D or 3D): start-up Couette (top wall moving at U) and
//! start-up Poiseuille (body acceleration g along x) between walls at y = 0 and y = H,
//! periodic along x (and z in 3D), run with [`ContinuumSystem`] and sampled as
//! layer-averaged velocity profiles.
//!
//! Fluid particles sit on a square (cubic) lattice of spacing dx = H/ny at y = (k + 1/2) dx,
//! k = 0..ny, so the wall surfaces lie half a spacing beyond the outer fluid layers; each
//! wall is ceil(h/dx) lattice layers thick (at least a kernel radius) and continues the
//! lattice. Wiring to cases/TOML lives elsewhere: this takes a plain parameter struct.

use super::comm::Comm;
use super::system::{ContinuumSystem, Material, Particles, Setup, Wall};
use crate::geometry::Vector;
use crate::sdpd::eos::Tait;
use crate::sdpd::kernel::AnyKernel;
use crate::sdpd::kernel::KernelKind;
use crate::{Error, Result};

/// Parameters of a channel run.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelParams {
    /// Gap H between the wall surfaces [length].
    pub height: f64,
    /// Fluid layers across the gap.
    pub ny: usize,
    /// Lattice columns along the periodic x (and z) axis; 0 picks ceil(2h/dx) + 4.
    pub nx: usize,
    /// Shear viscosity eta [viscosity].
    pub eta: f64,
    /// Bulk viscosity zeta [viscosity].
    pub zeta: f64,
    /// Reference mass density rho0 [mass/length^2].
    pub rho0: f64,
    /// Artificial sound speed c [length/time].
    pub c: f64,
    /// Background pressure of the Tait equation [pressure].
    pub p_background: f64,
    /// Kernel kind.
    pub kernel: KernelKind,
    /// Kernel support h in lattice spacings (h = h_factor dx; 3 is usual).
    pub h_factor: f64,
    /// Speed U of the top wall along x (Couette) [length/time].
    pub wall_speed: f64,
    /// Body acceleration g along x (Poiseuille) [length/time^2].
    pub body: f64,
    /// Sample times, increasing [time].
    pub times: Vec<f64>,
    /// Fraction of the smallest time-step limit used as the step.
    pub safety: f64,
    /// Cap of Morris' extrapolation factor 1 + d_B/d_A. The default 4 is never reached by a
    /// lattice pair with h = 3 dx (the largest is 1 + 1.5/0.5), so it only guards d_A -> 0;
    /// Morris' 1.5 makes the walls slip (measured: 10% of u_max at ny = 10 in steady
    /// Poiseuille, 5% at ny = 20).
    pub beta_max: f64,
}

impl Default for ChannelParams {
    fn default() -> Self {
        ChannelParams {
            height: 1.0,
            ny: 10,
            nx: 0,
            eta: 1.0,
            zeta: 0.0,
            rho0: 1.0,
            c: 1.0,
            p_background: 0.0,
            kernel: KernelKind::WendlandC2,
            h_factor: 3.0,
            wall_speed: 0.0,
            body: 0.0,
            times: vec![],
            safety: 0.9,
            beta_max: 4.0,
        }
    }
}

/// A layer-averaged velocity profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Sample time [time].
    pub time: f64,
    /// Mean y of each fluid layer, bottom to top [length].
    pub y: Vec<f64>,
    /// Mean x velocity of each layer [length/time].
    pub vx: Vec<f64>,
}

/// Result of a channel run.
#[derive(Debug, Clone)]
pub struct ChannelRun<const D: usize> {
    /// One profile per requested time.
    pub profiles: Vec<Profile>,
    /// Force of the fluid on the bottom and top walls at the end [force (per unit depth in
    /// 2D)].
    pub wall_force: [Vector<D>; 2],
    /// Steps taken.
    pub steps: u64,
    /// Periodic length Lx [length].
    pub length: f64,
}

/// Lattice columns along x (and z).
fn columns(p: &ChannelParams) -> usize {
    if p.nx == 0 {
        (2.0 * p.h_factor - 1e-9).ceil() as usize + 4
    } else {
        p.nx
    }
}

/// Number of fluid particles of the channel in D dimensions (their global ids are
/// 0..count).
pub fn fluid_count<const D: usize>(p: &ChannelParams) -> usize {
    columns(p).pow(D as u32 - 1) * p.ny
}

/// Build the channel in D = 2 or 3 (bottom wall = wall 0 at rest, top wall = wall 1 at
/// `wall_speed`), distributed over the macro ranks of `comm`.
pub fn build<const D: usize>(p: &ChannelParams, comm: Comm) -> Result<ContinuumSystem<D>> {
    let valid = p.ny > 0 && p.height > 0.0 && p.h_factor > 1.0;
    if !valid {
        return Err(Error::case(
            "channel",
            "needs ny >= 1, height > 0 and h_factor > 1",
        ));
    }
    let dx = p.height / p.ny as f64;
    let h = p.h_factor * dx;
    let nx = columns(p);
    let nw = (h / dx).ceil() as usize;
    let m = p.rho0 * dx.powi(D as i32);
    let mut particles = Particles::default();
    // Columns: x (and z in 3D) lattice positions.
    let columns = nx.pow(D as u32 - 1);
    for col in 0..columns {
        let mut x = Vector::<D>::zeros();
        x[0] = ((col % nx) as f64 + 0.5) * dx;
        if D == 3 {
            x[2] = ((col / nx) as f64 + 0.5) * dx;
        }
        for k in 0..p.ny {
            x[1] = (k as f64 + 0.5) * dx;
            particles.fluid.push((x, Vector::<D>::zeros(), m));
        }
        particles.push_wall_layers(x, nw, dx, p.height, m);
    }
    let axis = |k: usize, v: f64| {
        let mut e = Vector::<D>::zeros();
        e[k] = v;
        e
    };
    let wall_defs = vec![
        Wall {
            velocity: Vector::<D>::zeros(),
            normal: axis(1, 1.0),
            surface: 0.0,
        },
        Wall {
            velocity: axis(0, p.wall_speed),
            normal: axis(1, -1.0),
            surface: -p.height,
        },
    ];
    let material = Material {
        eos: Tait {
            c: p.c,
            rho0: p.rho0,
            p_background: p.p_background,
        },
        eta: p.eta,
        zeta: p.zeta,
    };
    let setup = Setup {
        walls: wall_defs,
        material,
        kernel: AnyKernel::new(p.kernel, D, h),
        periodic: std::array::from_fn(|k| (k != 1).then_some(nx as f64 * dx)),
        d0: dx.powi(-(D as i32)),
        body: axis(0, p.body),
    };
    let mut s = ContinuumSystem::new(particles, setup, comm)?;
    s.beta_max = p.beta_max;
    s.evaluate()?;
    Ok(s)
}

/// Layer-averaged profile of the fluid on all ranks: layer k collects the fluid particles
/// with floor(y/dx) = k (clamped to the gap), summed in global-id order.
pub fn profile<const D: usize>(s: &ContinuumSystem<D>, height: f64, ny: usize) -> Profile {
    let dx = height / ny as f64;
    let mut sum_y = vec![0.0; ny];
    let mut sum_v = vec![0.0; ny];
    let mut count = vec![0usize; ny];
    for r in s.gather().iter().filter(|r| r.wall.is_none()) {
        let k = ((r.pos[1] / dx).floor().max(0.0) as usize).min(ny - 1);
        sum_y[k] += r.pos[1];
        sum_v[k] += r.vel[0];
        count[k] += 1;
    }
    let mut y = Vec::new();
    let mut vx = Vec::new();
    for k in 0..ny {
        if count[k] > 0 {
            y.push(sum_y[k] / count[k] as f64);
            vx.push(sum_v[k] / count[k] as f64);
        }
    }
    Profile {
        time: s.time,
        y,
        vx,
    }
}

/// Build and run the channel on the macro ranks of `comm`, sampling the profile at each
/// requested time (steps end exactly on the sample times; the step is `safety` times the
/// smallest limit).
pub fn run<const D: usize>(p: &ChannelParams, comm: Comm) -> Result<ChannelRun<D>> {
    let mut s = build::<D>(p, comm)?;
    let mut profiles = Vec::new();
    let mut steps = 0u64;
    for &t in &p.times {
        if t < s.time {
            return Err(Error::case("channel.times", "sample times must increase"));
        }
        steps += s.advance_to(t, p.safety)?;
        profiles.push(profile(&s, p.height, p.ny));
    }
    Ok(ChannelRun {
        profiles,
        wall_force: [s.wall_force[0], s.wall_force[1]],
        steps,
        length: s.periodic()[0].unwrap_or(f64::NAN),
    })
}
