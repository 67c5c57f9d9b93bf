//! Turn a validated case into a ready periodic SDPD system: lattice, fluid, random stream,
//! velocities, the time step (checked against the stability limits) and the imposed flow.

use crate::geometry::{Cell, Matrix, Vector};
use crate::io::case::{BoxOrientation, ModelKind};
use crate::io::Case;
use crate::sdpd::bonds::Morse;
use crate::sdpd::eos::Tait;
use crate::sdpd::fluid::Fluid;
use crate::sdpd::gauss::Ziggurat;
use crate::sdpd::kernel::AnyKernel;
use crate::sdpd::noise;
use crate::sdpd::particles::{lattice, Particles};
use crate::sdpd::system::System;
use crate::sdpd::timestep::{limit_keys, Limits, StepOrigin};
use crate::{Error, Result};

/// A piecewise-constant velocity gradient: (start time, L) in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule<const D: usize> {
    pieces: Vec<(f64, Matrix<D>)>,
}

impl<const D: usize> Schedule<D> {
    /// The flow a case asks for (zero for scenes without flow).
    pub fn from_case(case: &Case) -> Self {
        let f = &case.flow;
        let to_matrix = |g: &Vec<Vec<f64>>| Matrix::<D>::from_fn(|r, c| g[r][c]);
        let mut pieces = Vec::new();
        if case.scene == crate::io::case::SceneKind::Shear {
            if let Some(rate) = f.shear_rate {
                let mut l = Matrix::<D>::zeros();
                l[(0, 1)] = rate;
                pieces.push((0.0, l));
            } else if let Some(g) = &f.gradient {
                pieces.push((0.0, to_matrix(g)));
            } else {
                let mut t = 0.0;
                for s in &f.segments {
                    pieces.push((t, to_matrix(&s.gradient)));
                    t += s.duration;
                }
            }
        }
        if pieces.is_empty() {
            pieces.push((0.0, Matrix::<D>::zeros()));
        }
        Schedule { pieces }
    }

    /// The gradient in force at time `t`.
    pub fn at(&self, t: f64) -> Matrix<D> {
        self.pieces
            .iter()
            .rev()
            .find(|(t0, _)| *t0 <= t + 1e-12)
            .map_or(self.pieces[0].1, |p| p.1)
    }

    /// Largest Frobenius norm |L| over the schedule [1/time].
    pub fn max_norm(&self) -> f64 {
        self.pieces
            .iter()
            .map(|(_, l)| l.norm())
            .fold(0.0, f64::max)
    }

    /// Largest |L| entry over the schedule [1/time].
    pub fn max_rate(&self) -> f64 {
        self.pieces
            .iter()
            .map(|(_, l)| l.abs().max())
            .fold(0.0, f64::max)
    }
}

/// The Morse bonds a network case will add to the box (they bound the time step).
pub fn network_bonds(case: &Case) -> Option<Morse> {
    let net = case.micro.as_ref()?.network.as_ref()?;
    (case.micro.as_ref()?.model == ModelKind::Network).then_some(Morse {
        k_s: net.k_s,
        r0: net.r0,
        r_break: net.r_c * net.r0,
    })
}

/// The rotation that puts the box's lattice in `orientation` (identity for `aligned`).
pub fn orientation<const D: usize>(orientation: BoxOrientation) -> Matrix<D> {
    match orientation {
        BoxOrientation::Aligned => Matrix::<D>::identity(),
        BoxOrientation::KraynikReinelt => {
            // tan(theta) = 1/phi: the eigenvectors of the cat map [[2, 1], [1, 1]], whose
            // eigenvalue phi^2 is the stretch of one period.
            let theta = (2.0 / (1.0 + 5f64.sqrt())).atan();
            let (s, c) = theta.sin_cos();
            let mut turn = Matrix::<D>::identity();
            turn[(0, 0)] = c;
            turn[(0, 1)] = -s;
            turn[(1, 0)] = s;
            turn[(1, 1)] = c;
            turn
        }
    }
}

/// A system ready to run and the quantities derived on the way.
pub struct Setup<const D: usize> {
    /// The system, forces evaluated, velocities drawn.
    pub system: System<D>,
    /// Steps to run.
    pub steps: u64,
    /// Stability limits of the initial state.
    pub limits: Limits,
    /// How dt was chosen, for the log.
    pub dt_origin: String,
    /// Imposed flow.
    pub schedule: Schedule<D>,
}

