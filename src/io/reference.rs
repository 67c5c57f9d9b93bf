//! The case key reference: one table of every key a case file accepts (dotted path, type,
//! default, allowed range, one-line doc), rendered as Markdown by `lhmm-mpi --keys`.
//!
//! This table is also the schema the loader checks a case against before deserialising it
//! (unknown keys, wrong types, unknown names), so the messages a user gets and the
//! documentation cannot disagree. `tests/case_reference.rs` checks that the table lists
//! exactly the keys `Case` accepts, that the defaults match the serde defaults, that the
//! docs match the doc comments in `case.rs`, and that `docs/case-reference.md` is the
//! current rendering.

use std::fmt::Write as _;

/// The TOML type a key takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyType {
    /// A number (TOML integer or float), stored as `f64`.
    Float,
    /// A non-negative TOML integer.
    UInt,
    /// `true` or `false`.
    Bool,
    /// A string naming one of a fixed set of choices.
    Choice(&'static [&'static str]),
    /// Free text (a path, a name).
    Str,
    /// An array of non-negative integers.
    UIntArray,
    /// An array of numbers, stored as `f64`.
    FloatArray,
    /// An array of arrays of numbers (a D x D matrix, row by row).
    Matrix,
}

impl KeyType {
    /// How the type is written in the reference.
    pub fn name(&self) -> &'static str {
        match self {
            KeyType::Float => "float",
            KeyType::UInt => "integer",
            KeyType::Bool => "bool",
            KeyType::Choice(_) | KeyType::Str => "string",
            KeyType::UIntArray => "array of integers",
            KeyType::FloatArray => "array of floats",
            KeyType::Matrix => "D x D array of floats",
        }
    }
}

/// One key of the case file.
#[derive(Debug, Clone, Copy)]
pub struct KeyDoc {
    /// Dotted path; entries of an array of tables are written `flow.segments[].duration`.
    pub path: &'static str,
    /// Its TOML type.
    pub ty: KeyType,
    /// The default as TOML text; `None` if the key is required or optional without default
    /// (see `required`).
    pub default: Option<&'static str>,
    /// Whether the key must be given.
    pub required: bool,
    /// Allowed values, as a user reads them.
    pub allowed: &'static str,
    /// What the key means (the doc comment of the field in `case.rs`).
    pub doc: &'static str,
}

/// A table (section) of the case file.
#[derive(Debug, Clone, Copy)]
pub struct SectionDoc {
    /// Dotted path of the table; `flow.segments[]` is an array of tables.
    pub path: &'static str,
    /// Whether the table must be present.
    pub required: bool,
    /// Whether it is an array of tables (`[[flow.segments]]`).
    pub array: bool,
    /// What the table holds (the doc comment of the field in `case.rs`).
    pub doc: &'static str,
}

/// Every table of the case file, in the order the reference shows them.
pub const SECTIONS: &[SectionDoc] = &[
    SectionDoc {
        path: "box",
        required: true,
        array: false,
        doc: "The periodic box and its initial lattice.",
    },
    SectionDoc {
        path: "sdpd",
        required: false,
        array: false,
        doc: "The SDPD medium.",
    },
    SectionDoc {
        path: "time",
        required: false,
        array: false,
        doc: "Time stepping and run length.",
    },
    SectionDoc {
        path: "flow",
        required: false,
        array: false,
        doc: "Imposed velocity gradient (scene `shear`).",
    },
    SectionDoc {
        path: "flow.segments[]",
        required: false,
        array: true,
        doc: "A piecewise-constant gradient: each segment holds for `duration`; the last one \
              holds until the end of the run.",
    },
    SectionDoc {
        path: "output",
        required: false,
        array: false,
        doc: "What to write and how often.",
    },
    SectionDoc {
        path: "run",
        required: false,
        array: false,
        doc: "Replicas and MPI distribution.",
    },
    SectionDoc {
        path: "micro",
        required: false,
        array: false,
        doc: "The micro model driven by `shear` and `saos` and formed by `form` (absent: the \
              plain SDPD box itself).",
    },
    SectionDoc {
        path: "micro.oldroyd_b",
        required: false,
        array: false,
        doc: "Oldroyd-B parameters (model `oldroyd_b`).",
    },
    SectionDoc {
        path: "micro.dumbbell",
        required: false,
        array: false,
        doc: "Dumbbell parameters (model `dumbbell`).",
    },
    SectionDoc {
        path: "micro.network",
        required: false,
        array: false,
        doc: "Network parameters (model `network`; the SDPD medium is [box] and [sdpd]).",
    },
    SectionDoc {
        path: "micro.maxwell",
        required: false,
        array: false,
        doc: "Multi-mode Maxwell parameters (model `maxwell`, and the surrogate of \
              coupling.adaptive).",
    },
    SectionDoc {
        path: "micro.regions[]",
        required: false,
        array: true,
        doc: "Micro models by region of the film (scene `tensile`): the first region holding a \
              particle's initial position gives its model; particles outside every region run \
              micro.model.",
    },
    SectionDoc {
        path: "saos",
        required: false,
        array: false,
        doc: "Oscillatory shear (scenes `saos` and `calibrate`).",
    },
    SectionDoc {
        path: "calibrate",
        required: false,
        array: false,
        doc: "Calibration of the network's K_s and c_d against a measured G', G'' (scene \
              `calibrate`; the SAOS settings come from [saos], the network from \
              [micro.network]).",
    },
    SectionDoc {
        path: "channel",
        required: false,
        array: false,
        doc: "Start-up channel flow between walls (scene `channel`).",
    },
    SectionDoc {
        path: "coupling",
        required: false,
        array: false,
        doc: "Coupling of the macroscale to its micro simulations (macroscale scenes with a \
              [micro] model other than `none`).",
    },
    SectionDoc {
        path: "coupling.adaptive",
        required: false,
        array: false,
        doc: "Adaptive mode: every particle starts on the [micro.maxwell] surrogate and \
              creates its micro.model simulation only when its accumulated strain or its \
              strain rate exceeds a threshold.",
    },
    SectionDoc {
        path: "tensile",
        required: false,
        array: false,
        doc: "Tensile test of a film between two walls (scene `tensile`).",
    },
    SectionDoc {
        path: "macro",
        required: false,
        array: false,
        doc: "The macroscale medium of scenes `channel` and `tensile` when it differs from [sdpd] \
              (which then describes the micro SDPD box).",
    },
    SectionDoc {
        path: "checkpoint",
        required: false,
        array: false,
        doc: "When checkpoints are written and how many are kept (scene `tensile`; parallel \
              HDF5 files in `<out>/checkpoints/`, continued with `--restart FILE|latest`). A \
              SIGTERM or SIGUSR1 always writes a last checkpoint and stops with exit code 5.",
    },
    SectionDoc {
        path: "units",
        required: false,
        array: false,
        doc: "Physical units of the model units (absent: outputs in model units only): with \
              them `tensile.csv`, `saos.csv`, `stress.csv` and `summary.json` also carry SI \
              columns (`stress_pa`, `omega_rad_s`, `time_s`, ...), added after the model ones.",
    },
];

