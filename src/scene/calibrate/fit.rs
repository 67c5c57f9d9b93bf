//! The joint fit of a measured G'(omega), G''(omega) by the sweep's moduli: the network
//! parameters (a family of sweep points per c_d and phi_gel, K_s continuous inside the
//! family's grid), the time mapping omega_model = s_omega omega_measured and the stress
//! mapping G_model = s_G G_measured, over every measured point that the mapping places
//! inside the simulated frequency window.
//!
//! **Objective** (the calibration's documented error): the root mean square over the
//! measured points inside the window and over both moduli of the log residuals,
//!
//!   E = sqrt( sum_i [ (ln G'_model(s_omega omega_i) - ln s_G G'_i)^2
//!                   + (ln G''_model(s_omega omega_i) - ln s_G G''_i)^2 ] / (2 n_inside) ),
//!
//! with the model moduli interpolated linearly in ln K_s and ln omega between the sweep's
//! grid points. For a free s_G the optimum is closed-form (ln s_G is the mean of
//! ln G_model - ln G_measured over those residuals); s_omega and ln K_s are searched.
//!
//! **Coverage first.** A time mapping that leaves measured points out of the window would
//! lower E by ignoring data, so s_omega is restricted to the mappings that place the most
//! measured points inside the window (all of them when the window is wide enough); among
//! those, E decides. The points left outside are reported, never silently dropped.

/// A relative tolerance on frequencies and grid ends (the measured and simulated windows
/// may share an end exactly).
const TOL: f64 = 1e-9;

/// Grid points per search direction before the local refinement.
const GRID: usize = 33;

/// Refinement rounds (each halves the search step).
const ROUNDS: usize = 24;

/// One family of sweep points sharing c_d and phi_gel: ln G', ln G'' on the grid
/// ln K_s x ln omega (model units; moduli floored before the logs are taken).
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// Crosslinking degree of the family.
    pub c_d: usize,
    /// Gel volume fraction of the family.
    pub phi_gel: f64,
    /// Micro medium viscosity of the family.
    pub eta: f64,
    /// ln K_s of the grid, increasing (at least 2 points).
    pub ln_k: Vec<f64>,
    /// ln omega of the SAOS frequencies, increasing (at least 2).
    pub ln_w: Vec<f64>,
    /// ln G' at [K_s index][omega index].
    pub ln_gs: Vec<Vec<f64>>,
    /// ln G'' at [K_s index][omega index].
    pub ln_gl: Vec<Vec<f64>>,
}

/// The measured curve in its own units, as logs, sorted by frequency.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// ln omega, increasing.
    pub ln_w: Vec<f64>,
    /// ln G'.
    pub ln_gs: Vec<f64>,
    /// ln G''.
    pub ln_gl: Vec<f64>,
}

/// The mappings held fixed by the case (None: fitted).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fixed {
    /// ln s_omega (model frequency per measured frequency unit).
    pub ln_omega_scale: Option<f64>,
    /// ln s_G (model stress per measured stress unit).
    pub ln_g_scale: Option<f64>,
}

/// One evaluated mapping of the curve onto a family.
#[derive(Debug, Clone, PartialEq)]
pub struct Mapping {
    /// ln K_s.
    pub ln_k: f64,
    /// ln s_omega.
    pub ln_omega_scale: f64,
    /// ln s_G.
    pub ln_g_scale: f64,
    /// The objective E (rms log residual over the points inside).
    pub error: f64,
    /// Whether each measured point lies inside the simulated window.
    pub inside: Vec<bool>,
    /// ln G'_model - ln s_G G'_measured per point (NaN outside).
    pub residual_storage: Vec<f64>,
    /// The same for G''.
    pub residual_loss: Vec<f64>,
    /// ln G'_model at each point's model frequency (NaN outside) [ln model stress].
    pub model_ln_storage: Vec<f64>,
    /// ln G''_model likewise.
    pub model_ln_loss: Vec<f64>,
}

impl Mapping {
    /// Measured points inside the window.
    pub fn covered(&self) -> usize {
        self.inside.iter().filter(|&&b| b).count()
    }
}

