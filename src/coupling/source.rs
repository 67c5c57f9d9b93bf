//! Where the macroscale's polymer stress comes from ([`PolymerSource`]): a constant polymer
//! viscosity ([`NewtonianPolymer`]) or the micro simulations through the coupling
//! ([`CoupledPolymer`]). The driver ([`super::driver`]) updates it when it is due; the
//! scenes choose which one.

use super::batch::Answer;
use super::coupler::{Coupler, CouplingState};
use crate::continuum::gradient::GradientOptions;
use crate::continuum::system::ContinuumSystem;
use crate::{Error, Result};
use std::time::Instant;

/// Where the macroscale's polymer stress comes from, and when it changes.
pub trait PolymerSource<const D: usize> {
    /// The next time at which [`Self::update`] must run (steps end exactly there).
    fn next_update(&self, sys: &ContinuumSystem<D>) -> f64;
    /// Set the polymer stress of the owned fluid particles for what follows. Collective.
    fn update(&mut self, sys: &mut ContinuumSystem<D>) -> Result<()>;
    /// This source's part of a checkpoint at macro step `step`: its micro simulations (the
    /// workers told to write theirs) and its own progress as JSON. Default: nothing.
    fn checkpoint(&mut self, _step: u64) -> Result<(crate::state::MicroStates, String)> {
        Ok((Vec::new(), String::new()))
    }
    /// Continue from the progress `state` saved by [`Self::checkpoint`] (the micro
    /// simulations themselves are restored where they live).
    fn resume(&mut self, _state: &str) -> Result<()> {
        Ok(())
    }
    /// Whether a rank holding micro simulations was asked to stop (SIGTERM/SIGUSR1).
    fn stop_requested(&self) -> bool {
        false
    }
    /// Mean broken-bond fraction of the micro simulations at the last update (0 without).
    fn broken_fraction(&self) -> f64 {
        0.0
    }
    /// RMS over the macroscale of the polymer stress and of its interval-to-interval noise
    /// at the last update (zeros without micro simulations).
    fn noise(&self) -> [f64; 2] {
        [0.0; 2]
    }
    /// Particles whose corrected gradient fell back to the plain one at the last update.
    fn gradient_fallbacks(&self) -> usize {
        0
    }
    /// What the source adds to the driver's progress line.
    fn progress(&self) -> String {
        String::new()
    }
}

/// pi = eta_p (L + L^T) from the corrected velocity gradient after every step, eta_p the
/// system's [`ContinuumSystem::polymer_viscosity`] (nothing to do when it is 0).
#[derive(Debug, Clone, Copy, Default)]
pub struct NewtonianPolymer {
    fallbacks: usize,
}

impl<const D: usize> PolymerSource<D> for NewtonianPolymer {
    fn next_update(&self, sys: &ContinuumSystem<D>) -> f64 {
        sys.time
    }

    fn update(&mut self, sys: &mut ContinuumSystem<D>) -> Result<()> {
        let eta_p = sys.polymer_viscosity;
        if eta_p == 0.0 {
            return Ok(());
        }
        let (grad, stats) = sys.velocity_gradients(&GradientOptions::default());
        self.fallbacks = stats.fallbacks;
        for i in 0..sys.n_owned() {
            if !sys.is_wall(i) {
                let l = grad[i];
                sys.polymer_stress[i] = (l + l.transpose()) * eta_p;
            }
        }
        Ok(())
    }

    fn gradient_fallbacks(&self) -> usize {
        self.fallbacks
    }
}

/// The polymer stress from the micro simulations: at the start of every coupling interval
/// the owned fluid particles' gradients go out and the stresses come back (see
/// [`crate::coupling`]). The film and the channel both use it.
pub struct CoupledPolymer<'a, const D: usize> {
    coupler: &'a mut Coupler<D>,
    broken: f64,
    noise: NoiseTally,
    started: Instant,
}

