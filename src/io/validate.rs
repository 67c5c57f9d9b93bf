//! Checking a case: first the raw TOML table against the key reference (unknown keys,
//! wrong types, unknown names, missing keys — each error names the dotted key), then the
//! typed [`Case`] value by value ([`Case::validate`]).

use super::case::{
    AdaptiveSpec, CalibrateSpec, Case, DumbbellSpec, FlowSegment, MaxwellSpec, MicroSpec,
    ModelKind, NetworkSpec, RegionModel, SaosSpec, SceneKind, SpringKind, TensileSpec,
};
use super::reference;
use crate::keys::KeyType;
use crate::sdpd::timestep::MAX_STEPS;
use crate::{Error, Result};
use toml::{Table, Value};

// ---------------------------------------------------------------------------------------
// Structural check of the raw table.
// ---------------------------------------------------------------------------------------

/// Check a parsed case table against the key reference: every key is known, has the right
/// type and (for names) an allowed value, and every required key is present.
pub fn check_table(table: &Table) -> Result<()> {
    check_section(table, "", "")
}

/// `schema` is the reference path of the table (`flow.segments[]`), `shown` the path the
/// user sees (`flow.segments[1]`).
fn check_section(table: &Table, schema: &str, shown: &str) -> Result<()> {
    let join = |base: &str, k: &str| {
        if base.is_empty() {
            k.to_string()
        } else {
            format!("{base}.{k}")
        }
    };
    for (k, v) in table {
        let schema_path = join(schema, k);
        let shown_path = join(shown, k);
        if let Some(key) = reference::find_key(&schema_path) {
            check_type(&shown_path, key.ty, v)?;
        } else if let Some(section) = reference::find_section(&schema_path) {
            check_sub_table(&section.path, &shown_path, v)?;
        } else if let Some(section) = reference::find_section(&format!("{schema_path}[]")) {
            check_sub_table(&section.path, &shown_path, v)?;
        } else {
            let allowed = reference::allowed_in(schema).join(", ");
            let place = if schema.is_empty() {
                "allowed top-level keys".to_string()
            } else {
                format!("allowed keys in [{shown}]")
            };
            return Err(Error::case(
                &shown_path,
                format!("unknown key `{shown_path}`; {place}: {allowed}"),
            ));
        }
    }
    let all = reference::schema();
    for key in all
        .keys
        .iter()
        .filter(|k| k.required && reference::parent(&k.path) == schema)
    {
        let name = reference::leaf(&key.path);
        if !table.contains_key(name) {
            let shown_path = join(shown, name);
            return Err(Error::case(
                &shown_path,
                format!(
                    "missing required key `{shown_path}` ({}: {}); allowed: {}",
                    key.ty.name(),
                    key.doc,
                    key.allowed
                ),
            ));
        }
    }
    for section in all
        .sections
        .iter()
        .filter(|s| s.required && reference::parent(&s.path) == schema)
    {
        let name = reference::leaf(&section.path);
        if !table.contains_key(name) {
            let shown_path = join(shown, name);
            let needs: Vec<String> = all
                .keys
                .iter()
                .filter(|k| reference::parent(&k.path) == section.path)
                .filter(|k| k.required || k.path == "time.steps" || k.path == "time.t_end")
                .map(|k| format!("`{}`", k.path))
                .collect();
            return Err(Error::case(
                &shown_path,
                format!(
                    "missing required table [{shown_path}] ({}); it needs {}",
                    section.doc,
                    needs.join(" or ")
                ),
            ));
        }
    }
    Ok(())
}

/// A table (`[sdpd]`) or an array of tables (`[[flow.segments]]`).
fn check_sub_table(section: &str, shown: &str, v: &Value) -> Result<()> {
    if let Some(schema) = section.strip_suffix("[]") {
        let Value::Array(items) = v else {
            return Err(wrong_type(shown, "an array of tables", v));
        };
        for (i, item) in items.iter().enumerate() {
            let shown_i = format!("{shown}[{i}]");
            let Value::Table(t) = item else {
                return Err(wrong_type(&shown_i, "a table", item));
            };
            check_section(t, &format!("{schema}[]"), &shown_i)?;
        }
        Ok(())
    } else {
        match v {
            Value::Table(t) => check_section(t, section, shown),
            other => Err(wrong_type(shown, "a table", other)),
        }
    }
}

/// A TOML value described for a user: its type and (short) text.
fn describe(v: &Value) -> String {
    let article = match v {
        Value::Integer(_) | Value::Array(_) => "an",
        _ => "a",
    };
    let text = v.to_string();
    if text.len() <= 40 {
        format!("{article} {} ({text})", v.type_str())
    } else {
        format!("{article} {}", v.type_str())
    }
}

fn wrong_type(key: &str, expected: &str, found: &Value) -> Error {
    Error::case(
        key,
        format!("expected {expected}, found {}", describe(found)),
    )
}

fn check_number(key: &str, v: &Value) -> Result<()> {
    match v {
        Value::Float(_) | Value::Integer(_) => Ok(()),
        other => Err(wrong_type(key, "a number", other)),
    }
}

fn check_uint(key: &str, v: &Value) -> Result<()> {
    match v {
        Value::Integer(i) if *i >= 0 => Ok(()),
        Value::Integer(i) => Err(Error::case(
            key,
            format!("expected a non-negative integer, found {i}"),
        )),
        other => Err(wrong_type(key, "an integer", other)),
    }
}