/// A family's best mapping and where it sits in the search.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The best mapping.
    pub best: Mapping,
    /// The optimum's K_s is at the lowest grid K_s.
    pub k_s_at_low_edge: bool,
    /// ... at the highest.
    pub k_s_at_high_edge: bool,
    /// The optimum's s_omega is held by the window (a larger or smaller s_omega would push
    /// measured points out of it); only when s_omega is fitted.
    pub omega_scale_at_window_edge: bool,
    /// The best error at each grid K_s (s_omega, s_G optimised): (K_s, E). A flat profile
    /// means the curve does not determine K_s.
    pub profile: Vec<(f64, f64)>,
}

/// Linear interpolation of y over increasing xs at x, clamped to the ends.
fn lerp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let j = xs.partition_point(|&v| v <= x).clamp(1, n - 1);
    let t = (x - xs[j - 1]) / (xs[j] - xs[j - 1]);
    ys[j - 1] + t * (ys[j] - ys[j - 1])
}

fn tol(xs: &[f64]) -> f64 {
    TOL * (xs[xs.len() - 1] - xs[0]).abs().max(1.0)
}

impl Family {
    /// ln G', ln G'' at (ln K_s, ln omega), bilinear in the logs; None when omega lies
    /// outside the simulated window. ln K_s is clamped to the grid.
    pub fn at(&self, lk: f64, lw: f64) -> Option<(f64, f64)> {
        let t = tol(&self.ln_w);
        if lw < self.ln_w[0] - t || lw > self.ln_w[self.ln_w.len() - 1] + t {
            return None;
        }
        let col = |m: &Vec<Vec<f64>>| -> f64 {
            let per_k: Vec<f64> = m.iter().map(|row| lerp(&self.ln_w, row, lw)).collect();
            lerp(&self.ln_k, &per_k, lk)
        };
        Some((col(&self.ln_gs), col(&self.ln_gl)))
    }

    /// The simulated window (ln omega_min, ln omega_max).
    pub fn window(&self) -> (f64, f64) {
        (self.ln_w[0], self.ln_w[self.ln_w.len() - 1])
    }
}

/// Evaluate the mapping (ln K_s, ln s_omega) of `curve` onto `fam`; ln s_G as fixed or
/// optimal. None when no measured point falls inside the window.
pub fn evaluate(
    fam: &Family,
    curve: &Curve,
    lk: f64,
    ls: f64,
    ln_g: Option<f64>,
) -> Option<Mapping> {
    let n = curve.ln_w.len();
    let mut model = Vec::with_capacity(n);
    for i in 0..n {
        model.push(fam.at(lk, curve.ln_w[i] + ls));
    }
    let inside: Vec<bool> = model.iter().map(Option::is_some).collect();
    let m = inside.iter().filter(|&&b| b).count();
    if m == 0 {
        return None;
    }
    let diffs: Vec<(f64, f64)> = (0..n)
        .filter_map(|i| model[i].map(|(s, l)| (s - curve.ln_gs[i], l - curve.ln_gl[i])))
        .collect();
    let lg = ln_g.unwrap_or_else(|| diffs.iter().map(|(a, b)| a + b).sum::<f64>() / (2 * m) as f64);
    let ss: f64 = diffs
        .iter()
        .map(|(a, b)| (a - lg).powi(2) + (b - lg).powi(2))
        .sum();
    let pick = |f: &dyn Fn(usize, (f64, f64)) -> f64| -> Vec<f64> {
        (0..n)
            .map(|i| model[i].map_or(f64::NAN, |v| f(i, v)))
            .collect()
    };
    Some(Mapping {
        ln_k: lk,
        ln_omega_scale: ls,
        ln_g_scale: lg,
        error: (ss / (2 * m) as f64).sqrt(),
        residual_storage: pick(&|i, (s, _)| s - lg - curve.ln_gs[i]),
        residual_loss: pick(&|i, (_, l)| l - lg - curve.ln_gl[i]),
        model_ln_storage: pick(&|_, (s, _)| s),
        model_ln_loss: pick(&|_, (_, l)| l),
        inside,
    })
}

