//! Scene `calibrate`: pick the network's bond strength K_s and crosslinking degree c_d that
//! reproduce a measured G'(omega), G''(omega) (the paper's SAOS calibration).
//!
//! 1. **Sweep.** SAOS of the network (the case's `[micro.network]`: phi_gel, r0, r_c, ...)
//!    at every (K_s, c_d) of `calibrate.k_s` x `calibrate.c_d`, over the `[saos]`
//!    frequencies and `run.replicas` realizations. Every (K_s, c_d, frequency, realization)
//!    is an independent task spread over the ranks round-robin
//!    ([`crate::parallel::distribute`]); tasks are ordered sweep point, frequency,
//!    realization, so a rank forms each network realization it needs once and every task
//!    starts from that pristine realization, formed from the stream (seed, realization):
//!    the results are the same bits on any number of ranks. Realization r of every sweep
//!    point starts from the same equilibrated fluid and gel selection (common random
//!    numbers), so the sweep's trends are smoother than independent draws would give; a
//!    sweep point is the same bits as scene `saos` run with that K_s and c_d.
//! 2. **Power law.** G' at the top frequency of every sweep point is fitted by least
//!    squares in logs to G' = C K_s^a c_d^b (the paper finds a ~ 1, b ~ 1.4); points with
//!    G' <= 0 are left out (with a warning). With a single c_d only C and a are fitted.
//! 3. **Measured curve.** The CSV (`omega,g_storage,g_loss`, any units) is brought to model
//!    units (G x `g_scale`, omega x `omega_scale`; by default omega_scale maps the highest
//!    measured frequency onto the highest SAOS frequency) and interpolated linearly in
//!    log-log onto the SAOS frequencies (which must lie inside the measured range). From
//!    it: G'_m at the top frequency, the log-log slope s_m of G'(omega) (least squares over
//!    the SAOS frequencies) and the ratios G''/G' at every frequency.
//! 4. **Choice.** For each c_d of the sweep, K_s(c_d) = (G'_m / (C c_d^b))^(1/a) from the
//!    fitted power law (so K_s can lie between grid points). The sweep's shape at that
//!    c_d — its slope s and its ln(G''/G') at every frequency — is interpolated linearly in
//!    ln K_s between the grid points around K_s(c_d) (held at the end value outside the
//!    grid, flagged `k_s_in_sweep = false`). The score of c_d is
//!    sqrt((s - s_m)^2 + mean_k (ln(G''/G')_k - ln(G''/G')_m,k)^2), a distance in log
//!    units; the c_d with the lowest score wins, with its K_s(c_d). Model moduli below
//!    1e-3 of the sweep point's top-frequency G' are floored there before taking logs (a
//!    network too floppy to carry G' at a low frequency then scores badly instead of
//!    failing). Each candidate also reports `k_s_sweep`, the K_s at which the sweep's own
//!    top-frequency G' at that c_d (log-log between grid points) equals the measured one:
//!    not used in the choice, it shows what the power law's lack of fit costs in K_s.
//!
//! Writes `calibration.csv` (`k_s,c_d,omega,g_storage,g_loss,g_storage_err,g_loss_err`,
//! every sweep point, the mean over realizations), `calibration.json` (the fit, the
//! measured figures, each c_d's K_s and score, the choice and what the chosen model
//! gives) and, with `calibrate.tensile_case`, `calibrated-tensile.toml`: that case with
//! micro.network k_s, c_d and phi_gel replaced and everything else kept.

use crate::io::case::{Case, SceneKind};
use crate::io::output::{write_json, Csv};
use crate::micro::model::{MicroModel, ModelState};
use crate::micro::network::Network;
use crate::micro::registry;
use crate::micro::saos::oscillate;
use crate::parallel::World;
use crate::scene::saos::{combine, frequencies, Fit, Point};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Model moduli below this fraction of the sweep point's top-frequency G' are floored
/// there before logs are taken.
pub const FLOOR: f64 = 1e-3;

/// Particle-steps per second and core of the 2D network box (README, bench-network), for
/// the plan's wall-time estimate.
const RATE_2D: f64 = 1.3e6;
/// The same for the 3D box.
const RATE_3D: f64 = 2.4e5;

const KEY: &str = "calibrate.measured";

// ---------------------------------------------------------------------------------------
// The measured curve.
// ---------------------------------------------------------------------------------------

/// A measured G'(omega), G''(omega), in its own units, sorted by frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// The file it was read from.
    pub path: PathBuf,
    /// Angular frequencies, increasing.
    pub omega: Vec<f64>,
    /// Storage moduli.
    pub g_storage: Vec<f64>,
    /// Loss moduli.
    pub g_loss: Vec<f64>,
}

/// The measured curve in model units on the SAOS frequencies, and the figures the
/// calibration matches.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// Model frequency per measured frequency unit (given or derived).
    pub omega_scale: f64,
    /// Whether omega_scale was given (else derived from the highest frequencies).
    pub omega_scale_given: bool,
    /// Model stress per measured stress unit.
    pub g_scale: f64,
    /// The SAOS frequencies [model units].
    pub omegas: Vec<f64>,
    /// Measured G' on them [model units].
    pub g_storage: Vec<f64>,
    /// Measured G'' on them [model units].
    pub g_loss: Vec<f64>,
    /// G' at the top SAOS frequency [model units].
    pub g_storage_top: f64,
    /// Log-log slope of G'(omega) (least squares over the SAOS frequencies).
    pub slope: f64,
    /// G''/G' at every SAOS frequency.
    pub ratio: Vec<f64>,
}

