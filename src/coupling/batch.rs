//! A worker's micro simulations and the wire format of one interval.
//!
//! Request from a macro rank: `[status, (id, L_11 .. L_DD)*]` with L the macro velocity
//! gradient (column-major). Reply: `[status, cost, (id, pi_11 .. pi_DD, broken_fraction)*]`
//! with cost the worker's micro particle-steps so far in this run and pi the macro polymer stress
//! alpha tau_m <pi'> (already scaled).

use super::transport::{CHECKPOINT, FAILED, GO, STOP};
use super::Scaling;
use crate::geometry::Matrix;
use crate::micro::model::MicroModel;
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::time::Instant;

/// What a served interval asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Go on with the next interval.
    Go,
    /// The run ended normally.
    Stop,
    /// Someone failed; stop. `rank` failed with exit `code` and printed why.
    Failed {
        /// The failing rank's exit code.
        code: i32,
        /// The failing rank.
        rank: usize,
    },
    /// Write checkpoint (macro step) collectively, then go on.
    Checkpoint(u64),
}

impl Outcome {
    /// What the requests of one interval ask for: a failure wins over a stop, a stop over a
    /// checkpoint.
    pub fn of(requests: &[Vec<f64>]) -> Self {
        let status = |r: &Vec<f64>| r.first().copied().unwrap_or(FAILED);
        if let Some(r) = requests
            .iter()
            .find(|r| ![GO, STOP, CHECKPOINT].contains(&status(r)))
        {
            let (code, rank) = failed_by(r);
            Outcome::Failed { code, rank }
        } else if requests.iter().any(|r| status(r) == STOP) {
            Outcome::Stop
        } else if let Some(r) = requests.iter().find(|r| status(r) == CHECKPOINT) {
            Outcome::Checkpoint(r.get(1).copied().unwrap_or(0.0) as u64)
        } else {
            Outcome::Go
        }
    }
}

/// A [`FAILED`] message: `[FAILED, exit code, failing rank]`.
pub fn failed_message(code: i32, rank: usize) -> Vec<f64> {
    vec![FAILED, f64::from(code), rank as f64]
}

/// The exit code and the failing rank of a [`FAILED`] message (4 and rank 0 if it lacks
/// them).
pub fn failed_by(msg: &[f64]) -> (i32, usize) {
    let code = msg.get(1).map_or(4, |&c| c as i32);
    (code, msg.get(2).map_or(0, |&r| r as usize))
}

/// Pack a request: status and one (id, gradient) record per micro simulation.
pub fn pack_request<const D: usize>(status: f64, grads: &[(u64, Matrix<D>)]) -> Vec<f64> {
    let mut buf = Vec::with_capacity(1 + grads.len() * (1 + D * D));
    buf.push(status);
    for (id, l) in grads {
        buf.push(*id as f64);
        buf.extend(l.iter());
    }
    buf
}

/// One micro simulation's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer<const D: usize> {
    /// Macro particle id.
    pub id: u64,
    /// Macro polymer stress alpha tau_m <pi'> [pressure].
    pub stress: Matrix<D>,
    /// Fraction of the micro simulation's bonds broken so far.
    pub broken_fraction: f64,
}

/// Unpack a reply: its status, the worker's micro particle-steps so far (0 in replies
/// other than [`GO`]) and the answers.
pub fn unpack_reply<const D: usize>(buf: &[f64]) -> (f64, u64, Vec<Answer<D>>) {
    let status = buf.first().copied().unwrap_or(FAILED);
    let cost = buf.get(1).copied().unwrap_or(0.0) as u64;
    let answers = buf
        .get(2..)
        .unwrap_or(&[])
        .chunks_exact(2 + D * D)
        .map(|c| Answer {
            id: c[0] as u64,
            stress: Matrix::<D>::from_column_slice(&c[1..1 + D * D]),
            broken_fraction: c[1 + D * D],
        })
        .collect();
    (status, cost, answers)
}

/// Where a worker's micro boxes go after each coupling interval (`output.micro_boxes`):
/// defined here, where they are written from, and implemented by the output layer
/// (`io::fields::MicroBoxes`).
pub trait BoxSink<const D: usize> {
    /// After `model` (the micro simulation of macro particle `id`) advanced over
    /// (t0, t0 + span]: write what is due.
    fn after_interval(
        &mut self,
        id: u64,
        model: &dyn MicroModel<D>,
        t0: f64,
        span: f64,
    ) -> Result<()>;
}

/// The micro simulations held by one worker, by macro particle id.
pub struct MicroBatch<const D: usize> {
    models: BTreeMap<u64, Box<dyn MicroModel<D>>>,
    scaling: Scaling,
    rank: usize,
    failed: Option<Error>,
    /// Wall time spent advancing micro simulations [s].
    pub busy_seconds: f64,
    /// [`Self::cost`] when the batch was built or restored: copies of a network template
    /// inherit its formation steps, which this run did not spend on them.
    cost_at_start: u64,
    /// Test hook: (macro particle, time) from which that micro simulation fails.
    pub inject_failure: Option<(u64, f64)>,
    /// Micro box snapshots written after the intervals (`output.micro_boxes`).
    pub boxes: Option<Box<dyn BoxSink<D>>>,
}

