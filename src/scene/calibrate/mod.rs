//! Scene `calibrate`: fit the network's bond strength K_s, crosslinking degree c_d (and,
//! when swept, its gel fraction phi_gel) together with the time and stress mappings of a
//! measured G'(omega), G''(omega), then measure the calibrated network's polymer
//! viscosity and write a consistent tensile case.
//!
//! 1. **Sweep.** SAOS of the network (the case's `[micro.network]`: r0, r_c, ...) at every
//!    (K_s, c_d, phi_gel) of `calibrate.k_s` x `calibrate.c_d` x `calibrate.phi_gel`, over
//!    the `[saos]` frequencies (the simulated window) and `run.replicas` realizations.
//!    Every (sweep point, frequency, realization) is an independent task spread over the
//!    ranks round-robin ([`crate::parallel::distribute`]); a rank forms each realization it
//!    needs once, every task starts from that pristine realization (stream (seed,
//!    realization)), so the results are the same bits on any number of ranks. Realization
//!    r of every sweep point starts from the same equilibrated fluid and gel selection
//!    (common random numbers). A sweep point is the same bits as scene `saos` with its
//!    parameters.
//! 2. **Fit** ([`fit`]): for every family (c_d, phi_gel), K_s continuous inside the swept
//!    range, s_omega (`calibrate.omega_scale`, model frequency per measured unit) and s_G
//!    (`calibrate.g_scale`, model stress per measured unit) fitted unless given; the
//!    objective is the rms over every measured point inside the window of the log
//!    residuals of G' and G''. Time mappings that leave points outside the window are
//!    used only when no mapping keeps them all. The family with the most points inside,
//!    then the lowest error, wins.
//! 3. **Uncertainty.** The fit is repeated with each realization left out (jackknife): the
//!    spread of K_s, s_omega, s_G and how often the same family wins.
//! 4. **Warnings** (log and `calibration.json`): the optimum on an edge of the K_s or c_d
//!    sweep or held by the window, measured points outside the window, an error above
//!    [`MAX_ERROR`], each with what would help.
//! 5. **eta'_p.** Scene `shear` of the calibrated network (formed at rest; rate
//!    [`SHEAR_RATE`], averaged over strains 0.2-0.5, `run.replicas` realizations), which
//!    sets alpha of a tensile case given through beta.
//! 6. **Tensile case** ([`tensile_case`]): `calibrate.tensile_case` written as
//!    `calibrated-tensile.toml` with the calibrated network, eta'_p and the units.
//!
//! The power law G' = C K_s^a c_d^b at the top frequency ([`power_law`]) is fitted and
//! reported as the paper does; it no longer picks the parameters.
//!
//! Writes `calibration.csv` (`k_s,c_d,omega,g_storage,g_loss,g_storage_err,g_loss_err`,
//! plus `phi_gel`: every sweep point, the mean over realizations), `calibration.json`
//! and `calibration-fit.csv` (per measured point: the data, its model frequency, the
//! fitted moduli in the measured units and the residuals).

pub mod fit;
pub mod measured;
pub mod power_law;
mod reuse;
pub mod tensile_case;

pub use measured::Measured;
pub use power_law::PowerLaw;
pub use tensile_case::{load_tensile_case, write_calibrated_tensile, Calibrated};

use crate::io::case::{Case, SceneKind};
use crate::io::output::{write_json, Csv};
use crate::micro::model::{MicroModel, ModelState};
use crate::micro::network::Network;
use crate::parallel::World;
use crate::scene::registry;
use crate::scene::saos::{combine, fit_at, Fit, Point};
use crate::{Error, Result};
use fit::{Curve, Family, Fixed, Solution};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

/// Model moduli below this fraction of the sweep point's top-frequency G' are floored
/// there before logs are taken (a network too floppy to carry G' at a low frequency then
/// fits badly instead of failing).
pub const FLOOR: f64 = 1e-3;

/// The rms log error above which the fit is reported as poor (a factor e^0.2 = 1.22 per
/// point on average).
pub const MAX_ERROR: f64 = 0.2;

/// Shear rate [1/micro time] and strain window of the eta'_p measurement (as the PSA
/// cases' eta_p_micro was measured).
pub const SHEAR_RATE: f64 = 0.05;
const SHEAR_STRAINS: (f64, f64) = (0.2, 0.5);

// ---------------------------------------------------------------------------------------
// The sweep.
// ---------------------------------------------------------------------------------------

/// One task's result: a SAOS fit of one realization of one sweep point at one frequency.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Task {
    fit: Fit,
    /// Mean bonds per gel particle of the formed realization.
    mean_bonds_per_gel: f64,
    /// Largest bonded cluster / gel particles of the formed realization.
    largest_cluster_fraction: f64,
    /// Particle-steps of network formation done for this task (0 when the rank had the
    /// realization already).
    formation_cost: u64,
}

/// A sweep point's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Bond strength [energy].
    pub k_s: f64,
    /// Crosslinking degree.
    pub c_d: usize,
    /// Gel volume fraction.
    pub phi_gel: f64,
    /// Viscosity of the micro SDPD medium (sdpd.eta) [micro viscosity].
    pub eta: f64,
}

/// One sweep point: its parameters and its mean moduli over the frequencies.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    /// The parameters.
    #[serde(flatten)]
    pub params: Params,
    /// Mean moduli at every SAOS frequency (in [saos] order).
    pub points: Vec<Point>,
    /// Mean bonds per gel particle over the realizations.
    pub mean_bonds_per_gel: f64,
    /// Mean largest-cluster fraction over the realizations.
    pub largest_cluster_fraction: f64,
}

/// The case of sweep point `p`: the case with micro.network k_s, c_d, phi_gel replaced.
pub fn point_case(case: &Case, p: Params) -> Case {
    let mut c = case.clone();
    if let Some(n) = c.micro.as_mut().and_then(|m| m.network.as_mut()) {
        n.k_s = p.k_s;
        n.c_d = p.c_d;
        n.phi_gel = p.phi_gel;
    }
    c.sdpd.eta = p.eta;
    c
}

/// The case's phi_gel.
fn case_phi_gel(case: &Case) -> f64 {
    case.micro
        .as_ref()
        .and_then(|m| m.network.as_ref())
        .map(|n| n.phi_gel)
        .unwrap_or_default()
}

/// The sweep points (eta outer, then phi_gel, K_s, c_d inner).
fn sweep(case: &Case) -> Result<Vec<Params>> {
    let c = spec(case)?;
    let phis = c
        .phi_gel
        .clone()
        .unwrap_or_else(|| vec![case_phi_gel(case)]);
    let etas = c.eta.clone().unwrap_or_else(|| vec![case.sdpd.eta]);
    let mut out = Vec::new();
    for &eta in &etas {
        for &phi_gel in &phis {
            for &k_s in &c.k_s {
                for &c_d in &c.c_d {
                    out.push(Params {
                        k_s,
                        c_d,
                        phi_gel,
                        eta,
                    });
                }
            }
        }
    }
    Ok(out)
}