impl Measured {
    /// Read a CSV with a header naming (at least) `omega`, `g_storage` and `g_loss`, in any
    /// order; blank lines and lines starting with `#` are skipped. Every value must be
    /// finite and > 0, frequencies distinct, at least two rows. Errors name
    /// `calibrate.measured` and the file.
    pub fn read(path: &Path) -> Result<Self> {
        Self::read_as(path, KEY)
    }

    /// [`Self::read`] for the case key `key` (named in the errors).
    pub fn read_as(path: &Path, key: &str) -> Result<Self> {
        let shown = path.display();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::case(
                key,
                format!("cannot read the measured curve `{shown}`: {e}"),
            )
        })?;
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let (_, header) = lines.next().ok_or_else(|| {
            Error::case(
                key,
                format!("`{shown}` is empty; it needs a header `omega,g_storage,g_loss` and rows"),
            )
        })?;
        let names: Vec<String> = header
            .split(',')
            .map(|h| h.trim().trim_matches('"').to_string())
            .collect();
        let column = |name: &str| {
            names.iter().position(|n| n == name).ok_or_else(|| {
                Error::case(
                    key,
                    format!(
                        "`{shown}` has no column `{name}`: its header must name omega, \
                         g_storage and g_loss (comma-separated), found `{header}`"
                    ),
                )
            })
        };
        let cols = [column("omega")?, column("g_storage")?, column("g_loss")?];
        let mut rows: Vec<[f64; 3]> = Vec::new();
        for (line, l) in lines {
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if fields.len() != names.len() {
                return Err(Error::case(
                    key,
                    format!(
                        "`{shown}` line {line}: {} fields, the header has {}",
                        fields.len(),
                        names.len()
                    ),
                ));
            }
            let mut row = [0.0; 3];
            for (k, &c) in cols.iter().enumerate() {
                let v: f64 = fields[c].parse().map_err(|_| {
                    Error::case(
                        key,
                        format!(
                            "`{shown}` line {line}: `{}` in column {} is not a number",
                            fields[c], names[c]
                        ),
                    )
                })?;
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::case(
                        key,
                        format!(
                            "`{shown}` line {line}: {} = {v}; every omega, g_storage and \
                             g_loss must be finite and > 0 (they are compared in logs)",
                            names[c]
                        ),
                    ));
                }
                row[k] = v;
            }
            rows.push(row);
        }
        if rows.len() < 2 {
            return Err(Error::case(
                key,
                format!(
                    "`{shown}` has {} data rows; the measured curve needs at least 2",
                    rows.len()
                ),
            ));
        }
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        if let Some(w) = rows.windows(2).find(|w| w[0][0] == w[1][0]) {
            return Err(Error::case(
                key,
                format!("`{shown}` lists omega = {} twice", w[0][0]),
            ));
        }
        Ok(Measured {
            path: path.to_path_buf(),
            omega: rows.iter().map(|r| r[0]).collect(),
            g_storage: rows.iter().map(|r| r[1]).collect(),
            g_loss: rows.iter().map(|r| r[2]).collect(),
        })
    }

    /// The curve in model units interpolated (linearly in log-log) onto the SAOS
    /// frequencies `omegas`, which must lie inside the scaled measured range.
    pub fn on_frequencies(
        &self,
        omegas: &[f64],
        g_scale: f64,
        omega_scale: Option<f64>,
    ) -> Result<Target> {
        let top = omegas.iter().cloned().fold(f64::MIN, f64::max);
        let w_max = *self.omega.last().expect("at least two rows");
        let scale = omega_scale.unwrap_or(top / w_max);
        let lw: Vec<f64> = self.omega.iter().map(|w| (w * scale).ln()).collect();
        let (lo, hi) = (lw[0], lw[lw.len() - 1]);
        let ln_gs: Vec<f64> = self.g_storage.iter().map(|g| g.ln()).collect();
        let ln_gl: Vec<f64> = self.g_loss.iter().map(|g| g.ln()).collect();
        let mut gs = Vec::with_capacity(omegas.len());
        let mut gl = Vec::with_capacity(omegas.len());
        for &w in omegas {
            let x = w.ln();
            if x < lo - 1e-9 || x > hi + 1e-9 {
                return Err(Error::case(
                    if omega_scale.is_some() {
                        "calibrate.omega_scale"
                    } else {
                        KEY
                    },
                    format!(
                        "the SAOS frequency {w} lies outside the measured range {} .. {} \
                         (`{}`: {} .. {} x omega_scale {scale}); choose saos frequencies \
                         inside it or another calibrate.omega_scale",
                        lo.exp(),
                        hi.exp(),
                        self.path.display(),
                        self.omega[0],
                        w_max
                    ),
                ));
            }
            let x = x.clamp(lo, hi);
            gs.push(g_scale * interpolate(&lw, &ln_gs, x).0.exp());
            gl.push(g_scale * interpolate(&lw, &ln_gl, x).0.exp());
        }
        let k_top = argmax(omegas);
        let lx: Vec<f64> = omegas.iter().map(|w| w.ln()).collect();
        let ly: Vec<f64> = gs.iter().map(|g| g.ln()).collect();
        Ok(Target {
            omega_scale: scale,
            omega_scale_given: omega_scale.is_some(),
            g_scale,
            omegas: omegas.to_vec(),
            g_storage_top: gs[k_top],
            slope: line(&lx, &ly).1,
            ratio: gl.iter().zip(&gs).map(|(l, s)| l / s).collect(),
            g_storage: gs,
            g_loss: gl,
        })
    }
}

