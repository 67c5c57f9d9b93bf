//! The typed case: what a TOML case file turns into. Physics code receives these structs
//! (or objects built from them), never TOML.
//!
//! Every struct denies unknown fields. Each key is described once, on its field: its type,
//! its default (`#[serde(default ...)]`, or the table's `impl Default` under a table-wide
//! `#[serde(default)]`), its range and what other keys constrain it (`#[key(range = "> 0",
//! note = "...")]`, checked for every key by `crate::keys::Keys::check`) and its doc
//! comment (with the unit in brackets). `#[derive(Keys)]` turns that into the schema the
//! loader checks raw TOML against and `lhmm-mpi --keys` renders into
//! `docs/case-reference.md`; `io::validate` keeps only the checks that involve several
//! keys, the scene or the files.

use crate::{Error, Result};
use lhmm_derive::{Choice, Keys};
use serde::{Deserialize, Serialize};

pub use crate::sdpd::kernel::KernelKind;

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Which scene to run: `equilibrium`, `shear`, `saos`, `form`, `channel`, `tensile` or
    /// `calibrate`.
    pub scene: SceneKind,
    /// Spatial dimension D: 2 or 3.
    #[serde(default = "default_dim")]
    #[key(range = "2 to 3")]
    pub dim: usize,
    /// Master seed of every random stream in the run (each replica derives its own stream).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The periodic box and its initial lattice.
    #[serde(rename = "box")]
    #[key(section)]
    pub box_: BoxSpec,
    /// The SDPD medium.
    #[serde(default)]
    #[key(section)]
    pub sdpd: SdpdSpec,
    /// Time stepping and run length.
    #[serde(default)]
    #[key(section)]
    pub time: TimeSpec,
    /// Imposed velocity gradient (scene `shear`).
    #[serde(default)]
    #[key(section)]
    pub flow: FlowSpec,
    /// What to write and how often.
    #[serde(default)]
    #[key(section)]
    pub output: OutputSpec,
    /// Replicas and MPI distribution.
    #[serde(default)]
    #[key(section)]
    pub run: RunSpec,
    /// The micro model driven by `shear` and `saos` and formed by `form` (absent: the plain
    /// SDPD box itself).
    #[serde(default)]
    #[key(section)]
    pub micro: Option<MicroSpec>,
    /// Oscillatory shear (scenes `saos` and `calibrate`).
    #[serde(default)]
    #[key(section)]
    pub saos: Option<SaosSpec>,
    /// Calibration of the network's K_s and c_d against a measured G', G'' (scene
    /// `calibrate`; the SAOS settings come from [saos], the network from [micro.network]).
    #[serde(default)]
    #[key(section)]
    pub calibrate: Option<CalibrateSpec>,
    /// Start-up channel flow between walls (scene `channel`).
    #[serde(default)]
    #[key(section)]
    pub channel: Option<ChannelSpec>,
    /// Coupling of the macroscale to its micro simulations (macroscale scenes with a
    /// [micro] model other than `none`).
    #[serde(default)]
    #[key(section)]
    pub coupling: Option<CouplingSpec>,
    /// The macroscale medium of scenes `channel` and `tensile` when it differs from [sdpd]
    /// (which then describes the micro SDPD box).
    #[serde(rename = "macro", default)]
    #[key(section)]
    pub macro_: Option<MacroSpec>,
    /// Tensile test of a film between two walls (scene `tensile`).
    #[serde(default)]
    #[key(section)]
    pub tensile: Option<TensileSpec>,
    /// When checkpoints are written and how many are kept (scene `tensile`; parallel HDF5
    /// files in `<out>/checkpoints/`, continued with `--restart FILE|latest`). A SIGTERM or
    /// SIGUSR1 always writes a last checkpoint and stops with exit code 5.
    #[serde(default)]
    #[key(section)]
    pub checkpoint: CheckpointSpec,
    /// Physical units of the model units (absent: outputs in model units only): with them
    /// `tensile.csv`, `saos.csv`, `stress.csv` and `summary.json` also carry SI columns
    /// (`stress_pa`, `omega_rad_s`, `time_s`, ...), added after the model ones.
    #[serde(default)]
    #[key(section)]
    pub units: Option<UnitsSpec>,
}