/// Scene names accepted by `scene`.
pub const SCENES: &[&str] = &[
    "equilibrium",
    "shear",
    "saos",
    "form",
    "channel",
    "tensile",
    "calibrate",
];
/// Remedies accepted by `tensile.remedy`.
pub const REMEDIES: &[&str] = &["none", "artificial_stress", "shifting"];
/// Starts accepted by `tensile.start`.
pub const STARTS: &[&str] = &["rest", "extension"];
/// Field snapshot formats accepted by `output.fields`.
pub const FIELD_FORMATS: &[&str] = &["xdmf", "vtk", "both"];
/// Kernel names accepted by `sdpd.kernel`.
pub const KERNELS: &[&str] = &["lucy", "wendland_c2"];
/// Micro model names accepted by `micro.model`.
pub const MODELS: &[&str] = &["none", "oldroyd_b", "dumbbell", "network", "maxwell"];
/// Models accepted by `micro.regions[].model`.
pub const REGION_MODELS: &[&str] = &["none", "maxwell", "oldroyd_b", "full"];
/// Spring laws accepted by `micro.dumbbell.spring`.
pub const SPRINGS: &[&str] = &["hookean", "fene_p", "fene"];

const fn key(
    path: &'static str,
    ty: KeyType,
    default: Option<&'static str>,
    allowed: &'static str,
    doc: &'static str,
) -> KeyDoc {
    KeyDoc {
        path,
        ty,
        default,
        required: false,
        allowed,
        doc,
    }
}

const fn required(
    path: &'static str,
    ty: KeyType,
    allowed: &'static str,
    doc: &'static str,
) -> KeyDoc {
    KeyDoc {
        path,
        ty,
        default: None,
        required: true,
        allowed,
        doc,
    }
}

use KeyType::*;