/// Index of the largest value.
fn argmax(x: &[f64]) -> usize {
    (0..x.len())
        .max_by(|&a, &b| x[a].total_cmp(&x[b]))
        .unwrap_or(0)
}

/// Linear interpolation of y(x) at `at` over increasing `xs`, held at the end values
/// outside; also whether `at` lies inside (within a relative 1e-9 of the range).
fn interpolate(xs: &[f64], ys: &[f64], at: f64) -> (f64, bool) {
    let n = xs.len();
    if n == 1 {
        return (ys[0], (at - xs[0]).abs() <= 1e-9 * xs[0].abs().max(1.0));
    }
    let tol = 1e-9 * (xs[n - 1] - xs[0]).abs().max(1e-300);
    let inside = at >= xs[0] - tol && at <= xs[n - 1] + tol;
    if at <= xs[0] {
        return (ys[0], inside);
    }
    if at >= xs[n - 1] {
        return (ys[n - 1], inside);
    }
    let j = xs.partition_point(|&x| x <= at).clamp(1, n - 1);
    let t = (at - xs[j - 1]) / (xs[j] - xs[j - 1]);
    (ys[j - 1] + t * (ys[j] - ys[j - 1]), inside)
}

/// Least-squares line y = c + m x: (c, m).
fn line(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let m = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (my - m * mx, m)
}

// ---------------------------------------------------------------------------------------
// The power law.
// ---------------------------------------------------------------------------------------

/// G' = C K_s^a c_d^b at the top frequency, fitted in logs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerLaw {
    /// Prefactor C [stress / energy^a].
    pub c: f64,
    /// Exponent of K_s.
    pub a: f64,
    /// Exponent of c_d (None with a single c_d in the sweep).
    pub b: Option<f64>,
    /// Root-mean-square residual of ln G'.
    pub residual_rms_log: f64,
    /// Coefficient of determination of ln G'.
    pub r2: f64,
    /// Sweep points fitted.
    pub points: usize,
    /// The frequency [model units].
    pub omega: f64,
}

impl PowerLaw {
    /// Least squares of ln G' = ln C + a ln K_s + b ln c_d over `pts` = (K_s, c_d, G').
    pub fn fit(pts: &[(f64, usize, f64)], omega: f64) -> Result<Self> {
        let n = pts.len() as f64;
        let x1: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
        let x2: Vec<f64> = pts.iter().map(|p| (p.1 as f64).ln()).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.2.ln()).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
        let (m1, m2, my) = (mean(&x1), mean(&x2), mean(&y));
        let dot = |u: &[f64], mu: f64, v: &[f64], mv: f64| {
            u.iter()
                .zip(v)
                .map(|(a, b)| (a - mu) * (b - mv))
                .sum::<f64>()
        };
        let (s11, s12, s22) = (
            dot(&x1, m1, &x1, m1),
            dot(&x1, m1, &x2, m2),
            dot(&x2, m2, &x2, m2),
        );
        let (s1y, s2y) = (dot(&x1, m1, &y, my), dot(&x2, m2, &y, my));
        let distinct_k = s11 > 1e-12;
        if !distinct_k {
            return Err(Error::numerics(
                "the power law needs sweep points at 2 or more distinct K_s with G' > 0 at \
                 the top frequency",
            ));
        }
        let (a, b) = if s22 > 1e-12 {
            let det = s11 * s22 - s12 * s12;
            (
                (s1y * s22 - s2y * s12) / det,
                Some((s2y * s11 - s1y * s12) / det),
            )
        } else {
            (s1y / s11, None)
        };
        let ln_c = my - a * m1 - b.unwrap_or(0.0) * m2;
        let res: Vec<f64> = (0..pts.len())
            .map(|k| y[k] - ln_c - a * x1[k] - b.unwrap_or(0.0) * x2[k])
            .collect();
        let ss_res: f64 = res.iter().map(|r| r * r).sum();
        let ss_tot = dot(&y, my, &y, my);
        Ok(PowerLaw {
            c: ln_c.exp(),
            a,
            b,
            residual_rms_log: (ss_res / n).sqrt(),
            r2: if ss_tot > 0.0 {
                1.0 - ss_res / ss_tot
            } else {
                1.0
            },
            points: pts.len(),
            omega,
        })
    }

    /// G' at (K_s, c_d).
    pub fn g_storage(&self, k_s: f64, c_d: usize) -> f64 {
        self.c * k_s.powf(self.a) * (c_d as f64).powf(self.b.unwrap_or(0.0))
    }

    /// The K_s giving G' = `g` at c_d.
    pub fn k_s_for(&self, g: f64, c_d: usize) -> f64 {
        (g / (self.c * (c_d as f64).powf(self.b.unwrap_or(0.0)))).powf(1.0 / self.a)
    }
}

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

