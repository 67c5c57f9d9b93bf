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

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

pub use crate::sdpd::kernel::KernelKind;

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Which scene to run: `equilibrium`, `shear`, `saos`, `form`, `channel`, `tensile` or
    /// `calibrate`.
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
    #[serde(default)]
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
    /// The micro model driven by `shear` and `saos` and formed by `form` (absent: the plain
    /// SDPD box itself).
    #[serde(default)]
    pub micro: Option<MicroSpec>,
    /// Oscillatory shear (scenes `saos` and `calibrate`).
    #[serde(default)]
    pub saos: Option<SaosSpec>,
    /// Calibration of the network's K_s and c_d against a measured G', G'' (scene
    /// `calibrate`; the SAOS settings come from [saos], the network from [micro.network]).
    #[serde(default)]
    pub calibrate: Option<CalibrateSpec>,
    /// Start-up channel flow between walls (scene `channel`).
    #[serde(default)]
    pub channel: Option<ChannelSpec>,
    /// Coupling of the macroscale to its micro simulations (macroscale scenes with a
    /// [micro] model other than `none`).
    #[serde(default)]
    pub coupling: Option<CouplingSpec>,
    /// The macroscale medium of scenes `channel` and `tensile` when it differs from [sdpd]
    /// (which then describes the micro SDPD box).
    #[serde(rename = "macro", default)]
    pub macro_: Option<MacroSpec>,
    /// Tensile test of a film between two walls (scene `tensile`).
    #[serde(default)]
    pub tensile: Option<TensileSpec>,
    /// When checkpoints are written and how many are kept (scene `tensile`; parallel HDF5
    /// files in `<out>/checkpoints/`, continued with `--restart FILE|latest`). A SIGTERM or
    /// SIGUSR1 always writes a last checkpoint and stops with exit code 5.
    #[serde(default)]
    pub checkpoint: CheckpointSpec,
    /// Physical units of the model units (absent: outputs in model units only): with them
    /// `tensile.csv`, `saos.csv`, `stress.csv` and `summary.json` also carry SI columns
    /// (`stress_pa`, `omega_rad_s`, `time_s`, ...), added after the model ones.
    #[serde(default)]
    pub units: Option<UnitsSpec>,
}

/// What one model unit is in SI units; each key is optional, and a physical column is
/// written only when the units it needs are given.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsSpec {
    /// One model length unit in metres [m per model length].
    #[serde(default)]
    pub length: Option<f64>,
    /// One model time unit in seconds [s per model time]; angular frequencies convert as
    /// omega [rad/s] = omega_model / time.
    #[serde(default)]
    pub time: Option<f64>,
    /// One model stress unit in pascals [Pa per model stress] (a coupled film: the micro
    /// unit over coupling.alpha; see README "Physical units").
    #[serde(default)]
    pub stress: Option<f64>,
}

impl Case {
    /// The micro network and medium that eta'_p depends on, as one line (None without a
    /// network model): what `coupling.eta_p_micro_for` records.
    pub fn network_fingerprint(&self) -> Option<String> {
        let n = self.micro.as_ref()?.network.as_ref()?;
        Some(format!(
            "k_s = {}, c_d = {}, phi_gel = {}, r_c = {}, r0 = {}, capture = {}, sdpd.eta = {}, \
             sdpd.kbt = {}, box.cells = {:?}",
            n.k_s,
            n.c_d,
            n.phi_gel,
            n.r_c,
            n.r0,
            n.capture.map_or("default".into(), |x| x.to_string()),
            self.sdpd.eta,
            self.sdpd.kbt,
            self.box_.cells
        ))
    }

    /// The typed unit conversions of `[units]` (every one `None` without the table).
    pub fn units(&self) -> crate::units::Units {
        self.units
            .map_or_else(crate::units::Units::default, |u| crate::units::Units {
                length: u.length,
                time: u.time,
                stress: u.stress,
            })
    }

    /// Whether the scene has a macroscale whose particles carry micro simulations: scene
    /// `channel` with a [micro] model other than `none`, or with model `none` and a
    /// [coupling] table (the coupling path with zero polymer stress, a check of the path).
    pub fn is_coupled(&self) -> bool {
        matches!(self.scene, SceneKind::Channel | SceneKind::Tensile)
            && self
                .micro
                .as_ref()
                .is_some_and(|m| m.model != ModelKind::None || self.coupling.is_some())
    }

