//! Scene `channel`: start-up Couette (top wall at `wall_speed`) and/or start-up Poiseuille
//! (`body_force`) of the macroscale SDPD between two walls, periodic along x. Writes
//! `profile.csv` (`time,y,vx` plus the analytic series `vx_exact`) and reports the largest
//! deviation from the series per sample time, relative to the largest velocity.

use super::coupled;
use crate::continuum::channel::{
    build, fluid_count, profile, run as run_channel, ChannelParams, Profile,
};
use crate::continuum::system::ContinuumSystem;
use crate::coupling::driver::{drive, Driven, Pace};
use crate::coupling::source::{CoupledPolymer, MacroRun, PolymerSource};
use crate::io::case::{ModelKind, SpringKind};
use crate::io::output::Csv;
use crate::io::Case;
use crate::parallel::World;
use crate::reference::newtonian::{couette_startup, poiseuille_startup};
use crate::reference::waters_king::{oldroyd_b_poiseuille_startup, OldroydBPoiseuille};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the run reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ChannelResult {
    /// Sample times.
    pub times: Vec<f64>,
    /// max |vx - vx_exact| / max |vx_exact| per sample time.
    pub max_relative_error: Vec<f64>,
    /// Force of the fluid on the bottom and top walls at the end (per unit depth in 2D).
    pub wall_force: [Vec<f64>; 2],
    /// Steps taken.
    pub steps: u64,
    /// Costs of the coupling on rank 0 (coupled runs).
    pub coupling: Option<MacroRun>,
    /// The noise of the coupled stress (coupled runs, see
    /// [`crate::coupling::source::NoiseTally::summary`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupling_noise: Option<serde_json::Value>,
}

/// Run the channel decomposed over all ranks (slabs across the gap; the profiles are the same
/// bits on any number of ranks); rank 0 writes `profile.csv` and gets the final figures.
pub fn run(case: &Case, world: &World, out: &Path) -> Result<Option<serde_json::Value>> {
    let res = one(case, out, world)?;
    Ok((world.rank() == 0).then(|| serde_json::json!(res)))
}

fn one(case: &Case, out: &Path, world: &World) -> Result<ChannelResult> {
    let c = case
        .channel
        .as_ref()
        .ok_or_else(|| Error::case("channel", "scene `channel` needs [channel]"))?;
    let p = params(case, c);
    // The reference: for a coupled Oldroyd-B fluid (micro model `oldroyd_b`, or Hookean
    // dumbbells, whose average is Oldroyd-B) driven by the body force, the Waters–King
    // series; otherwise the Newtonian start-up series with the zero-shear viscosity (exact
    // for a Newtonian macroscale, the steady limit of a coupled one).
    let eta_p = if case.is_coupled() {
        case.macro_polymer_viscosity().unwrap_or_else(|| {
            log::warn!(
                "channel: the micro model's polymer viscosity is unknown (coupling.eta_p_micro), \
                 so vx_exact is the Newtonian series of the macroscale solvent alone"
            );
            0.0
        })
    } else {
        0.0
    };
    let nu = (p.eta + eta_p) / p.rho0;
    let oldroyd_b = oldroyd_b_reference(case, &p, eta_p);
    let exact = |y: f64, t: f64| match &oldroyd_b {
        Some(wk) => oldroyd_b_poiseuille_startup(y, t, wk),
        None => {
            couette_startup(y, t, p.height, p.wall_speed, nu)
                + poiseuille_startup(y, t, p.height, p.body, nu)
        }
    };
    let ran = match (case.dim, case.is_coupled()) {
        (2, false) => Some(run_in::<2>(&p, world)?),
        (_, false) => Some(run_in::<3>(&p, world)?),
        (2, true) => run_coupled::<2>(case, &p, world, out)?,
        (_, true) => run_coupled::<3>(case, &p, world, out)?,
    };
    // Worker-only ranks of a coupled run have no macroscale.
    let Some(ran) = ran else {
        return Ok(ChannelResult {
            times: c.times.clone(),
            max_relative_error: Vec::new(),
            wall_force: [Vec::new(), Vec::new()],
            steps: 0,
            coupling: None,
            coupling_noise: None,
        });
    };
    let mut csv = if world.rank() == 0 {
        Some(Csv::create(
            &out.join("profile.csv"),
            &["time", "y", "vx", "vx_exact"],
        )?)
    } else {
        None
    };
    let mut errors = Vec::new();
    for prof in &ran.profiles {
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for (&y, &v) in prof.y.iter().zip(&prof.vx) {
            let e = exact(y, prof.time);
            if let Some(csv) = csv.as_mut() {
                csv.row(&[prof.time, y, v, e])?;
            }
            worst = worst.max((v - e).abs());
            scale = scale.max(e.abs());
        }
        errors.push(if scale > 0.0 { worst / scale } else { f64::NAN });
        log::info!(
            "t = {}: max |vx - series| = {:.3}% of max |vx|",
            prof.time,
            100.0 * errors.last().copied().unwrap_or(f64::NAN)
        );
    }
    if let Some(mut csv) = csv {
        csv.flush()?;
    }
    Ok(ChannelResult {
        times: c.times.clone(),
        max_relative_error: errors,
        wall_force: ran.wall_force,
        steps: ran.steps,
        coupling: ran.coupling,
        coupling_noise: ran.coupling_noise,
    })
}

