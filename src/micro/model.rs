//! The seam between the scales: a micro model takes a velocity gradient L' and a time span,
//! advances its own persistent state, and returns the time-averaged polymeric stress
//! (deviatoric, tension positive, force component first: traction sigma.n) with its
//! standard error. Implementations live one per file beside this one and are registered in
//! `crate::scene::registry::build`.

use crate::geometry::{Matrix, Vector};
use crate::Result;

pub use crate::state::ModelState;

/// Averaged polymeric stress over one span.
#[derive(Debug, Clone, PartialEq)]
pub struct StressAverage<const D: usize> {
    /// Time average of the deviatoric polymeric stress over the span [stress].
    pub mean: Matrix<D>,
    /// Standard error of each component of `mean` (batch means over the span's samples;
    /// zero for deterministic models).
    pub stderr: Matrix<D>,
    /// Number of samples averaged.
    pub samples: usize,
    /// Named contributions to `mean` (e.g. kinetic, pair, bond) for diagnostics; they sum to
    /// `mean`. Empty when the model has a single contribution.
    pub parts: Vec<(&'static str, Matrix<D>)>,
}

impl<const D: usize> StressAverage<D> {
    /// The average of a deterministic (closed-form) model: no spread, one sample, no parts.
    pub fn exact(mean: Matrix<D>) -> Self {
        StressAverage {
            mean,
            stderr: Matrix::<D>::zeros(),
            samples: 1,
            parts: Vec::new(),
        }
    }
}

/// A micro box as particles and bonds, for output (see [`MicroModel::snapshot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSnapshot<const D: usize> {
    /// Micro time of the state [time].
    pub time: f64,
    /// The cell: lattice vectors as columns [length].
    pub cell: Matrix<D>,
    /// Particle positions, wrapped into the cell [length].
    pub positions: Vec<Vector<D>>,
    /// Peculiar velocities (relative to the imposed flow) [length/time].
    pub velocity: Vec<Vector<D>>,
    /// Kind of each particle as a number (network: 1 gel, 0 sol).
    pub kind: Vec<f64>,
    /// Bonds as pairs of particle indices.
    pub bonds: Vec<[u32; 2]>,
}

/// Where an adaptive model stands (see [`crate::micro::adaptive`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchStatus {
    /// Accumulated equivalent micro strain int sqrt(2 D':D') dt.
    pub strain: f64,
    /// Micro time at which the full micro simulation was created (None: not created).
    pub switched_at: Option<f64>,
}

/// A persistent micro simulation (or closed-form surrogate) attached to one macro particle.
pub trait MicroModel<const D: usize>: Send {
    /// Registered name (`none`, `oldroyd_b`, `maxwell`, `dumbbell`, `network`, `adaptive`).
    fn name(&self) -> &'static str;

    /// Advance by `span` [micro time] under the velocity gradient `grad` (L_ab = dv_a/dx_b,
    /// traceless, micro units, constant over the span) and return the averaged stress.
    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>>;

    /// Micro time simulated so far.
    fn time(&self) -> f64;

    /// Work done so far in particle-steps (dumbbell-steps for ensembles, 0 for closed forms).
    fn cost(&self) -> u64;

    /// The model's internal time step (infinite for closed forms).
    fn dt(&self) -> f64;

    /// Fraction of the model's bonds broken so far (0 for models without bonds).
    fn broken_bond_fraction(&self) -> f64 {
        0.0
    }

    /// Wall time per phase of the model's particle dynamics (None for models without
    /// particles).
    fn timings(&self) -> Option<crate::sdpd::system::Timings> {
        None
    }

    /// The box as particles and bonds, for output (`output.micro_boxes`); `None` for models
    /// without particles.
    fn snapshot(&self) -> Option<BoxSnapshot<D>> {
        None
    }

    /// The switch state of an adaptive model (None for the others).
    fn switch(&self) -> Option<SwitchStatus> {
        None
    }

    /// Give the model its own random stream keyed by (`seed`, `id`), e.g. after it was cloned
    /// from a shared template (no-op for deterministic models).
    fn reseed(&mut self, _seed: u64, _id: u64) {}
    /// Save the complete state.
    fn save(&self) -> ModelState;

    /// Restore a state saved by the same model and parameters.
    fn restore(&mut self, state: &ModelState) -> Result<()>;
}
