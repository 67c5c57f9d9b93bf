//! Scene `shear` with a `[micro]` model: drive the model with the case's (piecewise
//! constant) velocity gradient span by span, write `stress.csv` (the model's averaged
//! deviatoric polymer stress, with its standard error), and report the polymer viscosity
//! eta'_p = <sxy>/gamma_dot over the averaging window (the zero-shear value when the rate is
//! small), which the coupling needs for alpha and beta.

use super::setup::{self, Schedule};
use crate::geometry::Vector;
use crate::io::output::{replica_file, Csv};
use crate::io::Case;
use crate::micro::stress::batch_mean_stderr;
use crate::parallel::World;
use crate::scene::registry;
use crate::sdpd::system::Timings;
use crate::Result;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Spans per run for closed-form models (no internal step).
const CLOSED_FORM_SPANS: f64 = 200.0;

/// What one replica reports.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelShear {
    /// Replica.
    pub replica: usize,
    /// Mean sxy over the averaging window.
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub sxy: f64,
    /// Its standard error (batch means of the rows).
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub sxy_err: f64,
    /// Mean N1 = sxx - syy over the window.
    #[serde(deserialize_with = "crate::io::output::nan_f64")]
    pub n1: f64,
    /// Cost in particle-steps.
    pub cost: u64,
    /// Span length used.
    pub span: f64,
    /// Wall time of the driven dynamics (after formation) [s].
    pub wall_seconds: f64,
    /// Wall time per phase of the driven dynamics (models with particles).
    pub timings: Option<Timings>,
    /// Fraction of the network's bonds broken by the end (0 without bonds).
    pub broken_bond_fraction: f64,
}

/// Run every replica; rank 0 gets the summary's `final` figures.
pub fn run(case: &Case, world: &World, out: &Path) -> Result<Option<serde_json::Value>> {
    let rs = crate::parallel::distribute(world, case.run.replicas, |r| match case.dim {
        2 => one::<2>(case, r, out),
        _ => one::<3>(case, r, out),
    })?;
    Ok(rs.map(|rs| summarize(case, &rs)))
}

/// Means over replicas; the error is their spread when there are several.
fn summarize(case: &Case, rs: &[ModelShear]) -> serde_json::Value {
    // The schedule in the case's dimension (a 2D `flow.gradient` has 2 x 2 entries).
    let rate = match case.dim {
        2 => setup::Schedule::<2>::from_case(case).max_rate(),
        _ => setup::Schedule::<3>::from_case(case).max_rate(),
    };
    let n = rs.len() as f64;
    let sxy = rs.iter().map(|r| r.sxy).sum::<f64>() / n;
    let err = if rs.len() > 1 {
        (rs.iter().map(|r| (r.sxy - sxy).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
    } else {
        rs[0].sxy_err
    };
    let mut v = serde_json::json!({
        "sxy": sxy,
        "sxy_stderr": err,
        "shear_rate": rate,
        "n1": rs.iter().map(|r| r.n1).sum::<f64>() / n,
        "broken_bond_fraction": rs.iter().map(|r| r.broken_bond_fraction).sum::<f64>() / n,
        "cost_particle_steps": rs.iter().map(|r| r.cost).sum::<u64>(),
        "dynamics_particle_steps_per_second": rs.iter().map(|r| r.cost as f64).sum::<f64>()
            / rs.iter().map(|r| r.wall_seconds).sum::<f64>(),
        "replica_results": rs,
    });
    // Without flow there is no viscosity (sxy/0 would be written as a NaN).
    if rate > 0.0 {
        v["polymer_viscosity"] = serde_json::json!(sxy / rate);
        v["polymer_viscosity_stderr"] = serde_json::json!(err / rate);
    }
    v
}

fn one<const D: usize>(case: &Case, r: usize, out: &Path) -> Result<ModelShear> {
    let mut model = registry::build::<D>(case, r as u64)?;
    let schedule = Schedule::<D>::from_case(case);
    let t_end = match (case.time.t_end, case.time.steps) {
        (Some(t), _) => t,
        (None, Some(n)) => n as f64 * case.time.dt.unwrap_or(model.dt()),
        (None, None) => 0.0,
    };
    let span = if model.dt().is_finite() {
        model.dt() * case.output.stress_every as f64
    } else {
        t_end / CLOSED_FORM_SPANS
    };
    let mut cols = vec!["time", "sxx", "syy", "sxy"];
    if D == 3 {
        cols.extend(["szz", "sxz", "syz"]);
    }
    cols.extend(["sxy_err", "broken_bond_fraction"]);
    // Models with particles also log their kinetic temperature and momentum, so a run at an
    // extreme can be checked for bounded energy and momentum.
    let particles = model.snapshot().is_some();
    if particles {
        cols.extend(["kinetic_temperature", "momentum"]);
    }
    let units = case.units();
    cols.extend(super::periodic::physical_stress_columns(&units));
    let mut csv = Csv::create(&out.join(replica_file("stress", r)), &cols)?;
    let c0 = model.cost();
    let clock = std::time::Instant::now();
    let t0 = model.timings();
    let (mut t, mut sxy, mut n1) = (0.0, Vec::new(), Vec::new());
    while t < t_end - 1e-12 * t_end {
        let h = span.min(t_end - t);
        let l = schedule.at(t + 0.5 * h);
        let avg = model.advance(&l, h)?;
        t += h;
        let m = &avg.mean;
        let mut row = vec![t, m[(0, 0)], m[(1, 1)], m[(0, 1)]];
        if D == 3 {
            row.extend([m[(2, 2)], m[(0, 2)], m[(1, 2)]]);
        }
        row.extend([avg.stderr[(0, 1)], model.broken_bond_fraction()]);
        if let Some(snap) = particles.then(|| model.snapshot()).flatten() {
            row.extend(temperature_momentum(&snap.velocity, case.sdpd.mass));
        }
        row.extend(units.time_s(t));
        row.extend(units.stress_pa(m[(0, 1)]));
        csv.row(&row)?;
        if t - 0.5 * h >= case.time.t_average_from {
            sxy.push(m[(0, 1)]);
            n1.push(m[(0, 0)] - m[(1, 1)]);
        }
    }
    csv.flush()?;
    let (s, e) = batch_mean_stderr(&sxy, 20);
    Ok(ModelShear {
        replica: r,
        sxy: s,
        sxy_err: e,
        n1: batch_mean_stderr(&n1, 20).0,
        cost: model.cost() - c0,
        span,
        wall_seconds: clock.elapsed().as_secs_f64(),
        timings: model.timings().zip(t0).map(|(b, a)| Timings {
            neighbours: b.neighbours - a.neighbours,
            density: b.density - a.density,
            pairs: b.pairs - a.pairs,
            bonds: b.bonds - a.bonds,
            integrate: b.integrate - a.integrate,
        }),
        broken_bond_fraction: model.broken_bond_fraction(),
    })
}

/// Kinetic temperature sum m u^2 / (D (N - 1)) and |sum m u| of equal-mass particles with
/// peculiar velocities `vel`.
fn temperature_momentum<const D: usize>(vel: &[Vector<D>], mass: f64) -> [f64; 2] {
    let ke: f64 = vel.iter().map(|u| mass * u.norm_squared()).sum();
    let dof = (D * (vel.len().max(2) - 1)) as f64;
    let p: Vector<D> = vel.iter().map(|u| u * mass).sum();
    [ke / dof, p.norm()]
}