/// What one model unit is in SI units; each key is optional, and a physical column is
/// written only when the units it needs are given.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct UnitsSpec {
    /// One model length unit in metres [m per model length].
    #[serde(default)]
    #[key(range = "> 0")]
    pub length: Option<f64>,
    /// One model time unit in seconds [s per model time]; angular frequencies convert as
    /// omega [rad/s] = omega_model / time.
    #[serde(default)]
    #[key(range = "> 0")]
    pub time: Option<f64>,
    /// One model stress unit in pascals [Pa per model stress] (a coupled film: the micro
    /// unit over coupling.alpha; see README "Physical units").
    #[serde(default)]
    #[key(range = "> 0")]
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

    /// The semi-implicit coupling's element (`coupling.scheme = semi_implicit`, else
    /// `None`): viscosity alpha eta'_p and the micro polymer's relaxation time, the model's
    /// where it has one, else `coupling.lambda_micro`, else 0 (the viscous limit).
    pub fn implicit_polymer(&self) -> Option<crate::continuum::system::ImplicitPolymer> {
        let c = self.coupling.as_ref()?;
        if c.scheme != CouplingScheme::SemiImplicit {
            return None;
        }
        let known = self.micro_parameters().map(|(_, lambda)| lambda);
        Some(crate::continuum::system::ImplicitPolymer {
            eta: self.macro_polymer_viscosity()?,
            lambda: c.lambda_micro.or(known).unwrap_or(0.0),
        })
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields, default)]
pub struct CheckpointSpec {
    /// Simulated time between checkpoints (absent: none by simulated time); written at the
    /// first step end past each multiple, so it never changes the steps.
    #[key(range = "> 0")]
    pub every: Option<f64>,
    /// Wall-clock seconds between checkpoints (rank 0's clock decides for all).
    #[key(range = "> 0")]
    pub every_wall: Option<f64>,
    /// Complete checkpoints kept (the newest); a crash never removes the last good one.
    #[key(range = "1 to 1000")]
    pub keep: usize,
    /// Write a checkpoint when the run ends, so that it can be extended (raise
    /// tensile.final_strain and pass --restart latest).
    pub at_end: bool,
}

impl Default for CheckpointSpec {
    fn default() -> Self {
        CheckpointSpec {
            every: None,
            every_wall: Some(1800.0),
            keep: 2,
            at_end: true,
        }
    }
}

/// The macroscale medium: each key left out takes the value of [sdpd].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct MacroSpec {
    /// Kernel of the macroscale (absent: sdpd.kernel).
    #[serde(default)]
    pub kernel: Option<KernelKind>,
    /// Macroscale (solvent) shear viscosity eta [viscosity] (absent: sdpd.eta).
    #[serde(default)]
    #[key(range = "> 0")]
    pub eta: Option<f64>,
    /// Macroscale bulk viscosity zeta [viscosity] (absent: sdpd.zeta).
    #[serde(default)]
    #[key(range = ">= 0")]
    pub zeta: Option<f64>,
    /// Macroscale artificial sound speed c [length/time] (absent: sdpd.c).
    #[serde(default)]
    #[key(range = "> 0")]
    pub c: Option<f64>,
    /// Macroscale reference mass density rho0 (absent: sdpd.rho0, else 1).
    #[serde(default)]
    #[key(range = "> 0")]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct CouplingSpec {
    /// Coupling interval: the macro gradient is held and each micro simulation advances
    /// this long [time].
    #[key(range = "> 0", note = "at most the run length")]
    pub t_coupling: f64,
    /// Stress scale alpha of pi_p = alpha tau_m <pi'_p> (give alpha or beta).
    #[serde(default)]
    #[key(range = "> 0", note = "give alpha or beta")]
    pub alpha: Option<f64>,
    /// Polymer viscosity ratio beta = eta_p/(eta + eta_p), eta the macro solvent viscosity
    /// (macro.eta, else sdpd.eta); then
    /// alpha = beta eta/((1 - beta) eta'_p).
    #[serde(default)]
    #[key(range = "(0, 1)", note = "give alpha or beta")]
    pub beta: Option<f64>,
    /// Zero-shear polymer viscosity eta'_p of the micro model (measured by the micro
    /// `shear` scene); needed with beta for model `network`, known for the others.
    #[serde(default)]
    #[key(range = "> 0")]
    pub eta_p_micro: Option<f64>,
    /// The network eta_p_micro was measured for, as `Case::network_fingerprint` writes it
    /// (scene `calibrate` records it); `--check` says when the case's network is another.
    #[serde(default)]
    #[key(note = "any text (scene `calibrate` writes the network's fingerprint)")]
    pub eta_p_micro_for: Option<String>,
    /// Rate scale tau_m = gamma_dot_max/gamma_dot'_max: micro gradients are macro ones
    /// divided by tau_m (absent: from the two rates below, else 1).
    #[serde(default)]
    #[key(range = "> 0", note = "not with gamma_dot_max")]
    pub tau_m: Option<f64>,
    /// Largest macro rate of the scene gamma_dot_max [1/time]; with micro_gamma_dot_max it
    /// gives tau_m.
    #[serde(default)]
    #[key(range = "> 0", note = "with micro_gamma_dot_max")]
    pub gamma_dot_max: Option<f64>,
    /// Largest rate gamma_dot'_max at which the micro model is to be driven [1/micro time];
    /// with gamma_dot_max it gives tau_m.
    #[serde(default)]
    #[key(range = "> 0", note = "with gamma_dot_max")]
    pub micro_gamma_dot_max: Option<f64>,
    /// Independent network realizations assigned at random to the macro particles.
    #[serde(default = "default_realizations")]
    #[key(range = "1 to 1000")]
    pub realizations: usize,
    /// Time constant tau_f of the exponential filter on the coupled polymer stress [time] (0: off):
    /// each interval the stress moves by w = 1 - exp(-t_coupling/tau_f) towards the new micro
    /// average, which cuts the variance of independent noise by w/(2 - w) and makes the stress lag
    /// a ramp by about tau_f - t_coupling/2.
    #[serde(default)]
    #[key(range = ">= 0", note = "0 is off")]
    pub filter_time: f64,
    /// How the micro stress enters the macroscale: `explicit` holds the micro box's stress
    /// over the interval; `semi_implicit` carries a linear Maxwell element (alpha eta'_p,
    /// coupling.lambda_micro) driven by the current gradient at every macro step and holds
    /// only the micro stress's remainder over the element's own prediction for the interval
    /// (README, "Semi-implicit coupling"): stable at intervals the explicit scheme refuses.
    #[serde(default)]
    #[key(note = "semi_implicit needs eta'_p: coupling.eta_p_micro, or a model that knows it")]
    pub scheme: CouplingScheme,
    /// Relaxation time of the micro polymer [time] for the semi-implicit element, e.g.
    /// 1/omega at the crossover G' = G'' of its SAOS (known for `oldroyd_b` and `dumbbell`;
    /// absent for `network`: 0, the viscous limit).
    #[serde(default)]
    #[key(range = ">= 0", note = "with coupling.scheme = \"semi_implicit\"")]
    pub lambda_micro: Option<f64>,
    /// For testing the failure path: the micro simulation of this macro particle fails.
    #[serde(default)]
    #[key(note = "a macro particle id")]
    pub fail_particle: Option<u64>,
    /// For testing: the time from which `fail_particle` fails [time].
    #[serde(default)]
    #[key(range = ">= 0")]
    pub fail_time: f64,
    /// Adaptive mode: every particle starts on the [micro.maxwell] surrogate and creates
    /// its micro.model simulation only when its accumulated strain or its strain rate
    /// exceeds a threshold.
    #[serde(default)]
    #[key(section)]
    pub adaptive: Option<AdaptiveSpec>,
}

