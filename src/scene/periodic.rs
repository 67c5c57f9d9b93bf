//! The driver of the periodic-box scenes (`equilibrium`, `shear`): advance one replica,
//! stream `thermo.csv` (and `stress.csv` under flow), log progress with an ETA, and return
//! the replica's averages.

use super::setup::{self, Setup};
use crate::geometry::Matrix;
use crate::io::case::SceneKind;
use crate::io::output::{replica_file, Csv};
use crate::io::Case;
use crate::micro::stress::{batch_mean_stderr, deviatoric, StressMean, StressParts};
use crate::Result;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Batches for the standard errors.
const BATCHES: usize = 20;

/// What one replica reports back to rank 0 (as JSON, where NaN travels as null).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReplicaResult {
    /// Replica index.
    pub replica: usize,
    /// Rank that ran it.
    pub rank: usize,
    /// Steps taken.
    pub steps: u64,
    /// Particles in the box.
    pub particles: usize,
    /// Wall time of the replica [s].
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub wall_seconds: f64,
    /// Mean kinetic temperature after `time.t_average_from`.
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub mean_kinetic_temperature: f64,
    /// Its standard error (batch means).
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub kinetic_temperature_stderr: f64,
    /// Largest |P(t) - P(0)| / sum m|u| over the run: momentum conservation.
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub momentum_drift: f64,
    /// Mean Irving–Kirkwood stress (row-major D x D) and its parts.
    #[serde(deserialize_with = "crate::io::output::nan_vec")]
    pub stress: Vec<f64>,
    /// Standard error of each stress component.
    #[serde(
        deserialize_with = "crate::io::output::nan_vec",
        skip_serializing_if = "has_nan",
        default
    )]
    pub stress_stderr: Vec<f64>,
    /// Mean contributions to the stress (row-major).
    pub stress_parts: PartsFlat,
    /// Effective viscosity dev(sigma):L / (2 S:S), S = sym(L) (NaN without flow).
    #[serde(
        deserialize_with = "crate::io::output::nan_f64",
        skip_serializing_if = "is_nan",
        default = "nan"
    )]
    pub viscosity: f64,
    /// Standard error of the viscosity.
    #[serde(
        deserialize_with = "crate::io::output::nan_f64",
        skip_serializing_if = "is_nan",
        default = "nan"
    )]
    pub viscosity_stderr: f64,
    /// Lattice-reduction remaps of the cell.
    pub remaps: u64,
    /// Hencky strain of the cell at the end.
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub hencky_strain: f64,
    /// Neighbour-list builds.
    pub list_builds: u64,
    /// Time step.
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub dt: f64,
}

/// NaN for a field left out of the JSON (no NaN is written: a missing figure is absent).
fn nan() -> f64 {
    f64::NAN
}

/// Whether a figure is NaN (then it is left out of the JSON).
fn is_nan(x: &f64) -> bool {
    x.is_nan()
}

/// Whether a series holds a NaN (then it is left out of the JSON).
fn has_nan(v: &[f64]) -> bool {
    v.iter().any(|x| x.is_nan())
}

/// Stress contributions, each row-major D x D.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PartsFlat {
    /// Kinetic.
    #[serde(deserialize_with = "crate::io::output::nan_vec")]
    pub kinetic: Vec<f64>,
    /// Pressure forces.
    #[serde(deserialize_with = "crate::io::output::nan_vec")]
    pub pressure: Vec<f64>,
    /// Friction.
    #[serde(deserialize_with = "crate::io::output::nan_vec")]
    pub viscous: Vec<f64>,
    /// Thermal noise.
    #[serde(deserialize_with = "crate::io::output::nan_vec")]
    pub noise: Vec<f64>,
    /// Bonds.
    #[serde(deserialize_with = "crate::io::output::nan_vec")]
    pub bond: Vec<f64>,
}

fn flat<const D: usize>(m: &Matrix<D>) -> Vec<f64> {
    (0..D * D).map(|k| m[(k / D, k % D)]).collect()
}

/// The stress columns of `stress.csv`: `sxx,syy,sxy` (+ `szz,sxz,syz` in 3D).
fn stress_columns<const D: usize>() -> Vec<(&'static str, usize, usize)> {
    let mut c = vec![("sxx", 0, 0), ("syy", 1, 1), ("sxy", 0, 1)];
    if D == 3 {
        c.extend([("szz", 2, 2), ("sxz", 0, 2), ("syz", 1, 2)]);
    }
    c
}

/// The physical columns `stress.csv` gains after the model ones (README "Physical units"):
/// `time_s` with units.time, `sxy_pa` (the shear stress) with units.stress.
pub fn physical_stress_columns(u: &crate::units::Units) -> Vec<&'static str> {
    let mut c = Vec::new();
    if u.time.is_some() {
        c.push("time_s");
    }
    if u.stress.is_some() {
        c.push("sxy_pa");
    }
    c
}

/// Progress log at most every `every` wall seconds.
struct Progress {
    start: Instant,
    last: Instant,
    every: f64,
    total: u64,
}

impl Progress {
    fn maybe_log(&mut self, replica: usize, step: u64, time: f64, temp: f64, n: usize) {
        if self.last.elapsed().as_secs_f64() < self.every {
            return;
        }
        self.last = Instant::now();
        let el = self.start.elapsed().as_secs_f64();
        let rate = step as f64 * n as f64 / el;
        let eta = el * (self.total - step) as f64 / step.max(1) as f64;
        log::info!(
            "replica {replica}: step {step}/{} ({:.1}%), t = {time:.4}, T = {temp:.4}, \
             {:.3e} particle-steps/s, ETA {eta:.0} s",
            self.total,
            100.0 * step as f64 / self.total as f64,
            rate
        );
    }
}