/// What a channel run gives a macro rank.
struct Ran {
    profiles: Vec<Profile>,
    /// Force of the fluid on the bottom and top walls at the end.
    wall_force: [Vec<f64>; 2],
    steps: u64,
    coupling: Option<MacroRun>,
    coupling_noise: Option<serde_json::Value>,
}

/// The components of the forces on the two walls.
fn wall_forces<const D: usize>(f: &[crate::geometry::Vector<D>]) -> [Vec<f64>; 2] {
    [0, 1].map(|k| f[k].iter().copied().collect())
}

/// The channel run in D dimensions.
fn run_in<const D: usize>(p: &ChannelParams, world: &World) -> Result<Ran> {
    let r = run_channel::<D>(p, world.macro_comm())?;
    Ok(Ran {
        wall_force: wall_forces(&r.wall_force),
        profiles: r.profiles,
        steps: r.steps,
        coupling: None,
        coupling_noise: None,
    })
}

/// The channel as the driver runs it: a profile at every sample time.
struct Profiles<'a, const D: usize> {
    sys: &'a mut ContinuumSystem<D>,
    height: f64,
    ny: usize,
    taken: Vec<Profile>,
}

impl<const D: usize> Driven<D> for Profiles<'_, D> {
    fn system(&mut self) -> &mut ContinuumSystem<D> {
        self.sys
    }

    fn stepped(&mut self, _dt: f64, _source: &mut dyn PolymerSource<D>) -> Result<()> {
        Ok(())
    }

    fn reached(&mut self, _k: usize, _source: &mut dyn PolymerSource<D>) -> Result<()> {
        self.taken.push(profile(self.sys, self.height, self.ny));
        Ok(())
    }

    fn progress(&self) -> String {
        "coupled channel".into()
    }
}

/// The coupled channel: macro ranks run the macroscale and their share of the micro
/// simulations, the other ranks only micro simulations (`None` there).
fn run_coupled<const D: usize>(
    case: &Case,
    p: &ChannelParams,
    world: &World,
    out: &Path,
) -> Result<Option<Ran>> {
    coupled::check_coupling_interval(case, p.h_factor * p.height / p.ny as f64, p.rho0)?;
    let n_polymer = fluid_count::<D>(p) as u64;
    let roles = coupled::roles(case, world, n_polymer as usize)?;
    let uniform = super::regions::Assignment::uniform();
    let mut coupler =
        coupled::coupler::<D>(case, world, roles.transport, n_polymer, out, None, &uniform)?;
    let Some(comm) = roles.macro_comm else {
        coupler.serve_until_stop(&mut |_, _| {
            Err(crate::Error::Parallel(
                "scene `channel` writes no checkpoints".into(),
            ))
        })?;
        return Ok(None);
    };
    let mut s = match build::<D>(p, comm) {
        Ok(s) => s,
        Err(e) => {
            coupler.finish(Err(&e));
            return Err(e);
        }
    };
    // The semi-implicit scheme's element, driven by the current gradient at every step.
    s.implicit_polymer = case.implicit_polymer();
    let mut source = CoupledPolymer::new(&mut coupler);
    let mut profiles = Profiles {
        sys: &mut s,
        height: p.height,
        ny: p.ny,
        taken: Vec::new(),
    };
    let pace = Pace {
        safety: p.safety,
        progress_seconds: case.output.progress_seconds,
        fresh: true,
    };
    let steps = drive(&mut profiles, &mut source, &p.times, pace);
    let costs = source.costs();
    let noise = source.noise_summary();
    // The workers are released at the end, also after a failure.
    coupler.finish(steps.as_ref().map(|_| ()));
    let run = MacroRun {
        steps: steps?,
        ..costs
    };
    log::info!(
        "coupled channel: {} macro steps, {} coupling intervals; rank 0 wall time: macro {:.2} \
         s, micro {:.2} s, communication + waiting {:.2} s; {:.0} gradient bytes sent per \
         interval",
        run.steps,
        run.intervals,
        run.macro_seconds,
        run.micro_seconds,
        run.wait_seconds,
        run.bytes_per_interval
    );
    Ok(Some(Ran {
        profiles: profiles.taken,
        wall_force: wall_forces(&s.wall_force),
        steps: run.steps,
        coupling: Some(run),
        coupling_noise: Some(noise),
    }))
}