/// When a macro particle switches from the surrogate to its micro simulation (one-way).
/// Strain and rate are those of dev(grad v) at the macroscale: the equivalent rate
/// sqrt(2 D:D), D = sym(dev grad v), and its time integral.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// Accumulated equivalent strain (macro units) beyond which a particle switches; absent:
    /// no strain threshold.
    #[serde(default)]
    #[key(range = "> 0", note = "strain or rate (or both) must be given")]
    pub strain: Option<f64>,
    /// Equivalent strain rate (macro units) beyond which a particle switches [1/time];
    /// absent: no rate threshold.
    #[serde(default)]
    #[key(range = "> 0")]
    pub rate: Option<f64>,
}

/// How the micro stress enters the macroscale (`coupling.scheme`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, Choice)]
#[serde(rename_all = "snake_case")]
pub enum CouplingScheme {
    /// The micro stress held over the interval.
    #[default]
    Explicit,
    /// Its viscous part alpha eta'_p (L + L^T) at every macro step, the remainder held.
    SemiImplicit,
}

/// How the tensile film starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct CalibrateSpec {
    /// CSV file of the measured moduli with columns omega,g_storage,g_loss (any units, see
    /// g_scale and omega_scale); a relative path is taken from the case file's directory.
    #[key(
        note = "a readable CSV with a header naming omega, g_storage, g_loss; >= 2 rows, each value > 0; covering the SAOS frequencies after omega_scale"
    )]
    pub measured: String,
    /// Bond strengths K_s of the sweep [energy] (they replace micro.network.k_s).
    #[key(range = "> 0", note = "at least 2 distinct values")]
    pub k_s: Vec<f64>,
    /// Crosslinking degrees c_d of the sweep (they replace micro.network.c_d).
    #[key(range = "1 to 12", note = "non-empty")]
    pub c_d: Vec<usize>,
    /// Gel volume fractions phi_gel of the sweep, e.g. within the measured gel content's
    /// uncertainty (absent: micro.network.phi_gel alone).
    #[serde(default)]
    #[key(range = "(0, 1]", note = "non-empty, each once")]
    pub phi_gel: Option<Vec<f64>>,
    /// Viscosities of the micro SDPD medium of the sweep [micro viscosity] (they replace
    /// sdpd.eta; absent: sdpd.eta alone). The medium changes the shape of G''/G', not only
    /// its time scale (docs/loss-tangent.md).
    #[serde(default)]
    #[key(range = "> 0", note = "non-empty, each once")]
    pub eta: Option<Vec<f64>>,
    /// Model stress per measured stress unit: G_model = g_scale x G_measured (absent:
    /// fitted).
    #[serde(default)]
    #[key(range = "> 0")]
    pub g_scale: Option<f64>,
    /// Model frequency per measured frequency unit: omega_model = omega_scale x
    /// omega_measured (absent: fitted).
    #[serde(default)]
    #[key(range = "> 0")]
    pub omega_scale: Option<f64>,
    /// A `calibration-realizations.csv` of an earlier calibration with the same sweep,
    /// frequencies and realizations: its results are fitted instead of simulating the sweep
    /// again (e.g. against another measured curve); a relative path is taken from the case
    /// file's directory.
    #[serde(default)]
    #[key(note = "a calibration-realizations.csv whose rows are exactly this case's sweep")]
    pub sweep_from: Option<String>,
    /// A tensile case written as `calibrated-tensile.toml` with the chosen micro.network
    /// k_s, c_d and phi_gel; a relative path is taken from the case file's directory.
    #[serde(default)]
    #[key(note = "a case file of scene `tensile` with micro.model = \"network\"")]
    pub tensile_case: Option<String>,
}

