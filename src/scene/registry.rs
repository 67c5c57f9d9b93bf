//! Build the micro model a case names: the one place where a case's [micro] table meets
//! the model constructors. A new model takes its file in `src/micro/` (and its `pub mod`
//! line), its table in `io/case.rs` (a `ModelKind` variant, a spec struct whose fields carry
//! their docs and ranges, a field of `MicroSpec`), one arm here, and one arm in
//! `io::validate`'s check that the named model's table is given; the key reference, the
//! type and range checks come with the spec struct (README, "Adding a micro model").

use crate::io::case::{ModelKind, NetworkSpec, SpringKind};
use crate::io::Case;
use crate::micro::adaptive::{Adaptive, Factory, SwitchRule};
use crate::micro::dumbbell::{DumbbellParams, Dumbbells, Spring};
use crate::micro::maxwell::{Maxwell, Spectrum};
use crate::micro::model::{MicroModel, ModelState};
use crate::micro::network::{Network, NetworkParams, NetworkStats};
use crate::micro::none::NoPolymer;
use crate::micro::oldroyd_b::OldroydB;
use crate::scene::setup;
use crate::{Error, Result};
use std::path::Path;

/// The model of `case` for replica (or macro particle) `id`, ready to advance.
pub fn build<const D: usize>(case: &Case, id: u64) -> Result<Box<dyn MicroModel<D>>> {
    let micro = case
        .micro
        .as_ref()
        .ok_or_else(|| Error::case("micro", "this scene needs a [micro] table"))?;
    build_kind(case, micro.model, id)
}

/// Model `kind` with the parameters of `case` for macro particle `id` (a region's model may
/// differ from micro.model).
pub fn build_kind<const D: usize>(
    case: &Case,
    kind: ModelKind,
    id: u64,
) -> Result<Box<dyn MicroModel<D>>> {
    let micro = case
        .micro
        .as_ref()
        .ok_or_else(|| Error::case("micro", "this scene needs a [micro] table"))?;
    let missing = |table: &str| {
        Error::case(
            format!("micro.{table}"),
            format!("model `{table}` needs [micro.{table}]"),
        )
    };
    Ok(match kind {
        ModelKind::None => Box::new(NoPolymer::<D>::new()),
        ModelKind::OldroydB => {
            let p = micro
                .oldroyd_b
                .as_ref()
                .ok_or_else(|| missing("oldroyd_b"))?;
            Box::new(OldroydB::<D>::new(p.eta_p, p.lambda))
        }
        ModelKind::Dumbbell => {
            let p = micro.dumbbell.as_ref().ok_or_else(|| missing("dumbbell"))?;
            let spring = match p.spring {
                SpringKind::Hookean => Spring::Hookean,
                SpringKind::FeneP => Spring::FeneP { b: p.b },
                SpringKind::Fene => Spring::Fene { b: p.b },
            };
            let dt = p.dt.unwrap_or(p.lambda / 100.0);
            let params = DumbbellParams::new(p.count, p.eta_p, p.lambda, p.kbt, spring, dt);
            Box::new(Dumbbells::<D>::new(params, case.seed, id))
        }
        ModelKind::Network => Box::new(network::<D>(case, id)?.0),
        ModelKind::Maxwell => {
            let p = micro.maxwell.as_ref().ok_or_else(|| missing("maxwell"))?;
            Box::new(Maxwell::<D>::new(p.spectrum()?)?)
        }
    })
}

/// The adaptive model of macro particle `id` (`coupling.adaptive`): the surrogate of
/// `spectrum` until the case's switching rule (thresholds divided by tau_m), then the model
/// `full` creates. None when the case is not adaptive.
pub fn adaptive<const D: usize>(
    case: &Case,
    spectrum: &Spectrum,
    full: Factory<D>,
    id: u64,
) -> Result<Option<Box<dyn MicroModel<D>>>> {
    let Some(a) = case.coupling.as_ref().and_then(|c| c.adaptive.as_ref()) else {
        return Ok(None);
    };
    let rule = SwitchRule::from_macro(a.strain, a.rate, case.coupling_scaling()?.tau_m);
    let surrogate = Maxwell::<D>::new(spectrum.clone())?;
    Ok(Some(Box::new(Adaptive::new(
        surrogate, full, rule, case.seed, id,
    ))))
}

/// The surrogate spectrum of an adaptive case (None when it is not adaptive), logged once.
pub fn adaptive_spectrum(case: &Case) -> Result<Option<Spectrum>> {
    if case
        .coupling
        .as_ref()
        .and_then(|c| c.adaptive.as_ref())
        .is_none()
    {
        return Ok(None);
    }
    let spec = case
        .micro
        .as_ref()
        .and_then(|m| m.maxwell.as_ref())
        .ok_or_else(|| Error::case("micro.maxwell", "coupling.adaptive needs [micro.maxwell]"))?;
    let s = spec.spectrum()?;
    log::info!(
        "adaptive surrogate: eta_s = {:.4e}, modes (G, lambda) {:?}, zero-shear viscosity \
         {:.4e} (micro units)",
        s.eta_s,
        s.modes,
        s.eta_0()
    );
    Ok(Some(s))
}