fn spec(case: &Case) -> Result<&crate::io::case::CalibrateSpec> {
    case.calibrate
        .as_ref()
        .ok_or_else(|| Error::case("calibrate", "scene `calibrate` needs a [calibrate] table"))
}

fn saos_spec(case: &Case) -> Result<&crate::io::case::SaosSpec> {
    case.saos
        .as_ref()
        .ok_or_else(|| Error::case("saos", "scene `calibrate` needs [saos]"))
}

/// The pristine realizations of the sweep point a rank is working on.
struct Pristine<const D: usize> {
    pair: usize,
    models: BTreeMap<usize, (Network<D>, ModelState, f64, f64)>,
}

/// Progress of rank 0's share of the tasks, logged at most every `every` seconds with an
/// ETA from the rate so far (the ranks' shares are equal to within one task).
struct Progress {
    start: std::time::Instant,
    last: std::time::Instant,
    every: f64,
    done: usize,
    total: usize,
}

impl Progress {
    fn new(total: usize, every: f64) -> Self {
        let now = std::time::Instant::now();
        Progress {
            start: now,
            last: now,
            every,
            done: 0,
            total,
        }
    }

    fn tick(&mut self, rank: usize) {
        self.done += 1;
        let since = self.last.elapsed().as_secs_f64();
        if rank != 0 || (since < self.every && self.done < self.total) {
            return;
        }
        self.last = std::time::Instant::now();
        let t = self.start.elapsed().as_secs_f64();
        let eta = t / self.done as f64 * (self.total - self.done) as f64;
        log::info!(
            "calibration sweep: {} of {} tasks on rank 0 ({:.0}%), {t:.0} s, ETA {eta:.0} s",
            self.done,
            self.total,
            100.0 * self.done as f64 / self.total as f64
        );
    }
}

/// Run every task; rank 0 gets the results in task order.
fn run_tasks<const D: usize>(
    case: &Case,
    world: &World,
    pairs: &[Params],
    omegas: &[f64],
) -> Result<Option<Vec<Task>>> {
    let s = saos_spec(case)?;
    let reps = case.run.replicas;
    let per_pair = omegas.len() * reps;
    let cases: Vec<Case> = pairs.iter().map(|&p| point_case(case, p)).collect();
    let mut cache = Pristine::<D> {
        pair: usize::MAX,
        models: BTreeMap::new(),
    };
    let n = pairs.len() * per_pair;
    let local = (n + world.size() - 1 - world.rank()) / world.size();
    let mut progress = Progress::new(local, case.output.progress_seconds);
    crate::parallel::distribute(world, n, |t| {
        let (pair, w, replica) = (t / per_pair, (t / reps) % omegas.len(), t % reps);
        let omega = omegas[w];
        if cache.pair != pair {
            // Tasks arrive in order: the earlier sweep points are done on this rank.
            cache.pair = pair;
            cache.models.clear();
        }
        let mut formation_cost = 0;
        let (model, state, bonds, cluster) = match cache.models.entry(replica) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => {
                let (net, stats) = registry::network::<D>(&cases[pair], replica as u64)?;
                formation_cost = net.cost();
                let st = net.save();
                e.insert((
                    net,
                    st,
                    stats.mean_bonds_per_gel,
                    stats.largest_cluster_fraction,
                ))
            }
        };
        model.restore(state)?;
        let fit = fit_at(model, s, omega, s.gamma0, replica)?;
        let Params {
            k_s,
            c_d,
            phi_gel,
            eta,
        } = pairs[pair];
        log::debug!(
            "K_s {k_s}, c_d {c_d}, phi_gel {phi_gel}, eta {eta}, omega {omega:.4e}, realization \
             {replica}: G' = {:.5e} +- {:.1e}, G'' = {:.5e} +- {:.1e}",
            fit.g_storage,
            fit.g_storage_err,
            fit.g_loss,
            fit.g_loss_err
        );
        progress.tick(world.rank());
        Ok(Task {
            fit,
            mean_bonds_per_gel: *bonds,
            largest_cluster_fraction: *cluster,
            formation_cost,
        })
    })
}

// ---------------------------------------------------------------------------------------
// Sweep means and families.
// ---------------------------------------------------------------------------------------

/// The sweep points' moduli: the mean over realizations, with realization `skip` left out
/// (jackknife; None: all of them).
fn sweep_points(
    pairs: &[Params],
    tasks: &[Task],
    nw: usize,
    reps: usize,
    skip: Option<usize>,
) -> Vec<SweepPoint> {
    let kept = |t: &&Task| Some(t.fit.replica) != skip;
    pairs
        .iter()
        .zip(tasks.chunks(nw * reps))
        .map(|(&params, ts)| {
            let first: Vec<&Task> = ts.iter().take(reps).filter(kept).collect();
            let mean = |f: &dyn Fn(&Task) -> f64| {
                first.iter().map(|t| f(t)).sum::<f64>() / first.len() as f64
            };
            SweepPoint {
                params,
                points: ts
                    .chunks(reps)
                    .map(|c| {
                        combine(
                            &c.iter()
                                .filter(kept)
                                .map(|t| t.fit.clone())
                                .collect::<Vec<_>>(),
                        )
                    })
                    .collect(),
                mean_bonds_per_gel: mean(&|t| t.mean_bonds_per_gel),
                largest_cluster_fraction: mean(&|t| t.largest_cluster_fraction),
            }
        })
        .collect()
}

/// Index of the largest value.
fn argmax(x: &[f64]) -> usize {
    (0..x.len())
        .max_by(|&a, &b| x[a].total_cmp(&x[b]))
        .unwrap_or(0)
}