/// One sweep point: its parameters and its mean moduli over the frequencies.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    /// Bond strength.
    pub k_s: f64,
    /// Crosslinking degree.
    pub c_d: usize,
    /// Mean moduli at every SAOS frequency (in [saos] order).
    pub points: Vec<Point>,
    /// Mean bonds per gel particle over the realizations.
    pub mean_bonds_per_gel: f64,
    /// Mean largest-cluster fraction over the realizations.
    pub largest_cluster_fraction: f64,
}

/// The case of sweep point (K_s, c_d): the case with micro.network k_s and c_d replaced.
pub fn point_case(case: &Case, k_s: f64, c_d: usize) -> Case {
    let mut c = case.clone();
    if let Some(n) = c.micro.as_mut().and_then(|m| m.network.as_mut()) {
        n.k_s = k_s;
        n.c_d = c_d;
    }
    c
}

/// The sweep points (K_s outer, c_d inner).
fn sweep(case: &Case) -> Result<Vec<(f64, usize)>> {
    let c = spec(case)?;
    Ok(c.k_s
        .iter()
        .flat_map(|&k| c.c_d.iter().map(move |&d| (k, d)))
        .collect())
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

/// Run every task; rank 0 gets the results in task order.
fn run_tasks<const D: usize>(
    case: &Case,
    world: &World,
    pairs: &[(f64, usize)],
    omegas: &[f64],
) -> Result<Option<Vec<Task>>> {
    let s = saos_spec(case)?;
    let reps = case.run.replicas;
    let per_pair = omegas.len() * reps;
    let cases: Vec<Case> = pairs.iter().map(|&(k, d)| point_case(case, k, d)).collect();
    let mut cache = Pristine::<D> {
        pair: usize::MAX,
        models: BTreeMap::new(),
    };
    crate::parallel::distribute(world, pairs.len() * per_pair, |t| {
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
        let c0 = model.cost();
        let p = oscillate(
            model,
            s.gamma0,
            omega,
            s.transient_cycles,
            s.cycles,
            s.spans_per_cycle,
        )?;
        let (k_s, c_d) = pairs[pair];
        log::info!(
            "K_s {k_s}, c_d {c_d}, omega {omega:.4e}, realization {replica}: G' = {:.5e} +- \
             {:.1e}, G'' = {:.5e} +- {:.1e}",
            p.g_storage,
            p.g_storage_err,
            p.g_loss,
            p.g_loss_err
        );
        Ok(Task {
            fit: Fit {
                omega,
                gamma0: s.gamma0,
                replica,
                g_storage: p.g_storage,
                g_loss: p.g_loss,
                g_storage_err: p.g_storage_err,
                g_loss_err: p.g_loss_err,
                cost: model.cost() - c0,
            },
            mean_bonds_per_gel: *bonds,
            largest_cluster_fraction: *cluster,
            formation_cost,
        })
    })
}

// ---------------------------------------------------------------------------------------
// The choice.
// ---------------------------------------------------------------------------------------

/// One c_d's candidate: its K_s from the power law and how well the sweep's shape there
/// matches the measured one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Crosslinking degree.
    pub c_d: usize,
    /// K_s from the measured top-frequency G' through the power law.
    pub k_s: f64,
    /// Whether K_s lies inside the swept K_s range (else the shape is the end point's).
    pub k_s_in_sweep: bool,
    /// A check on the power law, not used in the choice: the K_s at which the sweep's own
    /// top-frequency G' at this c_d, interpolated in log-log between grid points, equals
    /// the measured one (None when the grid does not bracket it).
    pub k_s_sweep: Option<f64>,
    /// The sweep's log-log slope of G'(omega) at that K_s.
    pub slope: f64,
    /// The sweep's G''/G' at every frequency at that K_s.
    pub ratio: Vec<f64>,
    /// The sweep's G' at every frequency at that K_s (ln-interpolated in ln K_s).
    pub g_storage: Vec<f64>,
    /// The sweep's G'' at every frequency at that K_s.
    pub g_loss: Vec<f64>,
    /// slope - measured slope.
    pub slope_error: f64,
    /// Root mean square over the frequencies of ln(G''/G') - measured ln(G''/G').
    pub ratio_error_rms_log: f64,
    /// sqrt(slope_error^2 + ratio_error_rms_log^2); the lowest wins.
    pub score: f64,
}

/// The log-moduli of a sweep point, floored at FLOOR x its top-frequency G'.
fn log_moduli(p: &SweepPoint, k_top: usize) -> (Vec<f64>, Vec<f64>) {
    let floor = FLOOR * p.points[k_top].g_storage.abs().max(1e-300);
    let ln = |g: f64| g.max(floor).ln();
    (
        p.points.iter().map(|q| ln(q.g_storage)).collect(),
        p.points.iter().map(|q| ln(q.g_loss)).collect(),
    )
}

