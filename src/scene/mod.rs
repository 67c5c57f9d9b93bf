//! Scene drivers: what a case asks the program to do. A scene is a file here plus one line
//! in [`run`]'s dispatch.

pub mod calibrate;
pub mod channel;
pub mod checkpoints;
pub mod cost;
pub mod coupled;
pub mod film;
pub mod form;
pub mod memory;
pub mod model_shear;
pub mod periodic;
pub mod regions;
pub mod registry;
pub mod saos;
pub mod setup;
pub mod tensile;

use crate::io::case::SceneKind;
use crate::io::lock::OutLock;
use crate::io::output::{prepare_dir, write_json};
use crate::io::Case;
use crate::micro::stress::batch_mean_stderr;
use crate::parallel::World;
use crate::sdpd::kernel::Kernel;
use crate::{Error, Result};
use memory::Machine;
use periodic::ReplicaResult;
use serde_json::json;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;

/// Derived quantities of a case, printed by `--check` and logged at start-up.
#[derive(Debug, Clone)]
pub struct Plan {
    /// One line per derived quantity, already formatted (name, value).
    pub lines: Vec<(String, String)>,
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, v) in &self.lines {
            writeln!(f, "{k:<32} {v}")?;
        }
        Ok(())
    }
}

/// Where and how a run writes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory (created if missing).
    pub out_dir: PathBuf,
    /// The resolved case (after `--set` overrides) as TOML, copied into the output directory.
    pub resolved_case_toml: String,
    /// Continue from this checkpoint (a file, or `latest` in `<out_dir>/checkpoints`).
    pub restart: Option<String>,
    /// Restart even when the case's physics differs from the checkpoint's.
    pub force: bool,
}

/// Validate the physics of a case (time-step limits included, and the saved networks it
/// loads) and compute its derived quantities without running. Its memory on `machine` is
/// estimated first, from the keys alone, and a case that cannot fit is refused before
/// anything is built.
pub fn plan(case: &Case, machine: &Machine) -> Result<Plan> {
    let memory = memory::estimate(case, machine.ranks)?;
    memory::check(&memory, machine)?;
    crate::scene::registry::check_saved_networks(case)?;
    let mut plan = match case.dim {
        2 => plan_dim::<2>(case),
        3 => plan_dim::<3>(case),
        d => Err(Error::case(
            "dim",
            format!("{d} is not supported; allowed: 2, 3"),
        )),
    }?;
    plan.lines.extend(memory::plan_lines(&memory, machine));
    plan.lines.push(cost::plan_line(case.dim));
    Ok(plan)
}

