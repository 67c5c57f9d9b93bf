//! `none`: no polymer stress. For Newtonian validation and the cheap parts of a scene; it
//! only keeps the micro time so that schedules and checkpoints treat it like any model.

use crate::geometry::Matrix;
use crate::micro::model::{MicroModel, ModelState, StressAverage};
use crate::{Error, Result};

/// A micro model with zero polymeric stress.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NoPolymer<const D: usize> {
    time: f64,
}

impl<const D: usize> NoPolymer<D> {
    /// A model at time zero.
    pub fn new() -> Self {
        NoPolymer { time: 0.0 }
    }
}

impl<const D: usize> MicroModel<D> for NoPolymer<D> {
    fn name(&self) -> &'static str {
        "none"
    }

    fn advance(&mut self, grad: &Matrix<D>, span: f64) -> Result<StressAverage<D>> {
        if !(span.is_finite() && span >= 0.0) {
            return Err(Error::numerics(format!(
                "model `none`: span must be finite and non-negative, got {span}"
            )));
        }
        if grad.iter().any(|g| !g.is_finite()) {
            return Err(Error::numerics(format!(
                "model `none`: non-finite velocity gradient {grad}"
            )));
        }
        self.time += span;
        Ok(StressAverage::exact(Matrix::<D>::zeros()))
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn cost(&self) -> u64 {
        0
    }

    fn dt(&self) -> f64 {
        f64::INFINITY
    }

    fn save(&self) -> ModelState {
        ModelState {
            model: "none".into(),
            reals: vec![("time".into(), vec![self.time])],
            words: Vec::new(),
        }
    }

    fn restore(&mut self, state: &ModelState) -> Result<()> {
        state.expect_model("none")?;
        let t = state.real("time")?;
        if t.len() != 1 {
            return Err(Error::Io(format!(
                "model state `none`: `time` has {} values, expected 1",
                t.len()
            )));
        }
        state.check_finite(&["time"])?;
        self.time = t[0];
        Ok(())
    }
}