    /// The zero-shear polymer viscosity eta'_p and relaxation time lambda of the micro
    /// model, where they are its parameters (`oldroyd_b`, `dumbbell`).
    pub fn micro_parameters(&self) -> Option<(f64, f64)> {
        let micro = self.micro.as_ref()?;
        match micro.model {
            ModelKind::OldroydB => micro.oldroyd_b.as_ref().map(|o| (o.eta_p, o.lambda)),
            ModelKind::Dumbbell => micro.dumbbell.as_ref().map(|d| (d.eta_p, d.lambda)),
            ModelKind::None | ModelKind::Network | ModelKind::Maxwell => None,
        }
    }

    /// The macro polymer viscosity eta_p = alpha eta'_p of a coupled case, when the micro
    /// model's eta'_p is known (given as coupling.eta_p_micro, or a closed-form parameter).
    pub fn macro_polymer_viscosity(&self) -> Option<f64> {
        let micro = self.micro.as_ref()?;
        let known = match micro.model {
            ModelKind::None => Some(0.0),
            _ => self.micro_parameters().map(|(eta_p, _)| eta_p),
        };
        let eta_p = self.coupling.as_ref()?.eta_p_micro.or(known)?;
        Some(self.coupling_scaling().ok()?.alpha * eta_p)
    }

    /// alpha and tau_m of a coupled case: alpha as given, or from beta as
    /// alpha = beta eta/((1 - beta) eta'_p) with eta'_p given or known from the model.
    pub fn coupling_scaling(&self) -> Result<crate::coupling::Scaling> {
        let c = self
            .coupling
            .as_ref()
            .ok_or_else(|| Error::case("coupling", "this scene needs a [coupling] table"))?;
        let alpha = match (c.alpha, c.beta) {
            (Some(a), _) => a,
            (None, Some(beta)) => {
                let known = self.micro_parameters().map(|(eta_p, _)| eta_p);
                let eta_p = c.eta_p_micro.or(known).ok_or_else(|| {
                    Error::case(
                        "coupling.eta_p_micro",
                        "coupling.beta needs the micro model's zero-shear polymer viscosity: \
                         measure it with the micro `shear` scene and give \
                         coupling.eta_p_micro (or give coupling.alpha)",
                    )
                })?;
                beta * self.macro_medium().eta / ((1.0 - beta) * eta_p)
            }
            (None, None) => {
                return Err(Error::case(
                    "coupling.alpha",
                    "give exactly one of coupling.alpha and coupling.beta",
                ))
            }
        };
        Ok(crate::coupling::Scaling {
            alpha,
            tau_m: c
                .tau_m
                .unwrap_or(match (c.gamma_dot_max, c.micro_gamma_dot_max) {
                    (Some(a), Some(b)) => a / b,
                    _ => 1.0,
                }),
        })
    }
}

/// Checkpoints of a macroscale run (parallel HDF5 in `<out>/checkpoints/`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointSpec {
    /// Simulated time between checkpoints (absent: none by simulated time); written at the
    /// first step end past each multiple, so it never changes the steps.
    #[serde(default)]
    pub every: Option<f64>,
    /// Wall-clock seconds between checkpoints (rank 0's clock decides for all).
    #[serde(default = "default_every_wall")]
    pub every_wall: Option<f64>,
    /// Complete checkpoints kept (the newest); a crash never removes the last good one.
    #[serde(default = "default_keep")]
    pub keep: usize,
    /// Write a checkpoint when the run ends, so that it can be extended (raise
    /// tensile.final_strain and pass --restart latest).
    #[serde(default = "default_true")]
    pub at_end: bool,
}

impl Default for CheckpointSpec {
    fn default() -> Self {
        CheckpointSpec {
            every: None,
            every_wall: default_every_wall(),
            keep: default_keep(),
            at_end: true,
        }
    }
}

fn default_every_wall() -> Option<f64> {
    Some(1800.0)
}

fn default_keep() -> usize {
    2
}

fn default_true() -> bool {
    true
}

/// The macroscale medium: each key left out takes the value of [sdpd].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MacroSpec {
    /// Kernel of the macroscale (absent: sdpd.kernel).
    #[serde(default)]
    pub kernel: Option<KernelKind>,
    /// Macroscale (solvent) shear viscosity eta [viscosity] (absent: sdpd.eta).
    #[serde(default)]
    pub eta: Option<f64>,
    /// Macroscale bulk viscosity zeta [viscosity] (absent: sdpd.zeta).
    #[serde(default)]
    pub zeta: Option<f64>,
    /// Macroscale artificial sound speed c [length/time] (absent: sdpd.c).
    #[serde(default)]
    pub c: Option<f64>,
    /// Macroscale reference mass density rho0 (absent: sdpd.rho0, else 1).
    #[serde(default)]
    pub rho0: Option<f64>,
    /// Macroscale background pressure of the Tait equation (absent: sdpd.p_background).
    #[serde(default)]
    pub p_background: Option<f64>,
}