fn plan_dim<const D: usize>(case: &Case) -> Result<Plan> {
    if case.scene == SceneKind::Tensile {
        return Ok(Plan {
            lines: tensile::plan_lines(case)?,
        });
    }
    if case.scene == SceneKind::Channel {
        return Ok(Plan {
            lines: channel::plan_lines(case)?,
        });
    }
    if case.scene == SceneKind::Calibrate {
        return Ok(Plan {
            lines: calibrate::plan_lines(case)?,
        });
    }
    let s = setup::build::<D>(case, 0)?;
    let sys = &s.system;
    let n = sys.particles.len();
    let pairs = sys.pairs.len();
    let widths = sys.cell.widths();
    let (limit, which) = s.limits.min();
    let mut lines = vec![
        ("scene".into(), format!("{:?}", case.scene).to_lowercase()),
        ("dimension".into(), D.to_string()),
        ("particles per replica".into(), n.to_string()),
        ("replicas".into(), case.run.replicas.to_string()),
        (
            "total particles".into(),
            (n * case.run.replicas).to_string(),
        ),
        ("box widths".into(), format!("{:?}", widths.as_slice())),
        (
            "kernel, support h".into(),
            format!("{:?}, {}", case.sdpd.kernel, sys.fluid.kernel.support()),
        ),
        (
            "neighbours per particle".into(),
            format!("{:.1}", 2.0 * pairs as f64 / n as f64),
        ),
        ("rho0".into(), format!("{}", sys.fluid.eos.rho0)),
        (
            "friction a, b".into(),
            format!("{:.6}, {:.6}", sys.fluid.friction.a, sys.fluid.friction.b),
        ),
        ("dt limits".into(), s.limits.to_string()),
        ("binding limit".into(), format!("{which} {limit:.4e}")),
        ("dt".into(), format!("{:.6e} ({})", sys.dt(), s.dt_origin)),
    ];
    if s.steps > 0 {
        lines.push(("steps".into(), s.steps.to_string()));
        lines.push((
            "simulated time".into(),
            format!("{:.4}", s.steps as f64 * sys.dt()),
        ));
    }
    if let Some(m) = &case.micro {
        lines.push((
            "micro model".into(),
            format!("{:?}", m.model).to_lowercase(),
        ));
        if let Some(morse) = setup::network_bonds(case) {
            lines.push((
                "bond limit (Morse 2 K_s)".into(),
                format!("{:.4e}", morse.dt_limit(case.sdpd.mass)),
            ));
        }
    }
    if let Some(sa) = &case.saos {
        let omegas = sa.frequencies()?;
        let cycles = (sa.cycles + sa.transient_cycles) as f64;
        let time: f64 = omegas
            .iter()
            .map(|w| cycles * 2.0 * std::f64::consts::PI / w)
            .sum();
        lines.push(("frequencies".into(), format!("{omegas:.4?}")));
        lines.push((
            "simulated time per realization".into(),
            format!("{time:.1}"),
        ));
        if case
            .micro
            .as_ref()
            .is_some_and(|m| m.model == crate::io::case::ModelKind::Network)
        {
            let ps = time / sys.dt() * n as f64 * case.run.replicas as f64;
            lines.push(("cost estimate".into(), format!("{ps:.3e} particle-steps")));
        }
    }
    if case.scene == SceneKind::Shear {
        lines.push((
            "max |L| entry".into(),
            format!("{:.4e} 1/time", s.schedule.max_rate()),
        ));
        lines.push((
            "strain over the run".into(),
            format!("{:.3}", s.schedule.max_rate() * s.steps as f64 * sys.dt()),
        ));
    }
    Ok(Plan { lines })
}

/// Run a case on `world`: replica r runs on rank r mod size; rank 0 writes the run-level
/// outputs (`case.toml`, `summary.json`). Every rank returns the same outcome.
///
/// The output directory belongs to this run while it runs: rank 0 takes its lock
/// ([`OutLock`]) before anything in it is written or removed and releases it on every way
/// out of this function (the process then ends with `std::process::exit`, which runs no
/// destructor).
pub fn run(case: &Case, opts: &RunOptions, world: &World) -> Result<()> {
    let start = Instant::now();
    if opts.restart.is_some() {
        restartable(case)?;
    }
    let machine = Machine::probe(world);
    let lock = prepare(case, opts, world, &machine)?;
    let outcome = run_scene(case, opts, world, start);
    if let Some(lock) = lock {
        lock.release();
        log_peak_memory(case, &machine);
    }
    outcome
}

/// Rank 0's peak resident memory against its estimate, so that the estimate can be judged
/// on real runs (README "Memory").
fn log_peak_memory(case: &Case, machine: &Machine) {
    let estimate = memory::estimate(case, machine.ranks).map(|e| e.rank0());
    if let (Some(peak), Ok(est)) = (memory::peak_resident(), estimate) {
        log::info!(
            "memory: peak resident {} on rank 0 (VmHWM; estimated {})",
            memory::human(peak),
            memory::human(est)
        );
    }
}

