//! The typed case: what a TOML case file turns into. Physics code receives these structs
//! (or objects built from them), never TOML.
//!
//! Every struct denies unknown fields. Defaults live here; validation lives in
//! `io::validate`; the key reference is generated in `io::reference`.
//!
//! The key reference (`io::reference::KEYS`, rendered by `lhmm-mpi --keys` into
//! `docs/case-reference.md`) repeats each field's doc comment, default and type; it is also
//! the schema the loader checks raw TOML against. Adding, renaming or re-documenting a field
//! here means updating `io/reference.rs` too: `tests/case_reference.rs` fails until both
//! agree (key set, defaults, doc text).

use serde::{Deserialize, Serialize};

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Which scene to run: `equilibrium` or `shear`.
    pub scene: SceneKind,
    /// Spatial dimension D: 2 or 3.
    #[serde(default = "default_dim")]
    pub dim: usize,
    /// Master seed of every random stream in the run (each replica derives its own stream).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The periodic box and its initial lattice.
    #[serde(rename = "box")]
    pub box_: BoxSpec,
    /// The SDPD medium.
    #[serde(default)]
    pub sdpd: SdpdSpec,
    /// Time stepping and run length.
    pub time: TimeSpec,
    /// Imposed velocity gradient (scene `shear`).
    #[serde(default)]
    pub flow: FlowSpec,
    /// What to write and how often.
    #[serde(default)]
    pub output: OutputSpec,
    /// Replicas and MPI distribution.
    #[serde(default)]
    pub run: RunSpec,
}

/// Scenes known to the program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// Periodic SDPD fluid at rest: checks equipartition, writes `thermo.csv`.
    Equilibrium,
    /// Periodic SDPD fluid in a deforming cell under an imposed velocity gradient: writes
    /// `stress.csv` (Irving–Kirkwood stress).
    Shear,
}

/// The periodic box, filled with a simple square (2D) or cubic (3D) lattice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lattice cells along each axis (D entries). Particle count N = product.
    pub cells: Vec<usize>,
    /// Lattice spacing [length]. Number density n = spacing^-D.
    #[serde(default = "one")]
    pub spacing: f64,
}

/// Smoothing kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Lucy (1977) quartic kernel, what the paper's authors use.
    Lucy,
    /// Wendland C2, robust against the pairing instability.
    WendlandC2,
}

/// The SDPD fluid (Español & Revenga 2003).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SdpdSpec {
    /// Kernel shape.
    #[serde(default = "default_kernel")]
    pub kernel: KernelKind,
    /// Kernel support radius h = cutoff [length].
    #[serde(default = "default_h")]
    pub h: f64,
    /// Particle mass m [mass].
    #[serde(default = "one")]
    pub mass: f64,
    /// Shear viscosity eta [mass length^(2-D) / time].
    #[serde(default = "one")]
    pub eta: f64,
    /// Bulk viscosity zeta [same units as eta].
    #[serde(default)]
    pub zeta: f64,
    /// Thermal energy kBT [energy]; 0 switches the thermal noise off.
    #[serde(default = "one")]
    pub kbt: f64,
    /// Artificial sound speed c of the Tait equation [length/time].
    #[serde(default = "default_c")]
    pub c: f64,
    /// Reference mass density rho0 [mass/length^D]; default: mass x lattice number density.
    #[serde(default)]
    pub rho0: Option<f64>,
    /// Background pressure p_b added to the Tait pressure [pressure].
    #[serde(default)]
    pub p_background: f64,
}

/// Time stepping. Exactly one of `steps` and `t_end`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Time step [time]. Absent: the code picks `dt_factor` x the smallest stability limit.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Safety factor on the automatic time step, in (0, 1].
    #[serde(default = "one")]
    pub dt_factor: f64,
    /// Accept a `dt` above a stability limit (at your own risk).
    #[serde(default)]
    pub allow_dt_above_limit: bool,
    /// Number of steps.
    #[serde(default)]
    pub steps: Option<u64>,
    /// Simulated end time [time] (steps = ceil(t_end/dt)).
    #[serde(default)]
    pub t_end: Option<f64>,
    /// Simulated time discarded before averages start [time].
    #[serde(default)]
    pub t_average_from: f64,
}

/// Imposed velocity gradient L (L_ab = d v_a / d x_b), piecewise constant in time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct FlowSpec {
    /// Convenience for simple shear: L_xy = shear_rate [1/time], flow along x, gradient along y.
    #[serde(default)]
    pub shear_rate: Option<f64>,
    /// A constant full D x D gradient, row by row [1/time].
    #[serde(default)]
    pub gradient: Option<Vec<Vec<f64>>>,
    /// A piecewise-constant gradient: each segment holds for `duration`; the last one holds
    /// until the end of the run.
    #[serde(default)]
    pub segments: Vec<FlowSegment>,
}

/// One piece of a piecewise-constant velocity gradient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSegment {
    /// How long this gradient holds [time].
    pub duration: f64,
    /// Full D x D gradient, row by row [1/time].
    pub gradient: Vec<Vec<f64>>,
}

/// Output cadence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Write a `thermo.csv` row every this many steps.
    #[serde(default = "default_every")]
    pub thermo_every: u64,
    /// Write a `stress.csv` row every this many steps (each row is the mean over the rows' span).
    #[serde(default = "default_every")]
    pub stress_every: u64,
    /// Log progress (with ETA) at most every this many wall-clock seconds.
    #[serde(default = "default_progress")]
    pub progress_seconds: f64,
}

/// Replicas and their distribution over MPI ranks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Independent replicas of the box (own random streams), spread over the ranks.
    #[serde(default = "default_replicas")]
    pub replicas: usize,
}

fn default_dim() -> usize {
    3
}
fn default_seed() -> u64 {
    12345
}
fn one() -> f64 {
    1.0
}
fn default_kernel() -> KernelKind {
    KernelKind::Lucy
}
fn default_h() -> f64 {
    3.0
}
fn default_c() -> f64 {
    10.0
}
fn default_every() -> u64 {
    10
}
fn default_progress() -> f64 {
    10.0
}
fn default_replicas() -> usize {
    1
}

impl Default for SdpdSpec {
    fn default() -> Self {
        SdpdSpec {
            kernel: default_kernel(),
            h: default_h(),
            mass: 1.0,
            eta: 1.0,
            zeta: 0.0,
            kbt: 1.0,
            c: default_c(),
            rho0: None,
            p_background: 0.0,
        }
    }
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            thermo_every: default_every(),
            stress_every: default_every(),
            progress_seconds: default_progress(),
        }
    }
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            replicas: default_replicas(),
        }
    }
}
