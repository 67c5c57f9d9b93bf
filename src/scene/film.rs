//! Running a tensile film ([`crate::continuum::tensile`]) through the one driver: its targets
//! (a sample every `sample_strain`, the snapshot strains, the end), what it does after every
//! step (shifting, the clumping guard, the load cell's integral, the observer's checkpoints)
//! and at every target (a sample, snapshots). [`run_film`] is the one way to run a film,
//! fresh or from a checkpoint, with any polymer source.

use crate::continuum::curve::NECK_PARTICLES;
use crate::continuum::remedy::ClumpStats;
use crate::continuum::system::ContinuumSystem;
use crate::continuum::tensile::{Film, Sample, TensileParams};
use crate::coupling::driver::{drive, Driven, Pace};
use crate::coupling::source::PolymerSource;
use crate::{Error, Result};
use std::time::Instant;

/// Result of a tensile run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TensileRun {
    /// Every sample, strain 0 first.
    pub samples: Vec<Sample>,
    /// Steps taken.
    pub steps: u64,
    /// Fluid and wall particles.
    pub particles: [usize; 2],
    /// Smallest and largest step [time].
    pub dt_range: [f64; 2],
    /// Most gradient fallbacks at one update.
    pub max_gradient_fallbacks: usize,
    /// Closest pair over the run, in units of dx.
    pub min_pair_distance: f64,
    /// Fluid density range over the run, in units of d0.
    pub density_range: [f64; 2],
    /// Strain from which the neck was under-resolved ([`NECK_PARTICLES`]), if it was.
    pub resolution_limited_from: Option<f64>,
    /// Wall-clock seconds of the stepping loop on this rank: the steps with the polymer
    /// stress update, the shifting and the clumping guard, but not the set-up, the samples
    /// or the snapshots [s].
    pub stepping_seconds: f64,
}

/// What the caller sees during a run.
pub trait Observer<const D: usize> {
    /// A sample was taken (every `sample_strain`, and at the end).
    fn sample(&mut self, _film: &Film<D>, _s: &Sample) -> Result<()> {
        Ok(())
    }
    /// The run reached snapshot strain number `index`.
    fn snapshot(&mut self, _film: &Film<D>, _s: &Sample, _index: usize) -> Result<()> {
        Ok(())
    }
    /// A step ended (`last`: the run's last step and sample are done): the place for
    /// checkpoints, with the loop's `progress` and the polymer `source` (whose micro
    /// simulations a checkpoint holds). An error stops the run ([`Error::Interrupted`] for a
    /// requested stop). Collective over the macro ranks.
    fn after_step(
        &mut self,
        _film: &Film<D>,
        _progress: &Progress,
        _source: &mut dyn PolymerSource<D>,
        _last: bool,
    ) -> Result<()> {
        Ok(())
    }
}

/// An observer that ignores everything.
impl<const D: usize> Observer<D> for () {}

/// The progress of [`run_film`]: with the particles, everything a restart needs to continue
/// bit for bit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Progress {
    /// Steps taken.
    pub steps: u64,
    /// Smallest and largest step so far [time].
    pub dt_range: [f64; 2],
    /// Every sample so far, strain 0 first.
    pub samples: Vec<Sample>,
    /// Most gradient fallbacks at one update.
    pub max_fallbacks: usize,
    /// Strain from which the neck was under-resolved.
    pub resolution_limited_from: Option<f64>,
    /// Closest pair so far, in units of dx.
    pub min_pair: f64,
    /// Fluid density range so far, in units of d0.
    pub density_range: [f64; 2],
    /// The clumping statistics of the last step.
    pub clump: ClumpStats,
    /// Targets (samples, snapshots) up to this time are done.
    pub done_until: Option<f64>,
    /// Wall-clock seconds of the stepping loop on this rank (over all restarts) [s].
    pub stepping_seconds: f64,
    /// Integral of the tensile stress over time since the last sample [pressure time].
    pub stress_integral: f64,
    /// Time of the last sample.
    pub last_sample_time: Option<f64>,
}

impl Progress {
    /// Nothing done yet, the film's state `clump` at the start.
    fn start(clump: ClumpStats) -> Self {
        Progress {
            steps: 0,
            dt_range: [f64::MAX, 0.0],
            samples: Vec::new(),
            max_fallbacks: 0,
            resolution_limited_from: None,
            min_pair: clump.min_distance,
            density_range: clump.density_range,
            clump,
            done_until: None,
            stepping_seconds: 0.0,
            stress_integral: 0.0,
            last_sample_time: None,
        }
    }

    /// Tally a step of `dt` that left the film in state `clump` with tensile stress
    /// `stress` and `fallbacks` gradient fallbacks.
    fn step(&mut self, dt: f64, stress: f64, fallbacks: usize, clump: ClumpStats) {
        self.steps += 1;
        self.dt_range = [self.dt_range[0].min(dt), self.dt_range[1].max(dt)];
        self.stress_integral += dt * stress;
        self.max_fallbacks = self.max_fallbacks.max(fallbacks);
        self.min_pair = self.min_pair.min(clump.min_distance);
        self.density_range = [
            self.density_range[0].min(clump.density_range[0]),
            self.density_range[1].max(clump.density_range[1]),
        ];
        self.clump = clump;
    }
}