fn check_type(key: &str, ty: KeyType, v: &Value) -> Result<()> {
    match ty {
        KeyType::Float => check_number(key, v),
        KeyType::UInt => check_uint(key, v),
        KeyType::Bool => match v {
            Value::Boolean(_) => Ok(()),
            other => Err(wrong_type(key, "a boolean (true or false)", other)),
        },
        KeyType::Choice(names) => match v {
            Value::String(s) if names.contains(&s.as_str()) => Ok(()),
            Value::String(s) => Err(Error::case(
                key,
                format!("unknown name `{s}`; allowed: {}", names.join(", ")),
            )),
            other => Err(wrong_type(
                key,
                &format!("a string (one of {})", names.join(", ")),
                other,
            )),
        },
        KeyType::Str => match v {
            Value::String(_) => Ok(()),
            other => Err(wrong_type(key, "a string", other)),
        },
        KeyType::FloatArray => {
            let Value::Array(items) = v else {
                return Err(wrong_type(key, "an array of numbers", v));
            };
            items
                .iter()
                .enumerate()
                .try_for_each(|(i, x)| check_number(&format!("{key}[{i}]"), x))
        }
        KeyType::UIntArray => {
            let Value::Array(items) = v else {
                return Err(wrong_type(key, "an array of integers", v));
            };
            items
                .iter()
                .enumerate()
                .try_for_each(|(i, x)| check_uint(&format!("{key}[{i}]"), x))
        }
        KeyType::Matrix => {
            let Value::Array(rows) = v else {
                return Err(wrong_type(key, "an array of rows (arrays of numbers)", v));
            };
            for (i, row) in rows.iter().enumerate() {
                let Value::Array(xs) = row else {
                    return Err(wrong_type(
                        &format!("{key}[{i}]"),
                        "a row (an array of numbers)",
                        row,
                    ));
                };
                for (j, x) in xs.iter().enumerate() {
                    check_number(&format!("{key}[{i}][{j}]"), x)?;
                }
            }
            Ok(())
        }
    }
}

// ---------------------------------------------------------------------------------------
// Value checks of the typed case.
// ---------------------------------------------------------------------------------------

fn finite(key: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::case(
            key,
            format!("must be a finite number, got {v}"),
        ))
    }
}

/// At most `hi`, a limit of the code (`why` says which).
fn at_most(key: &str, v: u64, hi: u64, why: &str) -> Result<()> {
    if v <= hi {
        Ok(())
    } else {
        Err(Error::case(
            key,
            format!("must be at most {hi} ({why}), got {v}"),
        ))
    }
}

/// A velocity gradient: `dim` x `dim`, finite, traceless within 1e-12 x max|L_ab|.
fn gradient(key: &str, rows: &[Vec<f64>], dim: usize) -> Result<()> {
    if rows.len() != dim || rows.iter().any(|r| r.len() != dim) {
        let shape: Vec<String> = rows.iter().map(|r| r.len().to_string()).collect();
        return Err(Error::case(
            key,
            format!(
                "must be a {dim} x {dim} matrix (dim = {dim}), row by row; got {} rows of lengths [{}]",
                rows.len(),
                shape.join(", ")
            ),
        ));
    }
    for (i, row) in rows.iter().enumerate() {
        for (j, &x) in row.iter().enumerate() {
            finite(&format!("{key}[{i}][{j}]"), x)?;
        }
    }
    let trace: f64 = (0..dim).map(|i| rows[i][i]).sum();
    let scale = rows.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
    let tol = 1e-12 * scale;
    if trace.abs() > tol {
        return Err(Error::case(
            key,
            format!(
                "velocity gradient must be traceless (incompressible cell: volume preserved); \
                 trace = {trace:e}, allowed |trace| <= 1e-12 x max|L_ab| = {tol:e}"
            ),
        ));
    }
    Ok(())
}

impl Case {
    /// Check every value of the case and their consistency. Each error names the dotted
    /// key, the bad value and the allowed range. (Time-step stability limits are checked by
    /// `scene::plan`, which knows the physics.)
    pub fn validate(&self) -> Result<()> {
        // Every key's own range (declared on its field in io::case), then what the keys
        // say together.
        crate::keys::Keys::check(self, "")?;
        self.validate_box()?;
        self.validate_sdpd()?;
        self.validate_time()?;
        self.validate_flow()?;
        self.validate_sheared_box()?;
        self.validate_scene()?;
        if let Some(m) = &self.micro {
            self.validate_micro(m)?;
        }
        if let Some(saos) = &self.saos {
            validate_saos(saos)?;
        }
        self.validate_coupling()?;
        self.validate_macro()?;
        self.validate_checkpoint()?;
        self.validate_micro_boxes()?;
        Ok(())
    }

    /// [checkpoint]: intervals positive, keep in range; only the tensile scene writes them.
    fn validate_checkpoint(&self) -> Result<()> {
        let c = &self.checkpoint;
        if c.every.is_some() && self.scene != SceneKind::Tensile {
            return Err(Error::case(
                "checkpoint.every",
                format!(
                    "checkpoints are written by scene `tensile` only, not `{:?}`; remove \
                     [checkpoint]",
                    self.scene
                ),
            ));
        }
        Ok(())
    }

    /// `output.micro_boxes` and `output.micro_box_every`: boxes of a coupled network scene,
    /// each id once, with a positive interval. (Whether each id is a macro fluid particle
    /// needs the geometry: `scene::coupled::check_micro_boxes`.)
    fn validate_micro_boxes(&self) -> Result<()> {
        let o = &self.output;
        if o.micro_boxes.is_empty() {
            return Ok(());
        }
        let network = self
            .micro
            .as_ref()
            .is_some_and(|m| m.model == ModelKind::Network);
        if !(self.is_coupled() && network) {
            return Err(Error::case(
                "output.micro_boxes",
                "micro boxes are written by the network micro simulations of a coupled scene \
                 (scene `channel` or `tensile` with micro.model = \"network\"); remove \
                 output.micro_boxes",
            ));
        }
        if o.micro_box_every.is_none() {
            return Err(Error::case(
                "output.micro_box_every",
                "output.micro_boxes is given, so output.micro_box_every (the simulated time \
                 between box snapshots, > 0) is required",
            ));
        }
        for (k, id) in o.micro_boxes.iter().enumerate() {
            if o.micro_boxes[..k].contains(id) {
                return Err(Error::case(
                    format!("output.micro_boxes[{k}]"),
                    format!("particle {id} is listed twice"),
                ));
            }
        }
        Ok(())
    }