/// Rank 0 checks the plan (memory included; it is deterministic, so one rank suffices and
/// the others need not build the system too), creates the output directory, takes its
/// lock and writes `case.toml`; its outcome is broadcast, so a refused plan or a busy
/// directory stops every rank (with rank 0's exit code) before any output is touched.
fn prepare(
    case: &Case,
    opts: &RunOptions,
    world: &World,
    machine: &Machine,
) -> Result<Option<OutLock>> {
    let mine = match world.rank() {
        0 => prepare_rank0(case, opts, machine).map(Some),
        _ => Ok(None),
    };
    let status = world.broadcast_status(mine.as_ref().map_or_else(Error::exit_code, |_| 0));
    if status != 0 {
        crate::error::mark_shared();
        if world.rank() != 0 {
            return Err(Error::Relayed {
                code: status,
                rank: 0,
            });
        }
    }
    let lock = mine?;
    prepare_dir(&opts.out_dir)?;
    Ok(lock)
}

/// Rank 0's part of [`prepare`]; the lock is released by its drop if `case.toml` cannot be
/// written.
fn prepare_rank0(case: &Case, opts: &RunOptions, machine: &Machine) -> Result<OutLock> {
    let plan = plan(case, machine)?;
    prepare_dir(&opts.out_dir)?;
    let lock = OutLock::acquire(&opts.out_dir)?;
    log::info!("plan:\n{plan}");
    std::fs::write(opts.out_dir.join("case.toml"), &opts.resolved_case_toml).map_err(|e| {
        Error::Io(format!(
            "cannot write `{}`: {e}",
            opts.out_dir.join("case.toml").display()
        ))
    })?;
    Ok(lock)
}

/// The scene itself, in a directory prepared by [`prepare`].
fn run_scene(case: &Case, opts: &RunOptions, world: &World, start: Instant) -> Result<()> {
    // Scenes on micro models collect their final figures; the periodic box scenes below
    // also write per-replica thermodynamics.
    let micro_scene = match case.scene {
        SceneKind::Form => Some(form::run(case, world, &opts.out_dir)?),
        SceneKind::Channel => Some(channel::run(case, world, &opts.out_dir)?),
        SceneKind::Tensile => Some(tensile::run(case, world, opts)?),
        SceneKind::Saos => Some(saos::run(case, world, &opts.out_dir)?),
        SceneKind::Calibrate => Some(calibrate::run(case, world, &opts.out_dir)?),
        SceneKind::Shear if case.micro.is_some() => {
            Some(model_shear::run(case, world, &opts.out_dir)?)
        }
        _ => None,
    };
    if let Some(fin) = micro_scene {
        if let Some(fin) = fin {
            write_scene_summary(case, world, opts, start, fin)?;
        }
        return Ok(());
    }
    let results = crate::parallel::distribute(world, case.run.replicas, |r| match case.dim {
        2 => periodic::run_replica::<2>(case, r, world.rank(), &opts.out_dir),
        _ => periodic::run_replica::<3>(case, r, world.rank(), &opts.out_dir),
    })?;
    if let Some(results) = results {
        write_summary(case, opts, world, &results, start.elapsed().as_secs_f64())?;
    }
    Ok(())
}

/// Refuse `--restart` for a scene that writes no checkpoints.
pub fn restartable(case: &Case) -> Result<()> {
    if case.scene == SceneKind::Tensile {
        return Ok(());
    }
    Err(Error::case(
        "--restart",
        format!(
            "scene `{}` writes no checkpoints; only scene `tensile` can be restarted",
            format!("{:?}", case.scene).to_lowercase()
        ),
    ))
}

/// `summary.json` gains `units` (the given [units] values: SI per model unit) when the case
/// has [units]; without it the summary is as before.
fn add_units(case: &Case, summary: &mut serde_json::Value) {
    if case.units.is_some() {
        summary["units"] = case.units().to_json();
    }
}