/// Every key of the case file, grouped by table in the order of [`SECTIONS`] (top-level
/// keys first).
pub const KEYS: &[KeyDoc] = &[
    required(
        "scene",
        Choice(SCENES),
        "`equilibrium`, `shear`, `saos`, `form`, `channel`, `tensile`, `calibrate`",
        "Which scene to run: `equilibrium`, `shear`, `saos`, `form`, `channel`, `tensile` or \
         `calibrate`.",
    ),
    key(
        "dim",
        UInt,
        Some("3"),
        "2 or 3",
        "Spatial dimension D: 2 or 3.",
    ),
    key(
        "seed",
        UInt,
        Some("12345"),
        "any integer >= 0",
        "Master seed of every random stream in the run (each replica derives its own stream).",
    ),
    // [box]
    required(
        "box.cells",
        UIntArray,
        "D entries, each >= 1; cells[k] x spacing >= 2 h, and >= sqrt(5) h where the box is sheared (shear, saos, calibrate, coupled network boxes)",
        "Lattice cells along each axis (D entries). Particle count N = product.",
    ),
    key(
        "box.spacing",
        Float,
        Some("1.0"),
        "> 0",
        "Lattice spacing [length]. Number density n = spacing^-D.",
    ),
    key(
        "box.orientation",
        Choice(&["aligned", "kraynik_reinelt"]),
        Some("\"aligned\""),
        "aligned or kraynik_reinelt (2D only)",
        "How the lattice sits against the axes: along them (aligned), or turned by the \
         Kraynik–Reinelt angle atan(1/phi) = 31.7175 deg, under which planar extension along \
         x, y maps the lattice onto itself every Hencky strain 0.9624, so that the remap keeps \
         the box wide at any strain (a micro box in a tensile neck).",
    ),
    // [sdpd]
    key(
        "sdpd.kernel",
        Choice(KERNELS),
        Some("\"lucy\""),
        "`lucy`, `wendland_c2`",
        "Kernel shape.",
    ),
    key(
        "sdpd.h",
        Float,
        Some("3.0"),
        "> 0",
        "Kernel support radius h = cutoff [length].",
    ),
    key(
        "sdpd.mass",
        Float,
        Some("1.0"),
        "> 0",
        "Particle mass m [mass].",
    ),
    key(
        "sdpd.eta",
        Float,
        Some("1.0"),
        "> 0",
        "Shear viscosity eta [mass length^(2-D) / time].",
    ),
    key(
        "sdpd.zeta",
        Float,
        Some("0.0"),
        ">= 0",
        "Bulk viscosity zeta [same units as eta].",
    ),
    key(
        "sdpd.kbt",
        Float,
        Some("1.0"),
        ">= 0",
        "Thermal energy kBT [energy]; 0 switches the thermal noise off.",
    ),
    key(
        "sdpd.c",
        Float,
        Some("10.0"),
        "> 0",
        "Artificial sound speed c of the Tait equation [length/time].",
    ),
    key(
        "sdpd.rho0",
        Float,
        None,
        "> 0",
        "Reference mass density rho0 [mass/length^D]; default: mass x lattice number density.",
    ),
    key(
        "sdpd.p_background",
        Float,
        Some("0.0"),
        "finite",
        "Background pressure p_b added to the Tait pressure [pressure].",
    ),
    // [time]
    key(
        "time.dt",
        Float,
        None,
        "> 0 (a normal number), at most the stability limits unless `allow_dt_above_limit`; \
         the run's steps (run length / dt) at most 10^12",
        "Time step [time]. Absent: the code picks `dt_factor` x the smallest stability limit.",
    ),
    key(
        "time.dt_factor",
        Float,
        Some("1.0"),
        "(0, 1]",
        "Safety factor on the automatic time step, in (0, 1].",
    ),
    key(
        "time.allow_dt_above_limit",
        Bool,
        Some("false"),
        "`true`, `false`",
        "Accept a `dt` above a stability limit (at your own risk).",
    ),
    key(
        "time.steps",
        UInt,
        None,
        "1 to 10^12; exactly one of `steps`, `t_end` for scenes `equilibrium`, `shear`; \
         neither for `saos`, `form`",
        "Number of steps.",
    ),
    key(
        "time.t_end",
        Float,
        None,
        "> 0, t_end/dt at most 10^12 steps; exactly one of `steps`, `t_end` for scenes \
         `equilibrium`, `shear`; neither for `saos`, `form`",
        "Simulated end time [time] (steps = ceil(t_end/dt)).",
    ),
    key(
        "time.t_average_from",
        Float,
        Some("0.0"),
        ">= 0 and < run length",
        "Simulated time discarded before averages start [time].",
    ),
    // [flow]
    key(
        "flow.shear_rate",
        Float,
        None,
        "finite; at most one of `shear_rate`, `gradient`, `segments`",
        "Convenience for simple shear: L_xy = shear_rate [1/time], flow along x, gradient along y.",
    ),
    key(
        "flow.gradient",
        Matrix,
        None,
        "D x D, finite, traceless",
        "A constant full D x D gradient, row by row [1/time].",
    ),
    // [[flow.segments]]
    required(
        "flow.segments[].duration",
        Float,
        "> 0",
        "How long this gradient holds [time].",
    ),
    required(
        "flow.segments[].gradient",
        Matrix,
        "D x D, finite, traceless",
        "Full D x D gradient, row by row [1/time].",
    ),
    // [output]
    key(
        "output.thermo_every",
        UInt,
        Some("10"),
        ">= 1",
        "Write a `thermo.csv` row every this many steps.",
    ),
    key(
        "output.stress_every",
        UInt,
        Some("10"),
        ">= 1",
        "Write a `stress.csv` row every this many steps (each row is the mean over the rows' span).",
    ),
    key(
        "output.progress_seconds",
        Float,
        Some("10.0"),
        "> 0",
        "Log progress (with ETA) at most every this many wall-clock seconds.",
    ),
    key(
        "output.fields",
        Choice(FIELD_FORMATS),
        Some("\"xdmf\""),
        "`xdmf`, `vtk`, `both`",
        "Format of the field snapshots of scene `tensile`: `xdmf` (`fields-NNNN.h5` and \
         `fields.xdmf` for ParaView), `vtk` (legacy `fields-NNNN.vtk`) or `both`.",
    ),
    key(
        "output.micro_boxes",
        UIntArray,
        Some("[]"),
        "ids of macro fluid particles (0 to fluid count - 1), each once; a coupled scene with \
         model `network`",
        "Macro particles whose micro simulation box is written (`micro-<id>-NNNN.h5` and \
         `micro-<id>.xdmf`; model `network`).",
    ),
    key(
        "output.micro_box_every",
        Float,
        None,
        "> 0; required when `micro_boxes` is not empty",
        "Simulated time between micro box snapshots [time] (needed with `micro_boxes`).",
    ),
    // [run]
    key(
        "run.replicas",
        UInt,
        Some("1"),
        "1 to 10000",
        "Independent replicas of the box (own random streams), spread over the ranks.",
    ),
    key(
        "run.macro_ranks",
        UInt,
        None,
        "1 to the number of ranks",
        "Ranks of the macro group (absent: all ranks for a Newtonian macroscale, rank 0 alone \
         when it is coupled to micro simulations).",
    ),
    // [micro]
    required(
        "micro.model",
        Choice(MODELS),
        "`none`, `oldroyd_b`, `dumbbell`, `network`, `maxwell`; the model's own table must \
         be given (none for `none`), no other but [micro.maxwell] with coupling.adaptive",
        "Model name: `none`, `oldroyd_b`, `dumbbell`, `network` or `maxwell`.",
    ),
    // [micro.oldroyd_b]
    required(
        "micro.oldroyd_b.eta_p",
        Float,
        "> 0",
        "Polymer viscosity eta_p [viscosity].",
    ),
    required(
        "micro.oldroyd_b.lambda",
        Float,
        "> 0",
        "Relaxation time lambda [time].",
    ),
    // [micro.dumbbell]
    key(
        "micro.dumbbell.count",
        UInt,
        Some("2000"),
        "1 to 10000000",
        "Dumbbells in the ensemble.",
    ),
    required(
        "micro.dumbbell.eta_p",
        Float,
        "> 0",
        "Polymer viscosity eta_p = n kBT lambda [viscosity].",
    ),
    required(
        "micro.dumbbell.lambda",
        Float,
        "> 0",
        "Relaxation time lambda = zeta/(4H) [time].",
    ),
    key(
        "micro.dumbbell.kbt",
        Float,
        Some("1.0"),
        "> 0",
        "Thermal energy kBT [energy].",
    ),
    key(
        "micro.dumbbell.spring",
        Choice(SPRINGS),
        Some("\"hookean\""),
        "`hookean`, `fene_p`, `fene`",
        "Spring law.",
    ),
    key(
        "micro.dumbbell.b",
        Float,
        Some("50.0"),
        "> 0; >= 3 for `fene_p` and `fene`",
        "FENE extensibility b = H Q0^2 / kBT (FENE and FENE-P only).",
    ),
    key(
        "micro.dumbbell.dt",
        Float,
        None,
        "> 0 and < lambda/2",
        "Time step [time]; absent: lambda/100.",
    ),
    // [micro.network]
    required(
        "micro.network.phi_gel",
        Float,
        "[0, 1]",
        "Gel fraction phi_gel = N_G / N, in [0, 1].",
    ),
    required(
        "micro.network.c_d",
        UInt,
        "1 to 12",
        "Crosslinking degree c_d: most bonds per gel particle.",
    ),
    required(
        "micro.network.k_s",
        Float,
        "> 0",
        "Morse bond strength K_s [energy].",
    ),
    key(
        "micro.network.r0",
        Float,
        Some("1.0"),
        "> 0",
        "Morse equilibrium length r0 [length].",
    ),
    required(
        "micro.network.r_c",
        Float,
        "> 1; r_c x r0 < half the smallest box width",
        "Bond-breaking distance r_c in units of r0 (> 1).",
    ),
    key(
        "micro.network.capture",
        Float,
        None,
        "> 0 and <= r_c x r0",
        "Capture distance for bonding during formation [length]; absent: r0.",
    ),
    key(
        "micro.network.target_bonds_per_gel",
        Float,
        None,
        "[0, c_d]",
        "Formation stops at this mean number of bonds per gel particle; absent: c_d.",
    ),
    key(
        "micro.network.equilibration_time",
        Float,
        Some("5.0"),
        ">= 0",
        "Fluid equilibration before bonding starts [time].",
    ),
    key(
        "micro.network.formation_time",
        Float,
        Some("50.0"),
        ">= 0",
        "Longest formation time [time].",
    ),
    key(
        "micro.network.load",
        Str,
        None,
        "non-empty path of a valid saved realization of this case (checked completely: \
         indices, lengths, cell, random stream, finite values); not with scene `form`",
        "Load a saved realization instead of forming one; `{r}` is replaced by the replica \
         index (e.g. `runs/form/network-r{r}.json`).",
    ),
    // [micro.maxwell]
    key(
        "micro.maxwell.saos",
        Str,
        None,
        "a CSV file with columns omega, g_storage, g_loss (each > 0, at least 2 rows); not \
         with g, lambda",
        "SAOS curve the modes are fitted to, e.g. the `saos.csv` of the full model's SAOS case \
         (columns omega,g_storage,g_loss, micro units); a relative path is taken from the case \
         file's directory.",
    ),
    key(
        "micro.maxwell.g",
        FloatArray,
        Some("[]"),
        "each >= 0, as many as lambda; not with saos",
        "Moduli G_k of given modes [stress] (instead of saos; with lambda).",
    ),
    key(
        "micro.maxwell.lambda",
        FloatArray,
        Some("[]"),
        "each > 0",
        "Relaxation times lambda_k of given modes [time].",
    ),
    key(
        "micro.maxwell.eta_s",
        Float,
        Some("0.0"),
        ">= 0; not with saos (the fit has its own)",
        "Newtonian viscosity eta_s besides the given modes [viscosity].",
    ),
    // [[micro.regions]]
    required(
        "micro.regions[].model",
        Choice(REGION_MODELS),
        "`none`, `maxwell` (needs [micro.maxwell]), `oldroyd_b` (needs [micro.oldroyd_b]), \
         `full`",
        "Model of the region's particles: `none`, `maxwell` (needs [micro.maxwell]), \
         `oldroyd_b` (needs [micro.oldroyd_b]) or `full` (micro.model, adaptive with \
         coupling.adaptive).",
    ),
    required(
        "micro.regions[].y_min",
        Float,
        "finite",
        "Lower bound of the initial y [length].",
    ),
    required(
        "micro.regions[].y_max",
        Float,
        "finite, > y_min",
        "Upper bound of the initial y [length].",
    ),
    key(
        "micro.regions[].x_min",
        Float,
        None,
        "finite",
        "Lower bound of the initial x [length]; absent: no bound.",
    ),
    key(
        "micro.regions[].x_max",
        Float,
        None,
        "finite, > x_min",
        "Upper bound of the initial x [length]; absent: no bound.",
    ),
    // [saos]
    key(
        "saos.gamma0",
        Float,
        Some("0.05"),
        "(0, 10]",
        "Strain amplitude gamma0.",
    ),
    key(
        "saos.omegas",
        FloatArray,
        None,
        "non-empty, each > 0; exactly one of `omegas` and the range \
         `omega_min`, `omega_max`, `n_omega`",
        "Angular frequencies [1/time]; alternatively omega_min, omega_max, n_omega.",
    ),
    key(
        "saos.omega_min",
        Float,
        None,
        "> 0; together with `omega_max`, `n_omega`",
        "Lowest frequency of a log range [1/time].",
    ),
    key(
        "saos.omega_max",
        Float,
        None,
        "> `omega_min`; together with `omega_min`, `n_omega`",
        "Highest frequency of a log range [1/time].",
    ),
    key(
        "saos.n_omega",
        UInt,
        None,
        "1 to 10000; together with `omega_min`, `omega_max`",
        "Frequencies in the log range.",
    ),
    key(
        "saos.cycles",
        UInt,
        Some("4"),
        "1 to 1000000",
        "Measured cycles per frequency.",
    ),
    key(
        "saos.transient_cycles",
        UInt,
        Some("1"),
        "0 to 1000000",
        "Cycles discarded as transient before measuring.",
    ),
    key(
        "saos.spans_per_cycle",
        UInt,
        Some("50"),
        "8 to 1000000; (transient_cycles + cycles) x spans_per_cycle x (frequencies + \
         amplitudes) at most 10^12",
        "Spans (stress samples) per cycle.",
    ),
    key(
        "saos.amplitudes",
        FloatArray,
        None,
        "non-empty, each in (0, 10]",
        "Optional strain amplitudes of a linearity check at the highest frequency.",
    ),
    // [calibrate]
    required(
        "calibrate.measured",
        Str,
        "a readable CSV with a header naming omega, g_storage, g_loss; >= 2 rows, each \
         value > 0; covering the SAOS frequencies after omega_scale",
        "CSV file of the measured moduli with columns omega,g_storage,g_loss (any units, see \
         g_scale and omega_scale); a relative path is taken from the case file's directory.",
    ),
    required(
        "calibrate.k_s",
        FloatArray,
        "each > 0, at least 2 distinct values",
        "Bond strengths K_s of the sweep [energy] (they replace micro.network.k_s).",
    ),
    required(
        "calibrate.c_d",
        UIntArray,
        "non-empty, each 1 to 12",
        "Crosslinking degrees c_d of the sweep (they replace micro.network.c_d).",
    ),
    key(
        "calibrate.phi_gel",
        FloatArray,
        None,
        "non-empty, each in (0, 1], each once",
        "Gel volume fractions phi_gel of the sweep, e.g. within the measured gel content's \
         uncertainty (absent: micro.network.phi_gel alone).",
    ),
    key(
        "calibrate.eta",
        FloatArray,
        None,
        "non-empty, each > 0, each once",
        "Viscosities of the micro SDPD medium of the sweep [micro viscosity] (they replace \
         sdpd.eta; absent: sdpd.eta alone). The medium changes the shape of G''/G', not only \
         its time scale (docs/loss-tangent.md).",
    ),
    key(
        "calibrate.g_scale",
        Float,
        None,
        "> 0",
        "Model stress per measured stress unit: G_model = g_scale x G_measured (absent: \
         fitted).",
    ),
    key(
        "calibrate.omega_scale",
        Float,
        None,
        "> 0",
        "Model frequency per measured frequency unit: omega_model = omega_scale x \
         omega_measured (absent: fitted).",
    ),
    key(
        "calibrate.sweep_from",
        Str,
        None,
        "a calibration-realizations.csv whose rows are exactly this case's sweep",
        "A `calibration-realizations.csv` of an earlier calibration with the same sweep, \
         frequencies and realizations: its results are fitted instead of simulating the sweep \
         again (e.g. against another measured curve); a relative path is taken from the case \
         file's directory.",
    ),
    key(
        "calibrate.tensile_case",
        Str,
        None,
        "a case file of scene `tensile` with micro.model = \"network\"",
        "A tensile case written as `calibrated-tensile.toml` with the chosen micro.network \
         k_s, c_d and phi_gel; a relative path is taken from the case file's directory.",
    ),
    // [channel]
    key(
        "channel.height",
        Float,
        Some("1.0"),
        "> 0",
        "Gap H between the wall surfaces [length].",
    ),
    key(
        "channel.ny",
        UInt,
        Some("16"),
        "4 to 10000",
        "Fluid particle layers across the gap.",
    ),
    key(
        "channel.wall_speed",
        Float,
        Some("0.0"),
        "finite; with body_force, not both zero",
        "Speed of the top wall along x from t = 0 (start-up Couette) [length/time].",
    ),
    key(
        "channel.body_force",
        Float,
        Some("0.0"),
        "finite; with wall_speed, not both zero",
        "Body acceleration along x from t = 0 (start-up Poiseuille) [length/time^2].",
    ),
    required(
        "channel.times",
        FloatArray,
        "non-empty, each > 0, increasing",
        "Times at which `profile.csv` gets a velocity profile, increasing [time].",
    ),
    // [coupling]
    required(
        "coupling.t_coupling",
        Float,
        "> 0, at most the run length",
        "Coupling interval: the macro gradient is held and each micro simulation advances this \
         long [time].",
    ),
    key(
        "coupling.alpha",
        Float,
        None,
        "> 0; give alpha or beta",
        "Stress scale alpha of pi_p = alpha tau_m <pi'_p> (give alpha or beta).",
    ),
    key(
        "coupling.beta",
        Float,
        None,
        "in (0, 1); give alpha or beta",
        "Polymer viscosity ratio beta = eta_p/(eta + eta_p), eta = sdpd.eta; then alpha = beta \
         eta/((1 - beta) eta'_p).",
    ),
    key(
        "coupling.eta_p_micro",
        Float,
        None,
        "> 0",
        "Zero-shear polymer viscosity eta'_p of the micro model (measured by the micro `shear` \
         scene); needed with beta for model `network`, known for the others.",
    ),
    key(
        "coupling.eta_p_micro_for",
        Str,
        None,
        "any text (scene `calibrate` writes the network's fingerprint)",
        "The network eta_p_micro was measured for, as `Case::network_fingerprint` writes it \
         (scene `calibrate` records it); `--check` says when the case's network is another.",
    ),
    key(
        "coupling.tau_m",
        Float,
        None,
        "> 0; not with gamma_dot_max",
        "Rate scale tau_m = gamma_dot_max/gamma_dot'_max: micro gradients are macro ones \
         divided by tau_m (absent: from the two rates below, else 1).",
    ),
    key(
        "coupling.gamma_dot_max",
        Float,
        None,
        "> 0; with micro_gamma_dot_max",
        "Largest macro rate of the scene gamma_dot_max [1/time]; with micro_gamma_dot_max it \
         gives tau_m.",
    ),
    key(
        "coupling.micro_gamma_dot_max",
        Float,
        None,
        "> 0; with gamma_dot_max",
        "Largest rate gamma_dot'_max at which the micro model is to be driven [1/micro \
         time]; with gamma_dot_max it gives tau_m.",
    ),
    key(
        "coupling.realizations",
        UInt,
        Some("5"),
        "1 to 1000",
        "Independent network realizations assigned at random to the macro particles.",
    ),
    key(
        "coupling.filter_time",
        Float,
        Some("0.0"),
        ">= 0; 0 is off",
        "Time constant tau_f of the exponential filter on the coupled polymer stress [time] \
         (0: off): each interval the stress moves by w = 1 - exp(-t_coupling/tau_f) towards \
         the new micro average, which cuts the variance of independent noise by w/(2 - w) and \
         makes the stress lag a ramp by about tau_f - t_coupling/2.",
    ),
    key(
        "coupling.fail_particle",
        UInt,
        None,
        "a macro particle id",
        "For testing the failure path: the micro simulation of this macro particle fails.",
    ),
    key(
        "coupling.fail_time",
        Float,
        Some("0.0"),
        ">= 0",
        "For testing: the time from which `fail_particle` fails [time].",
    ),
    // [coupling.adaptive]
    key(
        "coupling.adaptive.strain",
        Float,
        None,
        "> 0; strain or rate (or both) must be given",
        "Accumulated equivalent strain (macro units) beyond which a particle switches; absent: \
         no strain threshold.",
    ),
    key(
        "coupling.adaptive.rate",
        Float,
        None,
        "> 0",
        "Equivalent strain rate (macro units) beyond which a particle switches [1/time]; \
         absent: no rate threshold.",
    ),
    // [tensile]
    key(
        "tensile.width",
        Float,
        Some("1.0"),
        "> 0",
        r#"Initial film width d0 [length]; or with a unit, "5 mm" (m, cm, mm, um; needs units.length)."#,
    ),
    key(
        "tensile.length",
        Float,
        Some("4.0"),
        "> 0, at least 4 particle rows and 2 h",
        r#"Gauge length L0 between the wall surfaces [length]; or with a unit, "5 mm" (needs units.length)."#,
    ),
    key(
        "tensile.nx",
        UInt,
        Some("10"),
        "2 to 10000, and nx >= h_factor (film at least one kernel radius wide)",
        "Fluid particles across the width (spacing dx = width / nx).",
    ),
    key(
        "tensile.h_factor",
        Float,
        Some("3.0"),
        "(1, 6]",
        "Kernel support radius in particle spacings (h = h_factor dx).",
    ),
    required(
        "tensile.pull_speed",
        Float,
        "> 0 and <= 0.1 sdpd.c (Mach number <= 0.1)",
        r#"Pull speed V of the top wall along +y [length/time]; or with a unit, "0.01 mm/s" (length/s, /min, /h; needs units.length and units.time), or as the strain rate V/L0, "0.002 1/s" (needs units.time)."#,
    ),
    key(
        "tensile.eta_p",
        Float,
        Some("0.0"),
        ">= 0",
        "Constant polymer viscosity eta_p, polymer stress eta_p (L + L^T) from the corrected \
         velocity gradient [viscosity]; 0: no polymer stress.",
    ),
    key(
        "tensile.wall_layers",
        UInt,
        Some("0"),
        "0, or layers x dy >= h",
        "Lattice layers per wall; 0: one kernel radius (ceil(h / dy)).",
    ),
    key(
        "tensile.start",
        Choice(STARTS),
        Some("\"rest\""),
        "`rest`, `extension`",
        "How the fluid starts: `rest` (the walls start impulsively) or `extension` (in the \
         homogeneous extension V/L0 at constant volume, no start-up transient).",
    ),
    key(
        "tensile.remedy",
        Choice(REMEDIES),
        Some("\"shifting\""),
        "`none`, `artificial_stress`, `shifting`",
        "Tensile-instability remedy: `none`, `artificial_stress` or `shifting`.",
    ),
    key(
        "tensile.epsilon",
        Float,
        Some("0.2"),
        "[0, 2]",
        "Artificial-stress strength epsilon (remedy `artificial_stress`).",
    ),
    key(
        "tensile.exponent",
        UInt,
        Some("4"),
        "1 to 12",
        "Artificial-stress exponent n of (W(r)/W(dx))^n (remedy `artificial_stress`).",
    ),
    key(
        "tensile.shift_coefficient",
        Float,
        Some("2.0"),
        "(0, 20]",
        "Particle-shifting coefficient A (remedy `shifting`).",
    ),
    key(
        "tensile.final_strain",
        Float,
        Some("2.0"),
        "(0, 20]",
        "Strain at which the run ends.",
    ),
    key(
        "tensile.sample_strain",
        Float,
        Some("0.01"),
        "(0, final_strain]",
        "Strain between rows of `tensile.csv`.",
    ),
    key(
        "tensile.measured",
        Str,
        None,
        "a readable CSV with a header naming strain and stress_pa (needs units.stress) or stress; >= 2 rows, strains increasing",
        "A measured tensile curve to compare with (CSV `strain,stress_pa` in Pa, which needs \
         units.stress, or `strain,stress` in model units): `summary.json` gets \
         `final.measured_comparison`; a relative path is taken from the case file's directory.",
    ),
    key(
        "tensile.snapshot_strains",
        FloatArray,
        Some("[]"),
        "each in [0, 20], increasing",
        "Strains at which field snapshots (see `output.fields`) are written, increasing (those \
         beyond final_strain are taken when a restart extends the run).",
    ),
    key(
        "tensile.min_distance",
        Float,
        Some("0.3"),
        "(0, 1)",
        "Clumping guard: smallest allowed pair distance in particle spacings.",
    ),
    key(
        "tensile.density_min",
        Float,
        Some("0.5"),
        "(0, 1)",
        "Clumping guard: smallest allowed fluid density over the initial density.",
    ),
    key(
        "tensile.density_max",
        Float,
        Some("2.0"),
        "> 1",
        "Clumping guard: largest allowed fluid density over the initial density.",
    ),
    // [macro]
    key(
        "macro.kernel",
        Choice(KERNELS),
        None,
        "`lucy`, `wendland_c2`",
        "Kernel of the macroscale (absent: sdpd.kernel).",
    ),
    key(
        "macro.eta",
        Float,
        None,
        "> 0",
        "Macroscale (solvent) shear viscosity eta [viscosity] (absent: sdpd.eta).",
    ),
    key(
        "macro.zeta",
        Float,
        None,
        ">= 0",
        "Macroscale bulk viscosity zeta [viscosity] (absent: sdpd.zeta).",
    ),
    key(
        "macro.c",
        Float,
        None,
        "> 0",
        "Macroscale artificial sound speed c [length/time] (absent: sdpd.c).",
    ),
    key(
        "macro.rho0",
        Float,
        None,
        "> 0",
        "Macroscale reference mass density rho0 (absent: sdpd.rho0, else 1).",
    ),
    key(
        "macro.p_background",
        Float,
        None,
        "finite",
        "Macroscale background pressure of the Tait equation (absent: sdpd.p_background).",
    ),
    // [checkpoint]
    key(
        "checkpoint.every",
        Float,
        None,
        "> 0",
        "Simulated time between checkpoints (absent: none by simulated time); written at the \
         first step end past each multiple, so it never changes the steps.",
    ),
    key(
        "checkpoint.every_wall",
        Float,
        Some("1800.0"),
        "> 0",
        "Wall-clock seconds between checkpoints (rank 0's clock decides for all).",
    ),
    key(
        "checkpoint.keep",
        UInt,
        Some("2"),
        "1 to 1000",
        "Complete checkpoints kept (the newest); a crash never removes the last good one.",
    ),
    key(
        "checkpoint.at_end",
        Bool,
        Some("true"),
        "true or false",
        "Write a checkpoint when the run ends, so that it can be extended (raise \
         tensile.final_strain and pass --restart latest).",
    ),
    // [units]
    key(
        "units.length",
        Float,
        None,
        "finite, > 0",
        "One model length unit in metres [m per model length].",
    ),
    key(
        "units.time",
        Float,
        None,
        "finite, > 0",
        "One model time unit in seconds [s per model time]; angular frequencies convert as \
         omega [rad/s] = omega_model / time.",
    ),
    key(
        "units.stress",
        Float,
        None,
        "finite, > 0",
        "One model stress unit in pascals [Pa per model stress] (a coupled film: the micro \
         unit over coupling.alpha; see README \"Physical units\").",
    ),
];

