//! The driver of the periodic-box scenes (`equilibrium`, `shear`): advance one replica,
//! stream `thermo.csv` (and `stress.csv` under flow), log progress with an ETA, and return
//! the replica's averages.

use super::setup::{self, Setup};
use crate::geometry::{Matrix, Vector};
use crate::io::case::SceneKind;
use crate::io::output::{replica_file, Csv};
use crate::io::Case;
use crate::micro::stress::{batch_mean_stderr, deviatoric, StressMean, StressParts};
use crate::sdpd::system::{System, Timings};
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
    /// Wall time per phase of the step [s]: the profile behind a speed figure.
    #[serde(default)]
    pub timings: Timings,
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
    let mut tables = Tables::<D>::create(case, replica, out, flow)?;
    let mut progress = Progress {
        start,
        last: start,
        every: o.progress_seconds,
        total: steps,
    };
    let mut tally = Tally::<D>::new(&system);
    for n in 1..=steps {
        let grad = schedule.at(system.time);
        if grad != *system.gradient() {
            system.set_gradient(grad);
        }
        let want_stress = flow || n % o.thermo_every == 0;
        system.step(want_stress)?;
        let averaging = system.time >= case.time.t_average_from - 1e-12;
        let (temp, sample) = tally.step(&system, want_stress, flow, averaging);
        if n % o.thermo_every == 0 {
            tables.thermo(n, &system, temp, sample.as_ref())?;
        }
        if n % o.stress_every == 0 {
            tables.stress(&system, &mut tally, averaging)?;
        }
        progress.maybe_log(replica, n, system.time, temp, system.particles.len());
    }
    tables.thermo.flush()?;
    if let Some(csv) = tables.stress.as_mut() {
        csv.flush()?;
    }
    Ok(ReplicaResult {
        replica,
        rank,
        steps,
        wall_seconds: start.elapsed().as_secs_f64(),
        ..tally.result(&system, flow)
    })
}

/// The tables of a replica: `thermo.csv`, and `stress.csv` under flow.
struct Tables<const D: usize> {
    thermo: Csv,
    stress: Option<Csv>,
    columns: Vec<(&'static str, usize, usize)>,
    units: crate::units::Units,
}

impl<const D: usize> Tables<D> {
    fn create(case: &Case, replica: usize, out: &Path, flow: bool) -> Result<Self> {
        let thermo = Csv::create(
            &out.join(replica_file("thermo", replica)),
            &[
                "step",
                "time",
                "kinetic_temperature",
                "pressure",
                "momentum",
            ],
        )?;
        let columns = stress_columns::<D>();
        let units = case.units();
        let stress = if flow {
            let mut h = vec!["time"];
            h.extend(columns.iter().map(|c| c.0));
            h.extend(physical_stress_columns(&units));
            Some(Csv::create(&out.join(replica_file("stress", replica)), &h)?)
        } else {
            None
        };
        Ok(Tables {
            thermo,
            stress,
            columns,
            units,
        })
    }

    /// The row of step `n` in `thermo.csv` (pressure from the stress `sample`, if taken).
    fn thermo(
        &mut self,
        n: u64,
        system: &System<D>,
        temp: f64,
        sample: Option<&StressParts<D>>,
    ) -> Result<()> {
        let pressure = sample.map_or(f64::NAN, |s| -s.total().trace() / D as f64);
        let momentum = system.particles.momentum().norm();
        self.thermo
            .row(&[n as f64, system.time, temp, pressure, momentum])
    }

    /// The row of `stress.csv` (under flow): the stress averaged since the last row, which
    /// the tally then forgets (and keeps for the run's errors when `averaging`).
    fn stress(&mut self, system: &System<D>, tally: &mut Tally<D>, averaging: bool) -> Result<()> {
        let Some(csv) = self.stress.as_mut() else {
            return Ok(());
        };
        if tally.row_mean.count() == 0 {
            return Ok(());
        }
        let m = tally.row_mean.mean().total();
        let mut row = vec![system.time];
        row.extend(self.columns.iter().map(|&(_, a, b)| m[(a, b)]));
        row.extend(self.units.time_s(system.time));
        row.extend(self.units.stress_pa(m[(0, 1)]));
        csv.row(&row)?;
        if averaging {
            tally
                .row_visc
                .push(effective_viscosity(&m, system.gradient()));
            tally.rows_all.push(m);
        }
        tally.row_mean = StressMean::default();
        Ok(())
    }
}

/// What a replica accumulates step by step.
struct Tally<const D: usize> {
    /// Momentum at the start.
    p0: Vector<D>,
    momentum_drift: f64,
    /// Kinetic temperatures of the averaging window.
    temps: Vec<f64>,
    /// Stress since the last `stress.csv` row.
    row_mean: StressMean<D>,
    /// Stress over the averaging window.
    run_mean: StressMean<D>,
    /// Effective viscosity and stress of each row in the averaging window.
    row_visc: Vec<f64>,
    rows_all: Vec<Matrix<D>>,
}

impl<const D: usize> Tally<D> {
    fn new(system: &System<D>) -> Self {
        Tally {
            p0: system.particles.momentum(),
            momentum_drift: 0.0,
            temps: Vec::new(),
            row_mean: StressMean::default(),
            run_mean: StressMean::default(),
            row_visc: Vec::new(),
            rows_all: Vec::new(),
        }
    }

    /// Tally a step that ended in `system`: its kinetic temperature and, when `want_stress`,
    /// its stress sample (summed under `flow`, into the run's mean when `averaging`).
    fn step(
        &mut self,
        system: &System<D>,
        want_stress: bool,
        flow: bool,
        averaging: bool,
    ) -> (f64, Option<StressParts<D>>) {
        let p = &system.particles;
        let scale: f64 = p.vel.iter().zip(&p.mass).map(|(u, m)| m * u.norm()).sum();
        self.momentum_drift = self
            .momentum_drift
            .max((p.momentum() - self.p0).norm() / scale.max(f64::MIN_POSITIVE));
        let temp = p.kinetic_temperature();
        if averaging {
            self.temps.push(temp);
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
                self.row_mean.push(s);
                if averaging {
                    self.run_mean.push(s);
                }
            }
        }
        (temp, sample)
    }

    /// The replica's figures at the end (`replica`, `rank`, `steps` and `wall_seconds` are
    /// the caller's).
    fn result(&self, system: &System<D>, flow: bool) -> ReplicaResult {
        let (t_mean, t_err) = batch_mean_stderr(&self.temps, BATCHES);
        let mean = self.run_mean.mean();
        let stress_stderr = (0..D * D)
            .map(|k| {
                let series: Vec<f64> = self.rows_all.iter().map(|m| m[(k / D, k % D)]).collect();
                batch_mean_stderr(&series, BATCHES).1
            })
            .collect();
        let (_, visc_err) = batch_mean_stderr(&self.row_visc, BATCHES);
        ReplicaResult {
            replica: 0,
            rank: 0,
            steps: 0,
            particles: system.particles.len(),
            wall_seconds: 0.0,
            mean_kinetic_temperature: t_mean,
            kinetic_temperature_stderr: t_err,
            momentum_drift: self.momentum_drift,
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
            timings: system.timings,
            dt: system.dt(),
        }
    }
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