impl<const D: usize> MicroBatch<D> {
    /// A batch on world rank `rank`.
    pub fn new(
        models: BTreeMap<u64, Box<dyn MicroModel<D>>>,
        scaling: Scaling,
        rank: usize,
    ) -> Self {
        let cost_at_start = models.values().map(|m| m.cost()).sum();
        MicroBatch {
            cost_at_start,
            models,
            scaling,
            rank,
            failed: None,
            busy_seconds: 0.0,
            inject_failure: None,
            boxes: None,
        }
    }

    /// Number of micro simulations held.
    pub fn len(&self) -> usize {
        self.models.len()
    }

    /// Whether the batch holds none.
    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }

    /// Particle-steps done so far by all micro simulations of the batch.
    pub fn cost(&self) -> u64 {
        self.models.values().map(|m| m.cost()).sum()
    }

    /// Particle-steps of this run (since the batch was built or restored).
    pub fn run_cost(&self) -> u64 {
        self.cost() - self.cost_at_start
    }

    /// The micro simulation of macro particle `id`.
    pub fn model(&self, id: u64) -> Option<&dyn MicroModel<D>> {
        self.models.get(&id).map(|m| &**m)
    }

    /// The complete state of every micro simulation held, by id (for checkpoints).
    pub fn states(&self) -> crate::state::MicroStates {
        self.models
            .iter()
            .map(|(id, m)| (*id, m.save().to_bytes()))
            .collect()
    }

    /// The first failure of this batch, if any.
    pub fn failure(&self) -> Option<&Error> {
        self.failed.as_ref()
    }

    /// Serve one interval of length `span` starting at macro time `time`: `requests[m]` came
    /// from macro rank m; the replies go back in the same order. A model that fails is logged
    /// here (rank, macro particle, time, cause) and answered with [`FAILED`].
    pub fn serve(
        &mut self,
        requests: Vec<Vec<f64>>,
        span: f64,
        time: f64,
    ) -> (Vec<Vec<f64>>, Outcome) {
        let outcome = Outcome::of(&requests);
        if outcome != Outcome::Go || self.failed.is_some() {
            let reply = match (&self.failed, outcome) {
                (Some(e), _) => failed_message(e.exit_code(), self.rank),
                (None, Outcome::Failed { code, rank }) => failed_message(code, rank),
                (None, Outcome::Stop) => vec![STOP],
                (None, _) => vec![CHECKPOINT],
            };
            return (vec![reply; requests.len()], outcome);
        }
        let start = Instant::now();
        let mut replies = Vec::with_capacity(requests.len());
        for req in &requests {
            let mut out = vec![GO, 0.0];
            for rec in req[1..].chunks_exact(1 + D * D) {
                let id = rec[0] as u64;
                let l = Matrix::<D>::from_column_slice(&rec[1..]);
                match self.advance(id, &l, span, time) {
                    Ok((pi, broken)) => {
                        out.push(id as f64);
                        out.extend(pi.iter());
                        out.push(broken);
                    }
                    Err(e) => {
                        // Printed once, when this rank ends; its kind (and exit code) kept.
                        self.failed = Some(e.context(&format!(
                            "micro simulation of macro particle {id} at t = {time:.6}"
                        )));
                        break;
                    }
                }
            }
            if self.failed.is_some() {
                break;
            }
            replies.push(out);
        }
        self.busy_seconds += start.elapsed().as_secs_f64();
        if let Some(e) = &self.failed {
            let reply = failed_message(e.exit_code(), self.rank);
            return (vec![reply; requests.len()], Outcome::Go);
        }
        let cost = self.run_cost() as f64;
        replies.iter_mut().for_each(|r| r[1] = cost);
        (replies, Outcome::Go)
    }

    fn advance(
        &mut self,
        id: u64,
        l: &Matrix<D>,
        span: f64,
        time: f64,
    ) -> Result<(Matrix<D>, f64)> {
        if let Some((bad, from)) = self.inject_failure {
            if id == bad && time >= from {
                return Err(Error::numerics(
                    "injected failure (coupling.fail_particle, a test hook)",
                ));
            }
        }
        let model = self.models.get_mut(&id).ok_or_else(|| {
            Error::Parallel(format!("no micro simulation of macro particle {id} here"))
        })?;
        let avg = model.advance(&self.scaling.micro_gradient(l), span)?;
        let pi = self.scaling.macro_stress(&avg.mean);
        if !pi.iter().all(|x| x.is_finite()) {
            return Err(Error::numerics(format!("non-finite stress {pi}")));
        }
        if let Some(boxes) = self.boxes.as_mut() {
            boxes.after_interval(id, &**model, time, span)?;
        }
        Ok((pi, model.broken_bond_fraction()))
    }
}
