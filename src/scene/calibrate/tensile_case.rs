//! The calibrated tensile case: `calibrate.tensile_case` with the calibrated network, the
//! polymer viscosity eta'_p measured on that network, and the calibration's units.

use crate::io::case::{Case, SceneKind};
use crate::{Error, Result};
use std::path::Path;

/// What the calibration writes into the tensile case.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibrated {
    /// Bond strength K_s [energy].
    pub k_s: f64,
    /// Crosslinking degree.
    pub c_d: usize,
    /// Gel volume fraction.
    pub phi_gel: f64,
    /// Viscosity of the micro SDPD medium (sdpd.eta, written when the case has a [macro]
    /// medium of its own).
    pub eta: f64,
    /// eta'_p of the calibrated network (scene `shear`) [micro viscosity].
    pub eta_p_micro: Option<f64>,
    /// Seconds (of the measured curve's time unit) per model time unit: s_omega.
    pub time_unit: Option<f64>,
    /// Model stress per measured stress unit s_G (micro box).
    pub g_scale: Option<f64>,
}

/// Load the tensile case named by `calibrate.tensile_case`: it must be a valid case of
/// scene `tensile` with the network model. Errors name `calibrate.tensile_case`.
pub fn load_tensile_case(path: &Path) -> Result<(Case, String)> {
    let key = "calibrate.tensile_case";
    let (case, resolved) = crate::io::load_case(path, &[]).map_err(|e| {
        Error::case(
            key,
            format!("`{}` is not a case that loads: {e}", path.display()),
        )
    })?;
    if case.scene != SceneKind::Tensile {
        return Err(Error::case(
            key,
            format!(
                "`{}` is a case of scene `{}`; the calibrated case must be of scene `tensile`",
                path.display(),
                format!("{:?}", case.scene).to_lowercase()
            ),
        ));
    }
    let network = case
        .micro
        .as_ref()
        .is_some_and(|m| m.model == crate::io::case::ModelKind::Network && m.network.is_some());
    if !network {
        return Err(Error::case(
            key,
            format!(
                "`{}` has no network micro model; calibrated parameters go into its \
                 [micro.network] (micro.model = \"network\")",
                path.display()
            ),
        ));
    }
    Ok((case, resolved))
}

/// The leading comment block of a case file (lines up to the first that is neither blank
/// nor a comment): it describes the source's network, which the calibration replaces.
fn strip_header(text: &str) -> &str {
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        let l = line.trim();
        if !(l.is_empty() || l.starts_with('#')) {
            break;
        }
        at += line.len();
    }
    &text[at..]
}

/// Set `table.key = value` in the document, creating the table.
fn set(doc: &mut toml_edit::DocumentMut, table: &[&str], key: &str, value: toml_edit::Item) {
    let mut t = doc.as_table_mut();
    for name in table {
        if !t.contains_key(name) {
            let mut new = toml_edit::Table::new();
            new.set_implicit(table.len() > 1 && *name != table[table.len() - 1]);
            t.insert(name, toml_edit::Item::Table(new));
        }
        t = t[name].as_table_mut().expect("a table");
    }
    t.insert(key, value);
}

/// Write `header` and the document to `out` and load it back.
fn write_and_load(out: &Path, header: &str, doc: &toml_edit::DocumentMut) -> Result<Case> {
    std::fs::write(out, format!("{header}{doc}"))
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", out.display())))?;
    let (written, _) = crate::io::load_case(out, &[]).map_err(|e| {
        Error::Io(format!(
            "the calibrated case `{}` does not load: {e}",
            out.display()
        ))
    })?;
    Ok(written)
}

/// The expected case after the calibration: `original` with the calibrated values.
fn expected(original: &Case, c: &Calibrated) -> Case {
    let mut e = original.clone();
    if let Some(n) = e.micro.as_mut().and_then(|m| m.network.as_mut()) {
        n.k_s = c.k_s;
        n.c_d = c.c_d;
        n.phi_gel = c.phi_gel;
        n.load = None;
    }
    if e.macro_.is_some() {
        e.sdpd.eta = c.eta;
    }
    if let (Some(eta), Some(cp)) = (c.eta_p_micro, e.coupling.as_mut()) {
        cp.eta_p_micro = Some(eta);
    }
    e
}

