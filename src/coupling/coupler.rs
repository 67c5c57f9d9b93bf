//! One rank's side of the coupling: the macro ranks' exchange of every interval and the
//! worker-only ranks' serving loop, over a [`CouplingTransport`].
//!
//! Every call of [`Coupler::exchange`] on the macro ranks is matched by one served interval
//! on every rank; [`Coupler::finish`] ends the run for the workers (normally or because a
//! macro rank failed), so no rank is left waiting.

use super::batch::Outcome;
use super::batch::{failed_by, failed_message, pack_request, unpack_reply, Answer, MicroBatch};
use super::placement::Placement;
use super::transport::{CouplingTransport, CHECKPOINT, FAILED, GO, SIGNALLED, STOP};
use crate::geometry::Matrix;
use crate::{Error, Result};
use std::time::Instant;

/// The coupling as one rank sees it.
pub struct Coupler<const D: usize> {
    transport: Box<dyn CouplingTransport>,
    placement: Placement,
    batch: MicroBatch<D>,
    span: f64,
    time: f64,
    intervals: u64,
    /// Wall time inside intervals not spent on this rank's own micro simulations
    /// (communication and waiting for other workers) [s].
    pub wait_seconds: f64,
    /// Bytes sent in requests by this rank (macro ranks), all intervals.
    pub bytes_sent: u64,
    /// Micro particle-steps so far of each worker, from its last reply (macro ranks).
    worker_costs: Vec<u64>,
    /// Raised (by a signal handler) when this rank is asked to stop; a worker reports it
    /// in its replies ([`SIGNALLED`]).
    pub stop_flag: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Whether a worker reported [`SIGNALLED`] (macro ranks).
    signalled: bool,
    /// Time constant tau_f of the exponential filter on the coupled stress (0: off), see
    /// [`Self::set_filter_time`] [time].
    filter_time: f64,
}

/// The coupling's own progress, saved in checkpoints.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct CouplingState {
    /// Intervals served.
    pub intervals: u64,
    /// Macro time at the start of the next interval [time].
    pub time: f64,
}

impl<const D: usize> Coupler<D> {
    /// The coupling with interval `span` [time], starting at `time`.
    pub fn new(
        transport: Box<dyn CouplingTransport>,
        placement: Placement,
        batch: MicroBatch<D>,
        span: f64,
        time: f64,
    ) -> Self {
        Coupler {
            transport,
            placement,
            batch,
            span,
            time,
            intervals: 0,
            wait_seconds: 0.0,
            bytes_sent: 0,
            worker_costs: Vec::new(),
            stop_flag: None,
            signalled: false,
            filter_time: 0.0,
        }
    }

    /// Filter the coupled stress in time with constant `tau_f` [time] (0: off): each
    /// interval the macro stress moves by w = 1 - exp(-span/tau_f) towards the new micro
    /// average (`coupling.filter_time`).
    pub fn set_filter_time(&mut self, tau_f: f64) {
        self.filter_time = tau_f;
    }

    /// The filter weight of the interval just exchanged: 1 for the first (the filter starts
    /// from the first micro average, not from zero) and when the filter is off.
    pub fn filter_weight(&self) -> f64 {
        if self.intervals <= 1 {
            1.0
        } else {
            super::filter_weight(self.span, self.filter_time)
        }
    }

    /// The filter's time constant tau_f (0: off) [time].
    pub fn filter_time(&self) -> f64 {
        self.filter_time
    }

    /// Factor w/(2 - w) by which the filter reduces the variance of noise that is
    /// independent from interval to interval (1: off).
    pub fn filter_variance_factor(&self) -> f64 {
        super::filter_variance_factor(super::filter_weight(self.span, self.filter_time))
    }

    /// The progress to save.
    pub fn state(&self) -> CouplingState {
        CouplingState {
            intervals: self.intervals,
            time: self.time,
        }
    }

    /// Continue from saved progress.
    pub fn resume(&mut self, s: CouplingState) {
        self.intervals = s.intervals;
        self.time = s.time;
    }

    /// Whether a worker was asked to stop by a signal (macro ranks; seen in the replies).
    pub fn workers_signalled(&self) -> bool {
        self.signalled
    }

    /// Whether this rank belongs to the macro group.
    pub fn is_macro(&self) -> bool {
        self.transport.rank() < self.transport.macro_ranks()
    }

    /// The coupling interval [time].
    pub fn span(&self) -> f64 {
        self.span
    }

    /// Intervals served so far.
    pub fn intervals(&self) -> u64 {
        self.intervals
    }

    /// Micro particle-steps of all workers so far (macro ranks; as of the last interval).
    pub fn micro_cost(&self) -> u64 {
        self.worker_costs.iter().sum()
    }

    /// This rank's micro simulations.
    pub fn batch(&self) -> &MicroBatch<D> {
        &self.batch
    }

    /// The placement table.
    pub fn placement(&self) -> &Placement {
        &self.placement
    }