/// The key with this dotted path (array entries written `flow.segments[].duration`).
pub fn find_key(path: &str) -> Option<&'static KeyDoc> {
    KEYS.iter().find(|k| k.path == path)
}

/// The table with this dotted path.
pub fn find_section(path: &str) -> Option<&'static SectionDoc> {
    SECTIONS.iter().find(|s| s.path == path)
}

/// The dotted path of the table holding `path` (`""` for top-level keys).
pub fn parent(path: &str) -> &str {
    path.rfind('.').map_or("", |i| &path[..i])
}

/// The last component of a dotted path.
pub fn leaf(path: &str) -> &str {
    path.rfind('.').map_or(path, |i| &path[i + 1..])
}

/// The names allowed directly inside the table `section` (`""` = top level): its keys and
/// its sub-tables, in reference order.
pub fn allowed_in(section: &str) -> Vec<&'static str> {
    let keys = KEYS.iter().map(|k| k.path);
    let tables = SECTIONS.iter().map(|s| s.path);
    let mut names: Vec<&'static str> = Vec::new();
    for p in keys.chain(tables) {
        if parent(p) == section {
            let name = leaf(p).trim_end_matches("[]");
            if !names.contains(&name) {
                names.push(name);
            }
        }
    }
    names
}

/// Markdown for a table cell: pipes escaped.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