/// The medium of the macroscale, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Medium {
    /// Kernel kind.
    pub kernel: KernelKind,
    /// Shear viscosity [viscosity].
    pub eta: f64,
    /// Bulk viscosity [viscosity].
    pub zeta: f64,
    /// Sound speed [length/time].
    pub c: f64,
    /// Reference mass density.
    pub rho0: f64,
    /// Background pressure [pressure].
    pub p_background: f64,
}

impl Case {
    /// The macroscale medium: [macro] over [sdpd] key by key.
    pub fn macro_medium(&self) -> Medium {
        let sd = &self.sdpd;
        let m = self.macro_.as_ref();
        Medium {
            kernel: m.and_then(|m| m.kernel).unwrap_or(sd.kernel),
            eta: m.and_then(|m| m.eta).unwrap_or(sd.eta),
            zeta: m.and_then(|m| m.zeta).unwrap_or(sd.zeta),
            c: m.and_then(|m| m.c).unwrap_or(sd.c),
            rho0: m.and_then(|m| m.rho0).or(sd.rho0).unwrap_or(1.0),
            p_background: m.and_then(|m| m.p_background).unwrap_or(sd.p_background),
        }
    }
}

/// The LHMM coupling: every coupling interval each macro particle's micro simulation is
/// driven by L' = dev(grad v)/tau_m and returns <pi'_p>; the macro polymer stress is
/// pi_p = alpha tau_m <pi'_p>.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    /// Coupling interval: the macro gradient is held and each micro simulation advances
    /// this long [time].
    pub t_coupling: f64,
    /// Stress scale alpha of pi_p = alpha tau_m <pi'_p> (give alpha or beta).
    #[serde(default)]
    pub alpha: Option<f64>,
    /// Polymer viscosity ratio beta = eta_p/(eta + eta_p), eta = sdpd.eta; then
    /// alpha = beta eta/((1 - beta) eta'_p).
    #[serde(default)]
    pub beta: Option<f64>,
    /// Zero-shear polymer viscosity eta'_p of the micro model (measured by the micro
    /// `shear` scene); needed with beta for model `network`, known for the others.
    #[serde(default)]
    pub eta_p_micro: Option<f64>,
    /// The network eta_p_micro was measured for, as `Case::network_fingerprint` writes it
    /// (scene `calibrate` records it); `--check` says when the case's network is another.
    #[serde(default)]
    pub eta_p_micro_for: Option<String>,
    /// Rate scale tau_m = gamma_dot_max/gamma_dot'_max: micro gradients are macro ones
    /// divided by tau_m (absent: from the two rates below, else 1).
    #[serde(default)]
    pub tau_m: Option<f64>,
    /// Largest macro rate of the scene gamma_dot_max [1/time]; with micro_gamma_dot_max it
    /// gives tau_m.
    #[serde(default)]
    pub gamma_dot_max: Option<f64>,
    /// Largest rate gamma_dot'_max at which the micro model is to be driven [1/micro time];
    /// with gamma_dot_max it gives tau_m.
    #[serde(default)]
    pub micro_gamma_dot_max: Option<f64>,
    /// Independent network realizations assigned at random to the macro particles.
    #[serde(default = "default_realizations")]
    pub realizations: usize,
    /// Time constant tau_f of the exponential filter on the coupled polymer stress [time] (0: off):
    /// each interval the stress moves by w = 1 - exp(-t_coupling/tau_f) towards the new micro
    /// average, which cuts the variance of independent noise by w/(2 - w) and makes the stress lag
    /// a ramp by about tau_f - t_coupling/2.
    #[serde(default)]
    pub filter_time: f64,
    /// For testing the failure path: the micro simulation of this macro particle fails.
    #[serde(default)]
    pub fail_particle: Option<u64>,
    /// For testing: the time from which `fail_particle` fails [time].
    #[serde(default)]
    pub fail_time: f64,
    /// Adaptive mode: every particle starts on the [micro.maxwell] surrogate and creates
    /// its micro.model simulation only when its accumulated strain or its strain rate
    /// exceeds a threshold.
    #[serde(default)]
    pub adaptive: Option<AdaptiveSpec>,
}

/// When a macro particle switches from the surrogate to its micro simulation (one-way).
/// Strain and rate are those of dev(grad v) at the macroscale: the equivalent rate
/// sqrt(2 D:D), D = sym(dev grad v), and its time integral.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// Accumulated equivalent strain (macro units) beyond which a particle switches; absent:
    /// no strain threshold.
    #[serde(default)]
    pub strain: Option<f64>,
    /// Equivalent strain rate (macro units) beyond which a particle switches [1/time];
    /// absent: no rate threshold.
    #[serde(default)]
    pub rate: Option<f64>,
}