/// The families (c_d, phi_gel) of the sweep in the order they first appear, each on
/// increasing K_s and frequency, moduli floored at FLOOR x the point's top-frequency G'.
fn families(sweep: &[SweepPoint]) -> Vec<Family> {
    let omegas: Vec<f64> = sweep[0].points.iter().map(|q| q.omega).collect();
    let mut order: Vec<usize> = (0..omegas.len()).collect();
    order.sort_by(|&a, &b| omegas[a].total_cmp(&omegas[b]));
    let k_top = argmax(&omegas);
    let mut keys: Vec<(usize, f64, f64)> = Vec::new();
    for p in sweep {
        let k = (p.params.c_d, p.params.phi_gel, p.params.eta);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.iter()
        .map(|&(c_d, phi_gel, eta)| {
            let mut pts: Vec<&SweepPoint> = sweep
                .iter()
                .filter(|p| (p.params.c_d, p.params.phi_gel, p.params.eta) == (c_d, phi_gel, eta))
                .collect();
            pts.sort_by(|a, b| a.params.k_s.total_cmp(&b.params.k_s));
            let logs = |p: &SweepPoint, f: &dyn Fn(&Point) -> f64| -> Vec<f64> {
                let floor = FLOOR * p.points[k_top].g_storage.abs().max(1e-300);
                order
                    .iter()
                    .map(|&k| f(&p.points[k]).max(floor).ln())
                    .collect()
            };
            Family {
                c_d,
                phi_gel,
                eta,
                ln_k: pts.iter().map(|p| p.params.k_s.ln()).collect(),
                ln_w: order.iter().map(|&k| omegas[k].ln()).collect(),
                ln_gs: pts.iter().map(|p| logs(p, &|q| q.g_storage)).collect(),
                ln_gl: pts.iter().map(|p| logs(p, &|q| q.g_loss)).collect(),
            }
        })
        .collect()
}

/// The mappings the case fixes.
fn fixed(c: &crate::io::case::CalibrateSpec) -> Fixed {
    Fixed {
        ln_omega_scale: c.omega_scale.map(f64::ln),
        ln_g_scale: c.g_scale.map(f64::ln),
    }
}

/// Fit every family and pick the best; error when no measured point can be placed inside
/// the window (only with a given omega_scale, which validation refuses).
fn fit_sweep(fams: &[Family], curve: &Curve, fx: Fixed) -> Result<(Vec<Option<Solution>>, usize)> {
    let sols: Vec<Option<Solution>> = fams.iter().map(|f| fit::fit_family(f, curve, fx)).collect();
    let best = fit::best_family(&sols).ok_or_else(|| {
        Error::case(
            "calibrate.omega_scale",
            "no measured point falls inside the simulated frequency window under the given \
             time mapping; leave calibrate.omega_scale out to fit it",
        )
    })?;
    Ok((sols, best))
}

/// Jackknife over the realizations of the chosen family's K_s, s_omega, s_G and error,
/// and how often the free fit picks the same family.
#[derive(Debug, Clone, Serialize)]
pub struct Jackknife {
    /// Fits made (one per realization left out).
    pub fits: usize,
    /// Standard error of ln K_s (about the relative error of K_s).
    pub ln_k_s: f64,
    /// Standard error of ln s_omega.
    pub ln_omega_scale: f64,
    /// Standard error of ln s_G.
    pub ln_g_scale: f64,
    /// Standard error of the fit error.
    pub error: f64,
    /// Fits whose free choice of family was the chosen one.
    pub same_family: usize,
}

fn jackknife(
    pairs: &[Params],
    tasks: &[Task],
    nw: usize,
    reps: usize,
    chosen: usize,
    curve: &Curve,
    fx: Fixed,
) -> Option<Jackknife> {
    if reps < 3 {
        return None;
    }
    let mut xs: Vec<[f64; 4]> = Vec::new();
    let mut same = 0;
    for r in 0..reps {
        let fams = families(&sweep_points(pairs, tasks, nw, reps, Some(r)));
        let Ok((sols, best)) = fit_sweep(&fams, curve, fx) else {
            continue;
        };
        same += usize::from(best == chosen);
        if let Some(s) = &sols[chosen] {
            xs.push([
                s.best.ln_k,
                s.best.ln_omega_scale,
                s.best.ln_g_scale,
                s.best.error,
            ]);
        }
    }
    let n = xs.len() as f64;
    let sd = |k: usize| {
        let m = xs.iter().map(|x| x[k]).sum::<f64>() / n;
        ((n - 1.0) / n * xs.iter().map(|x| (x[k] - m).powi(2)).sum::<f64>()).sqrt()
    };
    Some(Jackknife {
        fits: xs.len(),
        ln_k_s: sd(0),
        ln_omega_scale: sd(1),
        ln_g_scale: sd(2),
        error: sd(3),
        same_family: same,
    })
}

// ---------------------------------------------------------------------------------------
// Warnings.
// ---------------------------------------------------------------------------------------

/// Mean and rms over the points inside of ln(G''/G') model minus measured (mean > 0: the
/// model is more viscous than the sample at the matched frequencies).
fn ratio_bias(m: &fit::Mapping) -> (f64, f64) {
    let d: Vec<f64> = (0..m.inside.len())
        .filter(|&i| m.inside[i])
        .map(|i| m.residual_loss[i] - m.residual_storage[i])
        .collect();
    let n = d.len().max(1) as f64;
    (
        d.iter().sum::<f64>() / n,
        (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
    )
}

/// The range of G''/G' the families reach anywhere in the window (at any K_s of the grid).
fn model_ratio_range(fams: &[Family]) -> (f64, f64) {
    let mut r = (f64::MAX, f64::MIN);
    for f in fams {
        for (gs, gl) in f.ln_gs.iter().zip(&f.ln_gl) {
            for (s, l) in gs.iter().zip(gl) {
                r = (r.0.min((l - s).exp()), r.1.max((l - s).exp()));
            }
        }
    }
    r
}

/// Everything a user should know about the fit, each with what would help.
fn warnings(
    c: &crate::io::case::CalibrateSpec,
    measured: &Measured,
    fams: &[Family],
    sol: &Solution,
    chosen: &Family,
    jk: Option<&Jackknife>,
) -> Vec<String> {
    let mut w = Vec::new();
    w.extend(coverage_warning(measured, sol, chosen));
    w.extend(sweep_edge_warnings(c, sol, chosen));
    if sol.omega_scale_at_window_edge {
        w.push(format!(
            "the time mapping s_omega = {:.4e} is held by the window: the best fit would move \
             measured points past one of its ends; extend the [saos] frequencies by half a \
             decade on both sides",
            sol.best.ln_omega_scale.exp()
        ));
    }
    w.extend(fit_error_warning(measured, fams, &sol.best));
    let ks = sol.best.ln_k.exp();
    let (klo, khi) = k_s_range(sol, jk);
    if (c.omega_scale.is_none() || c.g_scale.is_none()) && (klo / ks < 0.9 || khi / ks > 1.1) {
        w.push(format!(
            "K_s is poorly determined by this curve: every K_s from {klo:.4} to {khi:.4} fits \
             within the realizations' noise of the best error (the fitted scales trade off \
             against K_s); fix calibrate.omega_scale or calibrate.g_scale from an independent \
             measurement, widen the [saos] window or add realizations"
        ));
    }
    w
}

/// The measured points outside the simulated window under the fitted time mapping, if any.
fn coverage_warning(measured: &Measured, sol: &Solution, chosen: &Family) -> Option<String> {
    let m = &sol.best;
    let n = measured.omega.len();
    if m.covered() >= n {
        return None;
    }
    let s_omega = m.ln_omega_scale.exp();
    let (lo, hi) = chosen.window();
    let out: Vec<String> = (0..n)
        .filter(|&i| !m.inside[i])
        .map(|i| format!("{}", measured.omega[i]))
        .collect();
    Some(format!(
        "{} of {n} measured points fall outside the simulated window (model omega {:.4} .. \
         {:.4}) under the time mapping s_omega = {s_omega:.4e}: omega = [{}] (measured units) \
         are not in the fit; [saos] frequencies from {:.4} to {:.4} (model units) would cover \
         them all",
        n - m.covered(),
        lo.exp(),
        hi.exp(),
        out.join(", "),
        measured.omega[0] * s_omega,
        measured.omega[n - 1] * s_omega
    ))
}

/// The fitted parameters that lie at an end of their sweep (K_s, c_d, phi_gel, eta): the
/// optimum may lie beyond.
fn sweep_edge_warnings(
    c: &crate::io::case::CalibrateSpec,
    sol: &Solution,
    chosen: &Family,
) -> Vec<String> {
    let mut w = Vec::new();
    let ks = sol.best.ln_k.exp();
    if sol.k_s_at_low_edge || sol.k_s_at_high_edge {
        let (end, side) = match sol.k_s_at_low_edge {
            true => ("lower", "below"),
            false => ("upper", "above"),
        };
        w.push(format!(
            "the fitted K_s = {ks:.4} lies at the {end} end of calibrate.k_s {:?}: the optimum \
             may lie beyond it; extend the sweep {side}",
            c.k_s,
        ));
    }
    let edge = |v: usize, all: &[usize]| {
        all.len() > 1 && (v == *all.iter().min().unwrap() || v == *all.iter().max().unwrap())
    };
    if edge(chosen.c_d, &c.c_d) {
        w.push(format!(
            "the best c_d = {} is at an end of calibrate.c_d {:?}: add c_d = {} to the sweep \
             to see whether it fits better",
            chosen.c_d,
            c.c_d,
            if chosen.c_d == *c.c_d.iter().max().unwrap() {
                chosen.c_d + 1
            } else {
                chosen.c_d.saturating_sub(1).max(1)
            }
        ));
    }
    for (key, list, v, hint) in [
        (
            "phi_gel",
            &c.phi_gel,
            chosen.phi_gel,
            "within the measured gel content's uncertainty",
        ),
        ("eta", &c.eta, chosen.eta, "(the micro medium's viscosity)"),
    ] {
        if let Some(l) = list.as_ref().filter(|l| l.len() > 1) {
            let (lo, hi) = l
                .iter()
                .fold((f64::MAX, f64::MIN), |a, &p| (a.0.min(p), a.1.max(p)));
            if v == lo || v == hi {
                w.push(format!(
                    "the best {key} = {v} is at an end of calibrate.{key} {l:?}: widen the \
                     sweep {hint}"
                ));
            }
        }
    }
    w
}

/// When the fit error `m.error` exceeds [`MAX_ERROR`]: which way the model's G''/G' is off
/// and how far the swept networks reach.
fn fit_error_warning(measured: &Measured, fams: &[Family], m: &fit::Mapping) -> Option<String> {
    if m.error <= MAX_ERROR {
        return None;
    }
    let n = measured.omega.len();
    let (bias, rms) = ratio_bias(m);
    let (rlo, rhi) = model_ratio_range(fams);
    let (mlo, mhi) = (0..n)
        .map(|i| measured.g_loss[i] / measured.g_storage[i])
        .fold((f64::MAX, f64::MIN), |a, r| (a.0.min(r), a.1.max(r)));
    let side = if bias > 0.5 * rms {
        "the model is more viscous"
    } else if bias < -0.5 * rms {
        "the model is more elastic"
    } else {
        "its frequency dependence differs: too viscous at some frequencies, too elastic at \
         others"
    };
    Some(format!(
        "the fit error E = {:.3} (rms log residual) exceeds {MAX_ERROR} (a factor {:.2} per \
         point): the swept networks do not represent this curve. At the matched frequencies \
         the model's G''/G' is off by a factor {:.2} on average ({side}; mean factor {:.3}); \
         the measured G''/G' spans {mlo:.3} .. {mhi:.3}, the swept networks reach {rlo:.3} .. \
         {rhi:.3} in the window. What moves G''/G' in this model: docs/loss-tangent.md",
        m.error,
        m.error.exp(),
        rms.exp(),
        bias.exp(),
    ))
}

/// The K_s range over which the profile (best error at fixed K_s) stays within the
/// realizations' noise of the minimum: twice the jackknife error of E, at least 0.01.
fn k_s_range(sol: &Solution, jk: Option<&Jackknife>) -> (f64, f64) {
    let best = sol.best.error;
    let tol = jk.map_or(0.0, |j| 2.0 * j.error).max(0.01);
    let ks = sol.best.ln_k.exp();
    sol.profile
        .iter()
        .filter(|p| p.1 <= best + tol)
        .fold((ks, ks), |a, p| (a.0.min(p.0), a.1.max(p.0)))
}

// ---------------------------------------------------------------------------------------
// eta'_p of the calibrated network.
// ---------------------------------------------------------------------------------------

/// Scene `shear` of the network `p` (formed at rest, rate SHEAR_RATE, averaged over
/// SHEAR_STRAINS, `run.replicas` realizations) in `out`: rank 0 gets eta'_p and its
/// standard error. Collective.
fn measure_eta_p(case: &Case, world: &World, p: Params, out: &Path) -> Result<Option<(f64, f64)>> {
    let mut c = point_case(case, p);
    c.scene = SceneKind::Shear;
    c.saos = None;
    c.calibrate = None;
    c.flow = crate::io::case::FlowSpec {
        shear_rate: Some(SHEAR_RATE),
        ..Default::default()
    };
    c.time.steps = None;
    c.time.t_end = Some(SHEAR_STRAINS.1 / SHEAR_RATE);
    c.time.t_average_from = SHEAR_STRAINS.0 / SHEAR_RATE;
    std::fs::create_dir_all(out)
        .map_err(|e| Error::Io(format!("cannot create `{}`: {e}", out.display())))?;
    let v = crate::scene::model_shear::run(&c, world, out)?;
    Ok(v.and_then(|v| {
        Some((
            v["polymer_viscosity"].as_f64()?,
            v["polymer_viscosity_stderr"].as_f64()?,
        ))
    }))
}

/// Rank 0's value (or its error) on every rank. Collective. Rank 0 keeps its own error,
/// the others return [`Error::Relayed`] with its exit code (rank 0 prints it).
fn share<T: Serialize + serde::de::DeserializeOwned>(
    world: &World,
    root: Option<Result<T>>,
) -> Result<T> {
    // Only rank 0's text is read; its error stays with it, the others need its code.
    type Payload<T> = std::result::Result<T, i32>;
    let (payload, mut own): (Payload<T>, _) = match root {
        Some(Ok(v)) => (Ok(v), None),
        Some(Err(e)) => (Err(e.exit_code()), Some(e)),
        None => (Err(0), None),
    };
    let text = serde_json::to_string(&payload).unwrap_or_else(|e| {
        own = Some(Error::Parallel(format!(
            "rank 0's calibration does not encode: {e}"
        )));
        serde_json::to_string(&Payload::<T>::Err(4)).unwrap_or_default()
    });
    let all = world.all_gather_strings(&text);
    match serde_json::from_str::<Payload<T>>(&all[0]) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(code)) => {
            crate::error::mark_shared();
            Err(own.unwrap_or(Error::Relayed { code, rank: 0 }))
        }
        Err(e) => Err(Error::Parallel(format!(
            "rank 0's calibration did not decode: {e}"
        ))),
    }
}