impl<'a, const D: usize> CoupledPolymer<'a, D> {
    /// The source over `coupler`.
    pub fn new(coupler: &'a mut Coupler<D>) -> Self {
        CoupledPolymer {
            coupler,
            broken: 0.0,
            noise: NoiseTally::default(),
            started: Instant::now(),
        }
    }

    /// Costs so far on this rank (the macro time is the rest of the wall time).
    pub fn costs(&self) -> MacroRun {
        let micro = self.coupler.batch().busy_seconds;
        let wait = self.coupler.wait_seconds;
        MacroRun {
            steps: 0,
            intervals: self.coupler.intervals(),
            macro_seconds: self.started.elapsed().as_secs_f64() - micro - wait,
            micro_seconds: micro,
            wait_seconds: wait,
            bytes_per_interval: self.coupler.bytes_sent as f64
                / self.coupler.intervals().max(1) as f64,
            micro_particle_steps: self.coupler.micro_cost(),
        }
    }

    /// The noise of the coupled stress over the run (see [`NoiseTally::summary`]).
    pub fn noise_summary(&self) -> serde_json::Value {
        let c = &self.coupler;
        self.noise
            .summary(c.filter_time(), c.filter_variance_factor())
    }
}

impl<const D: usize> PolymerSource<D> for CoupledPolymer<'_, D> {
    fn next_update(&self, _sys: &ContinuumSystem<D>) -> f64 {
        self.coupler.intervals() as f64 * self.coupler.span()
    }

    fn update(&mut self, sys: &mut ContinuumSystem<D>) -> Result<()> {
        let answers = exchange_interval(sys, self.coupler)?;
        // Mean broken fraction over all micro simulations, summed in id order, and the noise
        // of the coupled stress (from the raw micro averages).
        let local: Vec<f64> = answers
            .iter()
            .flat_map(|a| {
                std::iter::once(a.id as f64)
                    .chain([a.broken_fraction])
                    .chain(a.stress.iter().copied())
            })
            .collect();
        let all = sys.comm().all_gather(&local);
        let mut rows: Vec<&[f64]> = all.chunks_exact(2 + D * D).collect();
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let n = rows.len().max(1) as f64;
        self.broken = rows.iter().map(|r| r[1]).sum::<f64>() / n;
        self.noise.add(rows.iter().map(|r| (r[0], &r[2..])));
        Ok(())
    }

    fn broken_fraction(&self) -> f64 {
        self.broken
    }

    fn noise(&self) -> [f64; 2] {
        self.noise.last
    }

    fn checkpoint(&mut self, step: u64) -> Result<(crate::state::MicroStates, String)> {
        self.coupler.begin_checkpoint(step)?;
        let state = CoupledState {
            coupling: self.coupler.state(),
            broken: self.broken,
            noise: self.noise.clone(),
        };
        let text = serde_json::to_string(&state).map_err(|e| Error::Io(e.to_string()))?;
        Ok((self.coupler.batch().states(), text))
    }

    fn resume(&mut self, state: &str) -> Result<()> {
        let st = CoupledState::parse(state)?;
        self.broken = st.broken;
        self.noise = st.noise;
        Ok(())
    }

    fn stop_requested(&self) -> bool {
        self.coupler.workers_signalled()
    }

    fn progress(&self) -> String {
        format!(
            "interval {}; rank 0 wall time: micro {:.1} s, communication + waiting {:.1} s",
            self.coupler.intervals(),
            self.coupler.batch().busy_seconds,
            self.coupler.wait_seconds
        )
    }
}