/// Score every c_d of the sweep against the target; candidates in sweep order.
pub fn candidates(
    sweep: &[SweepPoint],
    c_ds: &[usize],
    law: &PowerLaw,
    target: &Target,
) -> Vec<Candidate> {
    let k_top = argmax(&target.omegas);
    let lw: Vec<f64> = target.omegas.iter().map(|w| w.ln()).collect();
    let nw = lw.len();
    c_ds.iter()
        .map(|&c_d| {
            let mut pts: Vec<&SweepPoint> = sweep.iter().filter(|p| p.c_d == c_d).collect();
            pts.sort_by(|a, b| a.k_s.total_cmp(&b.k_s));
            let lk: Vec<f64> = pts.iter().map(|p| p.k_s.ln()).collect();
            let logs: Vec<(Vec<f64>, Vec<f64>)> =
                pts.iter().map(|p| log_moduli(p, k_top)).collect();
            let k_s = law.k_s_for(target.g_storage_top, c_d);
            let at = k_s.ln();
            let g_top = target.g_storage_top.ln();
            let k_s_sweep = (1..pts.len()).find_map(|j| {
                let (y0, y1) = (logs[j - 1].0[k_top], logs[j].0[k_top]);
                let inside = (y0 - g_top) * (y1 - g_top) <= 0.0 && y0 != y1;
                inside.then(|| (lk[j - 1] + (g_top - y0) / (y1 - y0) * (lk[j] - lk[j - 1])).exp())
            });
            let mut inside = true;
            let mut ln_gs = Vec::with_capacity(nw);
            let mut ln_gl = Vec::with_capacity(nw);
            for k in 0..nw {
                let ys: Vec<f64> = logs.iter().map(|l| l.0[k]).collect();
                let (v, i) = interpolate(&lk, &ys, at);
                inside &= i;
                ln_gs.push(v);
                let ys: Vec<f64> = logs.iter().map(|l| l.1[k]).collect();
                ln_gl.push(interpolate(&lk, &ys, at).0);
            }
            let slope = line(&lw, &ln_gs).1;
            let ln_ratio: Vec<f64> = ln_gl.iter().zip(&ln_gs).map(|(l, s)| l - s).collect();
            let slope_error = slope - target.slope;
            let ratio_error_rms_log = (ln_ratio
                .iter()
                .zip(&target.ratio)
                .map(|(m, r)| (m - r.ln()).powi(2))
                .sum::<f64>()
                / nw as f64)
                .sqrt();
            Candidate {
                c_d,
                k_s,
                k_s_in_sweep: inside,
                k_s_sweep,
                slope,
                ratio: ln_ratio.iter().map(|x| x.exp()).collect(),
                g_storage: ln_gs.iter().map(|x| x.exp()).collect(),
                g_loss: ln_gl.iter().map(|x| x.exp()).collect(),
                slope_error,
                ratio_error_rms_log,
                score: slope_error.hypot(ratio_error_rms_log),
            }
        })
        .collect()
}

/// The best candidate (lowest score; the first on a tie).
pub fn best(cands: &[Candidate]) -> &Candidate {
    cands
        .iter()
        .reduce(|a, b| if b.score < a.score { b } else { a })
        .expect("a non-empty sweep")
}

// ---------------------------------------------------------------------------------------
// The tensile case.
// ---------------------------------------------------------------------------------------

/// Load the tensile case named by `calibrate.tensile_case`: it must be a valid case of
/// scene `tensile` with the network model. Errors name `calibrate.tensile_case`.
pub fn load_tensile_case(path: &Path) -> Result<(Case, String)> {
    let key = "calibrate.tensile_case";
    let (case, resolved) = crate::io::load_case(path, &[]).map_err(|e| {
        Error::case(
            key,
            format!("`{}` is not a case that loads: {e}", path.display()),
        )
    })?;
    if case.scene != SceneKind::Tensile {
        return Err(Error::case(
            key,
            format!(
                "`{}` is a case of scene `{}`; the calibrated case must be of scene `tensile`",
                path.display(),
                format!("{:?}", case.scene).to_lowercase()
            ),
        ));
    }
    let network = case
        .micro
        .as_ref()
        .is_some_and(|m| m.model == crate::io::case::ModelKind::Network && m.network.is_some());
    if !network {
        return Err(Error::case(
            key,
            format!(
                "`{}` has no network micro model; calibrated parameters go into its \
                 [micro.network] (micro.model = \"network\")",
                path.display()
            ),
        ));
    }
    Ok((case, resolved))
}