/// How the tensile film starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// At rest: the walls start impulsively.
    Rest,
    /// In the homogeneous extension the walls impose.
    Extension,
}

/// SAOS calibration of the network model: a sweep over K_s and c_d at the case's phi_gel,
/// a power law G' = C K_s^a c_d^b at the top frequency, and the (K_s, c_d) whose curves
/// match a measured G'(omega), G''(omega) best.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrateSpec {
    /// CSV file of the measured moduli with columns omega,g_storage,g_loss (any units, see
    /// g_scale and omega_scale); a relative path is taken from the case file's directory.
    pub measured: String,
    /// Bond strengths K_s of the sweep [energy] (they replace micro.network.k_s).
    pub k_s: Vec<f64>,
    /// Crosslinking degrees c_d of the sweep (they replace micro.network.c_d).
    pub c_d: Vec<usize>,
    /// Gel volume fractions phi_gel of the sweep, e.g. within the measured gel content's
    /// uncertainty (absent: micro.network.phi_gel alone).
    #[serde(default)]
    pub phi_gel: Option<Vec<f64>>,
    /// Viscosities of the micro SDPD medium of the sweep [micro viscosity] (they replace
    /// sdpd.eta; absent: sdpd.eta alone). The medium changes the shape of G''/G', not only
    /// its time scale (docs/loss-tangent.md).
    #[serde(default)]
    pub eta: Option<Vec<f64>>,
    /// Model stress per measured stress unit: G_model = g_scale x G_measured (absent:
    /// fitted).
    #[serde(default)]
    pub g_scale: Option<f64>,
    /// Model frequency per measured frequency unit: omega_model = omega_scale x
    /// omega_measured (absent: fitted).
    #[serde(default)]
    pub omega_scale: Option<f64>,
    /// A `calibration-realizations.csv` of an earlier calibration with the same sweep,
    /// frequencies and realizations: its results are fitted instead of simulating the sweep
    /// again (e.g. against another measured curve); a relative path is taken from the case
    /// file's directory.
    #[serde(default)]
    pub sweep_from: Option<String>,
    /// A tensile case written as `calibrated-tensile.toml` with the chosen micro.network
    /// k_s, c_d and phi_gel; a relative path is taken from the case file's directory.
    #[serde(default)]
    pub tensile_case: Option<String>,
}

/// Tensile-instability remedies of the macroscale SPH.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RemedyKind {
    /// No remedy.
    None,
    /// Monaghan's artificial stress (epsilon, exponent).
    ArtificialStress,
    /// Particle shifting, tangential at the free surface (shift_coefficient).
    Shifting,
}

/// Tensile test: a film of width d0 and gauge length L0 clamped between two walls, the top
/// wall pulled along +y at constant speed, free surfaces on the sides; the medium is [sdpd]
/// (eta, zeta, c, rho0, p_background, kernel) without thermal noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TensileSpec {
    /// Initial film width d0 [length]; or with a unit, "5 mm" (m, cm, mm, um; needs
    /// units.length).
    #[serde(default = "one")]
    pub width: f64,
    /// Gauge length L0 between the wall surfaces [length]; or with a unit, "5 mm" (needs
    /// units.length).
    #[serde(default = "default_gauge")]
    pub length: f64,
    /// Fluid particles across the width (spacing dx = width / nx).
    #[serde(default = "default_tensile_nx")]
    pub nx: usize,
    /// Kernel support radius in particle spacings (h = h_factor dx).
    #[serde(default = "default_h_factor")]
    pub h_factor: f64,
    /// Pull speed V of the top wall along +y [length/time]; or with a unit, "0.01 mm/s"
    /// (length/s, /min, /h; needs units.length and units.time), or as the strain rate V/L0,
    /// "0.002 1/s" (needs units.time).
    pub pull_speed: f64,
    /// How the fluid starts: `rest` (the walls start impulsively) or `extension` (in the
    /// homogeneous extension V/L0 at constant volume, no start-up transient).
    #[serde(default = "default_start")]
    pub start: StartKind,
    /// Constant polymer viscosity eta_p, polymer stress eta_p (L + L^T) from the corrected
    /// velocity gradient [viscosity]; 0: no polymer stress.
    #[serde(default)]
    pub eta_p: f64,
    /// Lattice layers per wall; 0: one kernel radius (ceil(h / dy)).
    #[serde(default)]
    pub wall_layers: usize,
    /// Tensile-instability remedy: `none`, `artificial_stress` or `shifting`.
    #[serde(default = "default_remedy")]
    pub remedy: RemedyKind,
    /// Artificial-stress strength epsilon (remedy `artificial_stress`).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    /// Artificial-stress exponent n of (W(r)/W(dx))^n (remedy `artificial_stress`).
    #[serde(default = "default_exponent")]
    pub exponent: usize,
    /// Particle-shifting coefficient A (remedy `shifting`).
    #[serde(default = "default_shift")]
    pub shift_coefficient: f64,
    /// Strain at which the run ends.
    #[serde(default = "default_final_strain")]
    pub final_strain: f64,
    /// Strain between rows of `tensile.csv`.
    #[serde(default = "default_sample_strain")]
    pub sample_strain: f64,
    /// Strains at which field snapshots (see `output.fields`) are written, increasing (those
    /// beyond final_strain are taken when a restart extends the run).
    #[serde(default)]
    pub snapshot_strains: Vec<f64>,
    /// Clumping guard: smallest allowed pair distance in particle spacings.
    #[serde(default = "default_min_distance")]
    pub min_distance: f64,
    /// Clumping guard: smallest allowed fluid density over the initial density.
    #[serde(default = "default_density_min")]
    pub density_min: f64,
    /// Clumping guard: largest allowed fluid density over the initial density.
    #[serde(default = "default_density_max")]
    pub density_max: f64,
    /// A measured tensile curve to compare with (CSV `strain,stress_pa` in Pa, which needs
    /// units.stress, or `strain,stress` in model units): `summary.json` gets
    /// `final.measured_comparison`; a relative path is taken from the case file's directory.
    #[serde(default)]
    pub measured: Option<String>,
}