/// One coupling interval on a macro rank: the owned fluid particles' corrected velocity
/// gradients out, their micro simulations advanced, the polymer stresses set for the
/// interval (through the coupling's time filter, if any); with the macroscale's semi-implicit
/// element ([`ContinuumSystem::implicit_polymer`]) the stress set is the remainder pi - (the mean over the interval of the element's shadow,
/// driven as the box is, by the gradient sent). Returns the answers (sorted by id), with the raw micro
/// stresses. Collective over the world.
fn exchange_interval<const D: usize>(
    sys: &mut ContinuumSystem<D>,
    coupler: &mut Coupler<D>,
) -> Result<Vec<Answer<D>>> {
    let implicit = sys.implicit_polymer;
    let (g, _) = sys.velocity_gradients(&GradientOptions::default());
    let mut sent: Vec<_> = sys.owned_fluid().map(|i| (sys.gid[i], g[i], i)).collect();
    let grads: Vec<_> = sent.iter().map(|&(id, l, _)| (id, l)).collect();
    let answers = coupler.exchange(&grads)?;
    sent.sort_by_key(|&(id, _, _)| id);
    let matched =
        answers.len() == sent.len() && answers.iter().zip(&sent).all(|(a, s)| a.id == s.0);
    if !matched {
        return Err(Error::Parallel(format!(
            "coupling: {} answers for {} gradients sent",
            answers.len(),
            sent.len()
        )));
    }
    let span = coupler.span();
    let mut stresses = Vec::with_capacity(answers.len());
    for (a, &(_, l, i)) in answers.iter().zip(&sent) {
        let Some(m) = implicit else {
            stresses.push((a.id, a.stress));
            continue;
        };
        // The shadow element lags as the box does (one gradient per interval): what the box
        // says beyond it is what the macroscale's own element cannot say.
        let shadow = sys.implicit_shadow[i];
        stresses.push((a.id, a.stress - m.interval_mean(&shadow, &l, span)));
        sys.implicit_shadow[i] = m.advanced(&shadow, &l, span);
    }
    sys.filter_polymer_stress(stresses, coupler.filter_weight());
    sys.set_broken_fraction(answers.iter().map(|a| (a.id, a.broken_fraction)));
    Ok(answers)
}

/// What the macro ranks of a coupled run see.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct MacroRun {
    /// Steps of the macroscale.
    pub steps: u64,
    /// Coupling intervals.
    pub intervals: u64,
    /// Wall time of this rank in macro steps [s].
    pub macro_seconds: f64,
    /// Wall time of this rank's own micro simulations [s].
    pub micro_seconds: f64,
    /// Wall time of this rank in the exchange not spent on its micro simulations:
    /// communication and waiting for the other workers [s].
    pub wait_seconds: f64,
    /// Gradient bytes this rank sent per interval (mean).
    pub bytes_per_interval: f64,
    /// Particle-steps of all micro simulations on all workers in this run (since its start
    /// or restart; the formation of network templates is not counted).
    #[serde(default)]
    pub micro_particle_steps: u64,
}

/// The coupled polymer source's progress in a checkpoint.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct CoupledState {
    /// The coupling's counters.
    pub coupling: CouplingState,
    /// Mean broken-bond fraction at the last update.
    pub broken: f64,
    /// The noise of the coupled stress so far.
    #[serde(default)]
    pub noise: NoiseTally,
}

/// The signal and noise of the coupled polymer stress. The micro boxes take few steps per
/// interval (often one), so the noise is measured as the macro sees it: from one interval's
/// micro average to the next, e_i^2 = |pi_i(n) - pi_i(n-1)|^2 / 2, which is the variance of
/// interval-to-interval independent noise on a signal that changes slowly over an interval
/// (the drift adds (dpi/dt t_coupling)^2 / 2). Norms are Frobenius norms, RMS over the
/// macroscale's fluid particles.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct NoiseTally {
    /// RMS |pi| and RMS e at the last interval (e = 0 at the first) [pressure].
    pub last: [f64; 2],
    /// Sums over the intervals after the first of the mean |pi|^2 and mean e^2
    /// [pressure^2].
    pub sums: [f64; 2],
    /// Intervals summed.
    pub intervals: u64,
    /// The raw stresses of the last interval: (id, pi column-major) per micro simulation,
    /// in id order.
    pub previous: Vec<f64>,
}