/// The largest number of measured points a time mapping can place inside the window
/// (ln omega_lo, ln omega_hi), and the ln s_omega intervals that achieve it.
pub fn coverage_intervals(ln_w: &[f64], window: (f64, f64)) -> (usize, Vec<(f64, f64)>) {
    let (lo, hi) = window;
    let span = hi - lo;
    let t = TOL * span.abs().max(1.0);
    let n = ln_w.len();
    let mut best = 0;
    let mut out: Vec<(f64, f64)> = Vec::new();
    // A block of consecutive points i..=j fits when its span does not exceed the window's.
    for i in 0..n {
        for j in i..n {
            if ln_w[j] - ln_w[i] > span + t {
                break;
            }
            let count = j - i + 1;
            // A block spanning the window exactly gives one shift; round-off may order
            // its two ends the wrong way by an ulp.
            let (a, b) = (lo - ln_w[i], hi - ln_w[j]);
            let interval = if a <= b {
                (a, b)
            } else {
                (0.5 * (a + b), 0.5 * (a + b))
            };
            if count > best {
                best = count;
                out.clear();
            }
            if count == best {
                out.push(interval);
            }
        }
    }
    // Keep the maximal blocks only: a block inside a larger one was replaced above, and
    // blocks of equal size give disjoint or touching intervals.
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.dedup_by(|b, a| (b.0 - a.0).abs() <= t && (b.1 - a.1).abs() <= t);
    (best, out)
}

/// Minimise E over ln K_s in [k_lo, k_hi] and ln s_omega in [s_lo, s_hi]: a grid, then
/// local refinement (pattern search with halving steps), every point clamped to the box.
fn minimise(
    fam: &Family,
    curve: &Curve,
    (k_lo, k_hi): (f64, f64),
    (s_lo, s_hi): (f64, f64),
    ln_g: Option<f64>,
) -> Option<Mapping> {
    let steps = |lo: f64, hi: f64| if hi > lo { GRID } else { 1 };
    let (nk, ns) = (steps(k_lo, k_hi), steps(s_lo, s_hi));
    let at = |lo: f64, hi: f64, n: usize, i: usize| {
        if n == 1 {
            lo
        } else {
            lo + (hi - lo) * i as f64 / (n - 1) as f64
        }
    };
    let mut best: Option<Mapping> = None;
    let better = |m: &Mapping, b: &Option<Mapping>| b.as_ref().is_none_or(|b| m.error < b.error);
    for i in 0..nk {
        for j in 0..ns {
            let (lk, ls) = (at(k_lo, k_hi, nk, i), at(s_lo, s_hi, ns, j));
            if let Some(m) = evaluate(fam, curve, lk, ls, ln_g) {
                if better(&m, &best) {
                    best = Some(m);
                }
            }
        }
    }
    let mut best = best?;
    let div = |n: usize| (n.max(2) - 1) as f64;
    let (mut dk, mut ds) = ((k_hi - k_lo) / div(nk), (s_hi - s_lo) / div(ns));
    for _ in 0..ROUNDS {
        let (k0, s0) = (best.ln_k, best.ln_omega_scale);
        for (a, b) in [
            (-1.0, 0.0),
            (1.0, 0.0),
            (0.0, -1.0),
            (0.0, 1.0),
            (-1.0, -1.0),
            (1.0, 1.0),
            (-1.0, 1.0),
            (1.0, -1.0),
        ] {
            let lk = (k0 + a * dk).clamp(k_lo, k_hi);
            let ls = (s0 + b * ds).clamp(s_lo, s_hi);
            if let Some(m) = evaluate(fam, curve, lk, ls, ln_g) {
                if m.error < best.error {
                    best = m;
                }
            }
        }
        dk *= 0.5;
        ds *= 0.5;
    }
    Some(best)
}

/// The ln s_omega intervals to search and how many measured points (`ln_w`) they place
/// inside the window: the given mapping alone, or those of [`coverage_intervals`].
pub fn coverage(
    ln_w: &[f64],
    window: (f64, f64),
    ln_omega_scale: Option<f64>,
) -> (usize, Vec<(f64, f64)>) {
    match ln_omega_scale {
        Some(ls) => {
            let (lo, hi) = window;
            let t = TOL * (hi - lo).abs().max(1.0);
            let n = ln_w
                .iter()
                .filter(|&&w| w + ls >= lo - t && w + ls <= hi + t)
                .count();
            (n, vec![(ls, ls)])
        }
        None => coverage_intervals(ln_w, window),
    }
}