/// Write `out` = the tensile case at `src` with micro.network k_s, c_d and phi_gel
/// replaced (its comments and other keys kept; a `load` of saved realizations, formed
/// with other parameters, is removed), then check that it loads and differs from the
/// original in exactly those keys.
pub fn write_calibrated_tensile(
    src: &Path,
    out: &Path,
    header: &str,
    k_s: f64,
    c_d: usize,
    phi_gel: f64,
) -> Result<()> {
    let (original, _) = load_tensile_case(src)?;
    let text = std::fs::read_to_string(src)
        .map_err(|e| Error::Io(format!("cannot read `{}`: {e}", src.display())))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| Error::Io(format!("cannot parse `{}`: {e}", src.display())))?;
    let net = doc
        .get_mut("micro")
        .and_then(|m| m.as_table_like_mut())
        .and_then(|m| m.get_mut("network"))
        .and_then(|n| n.as_table_like_mut())
        .ok_or_else(|| {
            Error::Io(format!(
                "`{}`: no [micro.network] table to write into",
                src.display()
            ))
        })?;
    net.insert("k_s", toml_edit::value(k_s));
    net.insert("c_d", toml_edit::value(c_d as i64));
    net.insert("phi_gel", toml_edit::value(phi_gel));
    let removed_load = net.remove("load").is_some();
    if removed_load {
        log::warn!(
            "{}: micro.network.load removed from the calibrated case (its saved realizations \
             were formed with other parameters); the tensile run forms its own",
            src.display()
        );
    }
    let body = doc.to_string();
    std::fs::write(out, format!("{header}{body}"))
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", out.display())))?;
    let (written, _) = crate::io::load_case(out, &[]).map_err(|e| {
        Error::Io(format!(
            "the calibrated case `{}` does not load: {e}",
            out.display()
        ))
    })?;
    let mut expected = original;
    if let Some(n) = expected.micro.as_mut().and_then(|m| m.network.as_mut()) {
        n.k_s = k_s;
        n.c_d = c_d;
        n.phi_gel = phi_gel;
        n.load = None;
    }
    if written != expected {
        return Err(Error::Io(format!(
            "the calibrated case `{}` differs from `{}` in more than micro.network k_s, c_d \
             and phi_gel",
            out.display(),
            src.display()
        )));
    }
    Ok(())
}

/// Keys of the micro box that differ between the calibration case and the tensile case
/// (the calibration holds for the medium it was made in).
fn medium_differences(cal: &Case, tensile: &Case) -> Vec<String> {
    let mut diff = Vec::new();
    if cal.box_ != tensile.box_ {
        diff.push("box".to_string());
    }
    if cal.sdpd != tensile.sdpd {
        diff.push("sdpd".to_string());
    }
    if cal.dim != tensile.dim {
        diff.push("dim".to_string());
    }
    let net = |c: &Case| c.micro.as_ref().and_then(|m| m.network.clone());
    if let (Some(a), Some(b)) = (net(cal), net(tensile)) {
        for (k, same) in [
            ("r0", a.r0 == b.r0),
            ("capture", a.capture == b.capture),
            (
                "target_bonds_per_gel",
                a.target_bonds_per_gel == b.target_bonds_per_gel,
            ),
            (
                "equilibration_time",
                a.equilibration_time == b.equilibration_time,
            ),
            ("formation_time", a.formation_time == b.formation_time),
        ] {
            if !same {
                diff.push(format!("micro.network.{k}"));
            }
        }
    }
    diff
}

// ---------------------------------------------------------------------------------------
// Plan and run.
// ---------------------------------------------------------------------------------------

/// The plan of a calibration (`--check`): sweep size, tasks, time steps, cost.
pub fn plan_lines(case: &Case) -> Result<Vec<(String, String)>> {
    match case.dim {
        2 => plan_dim::<2>(case),
        _ => plan_dim::<3>(case),
    }
}