/// `summary.json` for scenes whose figures are already collected in `fin`.
fn write_scene_summary(
    case: &Case,
    world: &World,
    opts: &RunOptions,
    start: Instant,
    fin: serde_json::Value,
) -> Result<()> {
    let wall = start.elapsed().as_secs_f64();
    // Macro particle-steps plus those of the micro simulations of a coupled run.
    let micro = fin["coupling"]["micro_particle_steps"]
        .as_f64()
        .unwrap_or(0.0);
    let cost = fin["cost_particle_steps"].as_f64().map(|c| c + micro);
    let mut summary = json!({
        "scene": format!("{:?}", case.scene).to_lowercase(),
        "version": env!("CARGO_PKG_VERSION"),
        "dim": case.dim,
        "ranks": world.size(),
        "replicas": case.run.replicas,
        "wall_seconds": wall,
        "particle_steps": cost,
        "particle_steps_per_second": cost.map(|c| c / wall),
        "final": fin,
    });
    add_units(case, &mut summary);
    write_json(&opts.out_dir.join("summary.json"), &summary)?;
    log::info!("done in {wall:.1} s; outputs in {}", opts.out_dir.display());
    Ok(())
}

fn write_summary(
    case: &Case,
    opts: &RunOptions,
    world: &World,
    rs: &[ReplicaResult],
    wall: f64,
) -> Result<()> {
    let particle_steps: f64 = rs
        .iter()
        .map(|r| (r.steps * r.particles as u64) as f64)
        .sum();
    let mean_over = |f: &dyn Fn(&ReplicaResult) -> f64| -> (f64, f64) {
        let v: Vec<f64> = rs.iter().map(f).collect();
        if v.len() > 1 {
            batch_mean_stderr(&v, v.len())
        } else {
            (v[0], f64::NAN)
        }
    };
    let (t, t_err_between) = mean_over(&|r| r.mean_kinetic_temperature);
    let t_err = if rs.len() > 1 {
        t_err_between
    } else {
        rs[0].kinetic_temperature_stderr
    };
    let kbt = case.sdpd.kbt;
    let mut fin = json!({
        "mean_kinetic_temperature": t,
        "kinetic_temperature_stderr": t_err,
        "kbt": kbt,
        "momentum_drift": rs.iter().map(|r| r.momentum_drift).fold(0.0, f64::max),
        "remaps": rs[0].remaps,
        "hencky_strain": rs[0].hencky_strain,
    });
    if kbt > 0.0 {
        fin["temperature_relative_error"] = json!((t - kbt) / kbt);
    }
    if case.scene == SceneKind::Shear {
        let d = case.dim;
        let n = d * d;
        let stress: Vec<f64> = (0..n).map(|k| mean_over(&|r| r.stress[k]).0).collect();
        let (visc, visc_between) = mean_over(&|r| r.viscosity);
        let visc_err = if rs.len() > 1 {
            visc_between
        } else {
            rs[0].viscosity_stderr
        };
        fin["stress"] = json!(stress);
        fin["viscosity"] = json!(visc);
        fin["viscosity_stderr"] = json!(visc_err);
        fin["eta"] = json!(case.sdpd.eta);
        fin["viscosity_relative_error"] = json!((visc - case.sdpd.eta) / case.sdpd.eta);
    }
    let mut summary = json!({
        "scene": format!("{:?}", case.scene).to_lowercase(),
        "version": env!("CARGO_PKG_VERSION"),
        "dim": case.dim,
        "ranks": world.size(),
        "replicas": rs.len(),
        "particles_per_replica": rs[0].particles,
        "steps": rs[0].steps,
        "dt": rs[0].dt,
        "simulated_time": rs[0].steps as f64 * rs[0].dt,
        "wall_seconds": wall,
        "particle_steps": particle_steps,
        "particle_steps_per_second": particle_steps / wall,
        "final": fin,
        "replica_results": rs,
    });
    add_units(case, &mut summary);
    let path = opts.out_dir.join("summary.json");
    write_json(&path, &summary)?;
    log::info!(
        "done in {wall:.1} s ({:.3e} particle-steps/s); T = {t:.5} (kBT {kbt}); outputs in {}",
        particle_steps / wall,
        opts.out_dir.display()
    );
    Ok(())
}
