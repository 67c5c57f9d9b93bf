//! The seam between the scales: a micro model takes a velocity gradient L' and a time span,
//! advances its own persistent state, and returns the time-averaged polymeric stress
//! (deviatoric, tension positive, force component first: traction sigma.n) with its
//! standard error. Implementations live one per file beside this one and are registered in
//! [`crate::micro::registry::build`].

use crate::micro::cell::{Matrix, Vector};
use crate::Result;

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

/// The complete state of a model as plain named arrays, for checkpoints: restoring it and
/// continuing must give bit-identical results to not stopping.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ModelState {
    /// Model name (must match the model restoring it).
    pub model: String,
    /// Named f64 arrays.
    pub reals: Vec<(String, Vec<f64>)>,
    /// Named u64 arrays (counters, indices, RNG words).
    pub words: Vec<(String, Vec<u64>)>,
}

impl ModelState {
    /// Refuse a state saved by another model.
    pub fn expect_model(&self, name: &str) -> Result<()> {
        if self.model == name {
            Ok(())
        } else {
            Err(crate::Error::Io(format!(
                "cannot restore a `{}` state into model `{name}`",
                self.model
            )))
        }
    }

    /// Refuse the state if an array in `names` holds a value that is not finite (a saved
    /// state is checked before it is used).
    pub fn check_finite(&self, names: &[&str]) -> Result<()> {
        for name in names {
            let v = self.real(name)?;
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(crate::Error::Io(format!(
                    "model state `{}`: `{name}`[{k}] = {} is not finite",
                    self.model, v[k]
                )));
            }
        }
        Ok(())
    }

    /// The f64 array called `name`.
    pub fn real(&self, name: &str) -> Result<&[f64]> {
        self.reals
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| crate::Error::Io(format!("model state `{}` lacks `{name}`", self.model)))
    }
    /// The state as bytes (little-endian, f64 bits exact): `LMS1`, the model name, then
    /// each named array as name, length, values. For checkpoints.
    pub fn to_bytes(&self) -> Vec<u8> {
        fn text(b: &mut Vec<u8>, s: &str) {
            b.extend((s.len() as u64).to_le_bytes());
            b.extend(s.as_bytes());
        }
        let mut b = b"LMS1".to_vec();
        text(&mut b, &self.model);
        b.extend((self.reals.len() as u64).to_le_bytes());
        for (name, v) in &self.reals {
            text(&mut b, name);
            b.extend((v.len() as u64).to_le_bytes());
            v.iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        b.extend((self.words.len() as u64).to_le_bytes());
        for (name, v) in &self.words {
            text(&mut b, name);
            b.extend((v.len() as u64).to_le_bytes());
            v.iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        b
    }

    /// Decode [`Self::to_bytes`]; a truncated or garbled buffer is an error, never a panic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let mut c = Cursor { bytes, at: 0 };
        if c.take(4)? != b"LMS1" {
            return Err(Cursor::bad());
        }
        let mut st = ModelState {
            model: c.text()?,
            ..Default::default()
        };
        for _ in 0..c.count()? {
            let name = c.text()?;
            let v = c.words()?.into_iter().map(f64::from_bits).collect();
            st.reals.push((name, v));
        }
        for _ in 0..c.count()? {
            let name = c.text()?;
            st.words.push((name, c.words()?));
        }
        if c.at != bytes.len() {
            return Err(Cursor::bad());
        }
        Ok(st)
    }

    /// The u64 array called `name`.
    pub fn word(&self, name: &str) -> Result<&[u64]> {
        self.words
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| crate::Error::Io(format!("model state `{}` lacks `{name}`", self.model)))
    }
}

/// Reads [`ModelState::to_bytes`] back, refusing anything beyond the buffer.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn bad() -> crate::Error {
        crate::Error::Io("a saved micro state is truncated or garbled".into())
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(Self::bad)?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn word(&mut self) -> Result<u64> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(b.try_into().map_err(|_| Self::bad())?))
    }
    /// A length, which can never exceed the buffer (no huge allocation on garbage).
    fn count(&mut self) -> Result<usize> {
        let n = self.word()?;
        usize::try_from(n)
            .ok()
            .filter(|&n| n <= self.bytes.len())
            .ok_or_else(Self::bad)
    }
    fn text(&mut self) -> Result<String> {
        let n = self.count()?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| Self::bad())
    }
    fn words(&mut self) -> Result<Vec<u64>> {
        let n = self.count()?;
        (0..n).map(|_| self.word()).collect()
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
