//! Scene `saos`: small-amplitude oscillatory shear of the case's micro model over a list of
//! frequencies, every (frequency, realization) pair an independent task spread over the
//! ranks. Each task starts from the same pristine realization (formed or loaded once per
//! rank), so results do not depend on the rank layout. Writes `saos.csv`
//! (`omega,g_storage,g_loss` plus uncertainties; with [units] last `omega_rad_s` and the
//! moduli in Pa) and, when asked, an amplitude sweep.

use crate::io::case::SaosSpec;
use crate::io::output::Csv;
use crate::io::Case;
use crate::micro::model::{MicroModel, ModelState};
use crate::micro::saos::oscillate;
use crate::parallel::World;
use crate::scene::registry;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// One fitted (frequency, amplitude, realization).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Fit {
    /// Angular frequency.
    pub omega: f64,
    /// Strain amplitude.
    pub gamma0: f64,
    /// Realization (replica) index.
    pub replica: usize,
    /// G'.
    pub g_storage: f64,
    /// G''.
    pub g_loss: f64,
    /// Standard error of G' over cycles.
    pub g_storage_err: f64,
    /// Standard error of G'' over cycles.
    pub g_loss_err: f64,
    /// Micro particle-steps (or dumbbell-steps) spent.
    pub cost: u64,
}

/// A combined point of `saos.csv`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Point {
    /// Angular frequency.
    pub omega: f64,
    /// Mean G' over realizations.
    pub g_storage: f64,
    /// Mean G'' over realizations.
    pub g_loss: f64,
    /// Standard error of the mean G'.
    pub g_storage_err: f64,
    /// Standard error of the mean G''.
    pub g_loss_err: f64,
}

/// Per-rank cache of pristine realizations: model and its initial state.
struct Pristine<const D: usize> {
    models: BTreeMap<usize, (Box<dyn MicroModel<D>>, ModelState)>,
}

impl<const D: usize> Pristine<D> {
    fn fresh(&mut self, case: &Case, replica: usize) -> Result<&mut Box<dyn MicroModel<D>>> {
        let (m, st) = match self.models.entry(replica) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                let m = registry::build::<D>(case, replica as u64)?;
                let st = m.save();
                e.insert((m, st))
            }
        };
        m.restore(st)?;
        Ok(m)
    }
}

/// Run every task; rank 0 gets the fits in task order.
fn fits<const D: usize>(
    case: &Case,
    world: &World,
    tasks: &[(f64, f64, usize)],
) -> Result<Option<Vec<Fit>>> {
    let s = case
        .saos
        .as_ref()
        .ok_or_else(|| Error::case("saos", "scene `saos` needs [saos]"))?;
    let mut cache = Pristine::<D> {
        models: BTreeMap::new(),
    };
    crate::parallel::distribute(world, tasks.len(), |t| {
        let (omega, gamma0, replica) = tasks[t];
        let model = cache.fresh(case, replica)?;
        let f = fit_at(model.as_mut(), s, omega, gamma0, replica)?;
        log::info!(
            "omega {omega:.4e}, gamma0 {gamma0}, realization {replica}: G' = {:.5e} +- {:.1e}, G'' = {:.5e} +- {:.1e}",
            f.g_storage,
            f.g_storage_err,
            f.g_loss,
            f.g_loss_err
        );
        Ok(f)
    })
}

/// `model` oscillated at (omega, gamma0) with the `[saos]` cycles: the [`Fit`] of
/// realization `replica`, its cost the particle-steps spent.
pub fn fit_at<const D: usize>(
    model: &mut dyn MicroModel<D>,
    s: &SaosSpec,
    omega: f64,
    gamma0: f64,
    replica: usize,
) -> Result<Fit> {
    let c0 = model.cost();
    let p = oscillate(
        model,
        gamma0,
        omega,
        s.transient_cycles,
        s.cycles,
        s.spans_per_cycle,
    )?;
    Ok(Fit {
        omega,
        gamma0,
        replica,
        g_storage: p.g_storage,
        g_loss: p.g_loss,
        g_storage_err: p.g_storage_err,
        g_loss_err: p.g_loss_err,
        cost: model.cost() - c0,
    })
}

