//! Checking a case: first the raw TOML table against the key reference (unknown keys,
//! wrong types, unknown names, missing keys — each error names the dotted key), then the
//! typed [`Case`] value by value ([`Case::validate`]).

use super::case::{Case, FlowSegment, SceneKind};
use super::reference::{self, KeyType};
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
            check_sub_table(section.path, &shown_path, v)?;
        } else if let Some(section) = reference::find_section(&format!("{schema_path}[]")) {
            check_sub_table(section.path, &shown_path, v)?;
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
    for key in reference::KEYS
        .iter()
        .filter(|k| k.required && reference::parent(k.path) == schema)
    {
        let name = reference::leaf(key.path);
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
    for section in reference::SECTIONS
        .iter()
        .filter(|s| s.required && reference::parent(s.path) == schema)
    {
        let name = reference::leaf(section.path);
        if !table.contains_key(name) {
            let shown_path = join(shown, name);
            let needs: Vec<String> = reference::KEYS
                .iter()
                .filter(|k| reference::parent(k.path) == section.path)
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

/// `v > 0` and finite.
fn positive(key: &str, v: f64) -> Result<()> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::case(key, format!("must be > 0, got {v}")))
    }
}

/// `v >= 0` and finite.
fn non_negative(key: &str, v: f64) -> Result<()> {
    finite(key, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(Error::case(key, format!("must be >= 0, got {v}")))
    }
}

/// `lo < v <= hi`.
fn in_half_open(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    finite(key, v)?;
    if v > lo && v <= hi {
        Ok(())
    } else {
        Err(Error::case(
            key,
            format!("must be in ({lo}, {hi}], got {v}"),
        ))
    }
}

/// `lo <= v <= hi` for integers.
fn in_range<T: PartialOrd + std::fmt::Display>(key: &str, v: T, lo: T, hi: T) -> Result<()> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(Error::case(
            key,
            format!("must be between {lo} and {hi}, got {v}"),
        ))
    }
}

/// At least 1.
fn at_least_one(key: &str, v: u64) -> Result<()> {
    if v >= 1 {
        Ok(())
    } else {
        Err(Error::case(key, format!("must be >= 1, got {v}")))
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
        let dim = self.dim;
        in_range("dim", dim, 2, 3)?;
        self.validate_box()?;
        self.validate_sdpd()?;
        self.validate_time()?;
        self.validate_flow()?;
        let o = &self.output;
        at_least_one("output.thermo_every", o.thermo_every)?;
        at_least_one("output.stress_every", o.stress_every)?;
        positive("output.progress_seconds", o.progress_seconds)?;
        in_range("run.replicas", self.run.replicas, 1, 10_000)?;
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
        for (k, &n) in b.cells.iter().enumerate() {
            if n < 1 {
                return Err(Error::case(
                    "box.cells",
                    format!("entry {k} must be >= 1, got {n}"),
                ));
            }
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
        positive("box.spacing", b.spacing)?;
        Ok(())
    }

    fn validate_sdpd(&self) -> Result<()> {
        let s = &self.sdpd;
        positive("sdpd.h", s.h)?;
        positive("sdpd.mass", s.mass)?;
        positive("sdpd.eta", s.eta)?;
        non_negative("sdpd.zeta", s.zeta)?;
        non_negative("sdpd.kbt", s.kbt)?;
        positive("sdpd.c", s.c)?;
        if let Some(rho0) = s.rho0 {
            positive("sdpd.rho0", rho0)?;
        }
        finite("sdpd.p_background", s.p_background)?;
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
        if let Some(dt) = t.dt {
            positive("time.dt", dt)?;
        }
        in_half_open("time.dt_factor", t.dt_factor, 0.0, 1.0)?;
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
                at_least_one("time.steps", steps)?;
                t.dt.map(|dt| steps as f64 * dt)
            }
            (None, Some(t_end)) => {
                positive("time.t_end", t_end)?;
                Some(t_end)
            }
        };
        non_negative("time.t_average_from", t.t_average_from)?;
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
        if let Some(rate) = f.shear_rate {
            finite("flow.shear_rate", rate)?;
        }
        if let Some(l) = &f.gradient {
            gradient("flow.gradient", l, self.dim)?;
        }
        for (
            i,
            FlowSegment {
                duration,
                gradient: l,
            },
        ) in f.segments.iter().enumerate()
        {
            positive(&format!("flow.segments[{i}].duration"), *duration)?;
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
}