fn header(section: &str, array: bool) -> String {
    if array {
        format!("[[{}]]", section.trim_end_matches("[]"))
    } else {
        format!("[{section}]")
    }
}

fn render_keys(out: &mut String, section: &str) {
    out.push_str("| key | type | default | allowed | meaning |\n");
    out.push_str("|---|---|---|---|---|\n");
    for k in KEYS.iter().filter(|k| parent(k.path) == section) {
        let default = match (k.default, k.required) {
            (Some(d), _) => format!("`{d}`"),
            (None, true) => "required".to_string(),
            (None, false) => "absent".to_string(),
        };
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} | {} |",
            k.path,
            k.ty.name(),
            cell(&default),
            cell(k.allowed),
            cell(k.doc)
        );
    }
}

/// The key reference as Markdown. `docs/case-reference.md` is exactly this text
/// (regenerate with `lhmm-mpi --keys > docs/case-reference.md`).
pub fn markdown() -> String {
    let mut out = String::new();
    out.push_str("# Case file reference\n\n");
    out.push_str(
        "<!-- Generated by `lhmm-mpi --keys > docs/case-reference.md` from \
         src/io/reference.rs; do not edit by hand. -->\n\n",
    );
    out.push_str(
        "A case is one TOML file of at most 16 MiB, in UTF-8. Unknown keys, wrong types and \
         out-of-range values are errors that name the key (exit code 2), as are a case file \
         that is missing, bigger or not text (naming the file). No run may take more than \
         10^12 steps in one box (`time.steps`, and a run length over the time step). Any key \
         can be overridden on the command line with `--set key.path=value` (the value is \
         read as TOML; a bare word is a string). \"absent\" means the key is optional and \
         has no default value; its meaning says what happens then.\n\n",
    );
    out.push_str("## Top level\n\n");
    render_keys(&mut out, "");
    for s in SECTIONS {
        let _ = write!(
            out,
            "\n## `{}`{}\n\n{}\n\n",
            header(s.path, s.array),
            if s.required { " (required)" } else { "" },
            s.doc
        );
        render_keys(&mut out, s.path);
    }
    out
}
