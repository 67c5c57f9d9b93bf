//! The one coupled driver: steps a macroscale to its targets (sample times, snapshot
//! strains) with its polymer stress from a [`PolymerSource`]. Steps end exactly on every
//! target and on every update time of the source, by the one rule of
//! [`ContinuumSystem::step_toward`]; the source is updated right after the step that reaches
//! its update time. The channel and the tensile film both run through [`drive`]; what a
//! scene does after a step and at a target is its [`Driven`] implementation.

use super::source::PolymerSource;
use crate::continuum::system::ContinuumSystem;
use crate::{Error, Result};
use std::time::Instant;

/// A scene as the driver sees it.
pub trait Driven<const D: usize> {
    /// The macroscale the driver steps.
    fn system(&mut self) -> &mut ContinuumSystem<D>;
    /// A step of `dt` ended and the source was updated if that was due: the place for the
    /// scene's checks, tallies and checkpoints.
    fn stepped(&mut self, dt: f64, source: &mut dyn PolymerSource<D>) -> Result<()>;
    /// Target `k` of [`drive`]'s `targets` was reached.
    fn reached(&mut self, k: usize, source: &mut dyn PolymerSource<D>) -> Result<()>;
    /// The error of a failed step in the scene's words (what to change).
    fn failed(&self, e: Error) -> Error {
        e
    }
    /// The scene's part of the progress line (name and state).
    fn progress(&self) -> String;
}

/// How [`drive`] runs.
#[derive(Debug, Clone, Copy)]
pub struct Pace {
    /// Fraction of the smallest step limit taken as the step, in (0, 1].
    pub safety: f64,
    /// Log progress at most every this many wall-clock seconds (macro rank 0).
    pub progress_seconds: f64,
    /// Whether the run starts here (the source is updated before the first step) rather
    /// than continuing from a checkpoint, whose source state is current.
    pub fresh: bool,
}

/// Advance `scene` through the increasing `targets` [time], calling [`Driven::reached`] at
/// each. Returns the steps taken.
pub fn drive<const D: usize>(
    scene: &mut dyn Driven<D>,
    source: &mut dyn PolymerSource<D>,
    targets: &[f64],
    pace: Pace,
) -> Result<u64> {
    if pace.fresh {
        source.update(scene.system())?;
    }
    let t0 = scene.system().time;
    let t_end = targets.last().copied().unwrap_or(t0);
    let start = Instant::now();
    let mut last_log = start;
    let mut steps = 0;
    for (k, &t) in targets.iter().enumerate() {
        // The coupling's clock and the targets' are computed apart and may differ by an ulp:
        // an update within round-off of a target is taken there, not after a step of 1e-16.
        let tol = 1e-12 * t.abs().max(1.0);
        while scene.system().time < t {
            let sys = scene.system();
            let update_at = source.next_update(sys);
            let stop = if update_at > sys.time + tol && update_at < t - tol {
                update_at
            } else {
                t
            };
            let dt = match sys.step_toward(stop, pace.safety) {
                Ok(dt) => dt,
                Err(e) => return Err(scene.failed(e)),
            };
            let sys = scene.system();
            if sys.time + tol >= source.next_update(sys) {
                source.update(sys)?;
            }
            scene.stepped(dt, source)?;
            steps += 1;
            if last_log.elapsed().as_secs_f64() >= pace.progress_seconds {
                last_log = Instant::now();
                log_progress(scene, source, [t0, t_end], steps, dt, start);
            }
        }
        scene.reached(k, source)?;
    }
    Ok(steps)
}

/// One progress line on macro rank 0 (rank-local figures: the ranks' clocks do not agree, so
/// nothing collective).
fn log_progress<const D: usize>(
    scene: &mut dyn Driven<D>,
    source: &dyn PolymerSource<D>,
    [t0, t_end]: [f64; 2],
    steps: u64,
    dt: f64,
    start: Instant,
) {
    let sys = scene.system();
    if sys.comm().rank() != 0 {
        return;
    }
    let time = sys.time;
    let done = ((time - t0) / (t_end - t0)).clamp(0.0, 1.0);
    let elapsed = start.elapsed().as_secs_f64();
    let extra = source.progress();
    log::info!(
        "{}, t = {time:.4} of {t_end} ({:.1}%), step {steps}, dt {dt:.3e}, ETA {:.0} s{}{extra}",
        scene.progress(),
        100.0 * done,
        elapsed * (1.0 - done) / done.max(1e-12),
        if extra.is_empty() { "" } else { "; " },
    );
}