/// Start-up channel flow: walls at y = 0 and y = H, periodic along x; the medium is [sdpd]
/// (eta, zeta, c, rho0, kernel) without thermal noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    /// Gap H between the wall surfaces [length].
    #[serde(default = "one")]
    pub height: f64,
    /// Fluid particle layers across the gap.
    #[serde(default = "default_layers")]
    pub ny: usize,
    /// Speed of the top wall along x from t = 0 (start-up Couette) [length/time].
    #[serde(default)]
    pub wall_speed: f64,
    /// Body acceleration along x from t = 0 (start-up Poiseuille) [length/time^2].
    #[serde(default)]
    pub body_force: f64,
    /// Times at which `profile.csv` gets a velocity profile, increasing [time].
    pub times: Vec<f64>,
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
    /// Small-amplitude oscillatory shear of the micro model over a list of frequencies:
    /// writes `saos.csv` (omega, G', G'').
    Saos,
    /// Form and save network realizations (one per replica): writes `network-rK.json`.
    Form,
    /// Start-up Couette/Poiseuille flow of the macroscale SDPD between two walls: writes
    /// `profile.csv` (time, y, vx) against the analytic series.
    Channel,
    /// Tensile test of a film pulled between two walls: writes `tensile.csv` (time, strain,
    /// stress, width_ratio, broken_bond_fraction) and field snapshots.
    Tensile,
    /// SAOS sweep of the network over K_s and c_d, fitted to a measured G', G'': writes
    /// `calibration.csv` and `calibration.json`.
    Calibrate,
}

/// Micro models selectable by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// No polymer stress.
    None,
    /// Upper-convected Maxwell / Oldroyd-B constitutive equation.
    OldroydB,
    /// Brownian dumbbells (Hookean, FENE-P or FENE).
    Dumbbell,
    /// The paper's gel/sol SDPD network with breakable Morse bonds.
    Network,
    /// Multi-mode upper-convected Maxwell model (linear viscoelastic surrogate).
    Maxwell,
}

/// Which micro model, and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MicroSpec {
    /// Model name: `none`, `oldroyd_b`, `dumbbell`, `network` or `maxwell`.
    pub model: ModelKind,
    /// Oldroyd-B parameters (model `oldroyd_b`).
    #[serde(default)]
    pub oldroyd_b: Option<OldroydBSpec>,
    /// Dumbbell parameters (model `dumbbell`).
    #[serde(default)]
    pub dumbbell: Option<DumbbellSpec>,
    /// Network parameters (model `network`; the SDPD medium is [box] and [sdpd]).
    #[serde(default)]
    pub network: Option<NetworkSpec>,
    /// Multi-mode Maxwell parameters (model `maxwell`, and the surrogate of
    /// coupling.adaptive).
    #[serde(default)]
    pub maxwell: Option<MaxwellSpec>,
    /// Micro models by region of the film (scene `tensile`): the first region holding a
    /// particle's initial position gives its model; particles outside every region run
    /// micro.model.
    #[serde(default)]
    pub regions: Vec<RegionSpec>,
}