/// Write `out` = the tensile case at `src` with micro.network k_s, c_d and phi_gel,
/// coupling.eta_p_micro (when the case sets alpha through beta) and units.time,
/// units.stress (the macro unit: the micro one over alpha; units.length kept) replaced; its leading
/// comment block replaced by `header`, its other comments and keys kept; a `load` of saved
/// realizations (formed with other parameters) removed. Returns the written case, checked
/// to load and to differ from the original in exactly those keys.
pub fn write_calibrated_tensile(
    src: &Path,
    out: &Path,
    header: &str,
    c: &Calibrated,
) -> Result<Case> {
    let (original, _) = load_tensile_case(src)?;
    let text = std::fs::read_to_string(src)
        .map_err(|e| Error::Io(format!("cannot read `{}`: {e}", src.display())))?;
    let mut doc: toml_edit::DocumentMut = strip_header(&text)
        .parse()
        .map_err(|e| Error::Io(format!("cannot parse `{}`: {e}", src.display())))?;
    let net = ["micro", "network"];
    set(&mut doc, &net, "k_s", toml_edit::value(c.k_s));
    set(&mut doc, &net, "c_d", toml_edit::value(c.c_d as i64));
    set(&mut doc, &net, "phi_gel", toml_edit::value(c.phi_gel));
    let removed_load = doc["micro"]["network"]
        .as_table_mut()
        .and_then(|t| t.remove("load"))
        .is_some();
    if removed_load {
        log::warn!(
            "{}: micro.network.load removed from the calibrated case (its saved realizations \
             were formed with other parameters); the tensile run forms its own",
            src.display()
        );
    }
    if original.sdpd.eta != c.eta {
        if original.macro_.is_some() {
            set(&mut doc, &["sdpd"], "eta", toml_edit::value(c.eta));
        } else {
            log::warn!(
                "{}: the calibrated micro medium has sdpd.eta = {}, but the case has no \
                 [macro] table, so its [sdpd] is the macro medium as well: sdpd.eta left at {}",
                src.display(),
                c.eta,
                original.sdpd.eta
            );
        }
    }
    let through_beta = original
        .coupling
        .as_ref()
        .is_some_and(|cp| cp.beta.is_some());
    let c = &Calibrated {
        eta_p_micro: c.eta_p_micro.filter(|_| through_beta),
        ..c.clone()
    };
    // The case as it must load: the fingerprint and alpha below are the written case's.
    let mut expect = expected(&original, c);
    if let Some(eta) = c.eta_p_micro {
        set(
            &mut doc,
            &["coupling"],
            "eta_p_micro",
            toml_edit::value(eta),
        );
        if let (Some(fp), Some(cp)) = (expect.network_fingerprint(), expect.coupling.as_mut()) {
            set(
                &mut doc,
                &["coupling"],
                "eta_p_micro_for",
                toml_edit::value(fp.clone()),
            );
            cp.eta_p_micro_for = Some(fp);
        }
    }
    // One macro stress unit is the micro one over alpha (pi_macro = alpha tau_m <pi'>, and a
    // linear micro modulus G' acts as alpha G' at the same frequency).
    if let (Some(time), Some(g)) = (c.time_unit, c.g_scale) {
        let stress = 1.0 / (expect.coupling_scaling()?.alpha * g);
        set(&mut doc, &["units"], "time", toml_edit::value(time));
        set(&mut doc, &["units"], "stress", toml_edit::value(stress));
        let u = expect.units.get_or_insert_with(Default::default);
        u.time = Some(time);
        u.stress = Some(stress);
    }
    let written = write_and_load(out, header, &doc)?;
    if written != expect {
        return Err(Error::Io(format!(
            "the calibrated case `{}` differs from `{}` in more than micro.network k_s, c_d, \
             phi_gel, coupling.eta_p_micro and units.time, units.stress",
            out.display(),
            src.display()
        )));
    }
    Ok(written)
}

/// Keys of the micro box that differ between the calibration case and the tensile case
/// (the calibration holds for the medium it was made in).
pub fn medium_differences(cal: &Case, tensile: &Case) -> Vec<String> {
    let mut diff = Vec::new();
    // The orientation turns the initial lattice only (the box of a tensile neck is turned
    // so that it extends without end); the network it forms is the same in distribution.
    if (&cal.box_.cells, cal.box_.spacing) != (&tensile.box_.cells, tensile.box_.spacing) {
        diff.push("box".to_string());
    }
    if cal.sdpd != tensile.sdpd {
        diff.push("sdpd".to_string());
    }
    if cal.dim != tensile.dim {
        diff.push("dim".to_string());
    }
    let net = |c: &Case| c.micro.as_ref().and_then(|m| m.network.clone());
    if let (Some(a), Some(b)) = (net(cal), net(tensile)) {
        for (k, same) in [
            ("r0", a.r0 == b.r0),
            ("capture", a.capture == b.capture),
            (
                "target_bonds_per_gel",
                a.target_bonds_per_gel == b.target_bonds_per_gel,
            ),
            (
                "equilibration_time",
                a.equilibration_time == b.equilibration_time,
            ),
            ("formation_time", a.formation_time == b.formation_time),
        ] {
            if !same {
                diff.push(format!("micro.network.{k}"));
            }
        }
    }
    diff
}