fn plan_dim<const D: usize>(case: &Case) -> Result<Vec<(String, String)>> {
    let c = spec(case)?;
    let s = saos_spec(case)?;
    let net = case
        .micro
        .as_ref()
        .and_then(|m| m.network.as_ref())
        .ok_or_else(|| Error::case("micro.network", "scene `calibrate` needs [micro.network]"))?;
    let omegas = frequencies(s)?;
    let pairs = sweep(case)?;
    let reps = case.run.replicas;
    let mut lines: Vec<(String, String)> = vec![
        ("scene".into(), "calibrate".into()),
        ("dimension".into(), D.to_string()),
        ("phi_gel".into(), net.phi_gel.to_string()),
        ("K_s of the sweep".into(), format!("{:?}", c.k_s)),
        ("c_d of the sweep".into(), format!("{:?}", c.c_d)),
        ("frequencies".into(), format!("{omegas:.4?}")),
        ("realizations".into(), reps.to_string()),
        ("sweep points".into(), pairs.len().to_string()),
        (
            "tasks".into(),
            format!(
                "{} (sweep point x frequency x realization)",
                pairs.len() * omegas.len() * reps
            ),
        ),
        (
            "network formations".into(),
            format!(
                "{} on one rank (each rank forms the realizations of its tasks once; none \
                 twice when run.replicas is a multiple of the rank count)",
                pairs.len() * reps
            ),
        ),
    ];
    let mut n = 0;
    let mut total = 0.0;
    let cycles = (s.cycles + s.transient_cycles) as f64;
    for &k in &c.k_s {
        let pc = point_case(case, k, c.c_d[0]);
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
            format!("K_s {k}: dt"),
            format!(
                "{dt:.4e} ({which} limit {limit:.4e}); {saos_steps:.0} SAOS + <= \
                 {form_steps:.0} formation steps per realization"
            ),
        ));
        total += c.c_d.len() as f64 * reps as f64 * (saos_steps + form_steps) * n as f64;
    }
    let rate = if D == 2 { RATE_2D } else { RATE_3D };
    let time: f64 = omegas
        .iter()
        .map(|w| cycles * 2.0 * std::f64::consts::PI / w)
        .sum();
    lines.push(("particles per realization".into(), n.to_string()));
    lines.push((
        "simulated SAOS time per realization".into(),
        format!("{time:.1}"),
    ));
    lines.push((
        "cost estimate".into(),
        format!(
            "{total:.3e} particle-steps (~{:.0} core-seconds at {rate:.1e} particle-steps/s)",
            total / rate
        ),
    ));
    let measured = Measured::read(Path::new(&c.measured))?;
    let target = measured.on_frequencies(&omegas, c.g_scale, c.omega_scale)?;
    lines.push((
        "measured".into(),
        format!(
            "{} ({} rows, omega {} .. {})",
            measured.path.display(),
            measured.omega.len(),
            measured.omega[0],
            measured.omega[measured.omega.len() - 1]
        ),
    ));
    lines.push((
        "omega_scale, g_scale".into(),
        format!(
            "{:.6e} ({}), {:.6e}",
            target.omega_scale,
            if target.omega_scale_given {
                "given"
            } else {
                "top measured frequency -> top SAOS frequency"
            },
            target.g_scale
        ),
    ));
    lines.push((
        "measured G' at the top frequency".into(),
        format!("{:.5e} (model units)", target.g_storage_top),
    ));
    lines.push((
        "measured slope, G''/G'".into(),
        format!("{:.4}, {:.4?}", target.slope, target.ratio),
    ));
    if let Some(t) = &c.tensile_case {
        lines.push(("tensile case".into(), t.clone()));
    }
    Ok(lines)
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
    // Every rank has checked the plan (every sweep point's time step) before the scene
    // started (`scene::run`), so a refused sweep point stops them all.
    let c = spec(case)?;
    let s = saos_spec(case)?;
    let omegas = frequencies(s)?;
    let target = Measured::read(Path::new(&c.measured))?.on_frequencies(
        &omegas,
        c.g_scale,
        c.omega_scale,
    )?;
    let pairs = sweep(case)?;
    let reps = case.run.replicas;
    let Some(tasks) = run_tasks::<D>(case, world, &pairs, &omegas)? else {
        return Ok(None);
    };
    let per_pair = omegas.len() * reps;
    let sweep: Vec<SweepPoint> = pairs
        .iter()
        .zip(tasks.chunks(per_pair))
        .map(|(&(k_s, c_d), ts)| {
            let fits: Vec<Fit> = ts.iter().map(|t| t.fit.clone()).collect();
            let first: Vec<&Task> = ts.iter().take(reps).collect();
            let mean =
                |f: &dyn Fn(&Task) -> f64| first.iter().map(|t| f(t)).sum::<f64>() / reps as f64;
            SweepPoint {
                k_s,
                c_d,
                points: fits.chunks(reps).map(combine).collect(),
                mean_bonds_per_gel: mean(&|t| t.mean_bonds_per_gel),
                largest_cluster_fraction: mean(&|t| t.largest_cluster_fraction),
            }
        })
        .collect();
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
        ],
    )?;
    for p in &sweep {
        for q in &p.points {
            csv.row(&[
                p.k_s,
                p.c_d as f64,
                q.omega,
                q.g_storage,
                q.g_loss,
                q.g_storage_err,
                q.g_loss_err,
            ])?;
        }
    }
    csv.flush()?;

    let k_top = argmax(&omegas);
    let top = omegas[k_top];
    let mut fitted = Vec::new();
    let mut left_out = Vec::new();
    for p in &sweep {
        let g = p.points[k_top].g_storage;
        if g > 0.0 {
            fitted.push((p.k_s, p.c_d, g));
        } else {
            log::warn!(
                "K_s {}, c_d {}: G' = {g:.3e} <= 0 at the top frequency {top}; left out of \
                 the power law",
                p.k_s,
                p.c_d
            );
            left_out.push(json!({"k_s": p.k_s, "c_d": p.c_d, "g_storage": g}));
        }
    }
    let law = PowerLaw::fit(&fitted, top)?;
    log::info!(
        "power law at omega {top}: G' = {:.4e} K_s^{:.3} c_d^{} (rms log residual {:.3}, R^2 \
         {:.4}, {} points)",
        law.c,
        law.a,
        law.b.map_or("-".to_string(), |b| format!("{b:.3}")),
        law.residual_rms_log,
        law.r2,
        law.points
    );
    let cands = candidates(&sweep, &c.c_d, &law, &target);
    for k in &cands {
        log::info!(
            "c_d {}: K_s {:.4} ({}; the sweep's own G' gives {}), slope {:.4} (measured \
             {:.4}), ln(G''/G') rms error {:.4}, score {:.4}",
            k.c_d,
            k.k_s,
            if k.k_s_in_sweep {
                "inside the sweep"
            } else {
                "OUTSIDE the sweep"
            },
            k.k_s_sweep
                .map_or("no bracket".to_string(), |x| format!("{x:.4}")),
            k.slope,
            target.slope,
            k.ratio_error_rms_log,
            k.score
        );
    }
    let chosen = best(&cands).clone();
    if !chosen.k_s_in_sweep {
        log::warn!(
            "the chosen K_s = {:.4} (c_d {}) lies outside the swept K_s {:?}: its shape is \
             the end point's; extend calibrate.k_s",
            chosen.k_s,
            chosen.c_d,
            c.k_s
        );
    }
    let phi_gel = case
        .micro
        .as_ref()
        .and_then(|m| m.network.as_ref())
        .map(|n| n.phi_gel)
        .unwrap_or_default();
    log::info!(
        "calibrated: K_s = {:.4}, c_d = {}, phi_gel = {phi_gel} (score {:.4})",
        chosen.k_s,
        chosen.c_d,
        chosen.score
    );
    let tensile_out = match &c.tensile_case {
        Some(t) => {
            let src = Path::new(t);
            let (tensile, _) = load_tensile_case(src)?;
            let diff = medium_differences(case, &tensile);
            if !diff.is_empty() {
                log::warn!(
                    "the tensile case `{t}` differs from the calibration case in {}: the \
                     calibrated K_s and c_d hold for the calibration's micro box and medium",
                    diff.join(", ")
                );
            }
            let path = out.join("calibrated-tensile.toml");
            let header = format!(
                "# Calibrated by lhmm-mpi scene `calibrate` against {}:\n# micro.network \
                 k_s = {}, c_d = {}, phi_gel = {phi_gel} replaced in {t}.\n\n",
                target_file(c),
                chosen.k_s,
                chosen.c_d
            );
            write_calibrated_tensile(src, &path, &header, chosen.k_s, chosen.c_d, phi_gel)?;
            log::info!("wrote {}", path.display());
            Some(path)
        }
        None => None,
    };
    let model = json!({
        "k_s": chosen.k_s,
        "c_d": chosen.c_d,
        "omegas": omegas,
        "g_storage": chosen.g_storage,
        "g_loss": chosen.g_loss,
        "slope": chosen.slope,
        "ratio": chosen.ratio,
        "g_storage_top": chosen.g_storage[k_top],
        "g_storage_top_power_law": law.g_storage(chosen.k_s, chosen.c_d),
    });
    let report = json!({
        "fit": law,
        "left_out_of_fit": left_out,
        "measured": {
            "file": target_file(c),
            "target": target,
        },
        "candidates": cands,
        "chosen": {
            "k_s": chosen.k_s,
            "c_d": chosen.c_d,
            "phi_gel": phi_gel,
            "score": chosen.score,
            "k_s_in_sweep": chosen.k_s_in_sweep,
        },
        "model": model,
        "sweep": sweep.iter().map(|p| json!({
            "k_s": p.k_s,
            "c_d": p.c_d,
            "g_storage_top": p.points[k_top].g_storage,
            "mean_bonds_per_gel": p.mean_bonds_per_gel,
            "largest_cluster_fraction": p.largest_cluster_fraction,
        })).collect::<Vec<_>>(),
        "realizations": reps,
        "calibrated_tensile_case": tensile_out.as_ref().map(|_| "calibrated-tensile.toml"),
    });
    write_json(&out.join("calibration.json"), &report)?;
    let saos_cost: u64 = tasks.iter().map(|t| t.fit.cost).sum();
    let formation_cost: u64 = tasks.iter().map(|t| t.formation_cost).sum();
    Ok(Some(json!({
        "k_s": chosen.k_s,
        "c_d": chosen.c_d,
        "phi_gel": phi_gel,
        "score": chosen.score,
        "fit": {"c": law.c, "a": law.a, "b": law.b, "residual_rms_log": law.residual_rms_log},
        "scores": cands.iter().map(|k| json!({"c_d": k.c_d, "k_s": k.k_s, "score": k.score})).collect::<Vec<_>>(),
        "sweep_points": pairs.len(),
        "tasks": tasks.len(),
        "saos_particle_steps": saos_cost,
        "formation_particle_steps": formation_cost,
        "cost_particle_steps": saos_cost + formation_cost,
    })))
}