/// A box of the tensile film in its initial coordinates (origin at the film's bottom-left
/// corner: x across in [0, tensile.width], y along the pull in [0, tensile.length], the
/// bottom wall's surface at y = 0); a particle belongs to it when its initial position does
/// (bounds inclusive) and keeps its model as it moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Model of the region's particles: `none`, `maxwell` (needs [micro.maxwell]),
    /// `oldroyd_b` (needs [micro.oldroyd_b]) or `full` (micro.model, adaptive with
    /// coupling.adaptive).
    pub model: RegionModel,
    /// Lower bound of the initial y [length].
    pub y_min: f64,
    /// Upper bound of the initial y [length].
    pub y_max: f64,
    /// Lower bound of the initial x [length]; absent: no bound.
    #[serde(default)]
    pub x_min: Option<f64>,
    /// Upper bound of the initial x [length]; absent: no bound.
    #[serde(default)]
    pub x_max: Option<f64>,
}

/// Models a region can assign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegionModel {
    /// No polymer stress.
    None,
    /// The [micro.maxwell] surrogate.
    Maxwell,
    /// The [micro.oldroyd_b] model.
    OldroydB,
    /// The case's micro.model (and adaptive rule).
    Full,
}

impl RegionModel {
    /// The cheap closed-form model this names (None for `full`).
    pub fn cheap(self) -> Option<ModelKind> {
        match self {
            RegionModel::None => Some(ModelKind::None),
            RegionModel::Maxwell => Some(ModelKind::Maxwell),
            RegionModel::OldroydB => Some(ModelKind::OldroydB),
            RegionModel::Full => None,
        }
    }

    /// The name a case gives it.
    pub fn name(self) -> &'static str {
        match self {
            RegionModel::None => "none",
            RegionModel::Maxwell => "maxwell",
            RegionModel::OldroydB => "oldroyd_b",
            RegionModel::Full => "full",
        }
    }
}

impl RegionSpec {
    /// Whether the initial position (`x`, `y`) [length] lies in the region.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let lo = self.x_min.unwrap_or(f64::NEG_INFINITY);
        let hi = self.x_max.unwrap_or(f64::INFINITY);
        (self.y_min..=self.y_max).contains(&y) && (lo..=hi).contains(&x)
    }
}

/// Multi-mode upper-convected Maxwell model: fitted to a SAOS curve (`saos`) or given mode
/// by mode (`g`, `lambda`, `eta_s`), in micro units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaxwellSpec {
    /// SAOS curve the modes are fitted to, e.g. the `saos.csv` of the full model's SAOS
    /// case (columns omega,g_storage,g_loss, micro units); a relative path is taken from
    /// the case file's directory.
    #[serde(default)]
    pub saos: Option<String>,
    /// Moduli G_k of given modes [stress] (instead of saos; with lambda).
    #[serde(default)]
    pub g: Vec<f64>,
    /// Relaxation times lambda_k of given modes [time].
    #[serde(default)]
    pub lambda: Vec<f64>,
    /// Newtonian viscosity eta_s besides the given modes [viscosity].
    #[serde(default)]
    pub eta_s: f64,
}

/// Oldroyd-B / upper-convected Maxwell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OldroydBSpec {
    /// Polymer viscosity eta_p [viscosity].
    pub eta_p: f64,
    /// Relaxation time lambda [time].
    pub lambda: f64,
}

/// Dumbbell spring laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpringKind {
    /// Linear spring F = H Q.
    Hookean,
    /// Peterlin closure of FENE: F = H Q / (1 - <Q^2>/Q0^2).
    FeneP,
    /// Finitely extensible: F = H Q / (1 - Q^2/Q0^2).
    Fene,
}

/// An ensemble of Brownian dumbbells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DumbbellSpec {
    /// Dumbbells in the ensemble.
    #[serde(default = "default_dumbbells")]
    pub count: usize,
    /// Polymer viscosity eta_p = n kBT lambda [viscosity].
    pub eta_p: f64,
    /// Relaxation time lambda = zeta/(4H) [time].
    pub lambda: f64,
    /// Thermal energy kBT [energy].
    #[serde(default = "one")]
    pub kbt: f64,
    /// Spring law.
    #[serde(default = "default_spring")]
    pub spring: SpringKind,
    /// FENE extensibility b = H Q0^2 / kBT (FENE and FENE-P only).
    #[serde(default = "default_fene_b")]
    pub b: f64,
    /// Time step [time]; absent: lambda/100.
    #[serde(default)]
    pub dt: Option<f64>,
}