/// Tensile-instability remedies of the macroscale SPH.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct TensileSpec {
    /// Initial film width d0 [length]; or with a unit, "5 mm" (m, cm, mm, um; needs
    /// units.length).
    #[serde(default = "one")]
    #[key(range = "> 0")]
    pub width: f64,
    /// Gauge length L0 between the wall surfaces [length]; or with a unit, "5 mm" (needs
    /// units.length).
    #[serde(default = "default_gauge")]
    #[key(range = "> 0", note = "at least 4 particle rows and 2 h")]
    pub length: f64,
    /// Fluid particles across the width (spacing dx = width / nx).
    #[serde(default = "default_tensile_nx")]
    #[key(
        range = "2 to 10000",
        note = "nx >= h_factor (film at least one kernel radius wide)"
    )]
    pub nx: usize,
    /// Kernel support radius in particle spacings (h = h_factor dx).
    #[serde(default = "default_h_factor")]
    #[key(range = "(1, 6]")]
    pub h_factor: f64,
    /// Pull speed V of the top wall along +y [length/time]; or with a unit, "0.01 mm/s"
    /// (length/s, /min, /h; needs units.length and units.time), or as the strain rate V/L0,
    /// "0.002 1/s" (needs units.time).
    #[key(range = "> 0", note = "<= 0.1 sdpd.c (Mach number <= 0.1)")]
    pub pull_speed: f64,
    /// How the fluid starts: `rest` (the walls start impulsively) or `extension` (in the
    /// homogeneous extension V/L0 at constant volume, no start-up transient).
    #[serde(default = "default_start")]
    pub start: StartKind,
    /// Share of the film's solvent viscosity eta (macro.eta, else sdpd.eta) carried by the
    /// SPH pair friction; the rest is the stress form (1 - share) eta (L + L^T) of the
    /// corrected velocity gradient, whose traction at a free surface is the Newtonian one
    /// (the friction's is about two thirds of it). 1: all friction, as in the paper.
    #[serde(default = "default_friction_share")]
    #[key(range = "(0, 1]")]
    pub friction_share: f64,
    /// Constant polymer viscosity eta_p, polymer stress eta_p (L + L^T) from the corrected
    /// velocity gradient [viscosity]; 0: no polymer stress.
    #[serde(default)]
    #[key(range = ">= 0")]
    pub eta_p: f64,
    /// Lattice layers per wall; 0: one kernel radius (ceil(h / dy)).
    #[serde(default)]
    #[key(note = "0, or layers x dy >= h")]
    pub wall_layers: usize,
    /// Tensile-instability remedy: `none`, `artificial_stress` or `shifting`.
    #[serde(default = "default_remedy")]
    pub remedy: RemedyKind,
    /// Artificial-stress strength epsilon (remedy `artificial_stress`).
    #[serde(default = "default_epsilon")]
    #[key(range = "[0, 2]")]
    pub epsilon: f64,
    /// Artificial-stress exponent n of (W(r)/W(dx))^n (remedy `artificial_stress`).
    #[serde(default = "default_exponent")]
    #[key(range = "1 to 12")]
    pub exponent: usize,
    /// Particle-shifting coefficient A (remedy `shifting`).
    #[serde(default = "default_shift")]
    #[key(range = "(0, 20]")]
    pub shift_coefficient: f64,
    /// Strain at which the run ends.
    #[serde(default = "default_final_strain")]
    #[key(range = "(0, 20]")]
    pub final_strain: f64,
    /// Strain between rows of `tensile.csv`.
    #[serde(default = "default_sample_strain")]
    #[key(range = "> 0", note = "<= final_strain")]
    pub sample_strain: f64,
    /// Strains at which field snapshots (see `output.fields`) are written, increasing (those
    /// beyond final_strain are taken when a restart extends the run).
    #[serde(default)]
    #[key(range = "[0, 20]", note = "increasing")]
    pub snapshot_strains: Vec<f64>,
    /// Clumping guard: smallest allowed pair distance in particle spacings.
    #[serde(default = "default_min_distance")]
    #[key(range = "(0, 1)")]
    pub min_distance: f64,
    /// Clumping guard: smallest allowed fluid density over the initial density.
    #[serde(default = "default_density_min")]
    #[key(range = "(0, 1)")]
    pub density_min: f64,
    /// Clumping guard: largest allowed fluid density over the initial density.
    #[serde(default = "default_density_max")]
    #[key(range = "> 1")]
    pub density_max: f64,
    /// A measured tensile curve to compare with (CSV `strain,stress_pa` in Pa, which needs
    /// units.stress, or `strain,stress` in model units): `summary.json` gets
    /// `final.measured_comparison`; a relative path is taken from the case file's directory.
    #[serde(default)]
    #[key(
        note = "a readable CSV with a header naming strain and stress_pa (needs units.stress) or stress; >= 2 rows, strains increasing"
    )]
    pub measured: Option<String>,
}