// ---------------------------------------------------------------------------------------
// Plan and run.
// ---------------------------------------------------------------------------------------

/// Check a `calibrate.sweep_from` file against the case's sweep (validation).
pub fn check_sweep_from(case: &Case) -> Result<()> {
    let c = spec(case)?;
    if let Some(p) = &c.sweep_from {
        let omegas = saos_spec(case)?.frequencies()?;
        reuse::read(Path::new(p), &sweep(case)?, &omegas, case.run.replicas)?;
    }
    Ok(())
}

/// The measured curve of the case, checked against the simulated window, and how many of
/// its points fit inside it (under a given omega_scale, or under the best mapping when it
/// is fitted): at least 2. Errors name the key to change.
pub fn check_measured(case: &Case) -> Result<(Measured, usize)> {
    let c = spec(case)?;
    let omegas = saos_spec(case)?.frequencies()?;
    let measured = Measured::read(Path::new(&c.measured))?;
    let (lo, hi) = omegas
        .iter()
        .fold((f64::MAX, f64::MIN), |a, &w| (a.0.min(w), a.1.max(w)));
    let ln_scale = c.omega_scale.map(f64::ln);
    let n = fit::coverage(&measured.curve().ln_w, (lo.ln(), hi.ln()), ln_scale).0;
    let key = if c.omega_scale.is_some() {
        "calibrate.omega_scale"
    } else {
        "saos.omega_max"
    };
    if n < 2 {
        return Err(Error::case(
            key,
            format!(
                "at most {n} of the {} measured points (`{}`, omega {} .. {}) fit inside the \
                 simulated window {lo} .. {hi}{}; the fit needs at least 2: widen the [saos] \
                 frequencies{}",
                measured.omega.len(),
                measured.path.display(),
                measured.omega[0],
                measured.omega[measured.omega.len() - 1],
                c.omega_scale
                    .map_or(String::new(), |s| format!(" under omega_scale {s}")),
                if c.omega_scale.is_some() {
                    " or change calibrate.omega_scale"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok((measured, n))
}

/// The plan of a calibration (`--check`): sweep size, tasks, time steps, cost.
pub fn plan_lines(case: &Case) -> Result<Vec<(String, String)>> {
    match case.dim {
        2 => plan_dim::<2>(case),
        _ => plan_dim::<3>(case),
    }
}

/// The files a calibration reads, checked by its plan before anything runs: the measured
/// curve against the simulated window, `calibrate.sweep_from` against the sweep, and the
/// tensile case it rewrites.
fn check_files(case: &Case) -> Result<(Measured, usize)> {
    let measured = check_measured(case)?;
    check_sweep_from(case)?;
    if let Some(t) = &spec(case)?.tensile_case {
        load_tensile_case(Path::new(t))?;
    }
    Ok(measured)
}

fn plan_dim<const D: usize>(case: &Case) -> Result<Vec<(String, String)>> {
    let (measured, covered) = check_files(case)?;
    let c = spec(case)?;
    let s = saos_spec(case)?;
    let net = case
        .micro
        .as_ref()
        .and_then(|m| m.network.as_ref())
        .ok_or_else(|| Error::case("micro.network", "scene `calibrate` needs [micro.network]"))?;
    let omegas = s.frequencies()?;
    let pairs = sweep(case)?;
    let reps = case.run.replicas;
    let phis = c.phi_gel.clone().unwrap_or_else(|| vec![net.phi_gel]);
    let mut lines: Vec<(String, String)> = vec![
        ("scene".into(), "calibrate".into()),
        ("dimension".into(), D.to_string()),
        ("phi_gel of the sweep".into(), format!("{phis:?}")),
        (
            "sdpd.eta of the sweep".into(),
            format!("{:?}", c.eta.clone().unwrap_or_else(|| vec![case.sdpd.eta])),
        ),
        ("K_s of the sweep".into(), format!("{:?}", c.k_s)),
        ("c_d of the sweep".into(), format!("{:?}", c.c_d)),
        (
            "frequencies (the simulated window)".into(),
            format!("{omegas:.4?}"),
        ),
        ("realizations".into(), reps.to_string()),
        ("sweep points".into(), pairs.len().to_string()),
        (
            "tasks".into(),
            format!(
                "{} (sweep point x frequency x realization)",
                pairs.len() * omegas.len() * reps
            ),
        ),
    ];
    lines.extend(cost_lines::<D>(case, net, &omegas, &phis)?);
    lines.extend(measured_lines(&measured, &omegas, covered));
    let show = |v: Option<f64>| v.map_or("fitted".to_string(), |x| format!("{x:.6e} (given)"));
    lines.push((
        "omega_scale, g_scale".into(),
        format!("{}, {}", show(c.omega_scale), show(c.g_scale)),
    ));
    if let Some(t) = &c.tensile_case {
        lines.push(("tensile case".into(), t.clone()));
    }
    Ok(lines)
}

/// `--check` lines of the sweep's cost for the network `net` at the frequencies `omegas`
/// and gel contents `phis`: the step and the steps per realization of each (K_s, eta), the
/// particles per realization, and the total in particle-steps and core-seconds.
fn cost_lines<const D: usize>(
    case: &Case,
    net: &crate::io::case::NetworkSpec,
    omegas: &[f64],
    phis: &[f64],
) -> Result<Vec<(String, String)>> {
    let c = spec(case)?;
    let s = saos_spec(case)?;
    let mut lines = Vec::new();
    let mut n = 0;
    let mut total = 0.0;
    let cycles = (s.cycles + s.transient_cycles) as f64;
    let etas = c.eta.clone().unwrap_or_else(|| vec![case.sdpd.eta]);
    for (&k, &eta) in c.k_s.iter().flat_map(|k| etas.iter().map(move |e| (k, e))) {
        let pc = point_case(
            case,
            Params {
                k_s: k,
                c_d: c.c_d[0],
                phi_gel: phis[0],
                eta,
            },
        );
        let setup = crate::scene::setup::build::<D>(&pc, 0)?;
        let dt = setup.system.dt();
        let (limit, which) = setup.limits.min();
        n = setup.system.particles.len();
        let saos_steps: f64 = omegas
            .iter()
            .map(|w| {
                let span = 2.0 * std::f64::consts::PI / w / s.spans_per_cycle as f64;
                cycles * s.spans_per_cycle as f64 * (span / dt * (1.0 - 1e-12)).ceil().max(1.0)
            })
            .sum();
        let form_steps = (net.equilibration_time / dt).ceil() + (net.formation_time / dt).ceil();
        lines.push((
            format!("K_s {k}, eta {eta}: dt"),
            format!(
                "{dt:.4e} ({which} limit {limit:.4e}); {saos_steps:.0} SAOS + <= \
                 {form_steps:.0} formation steps per realization"
            ),
        ));
        total += (c.c_d.len() * phis.len() * case.run.replicas) as f64
            * (saos_steps + form_steps)
            * n as f64;
    }
    let rate = crate::scene::cost::micro_rate(D);
    lines.push(("particles per realization".into(), n.to_string()));
    lines.push((
        "cost estimate".into(),
        format!(
            "{total:.3e} particle-steps (~{:.0} core-seconds at {rate:.1e} particle-steps/s)",
            total / rate
        ),
    ));
    Ok(lines)
}

/// `--check` lines of the measured curve against the simulated window `omegas` (`covered`
/// of its points can be fitted).
fn measured_lines(measured: &Measured, omegas: &[f64], covered: usize) -> Vec<(String, String)> {
    let nm = measured.omega.len();
    let (lo, hi) = omegas
        .iter()
        .fold((f64::MAX, f64::MIN), |a, &w| (a.0.min(w), a.1.max(w)));
    vec![
        (
            "measured".into(),
            format!(
                "{} ({nm} rows, omega {} .. {})",
                measured.path.display(),
                measured.omega[0],
                measured.omega[nm - 1]
            ),
        ),
        (
            "window".into(),
            format!(
                "{:.2} decades simulated, {:.2} measured: {covered} of {nm} points can be \
                 fitted{}",
                (hi / lo).log10(),
                (measured.omega[nm - 1] / measured.omega[0]).log10(),
                if covered < nm {
                    " (widen the [saos] frequencies to fit them all)"
                } else {
                    ""
                }
            ),
        ),
    ]
}

/// Run the scene; rank 0 returns the summary's `final` figures.
pub fn run(case: &Case, world: &World, out: &Path) -> Result<Option<serde_json::Value>> {
    match case.dim {
        2 => run_dim::<2>(case, world, out),
        _ => run_dim::<3>(case, world, out),
    }
}

/// What rank 0 makes of the sweep.
struct Analysis {
    sweep: Vec<SweepPoint>,
    families: Vec<Family>,
    solutions: Vec<Option<Solution>>,
    chosen: usize,
    jackknife: Option<Jackknife>,
    law: Option<PowerLaw>,
    left_out: Vec<serde_json::Value>,
}

impl Analysis {
    fn params(&self) -> Params {
        let f = &self.families[self.chosen];
        let s = self.solutions[self.chosen]
            .as_ref()
            .expect("the chosen family has a fit");
        Params {
            k_s: s.best.ln_k.exp(),
            c_d: f.c_d,
            phi_gel: f.phi_gel,
            eta: f.eta,
        }
    }

    fn best(&self) -> &Solution {
        self.solutions[self.chosen]
            .as_ref()
            .expect("the chosen family has a fit")
    }
}

/// Power law at the top frequency over the sweep points with G' > 0 there (reported as the
/// paper does; None when it cannot be fitted).
fn power_law(sweep: &[SweepPoint], omegas: &[f64]) -> (Option<PowerLaw>, Vec<serde_json::Value>) {
    let k_top = argmax(omegas);
    let mut fitted = Vec::new();
    let mut left_out = Vec::new();
    for p in sweep {
        let g = p.points[k_top].g_storage;
        if g > 0.0 {
            fitted.push((p.params.k_s, p.params.c_d, g));
        } else {
            left_out.push(json!({"k_s": p.params.k_s, "c_d": p.params.c_d, "phi_gel": p.params.phi_gel, "g_storage": g}));
        }
    }
    (PowerLaw::fit(&fitted, omegas[k_top]).ok(), left_out)
}

fn analyse(
    case: &Case,
    tasks: &[Task],
    pairs: &[Params],
    omegas: &[f64],
    curve: &Curve,
) -> Result<Analysis> {
    let c = spec(case)?;
    let reps = case.run.replicas;
    let nw = omegas.len();
    let sweep = sweep_points(pairs, tasks, nw, reps, None);
    let fams = families(&sweep);
    let fx = fixed(c);
    let (solutions, chosen) = fit_sweep(&fams, curve, fx)?;
    let jackknife = jackknife(pairs, tasks, nw, reps, chosen, curve, fx);
    let (law, left_out) = power_law(&sweep, omegas);
    for (f, s) in fams.iter().zip(&solutions) {
        if let Some(s) = s {
            log::info!(
                "c_d {}, phi_gel {}: K_s {:.4}, s_omega {:.4e}, s_G {:.4e}: error {:.4} over {} \
                 points",
                f.c_d,
                f.phi_gel,
                s.best.ln_k.exp(),
                s.best.ln_omega_scale.exp(),
                s.best.ln_g_scale.exp(),
                s.best.error,
                s.best.covered()
            );
        }
    }
    Ok(Analysis {
        sweep,
        families: fams,
        solutions,
        chosen,
        jackknife,
        law,
        left_out,
    })
}

fn run_dim<const D: usize>(
    case: &Case,
    world: &World,
    out: &Path,
) -> Result<Option<serde_json::Value>> {
    // Every rank has checked the plan (every sweep point's time step) before the scene
    // started (`scene::run`), so a refused sweep point stops them all.
    let c = spec(case)?;
    let omegas = saos_spec(case)?.frequencies()?;
    let (measured, _) = check_measured(case)?;
    let curve = measured.curve();
    let pairs = sweep(case)?;
    let reps = case.run.replicas;
    // A failure on rank 0 alone (reading `sweep_from`, the fit) reaches every rank through
    // `share` below, so no rank waits for the others in the collective eta'_p runs.
    let tasks: Option<Result<Vec<Task>>> = match &c.sweep_from {
        Some(p) => (world.rank() == 0).then(|| reuse::read(Path::new(p), &pairs, &omegas, reps)),
        None => run_tasks::<D>(case, world, &pairs, &omegas)?.map(Ok),
    };
    let analysis = tasks.as_ref().map(|t| {
        t.as_ref()
            .map_err(Error::clone)
            .and_then(|t| analyse(case, t, &pairs, &omegas, &curve))
    });
    // Rank 0's choice, or its error, on every rank (the eta'_p runs are collective).
    let params = share(
        world,
        analysis
            .as_ref()
            .map(|a| a.as_ref().map(Analysis::params).map_err(Error::clone)),
    )?;
    let (analysis, tasks) = (analysis.transpose()?, tasks.transpose()?);
    log::info!("measuring eta'_p of the calibrated network (scene shear, rate {SHEAR_RATE})");
    let eta_p = measure_eta_p(case, world, params, &out.join("eta-p"))?;
    let (Some(a), Some(tasks)) = (analysis, tasks) else {
        return Ok(None);
    };
    report(case, c, &measured, &omegas, &a, &tasks, eta_p, out).map(Some)
}

/// `calibration.csv`: every sweep point's mean moduli.
fn write_sweep(out: &Path, sweep: &[SweepPoint]) -> Result<()> {
    let mut csv = Csv::create(
        &out.join("calibration.csv"),
        &[
            "k_s",
            "c_d",
            "omega",
            "g_storage",
            "g_loss",
            "g_storage_err",
            "g_loss_err",
            "phi_gel",
            "eta",
        ],
    )?;
    for p in sweep {
        for q in &p.points {
            csv.row(&[
                p.params.k_s,
                p.params.c_d as f64,
                q.omega,
                q.g_storage,
                q.g_loss,
                q.g_storage_err,
                q.g_loss_err,
                p.params.phi_gel,
                p.params.eta,
            ])?;
        }
    }
    csv.flush()
}

/// Per measured point: the data, its model frequency, the fitted moduli in the measured
/// units and the log residuals (null outside the window); the points inside are also
/// written as `calibration-fit.csv`.
fn point_report(
    out: &Path,
    measured: &Measured,
    m: &fit::Mapping,
) -> Result<Vec<serde_json::Value>> {
    let (so, sg) = (m.ln_omega_scale.exp(), m.ln_g_scale.exp());
    let mut csv = Csv::create(
        &out.join("calibration-fit.csv"),
        &[
            "omega",
            "g_storage",
            "g_loss",
            "omega_model",
            "inside",
            "g_storage_fit",
            "g_loss_fit",
            "residual_storage",
            "residual_loss",
        ],
    )?;
    let mut rows = Vec::new();
    for i in 0..measured.omega.len() {
        let row = [
            measured.omega[i],
            measured.g_storage[i],
            measured.g_loss[i],
            measured.omega[i] * so,
            f64::from(u8::from(m.inside[i])),
            m.model_ln_storage[i].exp() / sg,
            m.model_ln_loss[i].exp() / sg,
            m.residual_storage[i],
            m.residual_loss[i],
        ];
        if m.inside[i] {
            csv.row(&row)?;
        }
        rows.push(json!({
            "omega": row[0], "g_storage": row[1], "g_loss": row[2], "omega_model": row[3],
            "inside": m.inside[i], "g_storage_fit": m.inside[i].then_some(row[5]),
            "g_loss_fit": m.inside[i].then_some(row[6]),
            "residual_storage": m.inside[i].then_some(row[7]),
            "residual_loss": m.inside[i].then_some(row[8]),
        }));
    }
    csv.flush()?;
    Ok(rows)
}

/// The JSON of one family's solution.
fn family_json(f: &Family, s: &Option<Solution>) -> serde_json::Value {
    match s {
        None => json!({"c_d": f.c_d, "phi_gel": f.phi_gel, "eta": f.eta, "fit": null}),
        Some(s) => json!({
            "c_d": f.c_d,
            "phi_gel": f.phi_gel,
            "eta": f.eta,
            "k_s": s.best.ln_k.exp(),
            "omega_scale": s.best.ln_omega_scale.exp(),
            "g_scale": s.best.ln_g_scale.exp(),
            "error": s.best.error,
            "covered": s.best.covered(),
            "k_s_at_low_edge": s.k_s_at_low_edge,
            "k_s_at_high_edge": s.k_s_at_high_edge,
            "omega_scale_at_window_edge": s.omega_scale_at_window_edge,
            "profile": s.profile.iter().map(|(k, e)| json!({"k_s": k, "error": e})).collect::<Vec<_>>(),
        }),
    }
}

#[allow(clippy::too_many_arguments)]
fn report(
    case: &Case,
    c: &crate::io::case::CalibrateSpec,
    measured: &Measured,
    omegas: &[f64],
    a: &Analysis,
    tasks: &[Task],
    eta_p: Option<(f64, f64)>,
    out: &Path,
) -> Result<serde_json::Value> {
    write_sweep(out, &a.sweep)?;
    let pairs: Vec<Params> = a.sweep.iter().map(|q| q.params).collect();
    reuse::write(out, &pairs, tasks, omegas.len() * case.run.replicas)?;
    let p = a.params();
    let sol = a.best();
    let m = &sol.best;
    let (so, sg) = (m.ln_omega_scale.exp(), m.ln_g_scale.exp());
    let points = point_report(out, measured, m)?;
    let warns = warnings(
        c,
        measured,
        &a.families,
        sol,
        &a.families[a.chosen],
        a.jackknife.as_ref(),
    );
    for w in &warns {
        log::warn!("calibration: {w}");
    }
    log::info!(
        "calibrated: K_s = {:.4}, c_d = {}, phi_gel = {}, s_omega = {so:.4e} (model frequency \
         per measured unit), s_G = {sg:.4e} (model stress per measured unit): error {:.4} over \
         {} of {} points{}",
        p.k_s,
        p.c_d,
        p.phi_gel,
        m.error,
        m.covered(),
        measured.omega.len(),
        eta_p.map_or(String::new(), |(e, s)| format!(
            "; eta'_p = {e:.4} +- {s:.2}"
        ))
    );
    let tensile_out = match &c.tensile_case {
        Some(t) => Some(write_tensile(
            case,
            t,
            p,
            (so, sg, measured.si),
            eta_p,
            out,
        )?),
        None => None,
    };
    let jk = a.jackknife.as_ref();
    let report = json!({
        "objective": "rms over the measured points inside the simulated window and over G' and \
                      G'' of ln G_model(s_omega omega) - ln(s_G G_measured)",
        "max_error": MAX_ERROR,
        "chosen": chosen_json(c, measured, a, eta_p),
        "units": {
            "time": so,
            "micro_stress": 1.0 / sg,
            "measured_omega": if measured.si { "rad/s" } else { "measured units" },
            "measured_stress": if measured.si { "Pa" } else { "measured units" },
            "note": "one model time unit is `time` measured time units (s when omega is in rad/s); \
                     one micro stress unit is `micro_stress` measured stress units (Pa when G is in Pa)",
        },
        "jackknife": jk,
        "warnings": warns,
        "points": points,
        "families": a.families.iter().zip(&a.solutions).map(|(f, s)| family_json(f, s)).collect::<Vec<_>>(),
        "fit": a.law,
        "left_out_of_fit": a.left_out,
        "measured": {"file": c.measured, "omega": measured.omega, "g_storage": measured.g_storage, "g_loss": measured.g_loss},
        "omegas": omegas,
        "eta_p_micro": eta_p.map(|(e, s)| json!({"value": e, "stderr": s, "shear_rate": SHEAR_RATE,
            "strains": [SHEAR_STRAINS.0, SHEAR_STRAINS.1], "replicas": case.run.replicas})),
        "sweep": a.sweep.iter().map(|q| json!({
            "k_s": q.params.k_s, "c_d": q.params.c_d, "phi_gel": q.params.phi_gel,
            "g_storage_top": q.points[argmax(omegas)].g_storage,
            "mean_bonds_per_gel": q.mean_bonds_per_gel,
            "largest_cluster_fraction": q.largest_cluster_fraction,
        })).collect::<Vec<_>>(),
        "realizations": case.run.replicas,
        "calibrated_tensile_case": tensile_out.as_ref().map(|_| "calibrated-tensile.toml"),
    });
    write_json(&out.join("calibration.json"), &report)?;
    let saos_cost: u64 = tasks.iter().map(|t| t.fit.cost).sum();
    let formation_cost: u64 = tasks.iter().map(|t| t.formation_cost).sum();
    Ok(json!({
        "k_s": p.k_s,
        "c_d": p.c_d,
        "phi_gel": p.phi_gel,
        "eta": p.eta,
        "omega_scale": so,
        "g_scale": sg,
        "error": m.error,
        "score": m.error,
        "eta_p_micro": eta_p.map(|e| e.0),
        "warnings": report["warnings"].as_array().map_or(0, Vec::len),
        "fit": a.law.as_ref().map(|l| json!({"c": l.c, "a": l.a, "b": l.b, "residual_rms_log": l.residual_rms_log})),
        "sweep_points": a.sweep.len(),
        "tasks": tasks.len(),
        "saos_particle_steps": saos_cost,
        "formation_particle_steps": formation_cost,
        "cost_particle_steps": saos_cost + formation_cost,
    }))
}

/// The chosen network and scales of `calibration.json`, with their uncertainties.
fn chosen_json(
    c: &crate::io::case::CalibrateSpec,
    measured: &Measured,
    a: &Analysis,
    eta_p: Option<(f64, f64)>,
) -> serde_json::Value {
    let p = a.params();
    let sol = a.best();
    let m = &sol.best;
    let jk = a.jackknife.as_ref();
    let k_range = k_s_range(sol, jk);
    json!({
        "k_s": p.k_s, "c_d": p.c_d, "phi_gel": p.phi_gel, "eta": p.eta,
        "omega_scale": m.ln_omega_scale.exp(), "g_scale": m.ln_g_scale.exp(),
        "omega_scale_given": c.omega_scale.is_some(), "g_scale_given": c.g_scale.is_some(),
        "error": m.error, "score": m.error,
        "covered": m.covered(), "points": measured.omega.len(),
        "k_s_rel_err": jk.map(|j| j.ln_k_s),
        "k_s_range": [k_range.0, k_range.1], "omega_scale_rel_err": jk.map(|j| j.ln_omega_scale),
        "g_scale_rel_err": jk.map(|j| j.ln_g_scale),
        "eta_p_micro": eta_p.map(|e| e.0), "eta_p_micro_err": eta_p.map(|e| e.1),
    })
}

/// Write `calibrated-tensile.toml` from the tensile case `t`.
fn write_tensile(
    case: &Case,
    t: &str,
    p: Params,
    (so, sg, si): (f64, f64, bool),
    eta_p: Option<(f64, f64)>,
    out: &Path,
) -> Result<std::path::PathBuf> {
    let c = spec(case)?;
    let src = Path::new(t);
    let (tensile, _) = load_tensile_case(src)?;
    let diff = tensile_case::medium_differences(case, &tensile);
    if !diff.is_empty() {
        log::warn!(
            "the tensile case `{t}` differs from the calibration case in {}: the calibrated \
             network and eta'_p hold for the calibration's micro box and medium",
            diff.join(", ")
        );
    }
    let path = out.join("calibrated-tensile.toml");
    let header = format!(
        "# Calibrated by lhmm-mpi scene `calibrate` against {}: micro.network k_s = {}, c_d = \
         {}, phi_gel = {}{}\n# (the header of {t}, which described its uncalibrated network, \
         is replaced; the rest is kept). Time mapping: one model time unit = {so:.6e} \
         measured time units; stress mapping: one micro stress unit = {:.6e} measured \
         stress units.\n\n",
        c.measured,
        p.k_s,
        p.c_d,
        p.phi_gel,
        eta_p.map_or(String::new(), |(e, s)| format!(
            ", coupling.eta_p_micro = {e} +- {s:.3} (scene shear of this network at rate \
             {SHEAR_RATE}, strains {}-{})",
            SHEAR_STRAINS.0, SHEAR_STRAINS.1
        )),
        1.0 / sg
    );
    let cal = Calibrated {
        k_s: p.k_s,
        c_d: p.c_d,
        phi_gel: p.phi_gel,
        eta: p.eta,
        eta_p_micro: eta_p.map(|e| e.0),
        // Units only from a curve in rad/s and Pa: a normalised curve's scales are no SI.
        time_unit: si.then_some(so),
        g_scale: si.then_some(sg),
    };
    if !si {
        log::info!(
            "the measured curve names no SI columns ({}): calibrated-tensile.toml gets no \
             [units]",
            measured::SI_COLUMNS.join(", ")
        );
    }
    write_calibrated_tensile(src, &path, &header, &cal)?;
    log::info!("wrote {}", path.display());
    Ok(path)
}

/// A fit of a written sweep against a measured curve (see [`refit`]).
#[derive(Debug, Clone)]
pub struct Refit {
    /// The families of the sweep.
    pub families: Vec<Family>,
    /// Each family's solution.
    pub solutions: Vec<Option<Solution>>,
    /// The chosen family.
    pub chosen: usize,
    /// The warnings the scene would give (without the realizations' noise).
    pub warnings: Vec<String>,
}

/// Fit the sweep of a `calibration.csv` (mean moduli of every sweep point) to `measured`
/// with the mappings and sweep of `c`: the scene's fit and warnings without simulating
/// again (no jackknife: the file holds the means only).
pub fn refit(csv: &Path, c: &crate::io::case::CalibrateSpec, measured: &Measured) -> Result<Refit> {
    let text = std::fs::read_to_string(csv)
        .map_err(|e| Error::Io(format!("cannot read `{}`: {e}", csv.display())))?;
    let mut sweep: Vec<SweepPoint> = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse().unwrap_or(f64::NAN))
            .collect();
        if v.len() < 9 || v.iter().any(|x| !x.is_finite()) {
            return Err(Error::Io(format!(
                "`{}` line {}: not a calibration.csv row",
                csv.display(),
                n + 1
            )));
        }
        let params = Params {
            k_s: v[0],
            c_d: v[1] as usize,
            phi_gel: v[7],
            eta: v[8],
        };
        let point = Point {
            omega: v[2],
            g_storage: v[3],
            g_loss: v[4],
            g_storage_err: v[5],
            g_loss_err: v[6],
        };
        match sweep.last_mut() {
            Some(p) if p.params == params => p.points.push(point),
            _ => sweep.push(SweepPoint {
                params,
                points: vec![point],
                mean_bonds_per_gel: 0.0,
                largest_cluster_fraction: 0.0,
            }),
        }
    }
    if sweep.is_empty() {
        return Err(Error::Io(format!(
            "`{}` has no sweep points",
            csv.display()
        )));
    }
    let families = families(&sweep);
    let (solutions, chosen) = fit_sweep(&families, &measured.curve(), fixed(c))?;
    let sol = solutions[chosen]
        .as_ref()
        .expect("the chosen family has a fit");
    let warnings = warnings(c, measured, &families, sol, &families[chosen], None);
    Ok(Refit {
        families,
        solutions,
        chosen,
        warnings,
    })
}