/// The gel/sol network (Zohravi et al. formation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// Gel fraction phi_gel = N_G / N, in [0, 1].
    pub phi_gel: f64,
    /// Crosslinking degree c_d: most bonds per gel particle.
    pub c_d: usize,
    /// Morse bond strength K_s [energy].
    pub k_s: f64,
    /// Morse equilibrium length r0 [length].
    #[serde(default = "one")]
    pub r0: f64,
    /// Bond-breaking distance r_c in units of r0 (> 1).
    pub r_c: f64,
    /// Capture distance for bonding during formation [length]; absent: r0.
    #[serde(default)]
    pub capture: Option<f64>,
    /// Formation stops at this mean number of bonds per gel particle; absent: c_d.
    #[serde(default)]
    pub target_bonds_per_gel: Option<f64>,
    /// Fluid equilibration before bonding starts [time].
    #[serde(default = "default_equilibration")]
    pub equilibration_time: f64,
    /// Longest formation time [time].
    #[serde(default = "default_formation")]
    pub formation_time: f64,
    /// Load a saved realization instead of forming one; `{r}` is replaced by the replica
    /// index (e.g. `runs/form/network-r{r}.json`).
    #[serde(default)]
    pub load: Option<String>,
}

/// Small-amplitude oscillatory shear gamma(t) = gamma0 sin(omega t).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaosSpec {
    /// Strain amplitude gamma0.
    #[serde(default = "default_gamma0")]
    pub gamma0: f64,
    /// Angular frequencies [1/time]; alternatively omega_min, omega_max, n_omega.
    #[serde(default)]
    pub omegas: Option<Vec<f64>>,
    /// Lowest frequency of a log range [1/time].
    #[serde(default)]
    pub omega_min: Option<f64>,
    /// Highest frequency of a log range [1/time].
    #[serde(default)]
    pub omega_max: Option<f64>,
    /// Frequencies in the log range.
    #[serde(default)]
    pub n_omega: Option<usize>,
    /// Measured cycles per frequency.
    #[serde(default = "default_cycles")]
    pub cycles: usize,
    /// Cycles discarded as transient before measuring.
    #[serde(default = "default_transient")]
    pub transient_cycles: usize,
    /// Spans (stress samples) per cycle.
    #[serde(default = "default_spans")]
    pub spans_per_cycle: usize,
    /// Optional strain amplitudes of a linearity check at the highest frequency.
    #[serde(default)]
    pub amplitudes: Option<Vec<f64>>,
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
    /// How the lattice sits against the axes: along them (aligned), or turned by the
    /// Kraynik–Reinelt angle atan(1/phi) = 31.7175 deg, under which planar extension along
    /// x, y maps the lattice onto itself every Hencky strain 0.9624, so that the remap keeps
    /// the box wide at any strain (a micro box in a tensile neck).
    #[serde(default)]
    pub orientation: BoxOrientation,
}

/// Orientation of the periodic box's lattice against the coordinate axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxOrientation {
    /// Lattice vectors along the axes.
    #[default]
    Aligned,
    /// (2D) The lattice turned by the Kraynik–Reinelt angle atan(1/phi) = 31.7175 deg
    /// (phi the golden ratio): under planar extension along the axes it maps onto itself
    /// every Hencky strain 2 ln(phi) = 0.9624, so the lattice-reduction remap keeps the
    /// cell wide at any strain (Kraynik & Reinelt 1992; Todd & Daivis 1998).
    KraynikReinelt,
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

/// Time stepping. Exactly one of `steps` and `t_end` for scenes `equilibrium` and `shear`;
/// neither for `saos` and `form` (their run length comes from `[saos]` / the formation
/// times). The table may be left out for `saos` and `form`.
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
    /// Format of the field snapshots of scene `tensile`: `xdmf` (`fields-NNNN.h5` and
    /// `fields.xdmf` for ParaView), `vtk` (legacy `fields-NNNN.vtk`) or `both`.
    #[serde(default = "default_fields")]
    pub fields: FieldFormat,
    /// Macro particles whose micro simulation box is written (`micro-<id>-NNNN.h5` and
    /// `micro-<id>.xdmf`; model `network`).
    #[serde(default)]
    pub micro_boxes: Vec<u64>,
    /// Simulated time between micro box snapshots [time] (needed with `micro_boxes`).
    #[serde(default)]
    pub micro_box_every: Option<f64>,
}

/// Formats of the field snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldFormat {
    /// HDF5 files with an XDMF index.
    Xdmf,
    /// Legacy VTK files.
    Vtk,
    /// Both.
    Both,
}

impl FieldFormat {
    /// Whether HDF5 + XDMF files are written.
    pub fn xdmf(self) -> bool {
        matches!(self, FieldFormat::Xdmf | FieldFormat::Both)
    }