/// Start-up channel flow: walls at y = 0 and y = H, periodic along x; the medium is [sdpd]
/// (eta, zeta, c, rho0, kernel) without thermal noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    /// Gap H between the wall surfaces [length].
    #[serde(default = "one")]
    #[key(range = "> 0")]
    pub height: f64,
    /// Fluid particle layers across the gap.
    #[serde(default = "default_layers")]
    #[key(range = "4 to 10000")]
    pub ny: usize,
    /// Speed of the top wall along x from t = 0 (start-up Couette) [length/time].
    #[serde(default)]
    #[key(note = "with body_force, not both zero")]
    pub wall_speed: f64,
    /// Body acceleration along x from t = 0 (start-up Poiseuille) [length/time^2].
    #[serde(default)]
    #[key(note = "with wall_speed, not both zero")]
    pub body_force: f64,
    /// Times at which `profile.csv` gets a velocity profile, increasing [time].
    #[key(range = "> 0", note = "non-empty, increasing")]
    pub times: Vec<f64>,
}

/// Scenes known to the program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct MicroSpec {
    /// Model name: `none`, `oldroyd_b`, `dumbbell`, `network` or `maxwell`.
    #[key(
        note = "the model's own table must be given (none for `none`), no other but [micro.maxwell] with coupling.adaptive"
    )]
    pub model: ModelKind,
    /// Oldroyd-B parameters (model `oldroyd_b`).
    #[serde(default)]
    #[key(section)]
    pub oldroyd_b: Option<OldroydBSpec>,
    /// Dumbbell parameters (model `dumbbell`).
    #[serde(default)]
    #[key(section)]
    pub dumbbell: Option<DumbbellSpec>,
    /// Network parameters (model `network`; the SDPD medium is [box] and [sdpd]).
    #[serde(default)]
    #[key(section)]
    pub network: Option<NetworkSpec>,
    /// Multi-mode Maxwell parameters (model `maxwell`, and the surrogate of
    /// coupling.adaptive).
    #[serde(default)]
    #[key(section)]
    pub maxwell: Option<MaxwellSpec>,
    /// Micro models by region of the film (scene `tensile`): the first region holding a
    /// particle's initial position gives its model; particles outside every region run
    /// micro.model.
    #[serde(default)]
    #[key(tables)]
    pub regions: Vec<RegionSpec>,
}

/// A box of the tensile film in its initial coordinates (origin at the film's bottom-left
/// corner: x across in [0, tensile.width], y along the pull in [0, tensile.length], the
/// bottom wall's surface at y = 0); a particle belongs to it when its initial position does
/// (bounds inclusive) and keeps its model as it moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Model of the region's particles: `none`, `maxwell` (needs [micro.maxwell]),
    /// `oldroyd_b` (needs [micro.oldroyd_b]) or `full` (micro.model, adaptive with
    /// coupling.adaptive).
    #[key(note = "needs [micro.maxwell] for `maxwell`, [micro.oldroyd_b] for `oldroyd_b`")]
    pub model: RegionModel,
    /// Lower bound of the initial y [length].
    pub y_min: f64,
    /// Upper bound of the initial y [length].
    #[key(note = "> y_min")]
    pub y_max: f64,
    /// Lower bound of the initial x [length]; absent: no bound.
    #[serde(default)]
    pub x_min: Option<f64>,
    /// Upper bound of the initial x [length]; absent: no bound.
    #[serde(default)]
    #[key(note = "> x_min")]
    pub x_max: Option<f64>,
}