/// A time the run stops at: a sample, snapshots, or both.
#[derive(Debug, Clone, PartialEq)]
struct Target {
    time: f64,
    sample: bool,
    snapshots: Vec<usize>,
}

/// The targets of a film of `p` in time order: a sample every `sample_strain` and at the
/// end, the snapshot strains; targets closer than 1e-9 of the sample interval are one.
fn targets(p: &TensileParams) -> Result<Vec<Target>> {
    if !(p.pull_speed > 0.0 && p.final_strain > 0.0 && p.sample_strain > 0.0) {
        return Err(Error::case(
            "tensile",
            "needs pull_speed > 0, final_strain > 0 and sample_strain > 0",
        ));
    }
    if !(p.safety > 0.0 && p.safety <= 1.0) {
        return Err(Error::case("time.dt_factor", "must be in (0, 1]"));
    }
    let t_of = |strain: f64| strain * p.length / p.pull_speed;
    let target = |time, sample, snapshot: Option<usize>| Target {
        time,
        sample,
        snapshots: snapshot.into_iter().collect(),
    };
    let n_samples = (p.final_strain / p.sample_strain * (1.0 + 1e-12)).floor() as usize;
    let mut all: Vec<Target> = (0..=n_samples)
        .map(|k| target(t_of(k as f64 * p.sample_strain), true, None))
        .collect();
    // The end is a sample of its own unless it falls on one: then that sample's time, so
    // the steps do not depend on final_strain and a run extended by a restart stays the
    // same bits as one run to the longer strain.
    let tol = 1e-9 * t_of(p.sample_strain);
    let t_final = t_of(p.final_strain);
    if all.iter().all(|x| (x.time - t_final).abs() > tol) {
        all.push(target(t_final, true, None));
    }
    for (k, &e) in p.snapshot_strains.iter().enumerate() {
        if !(e >= 0.0 && e.is_finite()) {
            return Err(Error::case(
                format!("tensile.snapshot_strains[{k}]"),
                format!("must be a strain >= 0, got {e}"),
            ));
        }
        if e > p.final_strain * (1.0 + 1e-12) {
            // Kept in the case so that a run extended by a restart takes it.
            log::info!(
                "tensile.snapshot_strains[{k}] = {e} is beyond final_strain = {}: not taken \
                 in this run",
                p.final_strain
            );
            continue;
        }
        all.push(target(t_of(e), false, Some(k)));
    }
    all.sort_by(|a, b| a.time.total_cmp(&b.time));
    let mut merged: Vec<Target> = Vec::new();
    for t in all {
        match merged.last_mut() {
            Some(last) if (t.time - last.time).abs() <= tol => {
                // A snapshot within round-off of a sample is taken at the sample's time, so
                // a run with snapshots steps to the same times, and gives the same bits, as
                // one without.
                if t.sample && !last.sample {
                    last.time = t.time;
                }
                last.sample |= t.sample;
                last.snapshots.extend(t.snapshots);
            }
            _ => merged.push(t),
        }
    }
    Ok(merged)
}

/// Run a built film to `final_strain` with the polymer stress of `source`, sampling every
/// `sample_strain` (steps end exactly on sample and snapshot strains) and stopping with a
/// numerical error on clumping; or continue it from `resume` (the film and the source
/// restored from the same checkpoint).
pub fn run_film<const D: usize>(
    film: &mut Film<D>,
    observer: &mut dyn Observer<D>,
    source: &mut dyn PolymerSource<D>,
    resume: Option<Progress>,
) -> Result<TensileRun> {
    let all = targets(&film.params)?;
    let pace = Pace {
        safety: film.params.safety,
        progress_seconds: film.params.progress_seconds,
        fresh: resume.is_none(),
    };
    let progress = match resume {
        Some(pr) => pr,
        None => Progress::start(film.check()?),
    };
    let todo: Vec<Target> = all
        .into_iter()
        .filter(|m| progress.done_until.is_none_or(|d| m.time > d))
        .collect();
    let times: Vec<f64> = todo.iter().map(|t| t.time).collect();
    let mut run = FilmRun {
        film,
        observer,
        progress,
        targets: todo,
        clock: Instant::now(),
    };
    let steps = drive(&mut run, source, &times, pace)?;
    let FilmRun {
        film,
        observer,
        progress: pr,
        ..
    } = run;
    observer.after_step(film, &pr, source, true)?;
    log::debug!("tensile: {steps} steps in this run");
    Ok(TensileRun {
        steps: pr.steps,
        particles: [film.n_fluid, film.system.n_global() - film.n_fluid],
        dt_range: pr.dt_range,
        max_gradient_fallbacks: film.system.comm().max1(pr.max_fallbacks as f64) as usize,
        min_pair_distance: pr.min_pair,
        density_range: pr.density_range,
        resolution_limited_from: pr.resolution_limited_from,
        stepping_seconds: pr.stepping_seconds,
        samples: pr.samples,
    })
}