    /// Whether legacy VTK files are written.
    pub fn vtk(self) -> bool {
        matches!(self, FieldFormat::Vtk | FieldFormat::Both)
    }
}

/// Replicas and their distribution over MPI ranks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Independent replicas of the box (own random streams), spread over the ranks.
    #[serde(default = "default_replicas")]
    pub replicas: usize,
    /// Ranks of the macro group (absent: all ranks for a Newtonian macroscale, rank 0
    /// alone when it is coupled to micro simulations).
    #[serde(default)]
    pub macro_ranks: Option<usize>,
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
fn default_fields() -> FieldFormat {
    FieldFormat::Xdmf
}
fn default_replicas() -> usize {
    1
}
fn default_realizations() -> usize {
    5
}
fn default_layers() -> usize {
    16
}
fn default_gauge() -> f64 {
    4.0
}
fn default_tensile_nx() -> usize {
    10
}
fn default_h_factor() -> f64 {
    3.0
}
fn default_start() -> StartKind {
    StartKind::Rest
}

fn default_remedy() -> RemedyKind {
    RemedyKind::Shifting
}
fn default_epsilon() -> f64 {
    0.2
}
fn default_exponent() -> usize {
    4
}
fn default_shift() -> f64 {
    2.0
}
fn default_final_strain() -> f64 {
    2.0
}
fn default_sample_strain() -> f64 {
    0.01
}
fn default_min_distance() -> f64 {
    0.3
}
fn default_density_min() -> f64 {
    0.5
}
fn default_density_max() -> f64 {
    2.0
}
fn default_dumbbells() -> usize {
    2000
}
fn default_spring() -> SpringKind {
    SpringKind::Hookean
}
fn default_fene_b() -> f64 {
    50.0
}
fn default_equilibration() -> f64 {
    5.0
}
fn default_formation() -> f64 {
    50.0
}
fn default_gamma0() -> f64 {
    0.05
}
fn default_cycles() -> usize {
    4
}
fn default_transient() -> usize {
    1
}
fn default_spans() -> usize {
    50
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

impl Default for TimeSpec {
    fn default() -> Self {
        TimeSpec {
            dt: None,
            dt_factor: 1.0,
            allow_dt_above_limit: false,
            steps: None,
            t_end: None,
            t_average_from: 0.0,
        }
    }
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            thermo_every: default_every(),
            stress_every: default_every(),
            progress_seconds: default_progress(),
            fields: default_fields(),
            micro_boxes: Vec::new(),
            micro_box_every: None,
        }
    }
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            replicas: default_replicas(),
            macro_ranks: None,
        }
    }
}

impl MaxwellSpec {
    /// The spectrum of this table: fitted to its `saos` curve
    /// ([`crate::micro::maxwell::fit_spectrum`]) or its given modes.
    pub fn spectrum(&self) -> crate::Result<crate::micro::maxwell::Spectrum> {
        let s = match &self.saos {
            Some(path) => {
                let key = "micro.maxwell.saos";
                let m = super::measured::Measured::read_as(std::path::Path::new(path), key)?;
                let points: Vec<_> = (0..m.omega.len())
                    .map(|k| (m.omega[k], m.g_storage[k], m.g_loss[k]))
                    .collect();
                crate::micro::maxwell::fit_spectrum(&points)?
            }
            None => {
                if self.g.is_empty() || self.g.len() != self.lambda.len() {
                    return Err(crate::Error::case(
                        "micro.maxwell.g",
                        format!(
                            "give micro.maxwell.saos or modes: g and lambda of equal, non-zero \
                             length (got {} and {})",
                            self.g.len(),
                            self.lambda.len()
                        ),
                    ));
                }
                crate::micro::maxwell::Spectrum {
                    eta_s: self.eta_s,
                    modes: self
                        .g
                        .iter()
                        .copied()
                        .zip(self.lambda.iter().copied())
                        .collect(),
                }
            }
        };
        s.check("micro.maxwell")?;
        Ok(s)
    }
}

impl SaosSpec {
    /// The frequencies of the sweep: `omegas`, or `n_omega` log-spaced from `omega_min` to
    /// `omega_max` [1/time].
    pub fn frequencies(&self) -> crate::Result<Vec<f64>> {
        match (&self.omegas, self.omega_min, self.omega_max, self.n_omega) {
            (Some(w), ..) => Ok(w.clone()),
            (None, Some(lo), Some(hi), Some(n)) => {
                Ok(crate::micro::saos::log_frequencies(lo, hi, n))
            }
            _ => Err(crate::Error::case(
                "saos.omegas",
                "give omegas or omega_min, omega_max, n_omega",
            )),
        }
    }
}