    fn interval(&mut self, outgoing: Option<Vec<Vec<f64>>>) -> (Option<Vec<Vec<f64>>>, Outcome) {
        let start = Instant::now();
        let busy0 = self.batch.busy_seconds;
        let (span, time) = (self.span, self.time);
        let batch = &mut self.batch;
        let mut outcome = Outcome::Go;
        let signalled = self
            .stop_flag
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed));
        let replies = self.transport.interval(outgoing, &mut |req| {
            let (mut rep, o) = batch.serve(req, span, time);
            outcome = o;
            if signalled {
                for r in rep.iter_mut().filter(|r| r.first() == Some(&GO)) {
                    r[0] = SIGNALLED;
                }
            }
            rep
        });
        let own = self.batch.busy_seconds - busy0;
        self.wait_seconds += start.elapsed().as_secs_f64() - own;
        (replies, outcome)
    }

    /// Macro ranks: send the macro gradients `(id, L)` of this rank's polymer particles to
    /// their micro simulations, advance every micro simulation by one interval, and return
    /// their answers (sorted by id). Any failure anywhere is an error on every macro rank.
    pub fn exchange(&mut self, grads: &[(u64, Matrix<D>)]) -> Result<Vec<Answer<D>>> {
        let workers = self.transport.workers();
        let mut per_worker: Vec<Vec<(u64, Matrix<D>)>> = vec![Vec::new(); workers];
        for (id, l) in grads {
            let w = self.placement.worker(*id).ok_or_else(|| {
                Error::Parallel(format!("macro particle {id} has no micro simulation"))
            })?;
            per_worker[w].push((*id, *l));
        }
        let outgoing: Vec<Vec<f64>> = per_worker.iter().map(|g| pack_request(GO, g)).collect();
        self.bytes_sent += outgoing.iter().map(|b| 8 * b.len() as u64).sum::<u64>();
        let (replies, _) = self.interval(Some(outgoing));
        self.time += self.span;
        self.intervals += 1;
        let mut answers = Vec::with_capacity(grads.len());
        let replies = replies.unwrap_or_default();
        self.worker_costs.resize(replies.len(), 0);
        for (w, rep) in replies.iter().enumerate() {
            let (status, cost, a) = unpack_reply::<D>(rep);
            self.worker_costs[w] = cost;
            self.signalled |= status == SIGNALLED;
            answers.extend(a);
        }
        self.check_replies(&replies, &[GO, SIGNALLED])?;
        answers.sort_by_key(|a| a.id);
        Ok(answers)
    }

    /// An error if a worker's reply has a status other than `ok`: the lowest failing
    /// worker's own error on that rank, [`Error::Relayed`] naming it on the others (every
    /// macro rank sees every reply, and the workers hear of it from [`Self::finish`]).
    fn check_replies(&self, replies: &[Vec<f64>], ok: &[f64]) -> Result<()> {
        let Some((w, rep)) = replies
            .iter()
            .enumerate()
            .find(|(_, r)| !ok.contains(&r.first().copied().unwrap_or(FAILED)))
        else {
            return Ok(());
        };
        crate::error::mark_shared();
        let (code, _) = failed_by(rep);
        match self.batch.failure() {
            Some(e) if w == self.transport.rank() => Err(e.clone()),
            _ => Err(Error::Relayed { code, rank: w }),
        }
    }

    /// Macro ranks: ask every worker to write its part of the checkpoint of macro step
    /// `step` (each calls the hook of [`Self::serve_until_stop`]; macro ranks write theirs
    /// after this returns). A worker that has failed makes this an error.
    pub fn begin_checkpoint(&mut self, step: u64) -> Result<()> {
        let outgoing = vec![vec![CHECKPOINT, step as f64]; self.transport.workers()];
        let (replies, _) = self.interval(Some(outgoing));
        self.check_replies(&replies.unwrap_or_default(), &[CHECKPOINT])
    }

    /// Worker-only ranks: serve intervals until the macro group ends the run, calling
    /// `checkpoint(step, self)` whenever the macro ranks write a checkpoint.
    ///
    /// A worker leaves only when the macro group says so: a checkpoint that failed (on every
    /// rank, as its writing agrees) is kept until then, since the macro ranks still end the
    /// run through [`Self::finish`] and would otherwise wait for this rank for ever.
    pub fn serve_until_stop(
        &mut self,
        checkpoint: &mut dyn FnMut(u64, &Self) -> Result<()>,
    ) -> Result<()> {
        let mut failed_checkpoint = None;
        loop {
            let (_, outcome) = self.interval(None);
            match outcome {
                Outcome::Go => {
                    self.time += self.span;
                    self.intervals += 1;
                }
                Outcome::Checkpoint(step) => {
                    if let Err(e) = checkpoint(step, self) {
                        failed_checkpoint.get_or_insert(e);
                    }
                }
                Outcome::Stop => break,
                Outcome::Failed { code, rank } => {
                    // Printed once: by `rank`, the lowest that failed.
                    crate::error::mark_shared();
                    let own = failed_checkpoint.or_else(|| self.batch.failure().cloned());
                    return Err(match own {
                        Some(e) if rank == self.transport.rank() => e,
                        _ => Error::Relayed { code, rank },
                    });
                }
            }
        }
        match failed_checkpoint.or_else(|| self.batch.failure().cloned()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Macro ranks: end the run for every worker, normally (`Ok`) or after `failure`.
    pub fn finish(&mut self, failure: std::result::Result<(), &Error>) {
        let me = self.transport.rank();
        let msg = match failure {
            Ok(()) => vec![STOP],
            Err(Error::Relayed { code, rank }) => failed_message(*code, *rank),
            Err(e) => failed_message(e.exit_code(), me),
        };
        let outgoing = vec![msg; self.transport.workers()];
        self.interval(Some(outgoing));
    }
}
