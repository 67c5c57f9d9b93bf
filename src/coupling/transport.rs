//! The messages of one coupling interval, behind a trait so that the coupling logic never
//! touches MPI.
//!
//! Every interval each macro rank sends one buffer to every worker (the gradients of the
//! micro simulations that worker holds for this macro rank's particles; possibly empty),
//! every worker answers each macro rank with one buffer (the averaged stresses), so the
//! traffic is one message per macro-rank/worker pair and O(macro particles) in total. The
//! first f64 of every buffer is a status word ([`GO`], [`STOP`], [`FAILED`],
//! [`CHECKPOINT`]; a worker's reply may say [`SIGNALLED`] instead of [`GO`]).

/// Status: the interval goes ahead.
pub const GO: f64 = 0.0;
/// Status: the run ends normally after this message.
pub const STOP: f64 = 1.0;
/// Status: the sender failed (its own message is in the log); everyone stops.
pub const FAILED: f64 = 2.0;
/// Status: no interval; every rank writes its part of checkpoint `request[1]` (the macro
/// step) collectively, then the run goes on.
pub const CHECKPOINT: f64 = 3.0;
/// Reply status: the interval went ahead, and this worker was asked to stop (SIGTERM or
/// SIGUSR1): the macro ranks checkpoint and stop.
pub const SIGNALLED: f64 = 4.0;

/// The world as the coupling sees it: `macro_ranks` macro ranks (world ranks 0..M) and
/// `workers` workers (every world rank, so macro ranks hold micro simulations too).
pub trait CouplingTransport {
    /// This rank's world index.
    fn rank(&self) -> usize;
    /// Number of workers (world size).
    fn workers(&self) -> usize;
    /// Number of macro ranks (the first ranks of the world).
    fn macro_ranks(&self) -> usize;
    /// One interval. A macro rank passes `Some(outgoing)` with one buffer per worker and
    /// gets back one reply per worker; every rank (macro ranks included) serves: `serve`
    /// receives one request per macro rank and returns one reply per macro rank.
    fn interval(
        &self,
        outgoing: Option<Vec<Vec<f64>>>,
        serve: &mut dyn FnMut(Vec<Vec<f64>>) -> Vec<Vec<f64>>,
    ) -> Option<Vec<Vec<f64>>>;
}

/// A single rank: macro rank and the only worker.
#[derive(Debug, Clone, Copy, Default)]
pub struct Alone;

impl CouplingTransport for Alone {
    fn rank(&self) -> usize {
        0
    }
    fn workers(&self) -> usize {
        1
    }
    fn macro_ranks(&self) -> usize {
        1
    }
    fn interval(
        &self,
        outgoing: Option<Vec<Vec<f64>>>,
        serve: &mut dyn FnMut(Vec<Vec<f64>>) -> Vec<Vec<f64>>,
    ) -> Option<Vec<Vec<f64>>> {
        let requests = outgoing.expect("the single rank is a macro rank");
        Some(serve(requests))
    }
}