/// Run one replica of a periodic-box scene, writing its tables into `out`.
pub fn run_replica<const D: usize>(
    case: &Case,
    replica: usize,
    rank: usize,
    out: &Path,
) -> Result<ReplicaResult> {
    let start = Instant::now();
    let Setup {
        mut system,
        steps,
        schedule,
        ..
    } = setup::build::<D>(case, replica as u64)?;
    let flow = case.scene == SceneKind::Shear;
    let o = &case.output;
    let mut thermo = Csv::create(
        &out.join(replica_file("thermo", replica)),
        &[
            "step",
            "time",
            "kinetic_temperature",
            "pressure",
            "momentum",
        ],
    )?;
    let cols = stress_columns::<D>();
    let units = case.units();
    let mut stress_csv = if flow {
        let mut h = vec!["time"];
        h.extend(cols.iter().map(|c| c.0));
        h.extend(physical_stress_columns(&units));
        Some(Csv::create(&out.join(replica_file("stress", replica)), &h)?)
    } else {
        None
    };
    let mut progress = Progress {
        start,
        last: start,
        every: o.progress_seconds,
        total: steps,
    };

    let p0 = system.particles.momentum();
    let mut momentum_drift: f64 = 0.0;
    let mut temps = Vec::new();
    let mut row_mean = StressMean::<D>::default();
    let mut run_mean = StressMean::<D>::default();
    let mut row_visc = Vec::new();
    let mut rows_all: Vec<Matrix<D>> = Vec::new();
    for n in 1..=steps {
        let grad = schedule.at(system.time);
        if grad != *system.gradient() {
            system.set_gradient(grad);
        }
        let want_stress = flow || n % o.thermo_every == 0;
        system.step(want_stress)?;
        let p = &system.particles;
        let scale: f64 = p.vel.iter().zip(&p.mass).map(|(u, m)| m * u.norm()).sum();
        momentum_drift =
            momentum_drift.max((p.momentum() - p0).norm() / scale.max(f64::MIN_POSITIVE));
        let temp = p.kinetic_temperature();
        let averaging = system.time >= case.time.t_average_from - 1e-12;
        if averaging {
            temps.push(temp);
        }
        let sample = want_stress.then(|| {
            StressParts::new(
                &system.kinetic_tensor(),
                &system.virial,
                system.cell.volume(),
            )
        });
        if let Some(s) = &sample {
            if flow {
                row_mean.push(s);
                if averaging {
                    run_mean.push(s);
                }
            }
        }
        if n % o.thermo_every == 0 {
            let pressure = sample.map_or(f64::NAN, |s| -s.total().trace() / D as f64);
            thermo.row(&[n as f64, system.time, temp, pressure, p.momentum().norm()])?;
        }
        if let Some(csv) = stress_csv.as_mut() {
            if n % o.stress_every == 0 && row_mean.count() > 0 {
                let m = row_mean.mean().total();
                let mut row = vec![system.time];
                row.extend(cols.iter().map(|&(_, a, b)| m[(a, b)]));
                row.extend(units.time_s(system.time));
                row.extend(units.stress_pa(m[(0, 1)]));
                csv.row(&row)?;
                if averaging {
                    row_visc.push(effective_viscosity(&m, system.gradient()));
                    rows_all.push(m);
                }
                row_mean = StressMean::default();
            }
        }
        progress.maybe_log(replica, n, system.time, temp, system.particles.len());
    }
    thermo.flush()?;
    if let Some(csv) = stress_csv.as_mut() {
        csv.flush()?;
    }
    let (t_mean, t_err) = batch_mean_stderr(&temps, BATCHES);
    let mean = run_mean.mean();
    let stress_stderr = (0..D * D)
        .map(|k| {
            let series: Vec<f64> = rows_all.iter().map(|m| m[(k / D, k % D)]).collect();
            batch_mean_stderr(&series, BATCHES).1
        })
        .collect();
    let (_, visc_err) = batch_mean_stderr(&row_visc, BATCHES);
    Ok(ReplicaResult {
        replica,
        rank,
        steps,
        particles: system.particles.len(),
        wall_seconds: start.elapsed().as_secs_f64(),
        mean_kinetic_temperature: t_mean,
        kinetic_temperature_stderr: t_err,
        momentum_drift,
        stress: flat(&mean.total()),
        stress_stderr,
        stress_parts: PartsFlat {
            kinetic: flat(&mean.kinetic),
            pressure: flat(&mean.pressure),
            viscous: flat(&mean.viscous),
            noise: flat(&mean.noise),
            bond: flat(&mean.bond),
        },
        viscosity: if flow {
            effective_viscosity(&mean.total(), system.gradient())
        } else {
            f64::NAN
        },
        viscosity_stderr: visc_err,
        remaps: system.cell.remaps(),
        hencky_strain: system.cell.hencky_strain(),
        list_builds: system.list_builds(),
        dt: system.dt(),
    })
}

/// dev(sigma):L / (2 S:S) with S = sym(L): sigma_xy/gamma_dot in simple shear,
/// (sigma_xx - sigma_yy)/(4 eps) in planar extension — the shear viscosity of a Newtonian
/// fluid in any incompressible flow. NaN when L = 0.
pub fn effective_viscosity<const D: usize>(sigma: &Matrix<D>, grad: &Matrix<D>) -> f64 {
    let s = (grad + grad.transpose()) * 0.5;
    let ss = s.component_mul(&s).sum();
    if ss == 0.0 {
        return f64::NAN;
    }
    deviatoric(sigma).component_mul(grad).sum() / (2.0 * ss)
}