impl NoiseTally {
    /// Add one interval from the (id, pi column-major) of every micro simulation, in id
    /// order.
    fn add<'a>(&mut self, sims: impl Iterator<Item = (f64, &'a [f64])>) {
        let sims: Vec<(f64, &[f64])> = sims.collect();
        let n = sims.len().max(1) as f64;
        let s2 = sims.iter().map(|(_, pi)| sq(pi)).sum::<f64>() / n;
        let width = 1 + sims.first().map_or(0, |s| s.1.len());
        let prev: Vec<&[f64]> = self.previous.chunks_exact(width).collect();
        let same = prev.len() == sims.len() && prev.iter().zip(&sims).all(|(p, s)| p[0] == s.0);
        self.last = [s2.sqrt(), 0.0];
        if same && !sims.is_empty() {
            let e2 = prev
                .iter()
                .zip(&sims)
                .map(|(p, (_, pi))| {
                    let d: Vec<f64> = p[1..].iter().zip(*pi).map(|(a, b)| b - a).collect();
                    sq(&d) / 2.0
                })
                .sum::<f64>()
                / n;
            self.last[1] = e2.sqrt();
            self.sums[0] += s2;
            self.sums[1] += e2;
            self.intervals += 1;
        }
        self.previous = sims
            .iter()
            .flat_map(|&(id, pi)| std::iter::once(id).chain(pi.iter().copied()))
            .collect();
    }

    /// The run's figures: RMS signal and noise over the intervals, their ratio (the
    /// signal-to-noise ratio of the coupled stress per interval; null without noise), and
    /// the ratio after a time filter that reduces the variance of independent noise by
    /// `variance_factor`.
    pub fn summary(&self, filter_time: f64, variance_factor: f64) -> serde_json::Value {
        let n = self.intervals.max(1) as f64;
        let (s, e) = ((self.sums[0] / n).sqrt(), (self.sums[1] / n).sqrt());
        let snr = (e > 0.0).then(|| s / e);
        serde_json::json!({
            "intervals": self.intervals,
            "stress_rms": s,
            "noise_rms": e,
            "snr": snr,
            "filter_time": filter_time,
            "filter_variance_factor": variance_factor,
            "snr_filtered": snr.map(|r| r / variance_factor.sqrt()),
        })
    }
}

impl CoupledState {
    /// Read a state saved by [`CoupledPolymer`].
    pub fn parse(text: &str) -> Result<Self> {
        serde_json::from_str(text)
            .map_err(|e| Error::Io(format!("checkpoint: unreadable coupling progress: {e}")))
    }
}

/// Sum of squares.
fn sq(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_tally_recovers_the_noise_of_a_slow_signal() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // 50 particles, 2 x 2 stresses: a slow ramp plus uniform noise of standard
        // deviation sigma per component, so |e|^2 has mean 4 sigma^2.
        let sigma = 0.3 / 12f64.sqrt();
        let mut tally = NoiseTally::default();
        for n in 0..400 {
            let rows: Vec<Vec<f64>> = (0..50)
                .map(|id| {
                    let signal = 1.0 + 1e-3 * n as f64;
                    std::iter::once(id as f64)
                        .chain((0..4).map(|_| signal + 0.3 * (rng.random::<f64>() - 0.5)))
                        .collect()
                })
                .collect();
            tally.add(rows.iter().map(|r| (r[0], &r[1..])));
        }
        let s = tally.summary(0.0, 1.0);
        assert_eq!(s["intervals"], 399, "the first interval has no predecessor");
        let noise = s["noise_rms"].as_f64().unwrap();
        assert!((noise / (2.0 * sigma) - 1.0).abs() < 0.02, "noise {noise}");
        let snr = s["snr"].as_f64().unwrap();
        let expect = (4.0f64 * (1.2f64.powi(2) + sigma * sigma)).sqrt() / (2.0 * sigma);
        assert!(
            (snr / expect - 1.0).abs() < 0.05,
            "snr {snr} against about {expect}"
        );
        // A noise-free model has no signal-to-noise ratio, not an infinite one.
        let mut quiet = NoiseTally::default();
        for _ in 0..3 {
            quiet.add(std::iter::once((0.0, &[1.0, 0.0, 0.0, 1.0][..])));
        }
        assert!(quiet.summary(0.0, 1.0)["snr"].is_null());
    }
}