/// Models a region can assign.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct MaxwellSpec {
    /// SAOS curve the modes are fitted to, e.g. the `saos.csv` of the full model's SAOS
    /// case (columns omega,g_storage,g_loss, micro units); a relative path is taken from
    /// the case file's directory.
    #[serde(default)]
    #[key(
        note = "a CSV file with columns omega, g_storage, g_loss (each > 0, at least 2 rows); not with g, lambda"
    )]
    pub saos: Option<String>,
    /// Moduli G_k of given modes [stress] (instead of saos; with lambda).
    #[serde(default)]
    #[key(range = ">= 0", note = "as many as lambda; not with saos")]
    pub g: Vec<f64>,
    /// Relaxation times lambda_k of given modes [time].
    #[serde(default)]
    #[key(range = "> 0")]
    pub lambda: Vec<f64>,
    /// Newtonian viscosity eta_s besides the given modes [viscosity].
    #[serde(default)]
    #[key(range = ">= 0", note = "not with saos (the fit has its own)")]
    pub eta_s: f64,
}

/// Oldroyd-B / upper-convected Maxwell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct OldroydBSpec {
    /// Polymer viscosity eta_p [viscosity].
    #[key(range = "> 0")]
    pub eta_p: f64,
    /// Relaxation time lambda [time].
    #[key(range = "> 0")]
    pub lambda: f64,
}

/// Dumbbell spring laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct DumbbellSpec {
    /// Dumbbells in the ensemble.
    #[serde(default = "default_dumbbells")]
    #[key(range = "2 to 10000000")]
    pub count: usize,
    /// Polymer viscosity eta_p = n kBT lambda [viscosity].
    #[key(range = "> 0")]
    pub eta_p: f64,
    /// Relaxation time lambda = zeta/(4H) [time].
    #[key(range = "> 0")]
    pub lambda: f64,
    /// Thermal energy kBT [energy].
    #[serde(default = "one")]
    #[key(range = "> 0")]
    pub kbt: f64,
    /// Spring law.
    #[serde(default = "default_spring")]
    pub spring: SpringKind,
    /// FENE extensibility b = H Q0^2 / kBT (FENE and FENE-P only).
    #[serde(default = "default_fene_b")]
    #[key(range = "> 0", note = "> D + 2 for `fene_p` and `fene`")]
    pub b: f64,
    /// Time step [time]; absent: lambda/100.
    #[serde(default)]
    #[key(range = "> 0", note = "< lambda/2")]
    pub dt: Option<f64>,
}

/// The gel/sol network (Zohravi et al. formation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// Gel fraction phi_gel = N_G / N, in [0, 1].
    #[key(range = "[0, 1]")]
    pub phi_gel: f64,
    /// Crosslinking degree c_d: most bonds per gel particle.
    #[key(range = "1 to 12")]
    pub c_d: usize,
    /// Morse bond strength K_s [energy].
    #[key(range = "> 0")]
    pub k_s: f64,
    /// Morse equilibrium length r0 [length].
    #[serde(default = "one")]
    #[key(range = "> 0")]
    pub r0: f64,
    /// Bond-breaking distance r_c in units of r0 (> 1).
    #[key(range = "> 1", note = "r_c x r0 < half the smallest box width")]
    pub r_c: f64,
    /// Capture distance for bonding during formation [length]; absent: r0.
    #[serde(default)]
    #[key(range = "> 0", note = "<= r_c x r0")]
    pub capture: Option<f64>,
    /// Formation stops at this mean number of bonds per gel particle; absent: c_d.
    #[serde(default)]
    #[key(range = ">= 0", note = "<= c_d")]
    pub target_bonds_per_gel: Option<f64>,
    /// Fluid equilibration before bonding starts [time].
    #[serde(default = "default_equilibration")]
    #[key(range = ">= 0")]
    pub equilibration_time: f64,
    /// Longest formation time [time].
    #[serde(default = "default_formation")]
    #[key(range = ">= 0")]
    pub formation_time: f64,
    /// Load a saved realization instead of forming one; `{r}` is replaced by the replica
    /// index (e.g. `runs/form/network-r{r}.json`).
    #[serde(default)]
    #[key(
        note = "non-empty path of a valid saved realization of this case (checked completely: indices, lengths, cell, random stream, finite values); not with scene `form`"
    )]
    pub load: Option<String>,
}