    /// The [macro] medium: only for macroscale scenes, each value in range.
    fn validate_macro(&self) -> Result<()> {
        if self.macro_.is_none() {
            return Ok(());
        }
        if !matches!(self.scene, SceneKind::Channel | SceneKind::Tensile) {
            return Err(Error::case(
                "macro",
                format!(
                    "[macro] is given but scene `{}` has no macroscale (only `channel` and \
                     `tensile` do)",
                    self.scene.name()
                ),
            ));
        }
        Ok(())
    }

    /// The [coupling] table: present exactly for coupled scenes, consistent values.
    fn validate_coupling(&self) -> Result<()> {
        let c = match (&self.coupling, self.is_coupled()) {
            (None, false) => return Ok(()),
            (Some(_), false) => {
                return Err(Error::case(
                    "coupling",
                    format!(
                        "[coupling] is given but scene `{}` has no macroscale coupled to micro \
                         simulations (it needs scene = \"channel\" or \"tensile\" and a [micro] table)",
                        self.scene.name()
                    ),
                ))
            }
            (None, true) => {
                return Err(Error::case(
                    "coupling",
                    "a macroscale with a [micro] model needs a [coupling] table with at least \
                     coupling.t_coupling and coupling.alpha or coupling.beta",
                ))
            }
            (Some(c), true) => c,
        };
        if let Some(t) = &self.tensile {
            if t.eta_p != 0.0 {
                return Err(Error::case(
                    "tensile.eta_p",
                    format!(
                        "is {} but the polymer stress comes from the [micro] model; set it to 0 \
                         (or remove [micro] for the constant polymer viscosity)",
                        t.eta_p
                    ),
                ));
            }
        }
        if let Some(last) = self.channel.as_ref().and_then(|ch| ch.times.last()) {
            if c.t_coupling > *last {
                return Err(Error::case(
                    "coupling.t_coupling",
                    format!(
                        "{} is longer than the run (channel.times ends at {last})",
                        c.t_coupling
                    ),
                ));
            }
        }
        if c.alpha.is_some() == c.beta.is_some() {
            return Err(Error::case(
                "coupling.alpha",
                "give exactly one of coupling.alpha and coupling.beta",
            ));
        }
        match (c.gamma_dot_max, c.micro_gamma_dot_max) {
            (Some(_), Some(_)) => {
                if c.tau_m.is_some() {
                    return Err(Error::case(
                        "coupling.tau_m",
                        "give tau_m or the two rates gamma_dot_max and micro_gamma_dot_max, \
                         not both",
                    ));
                }
            }
            (None, None) => {}
            (Some(_), None) | (None, Some(_)) => {
                return Err(Error::case(
                    "coupling.gamma_dot_max",
                    "tau_m = gamma_dot_max/micro_gamma_dot_max needs both rates",
                ))
            }
        }
        if let Some(a) = &c.adaptive {
            self.validate_adaptive(a)?;
        }
        self.coupling_scaling().map(|_| ())
    }

    /// [coupling.adaptive]: a threshold at least, each > 0; a full micro model to switch to
    /// and the [micro.maxwell] surrogate to start on.
    fn validate_adaptive(&self, a: &AdaptiveSpec) -> Result<()> {
        if a.strain.is_none() && a.rate.is_none() {
            return Err(Error::case(
                "coupling.adaptive",
                "give coupling.adaptive.strain or coupling.adaptive.rate (or both): the \
                 thresholds beyond which a particle switches to its micro simulation",
            ));
        }
        let micro = self.micro.as_ref();
        let model = micro.map_or(ModelKind::None, |m| m.model);
        if matches!(model, ModelKind::None | ModelKind::Maxwell) {
            return Err(Error::case(
                "coupling.adaptive",
                format!(
                    "the adaptive mode switches to a full micro simulation, but micro.model is \
                     `{}`; use `network`, `dumbbell` or `oldroyd_b`",
                    model.name()
                ),
            ));
        }
        if micro.and_then(|m| m.maxwell.as_ref()).is_none() {
            return Err(Error::case(
                "micro.maxwell",
                "coupling.adaptive needs the surrogate the particles start on: a \
                 [micro.maxwell] table with saos (the full model's SAOS curve) or g, lambda",
            ));
        }
        Ok(())
    }

    fn validate_box(&self) -> Result<()> {
        let b = &self.box_;
        if b.cells.len() != self.dim {
            return Err(Error::case(
                "box.cells",
                format!(
                    "must have exactly dim = {} entries, got {} ({:?})",
                    self.dim,
                    b.cells.len(),
                    b.cells
                ),
            ));
        }
        if b.cells
            .iter()
            .try_fold(1usize, |p, &n| p.checked_mul(n))
            .is_none()
        {
            return Err(Error::case(
                "box.cells",
                format!("the particle count (product of {:?}) overflows", b.cells),
            ));
        }
        if b.orientation == crate::io::case::BoxOrientation::KraynikReinelt && self.dim != 2 {
            return Err(Error::case(
                "box.orientation",
                format!(
                    "\"kraynik_reinelt\" is the 2D lattice orientation for planar extension; \
                     dim = {} needs \"aligned\"",
                    self.dim
                ),
            ));
        }
        Ok(())
    }

