//! A sweep's per-realization results (`calibration-realizations.csv`), written by every
//! calibration and read back by `calibrate.sweep_from`: the same fit, uncertainty and
//! tensile case against another measured curve without simulating the sweep again.

use super::{Params, Task};
use crate::io::output::Csv;
use crate::scene::saos::Fit;
use crate::{Error, Result};
use std::path::Path;

const KEY: &str = "calibrate.sweep_from";

const COLUMNS: [&str; 12] = [
    "k_s",
    "c_d",
    "phi_gel",
    "eta",
    "omega",
    "realization",
    "g_storage",
    "g_loss",
    "g_storage_err",
    "g_loss_err",
    "mean_bonds_per_gel",
    "largest_cluster_fraction",
];

/// Write every task's result in task order.
pub(super) fn write(out: &Path, pairs: &[Params], tasks: &[Task], per_pair: usize) -> Result<()> {
    let mut csv = Csv::create(&out.join("calibration-realizations.csv"), &COLUMNS)?;
    for (t, task) in tasks.iter().enumerate() {
        let p = pairs[t / per_pair];
        let f = &task.fit;
        csv.row(&[
            p.k_s,
            p.c_d as f64,
            p.phi_gel,
            p.eta,
            f.omega,
            f.replica as f64,
            f.g_storage,
            f.g_loss,
            f.g_storage_err,
            f.g_loss_err,
            task.mean_bonds_per_gel,
            task.largest_cluster_fraction,
        ])?;
    }
    csv.flush()
}

/// Read the tasks of a written sweep, checked to be exactly the case's sweep (sweep points,
/// frequencies and realizations, in task order). Errors name `calibrate.sweep_from`.
pub(super) fn read(
    path: &Path,
    pairs: &[Params],
    omegas: &[f64],
    reps: usize,
) -> Result<Vec<Task>> {
    let shown = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::case(KEY, format!("cannot read `{shown}`: {e}")))?;
    let mut lines = text.lines();
    if lines.next() != Some(COLUMNS.join(",").as_str()) {
        return Err(Error::case(
            KEY,
            format!(
                "`{shown}` is not a calibration-realizations.csv (header {})",
                COLUMNS.join(",")
            ),
        ));
    }
    let per_pair = omegas.len() * reps;
    let n = pairs.len() * per_pair;
    let mut tasks = Vec::with_capacity(n);
    for (t, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        if t >= n || v.len() != COLUMNS.len() || v.iter().any(|x| !x.is_finite()) {
            return Err(Error::case(
                KEY,
                format!("`{shown}` line {}: not a row of this sweep", t + 2),
            ));
        }
        let (p, w, r) = (
            pairs[t / per_pair],
            omegas[(t / reps) % omegas.len()],
            t % reps,
        );
        let expected = [p.k_s, p.c_d as f64, p.phi_gel, p.eta, w, r as f64];
        if v[..6] != expected {
            return Err(Error::case(
                KEY,
                format!(
                    "`{shown}` line {}: (k_s, c_d, phi_gel, eta, omega, realization) = {:?}, the \
                     case's sweep has {expected:?} there; the file must come from a calibration \
                     with the same calibrate.k_s, c_d, phi_gel, eta, [saos] frequencies and \
                     run.replicas",
                    t + 2,
                    &v[..6]
                ),
            ));
        }
        tasks.push(Task {
            fit: Fit {
                omega: w,
                gamma0: 0.0,
                replica: r,
                g_storage: v[6],
                g_loss: v[7],
                g_storage_err: v[8],
                g_loss_err: v[9],
                cost: 0,
            },
            mean_bonds_per_gel: v[10],
            largest_cluster_fraction: v[11],
            formation_cost: 0,
        });
    }
    if tasks.len() != n {
        return Err(Error::case(
            KEY,
            format!(
                "`{shown}` has {} rows; the case's sweep has {n} tasks",
                tasks.len()
            ),
        ));
    }
    Ok(tasks)
}