/// The measured file as given in the case (after path resolution).
fn target_file(c: &crate::io::case::CalibrateSpec) -> String {
    c.measured.clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_law_recovers_exact_exponents() {
        let mut pts = Vec::new();
        for k in [25.0, 50.0, 100.0] {
            for d in [2usize, 3, 4] {
                pts.push((k, d, 0.3 * f64::powf(k, 1.1) * (d as f64).powf(1.4)));
            }
        }
        let law = PowerLaw::fit(&pts, 1.0).unwrap();
        assert!((law.a - 1.1).abs() < 1e-12, "{law:?}");
        assert!((law.b.unwrap() - 1.4).abs() < 1e-12, "{law:?}");
        assert!((law.c - 0.3).abs() < 1e-12, "{law:?}");
        assert!(law.residual_rms_log < 1e-12);
        assert!((law.k_s_for(law.g_storage(70.0, 3), 3) - 70.0).abs() < 1e-9);
    }

    #[test]
    fn interpolation_holds_the_ends() {
        let xs = [0.0, 1.0, 3.0];
        let ys = [0.0, 2.0, 4.0];
        assert_eq!(interpolate(&xs, &ys, 0.5), (1.0, true));
        assert_eq!(interpolate(&xs, &ys, 2.0), (3.0, true));
        assert_eq!(interpolate(&xs, &ys, -1.0), (0.0, false));
        assert_eq!(interpolate(&xs, &ys, 4.0), (4.0, false));
        assert_eq!(interpolate(&xs, &ys, 3.0), (4.0, true));
    }
}