    fn validate_sdpd(&self) -> Result<()> {
        let s = &self.sdpd;
        // The periodic box must hold at least two kernel cutoffs along every axis, so no
        // particle interacts with two images of the same neighbour.
        let b = &self.box_;
        for (k, &n) in b.cells.iter().enumerate() {
            let width = n as f64 * b.spacing;
            if width < 2.0 * s.h {
                return Err(Error::case(
                    "box.cells",
                    format!(
                        "box is {width} wide along axis {k} (cells[{k}] = {n} x spacing {}), \
                         thinner than 2 cutoffs (2 h = {}); increase box.cells or decrease sdpd.h",
                        b.spacing,
                        2.0 * s.h
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_time(&self) -> Result<()> {
        let t = &self.time;
        let source = match self.scene {
            SceneKind::Equilibrium | SceneKind::Shear => None,
            SceneKind::Saos | SceneKind::Calibrate => {
                Some("[saos] (cycles and transient_cycles per frequency)")
            }
            SceneKind::Form => {
                Some("the formation times (micro.network.equilibration_time + formation_time)")
            }
            SceneKind::Channel => Some("channel.times (the last sample time)"),
            SceneKind::Tensile => Some("tensile.final_strain and tensile.pull_speed"),
        };
        if let Some(source) = source {
            let scene = self.scene.name();
            for (k, given) in [
                ("time.steps", t.steps.is_some()),
                ("time.t_end", t.t_end.is_some()),
            ] {
                if given {
                    return Err(Error::case(
                        k,
                        format!(
                            "scene `{scene}` takes its run length from {source}; \
                             remove `{k}` (only time.dt, time.dt_factor and \
                             time.allow_dt_above_limit apply)"
                        ),
                    ));
                }
            }
            return Ok(());
        }
        let length = match (t.steps, t.t_end) {
            (Some(_), Some(_)) => {
                return Err(Error::case(
                    "time.steps",
                    "give exactly one of `time.steps` and `time.t_end`, not both",
                ))
            }
            (None, None) => return Err(Error::case(
                "time.steps",
                "give exactly one of `time.steps` (>= 1) and `time.t_end` (> 0); neither is set",
            )),
            (Some(steps), None) => {
                at_most("time.steps", steps, MAX_STEPS, "the step limit of a run")?;
                t.dt.map(|dt| steps as f64 * dt)
            }
            (None, Some(t_end)) => Some(t_end),
        };
        if let Some(length) = length {
            if t.t_average_from >= length {
                return Err(Error::case(
                    "time.t_average_from",
                    format!(
                        "must be < the run length {length}, got {}; nothing would be averaged",
                        t.t_average_from
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A sheared periodic cell is remapped once its tilt passes half an edge, so between
    /// remaps its thinnest width falls to 2/sqrt(5) of its smallest edge: that width must
    /// still hold two cutoffs, else the run would stop at the first tilt (box.cells just above
    /// 2 h). Applies where an SDPD box is sheared: scene `shear` with a shearing gradient,
    /// `saos`, `calibrate`, and the network boxes of the coupled scenes.
    fn validate_sheared_box(&self) -> Result<()> {
        let network = self.micro.as_ref().map(|m| m.model);
        let has_box = matches!(network, None | Some(ModelKind::Network));
        let sheared = match self.scene {
            SceneKind::Shear => {
                let f = &self.flow;
                let off = |g: &Vec<Vec<f64>>| {
                    g.iter()
                        .enumerate()
                        .any(|(r, row)| row.iter().enumerate().any(|(c, &v)| r != c && v != 0.0))
                };
                f.shear_rate.is_some_and(|r| r != 0.0)
                    || f.gradient.as_ref().is_some_and(off)
                    || f.segments.iter().any(|s| off(&s.gradient))
            }
            SceneKind::Saos | SceneKind::Calibrate => true,
            SceneKind::Tensile | SceneKind::Channel => network == Some(ModelKind::Network),
            _ => false,
        };
        if !(has_box && sheared) {
            return Ok(());
        }
        let b = &self.box_;
        let edge = b
            .cells
            .iter()
            .map(|&n| n as f64 * b.spacing)
            .fold(f64::INFINITY, f64::min);
        let need = 5f64.sqrt() * self.sdpd.h;
        if edge < need {
            return Err(Error::case(
                "box.cells",
                format!(
                    "the box's smallest edge {edge} (box.cells {:?} x spacing {}) is too small \
                     for a sheared cell: remapped at a tilt of half an edge, its thinnest width \
                     falls to 2/sqrt(5) of the edge = {:.4}, under 2 cutoffs (2 h = {}); it must \
                     be at least sqrt(5) h = {need:.4}: increase box.cells or decrease sdpd.h",
                    b.cells,
                    b.spacing,
                    2.0 * edge / 5f64.sqrt(),
                    2.0 * self.sdpd.h
                ),
            ));
        }
        Ok(())
    }

    fn validate_flow(&self) -> Result<()> {
        let f = &self.flow;
        let given: Vec<&str> = [
            ("flow.shear_rate", f.shear_rate.is_some()),
            ("flow.gradient", f.gradient.is_some()),
            ("flow.segments", !f.segments.is_empty()),
        ]
        .iter()
        .filter(|(_, on)| *on)
        .map(|(k, _)| *k)
        .collect();
        if given.len() > 1 {
            return Err(Error::case(
                given[1],
                format!(
                    "give at most one of flow.shear_rate, flow.gradient, flow.segments; got {}",
                    given.join(" and ")
                ),
            ));
        }
        if let Some(l) = &f.gradient {
            gradient("flow.gradient", l, self.dim)?;
        }
        for (i, FlowSegment { gradient: l, .. }) in f.segments.iter().enumerate() {
            gradient(&format!("flow.segments[{i}].gradient"), l, self.dim)?;
        }
        if self.scene == SceneKind::Shear && given.is_empty() {
            return Err(Error::case(
                "flow",
                "scene `shear` needs an imposed flow: set one of flow.shear_rate, \
                 flow.gradient or [[flow.segments]]",
            ));
        }
        Ok(())
    }

    /// Which tables each scene needs or refuses.
    fn validate_scene(&self) -> Result<()> {
        let scene = self.scene.name();
        // Tables that belong to other scenes.
        let own = [
            (
                "saos",
                self.saos.is_some(),
                "the scenes `saos` and `calibrate`",
            ),
            ("calibrate", self.calibrate.is_some(), "scene `calibrate`"),
            ("channel", self.channel.is_some(), "scene `channel`"),
            ("tensile", self.tensile.is_some(), "scene `tensile`"),
        ];
        for (table, given, scenes) in own {
            let mine = table == scene || (table == "saos" && self.scene == SceneKind::Calibrate);
            if given && !mine {
                return Err(Error::case(
                    table,
                    format!(
                        "[{table}] is given but scene is `{scene}`; [{table}] is only for \
                         {scenes}"
                    ),
                ));
            }
        }
        match self.scene {
            SceneKind::Tensile => {
                let t = self.tensile.as_ref().ok_or_else(|| {
                    Error::case(
                        "tensile",
                        "scene `tensile` needs a [tensile] table with at least \
                         tensile.pull_speed",
                    )
                })?;
                if self.dim != 2 {
                    return Err(Error::case(
                        "dim",
                        format!("scene `tensile` runs in 2D for now, got dim = {}", self.dim),
                    ));
                }
                self.validate_tensile(t)?;
            }
            SceneKind::Channel => self.validate_channel()?,
            SceneKind::Saos => {
                if self.saos.is_none() {
                    return Err(Error::case(
                        "saos",
                        "scene `saos` needs a [saos] table: gamma0 and the frequencies \
                         (saos.omegas, or saos.omega_min, saos.omega_max, saos.n_omega)",
                    ));
                }
                if self.micro.is_none() {
                    return Err(Error::case(
                        "micro",
                        "scene `saos` needs a [micro] table naming the model whose G', G'' \
                         are measured (micro.model = \"none\", \"oldroyd_b\", \"dumbbell\" \
                         or \"network\")",
                    ));
                }
            }
            SceneKind::Form => match &self.micro {
                None => {
                    return Err(Error::case(
                        "micro",
                        "scene `form` forms network realizations: it needs [micro] with \
                         micro.model = \"network\" and a [micro.network] table",
                    ))
                }
                Some(m) if m.model != ModelKind::Network => {
                    return Err(Error::case(
                        "micro.model",
                        format!(
                            "scene `form` forms network realizations: it needs \
                             micro.model = \"network\", got `{}`",
                            m.model.name()
                        ),
                    ))
                }
                Some(m) => {
                    if m.network.as_ref().is_some_and(|n| n.load.is_some()) {
                        return Err(Error::case(
                            "micro.network.load",
                            "scene `form` forms and saves realizations; `load` (use a saved \
                             one) is for the scenes `shear` and `saos`",
                        ));
                    }
                }
            },
            SceneKind::Calibrate => self.validate_calibrate()?,
            SceneKind::Equilibrium | SceneKind::Shear => {}
        }
        Ok(())
    }

    /// [channel]: something drives the flow, sample times increasing.
    fn validate_channel(&self) -> Result<()> {
        let c = self.channel.as_ref().ok_or_else(|| {
            Error::case(
                "channel",
                "scene `channel` needs a [channel] table with at least channel.times",
            )
        })?;
        if c.wall_speed == 0.0 && c.body_force == 0.0 {
            return Err(Error::case(
                "channel.wall_speed",
                "nothing drives the flow: give channel.wall_speed (Couette) or \
                 channel.body_force (Poiseuille)",
            ));
        }
        if c.times.is_empty() {
            return Err(Error::case("channel.times", "must list at least one time"));
        }
        for (i, &t) in c.times.iter().enumerate() {
            if i > 0 && t <= c.times[i - 1] {
                return Err(Error::case(
                    format!("channel.times[{i}]"),
                    format!("times must increase: {t} after {}", c.times[i - 1]),
                ));
            }
        }
        Ok(())
    }

    /// Scene `calibrate`: the network model, at least two SAOS frequencies, the sweep, the
    /// measured curve (read and checked here, so `--check` refuses a bad file) and the
    /// tensile case to write calibrated.
    fn validate_calibrate(&self) -> Result<()> {
        let c = self.calibrate.as_ref().ok_or_else(|| {
            Error::case(
                "calibrate",
                "scene `calibrate` needs a [calibrate] table with calibrate.measured, \
                 calibrate.k_s and calibrate.c_d",
            )
        })?;
        let saos = self.saos.as_ref().ok_or_else(|| {
            Error::case(
                "saos",
                "scene `calibrate` needs a [saos] table: gamma0 and the frequencies \
                 (saos.omegas, or saos.omega_min, saos.omega_max, saos.n_omega) of every \
                 sweep point",
            )
        })?;
        let net = match &self.micro {
            Some(m) if m.model == ModelKind::Network => m.network.as_ref(),
            Some(m) => {
                return Err(Error::case(
                    "micro.model",
                    format!(
                        "scene `calibrate` sweeps the network model: it needs \
                         micro.model = \"network\", got `{}`",
                        m.model.name()
                    ),
                ))
            }
            None => None,
        }
        .ok_or_else(|| {
            Error::case(
                "micro",
                "scene `calibrate` sweeps the network model: it needs [micro] with \
                 micro.model = \"network\" and a [micro.network] table (phi_gel, r_c, ...)",
            )
        })?;
        validate_saos(saos)?;
        let omegas = saos.frequencies()?;
        if omegas.len() < 2 {
            return Err(Error::case(
                if saos.omegas.is_some() {
                    "saos.omegas"
                } else {
                    "saos.n_omega"
                },
                format!(
                    "scene `calibrate` compares the log-log slope of G'(omega): it needs at \
                     least 2 frequencies, got {}",
                    omegas.len()
                ),
            ));
        }
        validate_sweep(c, net)?;
        // The files it reads are checked by the scene's plan (scene::calibrate).
        Ok(())
    }

    /// The tensile film, its walls, drive and guard (scene `tensile`).
    fn validate_tensile(&self, t: &TensileSpec) -> Result<()> {
        if let Some(m) = &t.measured {
            crate::io::measured::read_tensile_curve(std::path::Path::new(m), &self.units())?;
        }
        for (k, given) in [
            ("time.dt", self.time.dt.is_some()),
            ("time.allow_dt_above_limit", self.time.allow_dt_above_limit),
        ] {
            if given {
                return Err(Error::case(
                    k,
                    format!(
                        "scene `tensile` takes every step from the current stability limits \
                         (they change as the film deforms); remove `{k}` and use \
                         time.dt_factor in (0, 1] to take a fraction of them"
                    ),
                ));
            }
        }
        let dx = t.width / t.nx as f64;
        let h = t.h_factor * dx;
        if t.width < h {
            return Err(Error::case(
                "tensile.nx",
                format!(
                    "the film is thinner than one kernel radius: width {} < h = h_factor x \
                     width / nx = {h}; use tensile.nx >= tensile.h_factor ({})",
                    t.width, t.h_factor
                ),
            ));
        }
        let ny = (t.length / dx).round();
        if ny < 4.0 || t.length < 2.0 * h {
            return Err(Error::case(
                "tensile.length",
                format!(
                    "the gauge length {} must hold at least 4 particle rows (spacing {dx}) and \
                     two kernel radii (2 h = {}); got {ny} rows",
                    t.length,
                    2.0 * h
                ),
            ));
        }
        let mach = t.pull_speed / self.macro_medium().c;
        if mach > 0.1 {
            return Err(Error::case(
                "tensile.pull_speed",
                format!(
                    "pull speed {} is above the sound-speed limit: Mach number V/c = {mach:.3} \
                     with the macroscale sound speed c = {} (macro.c, else sdpd.c); allowed \
                     Mach in (0, 0.1], i.e. pull_speed <= {} (or raise the sound speed)",
                    t.pull_speed,
                    self.macro_medium().c,
                    0.1 * self.macro_medium().c
                ),
            ));
        }
        if self.macro_medium().eta + t.eta_p <= 0.0 {
            return Err(Error::case(
                "tensile.eta_p",
                "the film needs a viscosity: sdpd.eta + tensile.eta_p must be > 0",
            ));
        }
        let dy = t.length / ny;
        if t.wall_layers > 0 && (t.wall_layers as f64) * dy < h * (1.0 - 1e-9) {
            return Err(Error::case(
                "tensile.wall_layers",
                format!(
                    "walls of {} layers (spacing {dy}) are thinner than the cutoff h = {h}; use \
                     at least {} layers, or 0 for one kernel radius",
                    t.wall_layers,
                    (h / dy - 1e-9).ceil()
                ),
            ));
        }
        if t.sample_strain > t.final_strain {
            return Err(Error::case(
                "tensile.sample_strain",
                format!(
                    "must be <= tensile.final_strain = {}, got {}",
                    t.final_strain, t.sample_strain
                ),
            ));
        }
        for (i, &e) in t.snapshot_strains.iter().enumerate() {
            let key = format!("tensile.snapshot_strains[{i}]");
            // Beyond final_strain is allowed: taken when a restart extends the run.
            if i > 0 && e <= t.snapshot_strains[i - 1] {
                return Err(Error::case(
                    key,
                    format!(
                        "snapshot strains must increase: {e} after {}",
                        t.snapshot_strains[i - 1]
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_micro(&self, m: &MicroSpec) -> Result<()> {
        let model = m.model.name();
        let tables = [
            ("oldroyd_b", m.oldroyd_b.is_some()),
            ("dumbbell", m.dumbbell.is_some()),
            ("network", m.network.is_some()),
            ("maxwell", m.maxwell.is_some()),
        ];
        let adaptive = self.coupling.as_ref().is_some_and(|c| c.adaptive.is_some());
        let in_region = |name: &str| m.regions.iter().any(|r| r.model.name() == name);
        for (name, given) in tables {
            if given && name != model && !(adaptive && name == "maxwell") && !in_region(name) {
                return Err(Error::case(
                    format!("micro.{name}"),
                    format!(
                        "`micro.{name}` is given but micro.model is `{model}`; remove \
                         [micro.{name}] or set micro.model = \"{name}\""
                    ),
                ));
            }
        }
        let missing = |needs: &str| {
            Error::case(
                format!("micro.{model}"),
                format!("micro.model = \"{model}\" needs a [micro.{model}] table with {needs}"),
            )
        };
        match m.model {
            ModelKind::None => Ok(()),
            ModelKind::OldroydB => m
                .oldroyd_b
                .as_ref()
                .map(|_| ())
                .ok_or_else(|| missing("eta_p, lambda")),
            ModelKind::Dumbbell => {
                let d = m
                    .dumbbell
                    .as_ref()
                    .ok_or_else(|| missing("eta_p, lambda"))?;
                validate_dumbbell(d, self.dim)
            }
            ModelKind::Network => {
                let n = m
                    .network
                    .as_ref()
                    .ok_or_else(|| missing("phi_gel, c_d, k_s, r_c"))?;
                self.validate_network(n)
            }
            ModelKind::Maxwell => {
                let x = m
                    .maxwell
                    .as_ref()
                    .ok_or_else(|| missing("saos or g, lambda"))?;
                validate_maxwell(x)
            }
        }?;
        if let (ModelKind::Network | ModelKind::Dumbbell | ModelKind::OldroydB, true, Some(x)) =
            (m.model, adaptive, &m.maxwell)
        {
            validate_maxwell(x)?;
        }
        self.validate_regions(m)
    }

    /// [[micro.regions]]: a coupled tensile film, finite ordered bounds, and each cheap
    /// model's table (checked here when micro.model does not use it). Whether a region
    /// holds any particle needs the geometry: `scene::regions` warns.
    fn validate_regions(&self, m: &MicroSpec) -> Result<()> {
        if m.regions.is_empty() {
            return Ok(());
        }
        if self.scene != SceneKind::Tensile {
            return Err(Error::case(
                "micro.regions",
                format!(
                    "micro.regions: only scene tensile (its film has initial coordinates to \
                     place the regions in), not `{}`",
                    self.scene.name()
                ),
            ));
        }
        if !self.is_coupled() {
            return Err(Error::case(
                "micro.regions",
                "micro.regions assigns micro models to the particles of a coupled film: give \
                 a [coupling] table (or remove micro.regions)",
            ));
        }
        for (k, r) in m.regions.iter().enumerate() {
            let at = |key: &str| format!("micro.regions[{k}].{key}");
            for (key, lo, hi) in [("y", Some(r.y_min), Some(r.y_max)), ("x", r.x_min, r.x_max)] {
                if let (Some(lo), Some(hi)) = (lo, hi) {
                    if hi <= lo {
                        return Err(Error::case(
                            at(&format!("{key}_max")),
                            format!("must be > {key}_min = {lo}, got {hi}"),
                        ));
                    }
                }
            }
            let name = r.model.name();
            let missing = match r.model {
                RegionModel::Maxwell => m.maxwell.is_none(),
                RegionModel::OldroydB => m.oldroyd_b.is_none(),
                RegionModel::None | RegionModel::Full => false,
            };
            if missing {
                return Err(Error::case(
                    format!("micro.{name}"),
                    format!("{} = \"{name}\" needs a [micro.{name}] table", at("model")),
                ));
            }
        }
        let uses =
            |kind| m.model != kind && m.regions.iter().any(|r| r.model.cheap() == Some(kind));
        if let (true, Some(x)) = (uses(ModelKind::Maxwell), &m.maxwell) {
            validate_maxwell(x)?;
        }
        Ok(())
    }

    fn validate_network(&self, n: &NetworkSpec) -> Result<()> {
        let r_break = n.r_c * n.r0;
        let b = &self.box_;
        let min_width = b
            .cells
            .iter()
            .map(|&c| c as f64 * b.spacing)
            .fold(f64::INFINITY, f64::min);
        if r_break >= 0.5 * min_width {
            return Err(Error::case(
                "micro.network.r_c",
                format!(
                    "the bond-breaking length r_c x r0 = {} x {} = {r_break} must be < half the \
                     smallest box width ({min_width} / 2 = {}), so a bond never spans two \
                     periodic images; increase box.cells or decrease micro.network.r_c",
                    n.r_c,
                    n.r0,
                    0.5 * min_width
                ),
            ));
        }
        if let Some(capture) = n.capture {
            if capture > r_break {
                return Err(Error::case(
                    "micro.network.capture",
                    format!(
                        "must be <= r_c x r0 = {r_break}, got {capture}; bonds captured beyond \
                         the breaking length would be born broken"
                    ),
                ));
            }
        }
        if let Some(target) = n.target_bonds_per_gel {
            if target > n.c_d as f64 {
                return Err(Error::case(
                    "micro.network.target_bonds_per_gel",
                    format!("must be <= micro.network.c_d = {}, got {target}", n.c_d),
                ));
            }
        }
        if let Some(load) = &n.load {
            if load.trim().is_empty() {
                return Err(Error::case(
                    "micro.network.load",
                    "must be a non-empty path (e.g. \"runs/form/network-r{r}.json\"), got \"\"",
                ));
            }
        }
        Ok(())
    }
}

/// The sweep of [calibrate]: at least 2 distinct K_s, c_d and the optional phi_gel, eta
/// lists each given once, and a network formed per point (no `load`).
fn validate_sweep(c: &CalibrateSpec, net: &NetworkSpec) -> Result<()> {
    if c.k_s.is_empty() {
        return Err(Error::case(
            "calibrate.k_s",
            "the sweep is empty: list at least 2 distinct bond strengths (each > 0), e.g. \
             k_s = [25.0, 50.0, 100.0]",
        ));
    }
    for (i, &k) in c.k_s.iter().enumerate() {
        if c.k_s[..i].contains(&k) {
            return Err(Error::case(
                format!("calibrate.k_s[{i}]"),
                format!("{k} is listed twice; each K_s of the sweep once"),
            ));
        }
    }
    if c.k_s.len() < 2 {
        return Err(Error::case(
            "calibrate.k_s",
            format!(
                "the power law G' = C K_s^a c_d^b needs at least 2 distinct K_s, got {:?}",
                c.k_s
            ),
        ));
    }
    if c.c_d.is_empty() {
        return Err(Error::case(
            "calibrate.c_d",
            "the sweep is empty: list at least one crosslinking degree (each 1 to 12), \
             e.g. c_d = [2, 3, 4]",
        ));
    }
    for (i, &cd) in c.c_d.iter().enumerate() {
        let key = format!("calibrate.c_d[{i}]");
        if c.c_d[..i].contains(&cd) {
            return Err(Error::case(
                key,
                format!("{cd} is listed twice; each c_d of the sweep once"),
            ));
        }
        if let Some(target) = net.target_bonds_per_gel {
            if target > cd as f64 {
                return Err(Error::case(
                    "micro.network.target_bonds_per_gel",
                    format!(
                        "must be <= every c_d of the sweep; {target} > calibrate.c_d[{i}] \
                         = {cd} (leave it out: each sweep point then forms up to its c_d)"
                    ),
                ));
            }
        }
    }
    if net.load.is_some() {
        return Err(Error::case(
            "micro.network.load",
            "scene `calibrate` forms a network for every (K_s, c_d) of the sweep; `load` \
             (one saved set of realizations) does not apply",
        ));
    }
    if let Some(phis) = &c.phi_gel {
        if phis.is_empty() {
            return Err(Error::case(
                "calibrate.phi_gel",
                "is empty: list the gel fractions to sweep, or leave it out to keep \
                 micro.network.phi_gel",
            ));
        }
        for (i, &p) in phis.iter().enumerate() {
            if phis[..i].contains(&p) {
                let key = format!("calibrate.phi_gel[{i}]");
                return Err(Error::case(key, format!("{p} is listed twice")));
            }
        }
    }
    if let Some(etas) = &c.eta {
        if etas.is_empty() {
            return Err(Error::case(
                "calibrate.eta",
                "is empty: list the medium viscosities to sweep, or leave it out to keep \
                 sdpd.eta",
            ));
        }
        for (i, &e) in etas.iter().enumerate() {
            if etas[..i].contains(&e) {
                let key = format!("calibrate.eta[{i}]");
                return Err(Error::case(key, format!("{e} is listed twice")));
            }
        }
    }
    Ok(())
}

/// [micro.maxwell]: a readable SAOS curve, or given modes, not both; the spectrum checked
/// by building it.
fn validate_maxwell(x: &MaxwellSpec) -> Result<()> {
    if x.saos.is_some() && (!x.g.is_empty() || !x.lambda.is_empty() || x.eta_s != 0.0) {
        return Err(Error::case(
            "micro.maxwell.saos",
            "give either micro.maxwell.saos (a SAOS curve to fit) or the modes \
             micro.maxwell.g, lambda (and eta_s), not both",
        ));
    }
    x.spectrum().map(|_| ())
}

/// [micro.dumbbell]: what depends on more than one key (its own ranges are on its fields).
fn validate_dumbbell(d: &DumbbellSpec, dim: usize) -> Result<()> {
    let min_b = (dim + 2) as f64;
    if d.spring != SpringKind::Hookean && d.b <= min_b {
        return Err(Error::case(
            "micro.dumbbell.b",
            format!(
                "must be > D + 2 = {min_b} for spring `{}`, got {}; the finite extensibility \
                 b = H Q0^2 / kBT must leave the spring room to fluctuate in D dimensions",
                d.spring.name(),
                d.b
            ),
        ));
    }
    if let Some(dt) = d.dt {
        if dt >= 0.5 * d.lambda {
            return Err(Error::case(
                "micro.dumbbell.dt",
                format!(
                    "must be < lambda/2 = {} (micro.dumbbell.lambda = {}), got {dt}",
                    0.5 * d.lambda,
                    d.lambda
                ),
            ));
        }
    }
    Ok(())
}

fn validate_saos(s: &SaosSpec) -> Result<()> {
    let range = [
        ("saos.omega_min", s.omega_min.is_some()),
        ("saos.omega_max", s.omega_max.is_some()),
        ("saos.n_omega", s.n_omega.is_some()),
    ];
    let range_given: Vec<&str> = range.iter().filter(|(_, g)| *g).map(|(k, _)| *k).collect();
    match &s.omegas {
        Some(_) if !range_given.is_empty() => {
            return Err(Error::case(
                "saos.omegas",
                format!(
                    "give either saos.omegas or the range saos.omega_min, saos.omega_max, \
                     saos.n_omega, not both (got saos.omegas and {})",
                    range_given.join(", ")
                ),
            ))
        }
        Some(omegas) if omegas.is_empty() => {
            return Err(Error::case(
                "saos.omegas",
                "must list at least one frequency (each > 0), got []",
            ))
        }
        Some(_) => {}
        None if range_given.is_empty() => {
            return Err(Error::case(
                "saos.omegas",
                "no frequencies: give saos.omegas = [...] (each > 0) or the log range \
                 saos.omega_min, saos.omega_max, saos.n_omega",
            ))
        }
        None => {
            if let Some((k, _)) = range.iter().find(|(_, g)| !*g) {
                return Err(Error::case(
                    *k,
                    format!(
                        "the log range needs all of saos.omega_min, saos.omega_max, \
                         saos.n_omega; `{k}` is missing (got {})",
                        range_given.join(", ")
                    ),
                ));
            }
            let (lo, hi) = (
                s.omega_min.unwrap_or_default(),
                s.omega_max.unwrap_or_default(),
            );
            if hi <= lo {
                return Err(Error::case(
                    "saos.omega_max",
                    format!("must be > saos.omega_min = {lo}, got {hi}"),
                ));
            }
        }
    }
    if let Some(amps) = &s.amplitudes {
        if amps.is_empty() {
            return Err(Error::case(
                "saos.amplitudes",
                "must list at least one strain amplitude (each in (0, 10]) if given, got []",
            ));
        }
    }
    saos_spans(s)
}

/// The spans of every task of `[saos]` (frequencies and amplitudes, each (transient_cycles +
/// cycles) x spans_per_cycle; one micro model call each) within the step limit of a run.
fn saos_spans(s: &SaosSpec) -> Result<()> {
    let runs = match (&s.omegas, s.n_omega) {
        (Some(w), _) => w.len(),
        (None, n) => n.unwrap_or(0),
    } + s.amplitudes.as_ref().map_or(0, |a| a.len());
    let spans = (s.cycles as u64)
        .checked_add(s.transient_cycles as u64)
        .and_then(|c| c.checked_mul(s.spans_per_cycle as u64))
        .and_then(|c| c.checked_mul(runs as u64))
        .filter(|&n| n <= MAX_STEPS);
    if spans.is_some() {
        return Ok(());
    }
    Err(Error::case(
        "saos.spans_per_cycle",
        format!(
            "(saos.transient_cycles + cycles) x spans_per_cycle x (frequencies + amplitudes) \
             = ({} + {}) x {} x {runs} spans is above the limit of {MAX_STEPS} steps of a run; \
             lower saos.spans_per_cycle or the cycles",
            s.transient_cycles, s.cycles, s.spans_per_cycle
        ),
    ))
}