/// The Waters–King problem of a coupled Oldroyd-B channel (micro model `oldroyd_b` or
/// Hookean dumbbells, body force only), with the macro polymer viscosity `eta_p` and the
/// micro relaxation time (the coupling keeps it: L' = L/tau_m, pi = alpha tau_m pi').
fn oldroyd_b_reference(case: &Case, p: &ChannelParams, eta_p: f64) -> Option<OldroydBPoiseuille> {
    let micro = case.micro.as_ref().filter(|_| case.is_coupled())?;
    let oldroyd_b = match micro.model {
        ModelKind::OldroydB => true,
        ModelKind::Dumbbell => micro.dumbbell.as_ref()?.spring == SpringKind::Hookean,
        _ => false,
    };
    let (_, lambda) = case.micro_parameters().filter(|_| oldroyd_b)?;
    (p.wall_speed == 0.0).then_some(OldroydBPoiseuille {
        height: p.height,
        g: p.body,
        rho: p.rho0,
        eta_s: p.eta,
        eta_p,
        lambda,
    })
}

/// `--check` lines of the channel: particles, resolution, step limits; with the coupling's
/// lines when it is coupled.
pub fn plan_lines(case: &Case) -> Result<Vec<(String, String)>> {
    match case.dim {
        2 => plan_in::<2>(case),
        _ => plan_in::<3>(case),
    }
}

fn plan_in<const D: usize>(case: &Case) -> Result<Vec<(String, String)>> {
    let c = case
        .channel
        .as_ref()
        .ok_or_else(|| Error::case("channel", "scene `channel` needs [channel]"))?;
    let p = params(case, c);
    let s = build::<D>(&p, crate::continuum::comm::Comm::single())?;
    let n_fluid = fluid_count::<D>(&p);
    let (dt, which) = s.limits().min();
    let origin = super::setup::macro_step_origin(case, p.safety, dt, which);
    origin.check()?;
    let t_end = p.times.iter().cloned().fold(0.0, f64::max);
    origin.steps(t_end, "channel.times")?;
    let h = p.h_factor * p.height / p.ny as f64;
    let mut lines = vec![
        ("scene".into(), "channel".into()),
        ("dimension".into(), D.to_string()),
        (
            "particles (fluid, wall)".into(),
            format!("{n_fluid}, {}", s.n_global() - n_fluid),
        ),
        ("kernel support h".into(), format!("{h}")),
        ("binding limit".into(), format!("{which} {dt:.4e}")),
    ];
    if case.is_coupled() {
        let eta0 = p.eta + case.macro_polymer_viscosity().unwrap_or(0.0);
        let rate =
            (p.wall_speed / p.height).abs() + p.rho0 * p.body.abs() * p.height / (2.0 * eta0);
        let uniform = super::regions::Assignment::uniform();
        lines.extend(coupled::plan_lines::<D>(
            case, h, p.rho0, rate, n_fluid, &uniform,
        )?);
    }
    Ok(lines)
}

/// Fluid and wall particles of the case's channel in `dim` dimensions, its kernel support h
/// and lattice spacing dx (nothing built: the memory estimate).
pub fn counts(case: &Case, dim: usize) -> Result<(usize, usize, f64, f64)> {
    let c = case
        .channel
        .as_ref()
        .ok_or_else(|| Error::case("channel", "scene `channel` needs [channel]"))?;
    let p = params(case, c);
    let n_fluid = match dim {
        2 => fluid_count::<2>(&p),
        _ => fluid_count::<3>(&p),
    };
    let dx = p.height / p.ny.max(1) as f64;
    let layers = p.h_factor.ceil() as usize;
    let n_wall = n_fluid / p.ny.max(1) * layers * 2;
    Ok((n_fluid, n_wall, p.h_factor * dx, dx))
}

/// The channel parameters of a case.
fn params(case: &Case, c: &crate::io::case::ChannelSpec) -> ChannelParams {
    let sd = case.macro_medium();
    ChannelParams {
        height: c.height,
        ny: c.ny,
        eta: sd.eta,
        zeta: sd.zeta,
        rho0: sd.rho0,
        c: sd.c,
        p_background: sd.p_background,
        kernel: sd.kernel,
        wall_speed: c.wall_speed,
        body: c.body_force,
        times: c.times.clone(),
        ..ChannelParams::default()
    }
}