/// The network parameters of a case's `[micro.network]` table.
pub fn network_params(spec: &NetworkSpec) -> NetworkParams {
    NetworkParams {
        phi_gel: spec.phi_gel,
        c_d: spec.c_d,
        k_s: spec.k_s,
        r0: spec.r0,
        r_c: spec.r_c,
        capture: spec.capture.unwrap_or(spec.r0),
        target_bonds_per_gel: spec.target_bonds_per_gel.unwrap_or(spec.c_d as f64),
        equilibration_time: spec.equilibration_time,
        formation_time: spec.formation_time,
    }
}

/// A network realization for replica `id`: loaded from `micro.network.load` (with `{r}`
/// replaced by `id`) or formed in the case's SDPD box.
pub fn network<const D: usize>(case: &Case, id: u64) -> Result<(Network<D>, NetworkStats)> {
    let spec = case
        .micro
        .as_ref()
        .and_then(|m| m.network.as_ref())
        .ok_or_else(|| {
            Error::case(
                "micro.network",
                "model `network` needs a [micro.network] table",
            )
        })?;
    let s = setup::build::<D>(case, id)?;
    let mut net = Network::new(s.system, network_params(spec), case.seed, id)?;
    let stats = match &spec.load {
        Some(pattern) => {
            load_saved(&mut net, pattern, id)?;
            net.stats()
        }
        None => net.form()?,
    };
    log::info!(
        "network realization {id}: {} gel of {} particles, {} bonds ({:.3} per gel particle, \
         histogram {:?}), largest cluster {:.3} of the gel, percolates {:?}",
        stats.gel,
        stats.particles,
        stats.bonds,
        stats.mean_bonds_per_gel,
        stats.bonds_per_gel_histogram,
        stats.largest_cluster_fraction,
        stats.percolates
    );
    Ok((net, stats))
}

/// The key that names saved network realizations.
const LOAD_KEY: &str = "micro.network.load";

/// Restore realization `id` into `net` from the file of `pattern` (`{r}` replaced by `id`),
/// checked completely first; a file that cannot be read or is not a valid saved network of
/// this case is an input error naming the key and the file.
fn load_saved<const D: usize>(net: &mut Network<D>, pattern: &str, id: u64) -> Result<()> {
    let path = pattern.replace("{r}", &id.to_string());
    let state = read_state(Path::new(&path))?;
    net.restore(&state).map_err(|e| {
        let why = e.message();
        Error::case(
            LOAD_KEY,
            format!(
                "saved network `{path}` is not a valid realization {id} of this case: {why}; \
                 form it again with scene `form` and the same [box], [sdpd] and \
                 [micro.network]"
            ),
        )
    })
}

/// Check every saved realization `micro.network.load` names for the `run.replicas` of a
/// case (scenes `shear` and `saos`), so that `--check` refuses a bad file: each restored
/// into the box of realization 0 (the boxes differ only in their random streams, which the
/// files replace).
pub fn check_saved_networks(case: &Case) -> Result<()> {
    use crate::io::case::SceneKind;
    if !matches!(case.scene, SceneKind::Shear | SceneKind::Saos) {
        return Ok(());
    }
    match case.dim {
        2 => check_saved_in::<2>(case),
        _ => check_saved_in::<3>(case),
    }
}

fn check_saved_in<const D: usize>(case: &Case) -> Result<()> {
    let Some(spec) = case.micro.as_ref().and_then(|m| m.network.as_ref()) else {
        return Ok(());
    };
    let Some(pattern) = &spec.load else {
        return Ok(());
    };
    let s = setup::build::<D>(case, 0)?;
    let template = Network::new(s.system, network_params(spec), case.seed, 0)?;
    for r in 0..case.run.replicas as u64 {
        load_saved(&mut template.clone(), pattern, r)?;
    }
    Ok(())
}

/// Network realization `id` restored from a saved `state` (formed elsewhere).
pub fn network_from_state<const D: usize>(
    case: &Case,
    id: u64,
    state: &ModelState,
) -> Result<Network<D>> {
    let spec = case
        .micro
        .as_ref()
        .and_then(|m| m.network.as_ref())
        .ok_or_else(|| Error::case("micro.network", "model `network` needs [micro.network]"))?;
    let s = setup::build::<D>(case, id)?;
    let mut net = Network::new(s.system, network_params(spec), case.seed, id)?;
    net.restore(state)?;
    Ok(net)
}

/// Read a saved model state (JSON, as written by the `form` scene); errors name
/// `micro.network.load` and the file.
pub fn read_state(path: &Path) -> Result<ModelState> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::case(
            LOAD_KEY,
            format!("cannot read saved network `{}`: {e}", path.display()),
        )
    })?;
    serde_json::from_str(&text).map_err(|e| {
        Error::case(
            LOAD_KEY,
            format!("`{}` is not a saved model state: {e}", path.display()),
        )
    })
}

/// Write a model state as JSON (f64 values round-trip exactly).
pub fn write_state(path: &Path, st: &ModelState) -> Result<()> {
    let text = serde_json::to_string(st).map_err(|e| Error::Io(e.to_string()))?;
    std::fs::write(path, text)
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", path.display())))
}