/// A film as the driver runs it.
struct FilmRun<'a, const D: usize> {
    film: &'a mut Film<D>,
    observer: &'a mut dyn Observer<D>,
    progress: Progress,
    targets: Vec<Target>,
    /// Start of the stepping the clock is timing.
    clock: Instant,
}

impl<const D: usize> Driven<D> for FilmRun<'_, D> {
    fn system(&mut self) -> &mut ContinuumSystem<D> {
        &mut self.film.system
    }

    fn stepped(&mut self, dt: f64, source: &mut dyn PolymerSource<D>) -> Result<()> {
        self.film.shift(dt);
        let clump = self.film.check()?;
        let pr = &mut self.progress;
        pr.step(dt, self.film.stress(), source.gradient_fallbacks(), clump);
        pr.stepping_seconds += self.clock.elapsed().as_secs_f64();
        self.observer.after_step(self.film, pr, source, false)?;
        self.clock = Instant::now();
        Ok(())
    }

    fn reached(&mut self, k: usize, source: &mut dyn PolymerSource<D>) -> Result<()> {
        let (film, pr) = (&*self.film, &mut self.progress);
        pr.stepping_seconds += self.clock.elapsed().as_secs_f64();
        let mut s = film.measure(&pr.clump);
        s.broken_bond_fraction = source.broken_fraction();
        [s.polymer_stress_rms, s.polymer_noise_rms] = source.noise();
        if s.min_width_particles < NECK_PARTICLES && pr.resolution_limited_from.is_none() {
            log::warn!(
                "tensile: at strain {:.3} the narrowest part of the film is {:.1} particle \
                 spacings wide (below {NECK_PARTICLES}); from here the neck is under-resolved \
                 and may pinch off numerically (a stress drop then is not material failure): \
                 refine the film (tensile.nx, now {})",
                s.strain,
                s.min_width_particles,
                film.params.nx
            );
            pr.resolution_limited_from = Some(s.strain);
        }
        let target = &self.targets[k];
        if target.sample {
            if let Some(t0) = pr.last_sample_time.filter(|&t0| s.time > t0) {
                s.stress_mean = pr.stress_integral / (s.time - t0);
            }
            pr.stress_integral = 0.0;
            pr.last_sample_time = Some(s.time);
            self.observer.sample(film, &s)?;
            pr.samples.push(s);
        }
        for &index in &target.snapshots {
            self.observer.snapshot(film, &s, index)?;
        }
        pr.done_until = Some(target.time);
        self.clock = Instant::now();
        Ok(())
    }

    fn failed(&self, e: Error) -> Error {
        self.film.explain(e)
    }

    fn progress(&self) -> String {
        let last = self.progress.samples.last();
        format!(
            "tensile: strain {:.3} of {}, stress {:.4e}, d/d0 {:.4} (last sample)",
            self.film.strain(),
            self.film.params.final_strain,
            self.film.stress(),
            last.map_or(1.0, |s| s.width_ratio)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Snapshots on sample strains move no sample time by an ulp, on whichever side of the
    /// sample their own time falls (14 x 0.05 is 0.7000000000000001, 3 x 0.1 is
    /// 0.30000000000000004).
    #[test]
    fn snapshots_on_samples_keep_the_samples_times() {
        for (sample_strain, snaps) in [(0.05, vec![0.7, 0.35, 1.0]), (0.1, vec![0.3, 0.7])] {
            let p = TensileParams {
                length: 8.0,
                pull_speed: 1.0,
                final_strain: 1.5,
                sample_strain,
                ..TensileParams::default()
            };
            let plain = targets(&p).unwrap();
            let with = targets(&TensileParams {
                snapshot_strains: snaps.clone(),
                ..p.clone()
            })
            .unwrap();
            let times = |t: &[Target]| t.iter().map(|x| x.time.to_bits()).collect::<Vec<_>>();
            assert_eq!(times(&plain), times(&with), "sample_strain {sample_strain}");
            let taken: usize = with.iter().map(|t| t.snapshots.len()).sum();
            assert_eq!(taken, snaps.len());
        }
    }

    /// A snapshot between samples is a target of its own.
    #[test]
    fn a_snapshot_between_samples_is_its_own_target() {
        let p = TensileParams {
            length: 8.0,
            pull_speed: 1.0,
            final_strain: 1.0,
            sample_strain: 0.1,
            snapshot_strains: vec![0.25],
            ..TensileParams::default()
        };
        let t = targets(&p).unwrap();
        assert_eq!(t.len(), 12);
        let snap: Vec<_> = t.iter().filter(|x| !x.snapshots.is_empty()).collect();
        assert_eq!(snap.len(), 1);
        assert!(!snap[0].sample && (snap[0].time - 2.0).abs() < 1e-12);
    }
}