/// Mean over realizations; the error is the spread over realizations when there are
/// several, else the fit's own error.
pub fn combine(fits: &[Fit]) -> Point {
    let n = fits.len() as f64;
    let mean = |f: &dyn Fn(&Fit) -> f64| fits.iter().map(f).sum::<f64>() / n;
    let sem = |f: &dyn Fn(&Fit) -> f64, own: &dyn Fn(&Fit) -> f64| {
        if fits.len() > 1 {
            let m = mean(f);
            (fits.iter().map(|x| (f(x) - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
        } else {
            own(&fits[0])
        }
    };
    Point {
        omega: fits[0].omega,
        g_storage: mean(&|f| f.g_storage),
        g_loss: mean(&|f| f.g_loss),
        g_storage_err: sem(&|f| f.g_storage, &|f| f.g_storage_err),
        g_loss_err: sem(&|f| f.g_loss, &|f| f.g_loss_err),
    }
}

/// Run the scene; rank 0 returns the summary's `final` figures.
pub fn run(case: &Case, world: &World, out: &Path) -> Result<Option<serde_json::Value>> {
    match case.dim {
        2 => run_dim::<2>(case, world, out),
        _ => run_dim::<3>(case, world, out),
    }
}

fn run_dim<const D: usize>(
    case: &Case,
    world: &World,
    out: &Path,
) -> Result<Option<serde_json::Value>> {
    let s = case
        .saos
        .as_ref()
        .ok_or_else(|| Error::case("saos", "scene `saos` needs [saos]"))?;
    let omegas = s.frequencies()?;
    let reps = case.run.replicas;
    let top = omegas.iter().cloned().fold(f64::MIN, f64::max);
    let mut tasks: Vec<(f64, f64, usize)> = Vec::new();
    for &w in &omegas {
        tasks.extend((0..reps).map(|r| (w, s.gamma0, r)));
    }
    let amplitudes = s.amplitudes.clone().unwrap_or_default();
    for &g in &amplitudes {
        tasks.extend((0..reps).map(|r| (top, g, r)));
    }
    let Some(all) = fits::<D>(case, world, &tasks)? else {
        return Ok(None);
    };
    let (main, sweep) = all.split_at(omegas.len() * reps);
    let units = case.units();
    let mut header = vec![
        "omega",
        "g_storage",
        "g_loss",
        "g_storage_err",
        "g_loss_err",
        "realizations",
    ];
    // Physical columns after the model ones (README "Physical units").
    if units.time.is_some() {
        header.push("omega_rad_s");
    }
    if units.stress.is_some() {
        header.extend([
            "g_storage_pa",
            "g_loss_pa",
            "g_storage_err_pa",
            "g_loss_err_pa",
        ]);
    }
    let mut csv = Csv::create(&out.join("saos.csv"), &header)?;
    let points: Vec<Point> = main.chunks(reps).map(combine).collect();
    for p in &points {
        let mut row = vec![
            p.omega,
            p.g_storage,
            p.g_loss,
            p.g_storage_err,
            p.g_loss_err,
            reps as f64,
        ];
        row.extend(units.omega_rad_s(p.omega));
        for g in [p.g_storage, p.g_loss, p.g_storage_err, p.g_loss_err] {
            row.extend(units.stress_pa(g));
        }
        csv.row(&row)?;
    }
    csv.flush()?;
    let mut fin = serde_json::json!({
        "points": points,
        "cost_particle_steps": all.iter().map(|f| f.cost).sum::<u64>(),
    });
    if !amplitudes.is_empty() {
        let sweep_points: Vec<Point> = sweep.chunks(reps).map(combine).collect();
        let g_ref = sweep_points[0].g_storage;
        let rel: Vec<f64> = sweep_points
            .iter()
            .map(|p| p.g_storage / g_ref - 1.0)
            .collect();
        let linear = rel.iter().all(|r| r.abs() <= LINEAR_TOLERANCE);
        fin["amplitude_sweep"] = serde_json::json!({
            "omega": top,
            "amplitudes": amplitudes,
            "g_storage": sweep_points.iter().map(|p| p.g_storage).collect::<Vec<_>>(),
            "relative_change": rel,
            "linear": linear,
            "tolerance": LINEAR_TOLERANCE,
        });
        log::info!("amplitude sweep at omega {top}: G' changes by {rel:?} -> linear = {linear}");
    }
    Ok(Some(fin))
}

/// G' may change by this much across the amplitude sweep for the response to count as
/// linear.
pub const LINEAR_TOLERANCE: f64 = 0.1;