/// The best mapping of `curve` onto `fam` with the coverage rule; None when no measured
/// point can be placed inside the window (a fixed s_omega outside it).
pub fn fit_family(fam: &Family, curve: &Curve, fixed: Fixed) -> Option<Solution> {
    let (_, intervals) = coverage(&curve.ln_w, fam.window(), fixed.ln_omega_scale);
    let k_range = (fam.ln_k[0], fam.ln_k[fam.ln_k.len() - 1]);
    let best_in = |k: (f64, f64)| {
        intervals
            .iter()
            .filter_map(|&s| minimise(fam, curve, k, s, fixed.ln_g_scale).map(|m| (m, s)))
            .reduce(|a, b| if b.0.error < a.0.error { b } else { a })
    };
    let (best, interval) = best_in(k_range)?;
    let tk = tol(&fam.ln_k);
    let ts = TOL * (interval.1 - interval.0).abs().max(1.0);
    let profile = (0..GRID)
        .filter_map(|i| {
            let lk = k_range.0 + (k_range.1 - k_range.0) * i as f64 / (GRID - 1) as f64;
            best_in((lk, lk)).map(|(m, _)| (lk.exp(), m.error))
        })
        .collect();
    Some(Solution {
        k_s_at_low_edge: best.ln_k <= k_range.0 + tk,
        k_s_at_high_edge: best.ln_k >= k_range.1 - tk,
        omega_scale_at_window_edge: fixed.ln_omega_scale.is_none()
            && interval.1 > interval.0
            && (best.ln_omega_scale <= interval.0 + ts || best.ln_omega_scale >= interval.1 - ts),
        best,
        profile,
    })
}