/// Small-amplitude oscillatory shear gamma(t) = gamma0 sin(omega t).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct SaosSpec {
    /// Strain amplitude gamma0.
    #[serde(default = "default_gamma0")]
    #[key(range = "(0, 10]")]
    pub gamma0: f64,
    /// Angular frequencies [1/time]; alternatively omega_min, omega_max, n_omega.
    #[serde(default)]
    #[key(
        range = "> 0",
        note = "non-empty; exactly one of `omegas` and the range `omega_min`, `omega_max`, `n_omega`"
    )]
    pub omegas: Option<Vec<f64>>,
    /// Lowest frequency of a log range [1/time].
    #[serde(default)]
    #[key(range = "> 0", note = "together with `omega_max`, `n_omega`")]
    pub omega_min: Option<f64>,
    /// Highest frequency of a log range [1/time].
    #[serde(default)]
    #[key(
        range = "> 0",
        note = "> `omega_min`; together with `omega_min`, `n_omega`"
    )]
    pub omega_max: Option<f64>,
    /// Frequencies in the log range.
    #[serde(default)]
    #[key(range = "1 to 10000", note = "together with `omega_min`, `omega_max`")]
    pub n_omega: Option<usize>,
    /// Measured cycles per frequency.
    #[serde(default = "default_cycles")]
    #[key(range = "1 to 1000000")]
    pub cycles: usize,
    /// Cycles discarded as transient before measuring.
    #[serde(default = "default_transient")]
    #[key(range = "0 to 1000000")]
    pub transient_cycles: usize,
    /// Spans (stress samples) per cycle.
    #[serde(default = "default_spans")]
    #[key(
        range = "8 to 1000000",
        note = "(transient_cycles + cycles) x spans_per_cycle x (frequencies + amplitudes) at most 10^12"
    )]
    pub spans_per_cycle: usize,
    /// Optional strain amplitudes of a linearity check at the highest frequency.
    #[serde(default)]
    #[key(range = "(0, 10]", note = "non-empty")]
    pub amplitudes: Option<Vec<f64>>,
}

/// The periodic box, filled with a simple square (2D) or cubic (3D) lattice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lattice cells along each axis (D entries). Particle count N = product.
    #[key(
        range = ">= 1",
        note = "D entries; cells[k] x spacing >= 2 h, and >= sqrt(5) h where the box is sheared (shear, saos, calibrate, coupled network boxes)"
    )]
    pub cells: Vec<usize>,
    /// Lattice spacing [length]. Number density n = spacing^-D.
    #[serde(default = "one")]
    #[key(range = "> 0")]
    pub spacing: f64,
    /// How the lattice sits against the axes: along them (aligned), or turned by the
    /// Kraynik–Reinelt angle atan(1/phi) = 31.7175 deg, under which planar extension along
    /// x, y maps the lattice onto itself every Hencky strain 0.9624, so that the remap keeps
    /// the box wide at any strain (a micro box in a tensile neck).
    #[serde(default)]
    #[key(note = "`kraynik_reinelt` in 2D only")]
    pub orientation: BoxOrientation,
}

/// Orientation of the periodic box's lattice against the coordinate axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields, default)]
pub struct SdpdSpec {
    /// Kernel shape.
    pub kernel: KernelKind,
    /// Kernel support radius h = cutoff [length].
    #[key(range = "> 0")]
    pub h: f64,
    /// Particle mass m [mass].
    #[key(range = "> 0")]
    pub mass: f64,
    /// Shear viscosity eta [mass length^(2-D) / time].
    #[key(range = "> 0")]
    pub eta: f64,
    /// Bulk viscosity zeta [same units as eta].
    #[key(range = ">= 0")]
    pub zeta: f64,
    /// Thermal energy kBT [energy]; 0 switches the thermal noise off.
    #[key(range = ">= 0")]
    pub kbt: f64,
    /// Artificial sound speed c of the Tait equation [length/time].
    #[key(range = "> 0")]
    pub c: f64,
    /// Reference mass density rho0 [mass/length^D]; default: mass x lattice number density.
    #[key(range = "> 0")]
    pub rho0: Option<f64>,
    /// Background pressure p_b added to the Tait pressure [pressure].
    pub p_background: f64,
}

/// Time stepping. Exactly one of `steps` and `t_end` for scenes `equilibrium` and `shear`;
/// neither for `saos` and `form` (their run length comes from `[saos]` / the formation
/// times). The table may be left out for `saos` and `form`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields, default)]
pub struct TimeSpec {
    /// Time step [time]. Absent: the code picks `dt_factor` x the smallest stability limit.
    #[key(
        range = "> 0",
        note = "a normal number, at most the stability limits unless `allow_dt_above_limit`; the run's steps (run length / dt) at most 10^12"
    )]
    pub dt: Option<f64>,
    /// Safety factor on the automatic time step, in (0, 1].
    #[key(range = "(0, 1]")]
    pub dt_factor: f64,
    /// Accept a `dt` above a stability limit (at your own risk).
    pub allow_dt_above_limit: bool,
    /// Number of steps.
    #[key(
        range = ">= 1",
        note = "at most 10^12; exactly one of `steps`, `t_end` for scenes `equilibrium`, `shear`; neither for `saos`, `form`"
    )]
    pub steps: Option<u64>,
    /// Simulated end time [time] (steps = ceil(t_end/dt)).
    #[key(
        range = "> 0",
        note = "t_end/dt at most 10^12 steps; exactly one of `steps`, `t_end` for scenes `equilibrium`, `shear`; neither for `saos`, `form`"
    )]
    pub t_end: Option<f64>,
    /// Simulated time discarded before averages start [time].
    #[key(range = ">= 0", note = "< run length")]
    pub t_average_from: f64,
}