/// Build replica `replica` of the case's periodic box. Every replica has the same dt (the
/// limits are taken from the lattice at rest) and its own random stream.
pub fn build<const D: usize>(case: &Case, replica: u64) -> Result<Setup<D>> {
    let cells: [usize; D] = std::array::from_fn(|k| case.box_.cells[k]);
    let spacing = case.box_.spacing;
    let sd = &case.sdpd;
    let density = spacing.powi(-(D as i32));
    let rho0 = sd.rho0.unwrap_or(sd.mass * density);
    let kernel = AnyKernel::new(sd.kernel, D, sd.h);
    let eos = Tait {
        c: sd.c,
        rho0,
        p_background: sd.p_background,
    };
    let fluid = Fluid::new(D, kernel, eos, sd.eta, sd.zeta, sd.kbt);
    let turn = orientation::<D>(case.box_.orientation);
    let cell = Cell::from_matrix(
        turn * Matrix::<D>::from_diagonal(&Vector::<D>::from_fn(|k, _| cells[k] as f64 * spacing)),
    );
    let sites = lattice::<D>(&cells, spacing).into_iter().map(|r| turn * r);
    let particles = Particles::new(sites.collect(), sd.mass);
    let rng = noise::stream(case.seed, replica);

    let mut system = System::new(particles, cell, fluid, rng, 1.0)?;
    let mut limits = system.limits()?;
    // The imposed flow moves neighbours apart at up to |L| h: sound must outrun that too.
    let schedule = Schedule::from_case(case);
    limits.cfl = crate::sdpd::timestep::CFL_FACTOR * sd.h / (sd.c + schedule.max_norm() * sd.h);
    if let Some(morse) = network_bonds(case) {
        limits.bond = morse.dt_limit(sd.mass);
    }
    let (limit, which) = limits.min();
    let t = &case.time;
    let (dt, dt_origin) = match t.dt {
        Some(dt) if dt > limit && !t.allow_dt_above_limit => {
            return Err(Error::case(
                "time.dt",
                format!(
                "dt = {dt} is above the {which} stability limit {limit:.4e} (limits: {limits}); \
                     lower it, remove it to let the code choose, or set \
                     time.allow_dt_above_limit = true"
            ),
            ))
        }
        Some(dt) if dt > limit => (
            dt,
            format!("given, ABOVE the {which} limit {limit:.4e} (allowed by the case)"),
        ),
        Some(dt) => (
            dt,
            format!("given ({:.1}% of the {which} limit)", 100.0 * dt / limit),
        ),
        None => (
            t.dt_factor * limit,
            format!("{} x the {which} limit", t.dt_factor),
        ),
    };
    let (key, from) = match t.dt {
        Some(_) => ("time.dt".to_string(), "time.dt".to_string()),
        None => (
            first_key(limit_keys(which)),
            format!(
                "time.dt_factor x the {which} limit, set by {}",
                limit_keys(which)
            ),
        ),
    };
    let origin = StepOrigin { dt, key, from };
    origin.check()?;
    system.set_dt(dt);
    system.strict_dt = !t.allow_dt_above_limit;
    // Scenes without a run length in [time] (saos, form) take theirs elsewhere.
    let steps = match (t.steps, t.t_end) {
        (Some(n), _) => n,
        (None, Some(t_end)) => origin.steps(t_end, "time.t_end")?,
        (None, None) => 0,
    };
    check_box_steps(case, &origin)?;
    system.set_gradient(schedule.at(0.0));

    // Maxwell–Boltzmann peculiar velocities with zero total momentum.
    if sd.kbt > 0.0 {
        let p = &mut system.particles;
        for (u, m) in p.vel.iter_mut().zip(&p.mass) {
            let s = (sd.kbt / m).sqrt();
            *u = Vector::<D>::from_fn(|_, _| s * Ziggurat::get().sample(&mut system.rng));
        }
        let total_mass: f64 = p.mass.iter().sum();
        let drift = p.momentum() / total_mass;
        for u in p.vel.iter_mut() {
            *u -= drift;
        }
    }
    system.compute_forces(true, true)?;
    Ok(Setup {
        system,
        steps,
        limits,
        dt_origin,
        schedule,
    })
}

/// The first of a comma-separated list of keys.
pub fn first_key(keys: &str) -> String {
    keys.split(',').next().unwrap_or(keys).trim().to_string()
}

/// Refuse a box whose run, in the scenes that take the run length from elsewhere than
/// [time], would take more than [`crate::sdpd::timestep::MAX_STEPS`] steps at `origin`'s
/// dt: the formation of a network (scene `form`, and `saos`, `calibrate` unless loaded),
/// and the oscillation of a network box (`saos`, `calibrate`: every span at least one
/// step).
fn check_box_steps(case: &Case, origin: &StepOrigin) -> Result<()> {
    use crate::io::case::SceneKind;
    let net = case.micro.as_ref().and_then(|m| m.network.as_ref());
    let Some(net) = net.filter(|_| network_bonds(case).is_some()) else {
        return Ok(());
    };
    let formation = net.equilibration_time + net.formation_time;
    let forms = case.scene == SceneKind::Form || net.load.is_none();
    let form_steps = if forms {
        origin.count(
            (net.equilibration_time / origin.dt).ceil() + (net.formation_time / origin.dt).ceil(),
            &format!(
                "the network formation (micro.network.equilibration_time + formation_time = \
                 {formation})"
            ),
        )?
    } else {
        0
    };
    let Some(s) = case.saos.as_ref() else {
        return Ok(());
    };
    origin.count(
        form_steps as f64 + s.box_steps(origin.dt)?,
        "the oscillation (saos.omegas or omega_min, n_omega, saos.cycles, \
         saos.transient_cycles, saos.spans_per_cycle, saos.amplitudes) after the formation",
    )?;
    Ok(())
}

/// The time step of a macroscale (scenes `tensile`, `channel`): `safety` x its binding
/// `limit` called `which` (a name of the continuum's limits), with the keys that set it.
pub fn macro_step_origin(case: &Case, safety: f64, limit: f64, which: &str) -> StepOrigin {
    let m = case.macro_.as_ref();
    let medium = |leaf: &str, given: bool| match given {
        true => format!("macro.{leaf}"),
        false => format!("sdpd.{leaf}"),
    };
    let c = medium("c", m.is_some_and(|m| m.c.is_some()));
    let eta = medium("eta", m.is_some_and(|m| m.eta.is_some()));
    let keys = match which {
        "viscous" => format!(
            "{eta}, {}",
            medium("zeta", m.is_some_and(|m| m.zeta.is_some()))
        ),
        "force" => format!("{c}, {eta}"),
        "polymer stress" => "coupling.alpha, coupling.beta".to_string(),
        _ => c,
    };
    StepOrigin {
        dt: safety * limit,
        key: first_key(&keys),
        from: format!("{safety} x the {which} limit {limit:.4e}, set by {keys}"),
    }
}