/// The index of the family whose solution covers the most points with the lowest error
/// (coverage first, as within a family).
pub fn best_family(solutions: &[Option<Solution>]) -> Option<usize> {
    let key = |s: &Solution| (s.best.covered(), -s.best.error);
    (0..solutions.len())
        .filter(|&i| solutions[i].is_some())
        .reduce(|a, b| {
            let (ka, kb) = (
                key(solutions[a].as_ref().unwrap()),
                key(solutions[b].as_ref().unwrap()),
            );
            if kb.0 > ka.0 || (kb.0 == ka.0 && kb.1 > ka.1) {
                b
            } else {
                a
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Maxwell-like family: G' = K w^2 t^2/(1 + w^2 t^2), G'' = K w t/(1 + w^2 t^2) + eta w
    /// with t = t0 (K/K0)^p: the shape depends on K through p, the medium eta breaks the
    /// pure scaling.
    fn family(p: f64) -> Family {
        let ln_k: Vec<f64> = [10.0f64, 14.0, 20.0, 28.0, 40.0, 57.0, 80.0, 113.0, 160.0]
            .iter()
            .map(|k| k.ln())
            .collect();
        let ln_w: Vec<f64> = (0..25)
            .map(|i| (0.01f64).ln() + i as f64 * (1e4f64).ln() / 24.0)
            .collect();
        let moduli = |k: f64, w: f64| {
            let t = 1.0 * (k / 40.0).powf(p);
            let x = w * t;
            (k * x * x / (1.0 + x * x), k * x / (1.0 + x * x) + 0.5 * w)
        };
        let grid = |f: &dyn Fn((f64, f64)) -> f64| -> Vec<Vec<f64>> {
            ln_k.iter()
                .map(|lk| {
                    ln_w.iter()
                        .map(|lw| f(moduli(lk.exp(), lw.exp())).ln())
                        .collect()
                })
                .collect()
        };
        Family {
            c_d: 3,
            phi_gel: 0.7,
            eta: 0.5,
            ln_gs: grid(&|m| m.0),
            ln_gl: grid(&|m| m.1),
            ln_k,
            ln_w,
        }
    }

    /// The family's own curve at K, in units omega x so, G x sg.
    fn curve_of(fam: &Family, k: f64, so: f64, sg: f64, ws: &[f64]) -> Curve {
        let ln_w: Vec<f64> = ws.iter().map(|w| w.ln()).collect();
        let at: Vec<(f64, f64)> = ln_w
            .iter()
            .map(|lw| fam.at(k.ln(), lw + so.ln()).unwrap())
            .collect();
        Curve {
            ln_gs: at.iter().map(|a| a.0 - sg.ln()).collect(),
            ln_gl: at.iter().map(|a| a.1 - sg.ln()).collect(),
            ln_w,
        }
    }

    #[test]
    fn hidden_scales_and_k_s_are_recovered_when_the_shape_depends_on_k_s() {
        let fam = family(-0.3);
        // Measured omega = model omega / 3.7 (s_omega 3.7), G = model G / 2.4e4.
        let ws: Vec<f64> = (0..9)
            .map(|i| 0.01 * 10f64.powf(i as f64 * 3.0 / 8.0))
            .collect();
        let c = curve_of(&fam, 55.0, 3.7, 2.4e4, &ws);
        let s = fit_family(&fam, &c, Fixed::default()).unwrap();
        assert_eq!(s.best.covered(), 9);
        // Bilinear interpolation of the grid is the only error left.
        assert!(s.best.error < 0.03, "{:?}", s.best);
        assert!(
            (s.best.ln_k.exp() / 55.0 - 1.0).abs() < 0.05,
            "{}",
            s.best.ln_k.exp()
        );
        assert!((s.best.ln_omega_scale.exp() / 3.7 - 1.0).abs() < 0.05);
        assert!((s.best.ln_g_scale.exp() / 2.4e4 - 1.0).abs() < 0.05);
        assert!(!s.k_s_at_low_edge && !s.k_s_at_high_edge);
    }

    #[test]
    fn a_fixed_stress_scale_is_kept_and_counted_in_the_error() {
        let fam = family(-0.7);
        let ws = [0.3, 1.0, 3.0, 10.0];
        let c = curve_of(&fam, 40.0, 1.0, 1.0, &ws);
        let s = fit_family(
            &fam,
            &c,
            Fixed {
                ln_omega_scale: Some(0.0),
                ln_g_scale: Some(0.0),
            },
        )
        .unwrap();
        assert!(s.best.error < 1e-9 + 0.02, "{:?}", s.best);
        // A wrong fixed stress scale by e^0.5 costs exactly 0.5 when nothing else moves.
        let m = evaluate(&fam, &c, 40f64.ln(), 0.0, Some(0.5)).unwrap();
        assert!((m.error - 0.5).abs() < 1e-9, "{}", m.error);
    }

    #[test]
    fn a_curve_spanning_the_window_exactly_gives_one_ordered_shift() {
        // ln(27 x) - ln(3 x) equals ln 27 - ln 3 only to round-off for most x.
        for k in 1..200 {
            let x = 0.37 * k as f64;
            let lw = [(3.0 * x).ln(), (9.0 * x).ln(), (27.0 * x).ln()];
            let (n, iv) = coverage_intervals(&lw, (3f64.ln(), 27f64.ln()));
            assert_eq!(n, 3, "x = {x}");
            assert!(iv.iter().all(|i| i.0 <= i.1), "x = {x}: {iv:?}");
        }
    }

    #[test]
    fn coverage_prefers_mappings_that_keep_every_point() {
        // Window 2 decades wide, data 3 decades: at most the points of 2 decades fit.
        let lw: Vec<f64> = [0.1f64, 1.0, 10.0, 100.0].iter().map(|w| w.ln()).collect();
        let (n, iv) = coverage_intervals(&lw, (1f64.ln(), 100f64.ln()));
        assert_eq!(n, 3);
        assert_eq!(iv.len(), 2, "{iv:?}");
        // Data narrower than the window: every point, over one interval of shifts.
        let (n, iv) = coverage_intervals(&lw[..2], (1f64.ln(), 100f64.ln()));
        assert_eq!(n, 2);
        assert_eq!(iv.len(), 1);
        assert!((iv[0].0 - 10f64.ln()).abs() < 1e-12 && (iv[0].1 - 100f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn an_exactly_scaling_family_leaves_k_s_undetermined() {
        // p = -1 with no medium: G(w; K) = K f(w K/K0) exactly, so every K_s fits as well
        // once both scales are free: the profile is flat.
        let mut fam = family(-1.0);
        let ln_w = fam.ln_w.clone();
        let ln_k = fam.ln_k.clone();
        let moduli = |k: f64, w: f64| {
            let x = w * 40.0 / k;
            (k * x * x / (1.0 + x * x), k * x / (1.0 + x * x))
        };
        fam.ln_gs = ln_k
            .iter()
            .map(|lk| {
                ln_w.iter()
                    .map(|lw| moduli(lk.exp(), lw.exp()).0.ln())
                    .collect()
            })
            .collect();
        fam.ln_gl = ln_k
            .iter()
            .map(|lk| {
                ln_w.iter()
                    .map(|lw| moduli(lk.exp(), lw.exp()).1.ln())
                    .collect()
            })
            .collect();
        let c = curve_of(&fam, 40.0, 1.0, 1.0, &[0.5, 1.0, 2.0]);
        let s = fit_family(&fam, &c, Fixed::default()).unwrap();
        let (lo, hi) = s
            .profile
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        assert!(hi - lo < 0.02, "profile {:?}", s.profile);
    }
}