/// Imposed velocity gradient L (L_ab = d v_a / d x_b), piecewise constant in time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, Keys)]
#[serde(deny_unknown_fields)]
pub struct FlowSpec {
    /// Convenience for simple shear: L_xy = shear_rate [1/time], flow along x, gradient along y.
    #[serde(default)]
    #[key(note = "at most one of `shear_rate`, `gradient`, `segments`")]
    pub shear_rate: Option<f64>,
    /// A constant full D x D gradient, row by row [1/time].
    #[serde(default)]
    #[key(note = "D x D, traceless")]
    pub gradient: Option<Vec<Vec<f64>>>,
    /// A piecewise-constant gradient: each segment holds for `duration`; the last one holds
    /// until the end of the run.
    #[serde(default)]
    #[key(tables)]
    pub segments: Vec<FlowSegment>,
}

/// One piece of a piecewise-constant velocity gradient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields)]
pub struct FlowSegment {
    /// How long this gradient holds [time].
    #[key(range = "> 0")]
    pub duration: f64,
    /// Full D x D gradient, row by row [1/time].
    #[key(note = "D x D, traceless")]
    pub gradient: Vec<Vec<f64>>,
}

/// Output cadence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Write a `thermo.csv` row every this many steps.
    #[key(range = ">= 1")]
    pub thermo_every: u64,
    /// Write a `stress.csv` row every this many steps (each row is the mean over the rows' span).
    #[key(range = ">= 1")]
    pub stress_every: u64,
    /// Log progress (with ETA) at most every this many wall-clock seconds.
    #[key(range = "> 0")]
    pub progress_seconds: f64,
    /// Format of the field snapshots of scene `tensile`: `xdmf` (`fields-NNNN.h5` and
    /// `fields.xdmf` for ParaView), `vtk` (legacy `fields-NNNN.vtk`) or `both`.
    pub fields: FieldFormat,
    /// Macro particles whose micro simulation box is written (`micro-<id>-NNNN.h5` and
    /// `micro-<id>.xdmf`; model `network`).
    #[key(
        note = "ids of macro fluid particles (0 to fluid count - 1), each once; a coupled scene with model `network`"
    )]
    pub micro_boxes: Vec<u64>,
    /// Simulated time between micro box snapshots [time] (needed with `micro_boxes`).
    #[key(range = "> 0", note = "required when `micro_boxes` is not empty")]
    pub micro_box_every: Option<f64>,
}

/// Formats of the field snapshots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Choice)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Keys)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// Independent replicas of the box (own random streams), spread over the ranks.
    #[key(range = "1 to 10000")]
    pub replicas: usize,
    /// Ranks of the macro group (absent: all ranks for a Newtonian macroscale, rank 0
    /// alone when it is coupled to micro simulations).
    #[key(range = "1 to 100000", note = "at most the number of ranks")]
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
fn default_friction_share() -> f64 {
    crate::continuum::tensile::FRICTION_SHARE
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
            kernel: KernelKind::Lucy,
            h: 3.0,
            mass: 1.0,
            eta: 1.0,
            zeta: 0.0,
            kbt: 1.0,
            c: 10.0,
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
            thermo_every: 10,
            stress_every: 10,
            progress_seconds: 10.0,
            fields: FieldFormat::Xdmf,
            micro_boxes: Vec::new(),
            micro_box_every: None,
        }
    }
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            replicas: 1,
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

    /// Steps one realization's SDPD box takes in the tasks of this table at the box time
    /// step `dt`: every frequency, and every amplitude of the sweep at the highest,
    /// (transient_cycles + cycles) x spans_per_cycle spans of max(1, ceil(span / dt)) steps
    /// each (as the network model takes them). In f64, for the check against the step
    /// limit.
    pub fn box_steps(&self, dt: f64) -> crate::Result<f64> {
        let omegas = self.frequencies()?;
        let spans = self.spans_per_cycle as f64;
        let cycles = self.cycles as f64 + self.transient_cycles as f64;
        let per = |w: f64| {
            let span = 2.0 * std::f64::consts::PI / w / spans;
            cycles * spans * ((span / dt) * (1.0 - 1e-12)).ceil().max(1.0)
        };
        let top = omegas.iter().cloned().fold(0.0, f64::max);
        let sweep = self.amplitudes.as_ref().map_or(0, |a| a.len()) as f64 * per(top);
        Ok(omegas.iter().map(|&w| per(w)).sum::<f64>() + sweep)
    }
}
