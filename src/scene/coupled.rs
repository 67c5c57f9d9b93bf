//! Setting up a macroscale coupled to its micro simulations (LHMM): roles, placement and
//! the micro simulations of each worker, built from the case. The interval loop is the one
//! driver of [`crate::coupling::driver`] with [`crate::coupling::source::CoupledPolymer`].
//!
//! Every polymer-carrying macro particle (all fluid particles; wall particles carry none)
//! owns one micro simulation keyed by its global id, so its random stream, and therefore
//! the whole run, does not depend on how many ranks there are or where it is placed.

use crate::coupling::batch::MicroBatch;
use crate::coupling::coupler::Coupler;
use crate::coupling::placement::Placement;
use crate::coupling::source::CoupledState;
use crate::io::checkpoint::Checkpoint;
use crate::io::Case;
use crate::parallel::{Roles, World};
use crate::scene::regions::Assignment;
use crate::scene::registry;
use crate::Result;
use std::collections::BTreeMap;
use std::time::Instant;

/// Number of macro ranks for `case` on `world` with `n_macro` macro particles:
/// `run.macro_ranks`; else every rank when the macroscale is Newtonian, and when it is
/// coupled one macro rank per [`MACRO_PARTICLES_PER_RANK`] particles (at least one, at most
/// every rank): the micro simulations dominate the cost, so few macro ranks suffice.
pub fn macro_ranks(case: &Case, world: &World, n_macro: usize) -> usize {
    macro_ranks_of(case, world.size(), n_macro)
}

/// [`macro_ranks`] for a run on `ranks` ranks (no MPI needed: the memory estimate).
pub fn macro_ranks_of(case: &Case, ranks: usize, n_macro: usize) -> usize {
    match case.run.macro_ranks {
        Some(m) => m,
        None if case.is_coupled() => n_macro.div_ceil(MACRO_PARTICLES_PER_RANK).clamp(1, ranks),
        None => ranks,
    }
}

/// Macro particles per macro rank chosen automatically for a coupled run.
pub const MACRO_PARTICLES_PER_RANK: usize = 20_000;

/// Refuse a coupling interval too long for the explicit coupling to be stable: over one
/// interval the micro stress acts like an explicit viscosity eta_p min(1, dt_c/lambda)
/// (the polymer relaxes only that far within the interval), so the diffusion number
/// N_c = eta_p dt_c min(1, dt_c/lambda)/(rho h^2) must stay below [`MAX_COUPLING_NUMBER`]
/// (twice the SPH viscous coefficient; measured on the tensile film with lambda = 0.01:
/// stable at N_c = 0.056, unstable at 0.1). eta_p = alpha eta'_p; lambda is the micro
/// model's relaxation time where it has one (none known: lambda = 0, the conservative case).
pub fn check_coupling_interval(case: &Case, h: f64, rho: f64) -> Result<()> {
    let Some(c) = case.coupling.as_ref() else {
        return Ok(());
    };
    let semi = c.scheme == crate::io::case::CouplingScheme::SemiImplicit;
    if !semi && c.lambda_micro.is_some() {
        return Err(crate::Error::case(
            "coupling.lambda_micro",
            "is the semi-implicit element's relaxation time: give it with coupling.scheme = \
             \"semi_implicit\", or remove it",
        ));
    }
    if semi && case.macro_polymer_viscosity().is_none() {
        return Err(crate::Error::case(
            "coupling.scheme",
            "semi_implicit needs the micro model's polymer viscosity eta'_p: give \
             coupling.eta_p_micro (measured with the micro `shear` scene)",
        ));
    }
    if semi {
        // Stable for any interval while alpha eta'_p is at least half the polymer's
        // viscosity over the interval (README, "Semi-implicit coupling").
        return Ok(());
    }
    let Some(eta_p) = case.macro_polymer_viscosity() else {
        log::warn!(
            "coupling: the macro polymer viscosity is unknown (give coupling.eta_p_micro), so \
             the stability of coupling.t_coupling = {} is not checked",
            c.t_coupling
        );
        return Ok(());
    };
    let lambda = case.micro_parameters().map_or(0.0, |(_, lambda)| lambda);
    let number = |dt: f64| eta_p * dt * (dt / lambda).min(1.0) / (rho * h * h);
    let n = number(c.t_coupling);
    if n > MAX_COUPLING_NUMBER {
        // Largest stable interval: bisect number(dt) = MAX (it increases with dt).
        let (mut lo, mut hi) = (0.0, c.t_coupling);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if number(mid) > MAX_COUPLING_NUMBER {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        return Err(crate::Error::case(
            "coupling.t_coupling",
            format!(
                "{} is too long for the explicit coupling to be stable: its diffusion number \
                 eta_p dt_c min(1, dt_c/lambda)/(rho h^2) = {n:.3} exceeds \
                 {MAX_COUPLING_NUMBER} (eta_p = {eta_p}, lambda = {lambda}, h = {h}); use \
                 t_coupling <= {lo:.3e}, or coupling.scheme = \"semi_implicit\", which is \
                 stable at any interval",
                c.t_coupling
            ),
        ));
    }
    Ok(())
}

/// Lines of `--check` for a coupled scene: the scaling, the coupling's stability number, the
/// Weissenberg numbers at the scene's largest rate `rate_max` [1/time] and the cost estimate
/// for `n_polymer` micro simulations (those `assignment` puts on cheap models cost nothing).
/// Also runs [`check_coupling_interval`].
pub fn plan_lines<const D: usize>(
    case: &Case,
    h: f64,
    rho: f64,
    rate_max: f64,
    n_polymer: usize,
    assignment: &Assignment,
) -> Result<Vec<(String, String)>> {
    check_coupling_interval(case, h, rho)?;
    check_micro_boxes(case, n_polymer as u64)?;
    let scaling = case.coupling_scaling()?;
    let c = case
        .coupling
        .as_ref()
        .ok_or_else(|| crate::Error::case("coupling", "this scene needs [coupling]"))?;
    let eta_p = case.macro_polymer_viscosity();
    let beta = eta_p.map(|e| e / (case.macro_medium().eta + e));
    let micro = case.micro.as_ref();
    let lambda = case.micro_parameters().map(|(_, lambda)| lambda);
    let fmt = |x: Option<f64>| x.map_or("unknown".to_string(), |v| format!("{v:.4}"));
    let n_full = assignment.full_count(n_polymer as u64);
    // Micro particle-steps per unit of (micro = macro) time, per simulation. A model
    // advances each coupling interval in whole steps of at most its dt, at least one (as
    // `advance` does), so an interval shorter than dt still costs a full step.
    let steps_per_interval = |dt: f64| ((c.t_coupling / dt) * (1.0 - 1e-12)).ceil().max(1.0);
    let per_sim = match micro.map(|m| m.model) {
        Some(crate::io::case::ModelKind::Dumbbell) => {
            micro.and_then(|m| m.dumbbell.as_ref()).map(|d| {
                let dt = d.dt.unwrap_or(d.lambda / 100.0);
                d.count as f64 * steps_per_interval(dt) / c.t_coupling
            })
        }
        Some(crate::io::case::ModelKind::Network) => {
            let s = crate::scene::setup::build::<D>(case, 0)?;
            let n = s.system.particles.len() as f64;
            Some(n * steps_per_interval(s.system.dt()) / c.t_coupling)
        }
        _ => Some(0.0),
    };
    Ok(vec![
        (
            "coupling alpha, beta, tau_m".into(),
            format!("{:.4}, {}, {}", scaling.alpha, fmt(beta), scaling.tau_m),
        ),
        ("macro polymer viscosity alpha eta'_p".into(), fmt(eta_p)),
        (
            "coupling scheme".into(),
            match c.scheme {
                crate::io::case::CouplingScheme::Explicit => {
                    "explicit (the interval is bounded by the coupling's diffusion number)".into()
                }
                crate::io::case::CouplingScheme::SemiImplicit => match case.implicit_polymer() {
                    Some(m) => format!(
                        "semi_implicit: a Maxwell element (eta {:.4}, lambda {}) at every macro \
                         step, the micro stress beyond it held over the interval",
                        m.eta, m.lambda
                    ),
                    None => "semi_implicit (eta'_p unknown)".into(),
                },
            },
        ),
        ("eta_p_micro measured for".into(), eta_p_provenance(case)),
        (
            "coupling interval, intervals per unit time".into(),
            format!("{}, {:.1}", c.t_coupling, 1.0 / c.t_coupling),
        ),
        (
            "Weissenberg macro (lambda rate_max), micro (/tau_m)".into(),
            format!(
                "{}, {}",
                fmt(lambda.map(|l| l * rate_max)),
                fmt(lambda.map(|l| l * rate_max / scaling.tau_m))
            ),
        ),
        (
            "micro simulations".into(),
            match n_polymer - n_full {
                0 => n_polymer.to_string(),
                cheap => format!("{n_full} (and {cheap} particles on cheap region models)"),
            },
        ),
        (
            "cost estimate".into(),
            per_sim.map_or("unknown".into(), |r| {
                let adaptive = if c.adaptive.is_some() {
                    " at most (adaptive: only the particles that switch create theirs)"
                } else {
                    ""
                };
                format!(
                    "{:.3e} micro particle-steps per unit macro time{adaptive}",
                    r * n_full as f64
                )
            }),
        ),
    ])
}

/// Largest coupling diffusion number (see [`check_coupling_interval`]).
pub const MAX_COUPLING_NUMBER: f64 = 0.0625;

/// Refuse `output.micro_boxes` ids that are not macro fluid particles `0..n_polymer` (the
/// ones carrying a micro simulation; walls come after them).
pub fn check_micro_boxes(case: &Case, n_polymer: u64) -> Result<()> {
    for (k, &id) in case.output.micro_boxes.iter().enumerate() {
        if id >= n_polymer {
            return Err(crate::Error::case(
                format!("output.micro_boxes[{k}]"),
                format!(
                    "{id} is not a macro fluid particle: the fluid particles, which carry the \
                     micro simulations, are 0 to {} (wall particles carry none)",
                    n_polymer.saturating_sub(1)
                ),
            ));
        }
    }
    Ok(())
}

/// The coupling of this rank for macro particles `0..n_polymer` (global ids): placement by
/// cost over all ranks, this rank's micro simulations built, and the transport. Micro box
/// snapshots (`output.micro_boxes`) go to `out`.
///
/// With `restart`, every micro simulation is restored from the checkpoint instead (wherever
/// it was placed when written) and the coupling continues from the saved progress.
///
/// `assignment` puts some particles on cheap region models: they never create a micro
/// simulation and weigh almost nothing in the placement (every full one costs the same:
/// same model, same size).
pub fn coupler<const D: usize>(
    case: &Case,
    world: &World,
    roles_transport: Box<dyn crate::coupling::transport::CouplingTransport>,
    n_polymer: u64,
    out: &std::path::Path,
    restart: Option<(&Checkpoint, CoupledState)>,
    assignment: &Assignment,
) -> Result<Coupler<D>> {
    check_micro_boxes(case, n_polymer)?;
    let scaling = case.coupling_scaling()?;
    let span = case
        .coupling
        .as_ref()
        .map(|c| c.t_coupling)
        .unwrap_or(f64::NAN);
    let sims: Vec<(u64, f64)> = (0..n_polymer).map(|id| (id, assignment.cost(id))).collect();
    let placement = Placement::balanced(&sims, &vec![1.0; world.size()]);
    if world.rank() == 0 {
        log::info!(
            "placement: {} micro simulations on {} worker(s), estimated cost per worker \
             {:?} (a full micro simulation 1)",
            placement.len(),
            world.size(),
            placement
                .load()
                .iter()
                .map(|&l| (l * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
    let start = Instant::now();
    let (cheap, mine): (Vec<u64>, Vec<u64>) = placement
        .on_worker(world.rank())
        .into_iter()
        .partition(|&id| assignment.cheap(id).is_some());
    let checkpoint = restart.as_ref().map(|r| r.0);
    let mut models = cheap_models::<D>(case, world, assignment, &cheap, checkpoint)?;
    // All ranks know the assignment, so all skip (or all join) the collective formation.
    if assignment.full_count(n_polymer) > 0 {
        models.append(&mut full_models::<D>(case, world, &mine, checkpoint)?);
    }
    if world.rank() == 0 {
        log::info!(
            "micro simulations of rank 0 built in {:.2} s",
            start.elapsed().as_secs_f64()
        );
    }
    let mut batch = MicroBatch::new(models, scaling, world.rank());
    if let Some(c) = &case.coupling {
        batch.inject_failure = c.fail_particle.map(|id| (id, c.fail_time));
    }
    if let (false, Some(every)) = (
        case.output.micro_boxes.is_empty(),
        case.output.micro_box_every,
    ) {
        let ids = &case.output.micro_boxes;
        batch.boxes = Some(Box::new(match &restart {
            Some((_, st)) => {
                crate::io::fields::MicroBoxes::resume(out, ids, every, st.coupling.time)
            }
            None => crate::io::fields::MicroBoxes::new(out, ids, every),
        }));
    }
    let mut coupler = Coupler::new(roles_transport, placement, batch, span, 0.0);
    coupler.set_filter_time(case.coupling.as_ref().map_or(0.0, |c| c.filter_time));
    if let Some((_, st)) = restart {
        coupler.resume(st.coupling);
    }
    Ok(coupler)
}

/// A worker's micro simulations by macro particle id.
type Models<const D: usize> = BTreeMap<u64, Box<dyn crate::micro::model::MicroModel<D>>>;

/// This worker's particles `mine` on micro.model (adaptive with `coupling.adaptive`),
/// built, or restored from `restart`. Collective.
fn full_models<const D: usize>(
    case: &Case,
    world: &World,
    mine: &[u64],
    restart: Option<&Checkpoint>,
) -> Result<Models<D>> {
    let network = case
        .micro
        .as_ref()
        .is_some_and(|m| m.model == crate::io::case::ModelKind::Network);
    if let Some(spectrum) = registry::adaptive_spectrum(case)? {
        return adaptive_models::<D>(case, world, mine, network, &spectrum, restart);
    }
    if let Some(c) = restart {
        return restored_models::<D>(world, c, mine, |id, state| {
            if network {
                Ok(Box::new(registry::network_from_state::<D>(
                    case, id, state,
                )?))
            } else {
                let mut m = registry::build::<D>(case, id)?;
                m.restore(state)?;
                Ok(m)
            }
        });
    }
    if network {
        return network_models::<D>(case, world, mine);
    }
    mine.iter()
        .map(|&id| Ok((id, registry::build::<D>(case, id)?)))
        .collect()
}

/// This worker's particles `mine` on the cheap models `assignment` gives them (closed
/// forms: no micro simulation), built, or restored from `restart` (collective then). The
/// Maxwell spectrum is fitted once, on every rank alike.
fn cheap_models<const D: usize>(
    case: &Case,
    world: &World,
    assignment: &Assignment,
    mine: &[u64],
    restart: Option<&Checkpoint>,
) -> Result<Models<D>> {
    use crate::io::case::ModelKind;
    use crate::micro::model::MicroModel;
    let maxwell = case.micro.as_ref().and_then(|m| {
        m.regions
            .iter()
            .any(|r| r.model.cheap() == Some(ModelKind::Maxwell))
            .then_some(m.maxwell.as_ref())
            .flatten()
    });
    let spectrum = maxwell.map(|m| m.spectrum()).transpose()?;
    let make = |id: u64| -> Result<Box<dyn MicroModel<D>>> {
        match (assignment.cheap(id), &spectrum) {
            (Some(ModelKind::Maxwell), Some(s)) => Ok(Box::new(
                crate::micro::maxwell::Maxwell::<D>::new(s.clone())?,
            )),
            (Some(kind), _) => registry::build_kind::<D>(case, kind, id),
            (None, _) => Err(crate::Error::Parallel(format!(
                "particle {id} has no cheap model"
            ))),
        }
    };
    match restart {
        Some(c) => restored_models::<D>(world, c, mine, |id, state| {
            let mut m = make(id)?;
            m.restore(state)?;
            Ok(m)
        }),
        None => mine.iter().map(|&id| Ok((id, make(id)?))).collect(),
    }
}

/// This worker's micro simulations `mine` restored from checkpoint `c`, each built from its
/// saved state by `make(id, state)`, every rank agreeing on success (a failure on one stops
/// all). Collective.
fn restored_models<const D: usize>(
    world: &World,
    c: &Checkpoint,
    mine: &[u64],
    make: impl Fn(
        u64,
        &crate::micro::model::ModelState,
    ) -> Result<Box<dyn crate::micro::model::MicroModel<D>>>,
) -> Result<Models<D>> {
    let restored = (|| -> Result<Models<D>> {
        use crate::micro::model::{MicroModel, ModelState};
        let index = c.micro_index()?;
        let mut models: BTreeMap<u64, Box<dyn MicroModel<D>>> = BTreeMap::new();
        for &id in mine {
            let entry = index.get(&id).ok_or_else(|| {
                crate::Error::Io(format!(
                    "checkpoint `{}` holds no micro simulation of macro particle {id}",
                    c.path().display()
                ))
            })?;
            let state = ModelState::from_bytes(&c.micro_state(*entry)?)?;
            let model: Box<dyn MicroModel<D>> = make(id, &state)?;
            models.insert(id, model);
        }
        Ok(models)
    })();
    let status = restored.as_ref().map(|_| ()).map_err(|e| e.clone());
    crate::io::checkpoint::agree(&world.comm(), status)?;
    restored
}

/// The micro simulations of a coupled run, gathered on rank 0 (point to point; every rank
/// calls it once its coupling has ended normally): `micro_simulations_created` (an
/// all-micro run creates one per particle, an adaptive one only for the particles that
/// switched, a cheap region model never) and, with regions, each region's model and
/// particle count, for `summary.json`. An adaptive run or one with regions also gets
/// `micro.csv` in `out`: per particle its accumulated equivalent strain (macro units, the
/// micro one times tau_m; -1 when its model is not adaptive), the time it switched (-1:
/// never), its particle-steps, its region (-1: outside every region) and the model it
/// runs. Other ranks get None.
pub fn micro_report<const D: usize>(
    world: &World,
    coupler: &Coupler<D>,
    tau_m: f64,
    out: &std::path::Path,
    assignment: &Assignment,
) -> Result<Option<serde_json::Value>> {
    type Row = ([f64; 5], String);
    let batch = coupler.batch();
    let rows: Vec<Row> = coupler
        .placement()
        .on_worker(world.rank())
        .into_iter()
        .filter_map(|id| batch.model(id).map(|m| (id, m)))
        .map(|(id, m)| {
            let (created, strain, at) = match m.switch() {
                Some(s) => (
                    s.switched_at.is_some(),
                    s.strain * tau_m,
                    s.switched_at.unwrap_or(-1.0),
                ),
                None => (m.dt().is_finite(), f64::NAN, -1.0),
            };
            let row = [id as f64, created as u8 as f64, strain, at, m.cost() as f64];
            (row, m.name().to_string())
        })
        .collect();
    let local = serde_json::to_string(&rows).map_err(|e| crate::Error::Io(e.to_string()))?;
    let Some(all) = world.gather_strings(&local) else {
        return Ok(None);
    };
    let mut rows: Vec<Row> = Vec::new();
    for text in all {
        let part: Vec<([Option<f64>; 5], String)> =
            serde_json::from_str(&text).map_err(|e| crate::Error::Parallel(e.to_string()))?;
        rows.extend(
            part.into_iter()
                .map(|(r, name)| (r.map(|x| x.unwrap_or(f64::NAN)), name)),
        );
    }
    rows.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
    let adaptive = rows.iter().any(|r| r.0[2].is_finite());
    let regions = assignment.summary();
    let by_region = regions.as_array().is_some_and(|r| !r.is_empty());
    if adaptive || by_region {
        let mut csv = crate::io::output::Csv::create(
            &out.join("micro.csv"),
            &[
                "id",
                "accumulated_strain",
                "switched_at",
                "particle_steps",
                "region",
                "model",
            ],
        )?;
        for (r, name) in &rows {
            let region = assignment.region(r[0] as u64).map_or(-1.0, |k| k as f64);
            let strain = if r[2].is_finite() { r[2] } else { -1.0 };
            csv.row_labelled(&[r[0], strain, r[3], r[4], region], name)?;
        }
        csv.flush()?;
    }
    let mut v = serde_json::json!({
        "adaptive": adaptive,
        "micro_simulations": rows.len(),
        "micro_simulations_created": rows.iter().filter(|r| r.0[1] > 0.0).count(),
    });
    if by_region {
        v["regions"] = regions;
        v["outside_regions"] = assignment.outside(rows.len() as u64).into();
    }
    Ok(Some(v))
}

/// The realization (template) of macro particle `id`: drawn at random, keyed by the case
/// seed and the id.
pub fn realization_of(seed: u64, id: u64, realizations: usize) -> u64 {
    use rand::Rng;
    crate::sdpd::noise::stream(seed ^ 0x7265_616c_697a_6174, id).next_u64() % realizations as u64
}

/// This worker's network micro simulations: `coupling.realizations` templates formed in
/// parallel (template r on rank r mod P, shared as saved states), each macro particle's
/// simulation a copy of its template with its own random stream (seed, id). Collective.
fn network_models<const D: usize>(case: &Case, world: &World, mine: &[u64]) -> Result<Models<D>> {
    use crate::micro::model::MicroModel;
    let templates = network_templates::<D>(case, world, mine)?;
    let realizations = case.coupling.as_ref().map_or(1, |c| c.realizations);
    let mut models: Models<D> = BTreeMap::new();
    for &id in mine {
        let mut net = templates[&realization_of(case.seed, id, realizations)].clone();
        net.reseed(case.seed, id);
        models.insert(id, Box::new(net));
    }
    Ok(models)
}

/// The network templates (realizations) the macro particles `mine` use, by realization:
/// `coupling.realizations` formed in parallel (template r on rank r mod P) and shared as
/// saved states. Collective.
fn network_templates<const D: usize>(
    case: &Case,
    world: &World,
    mine: &[u64],
) -> Result<BTreeMap<u64, crate::micro::network::Network<D>>> {
    use crate::micro::model::{MicroModel, ModelState};
    let realizations = case.coupling.as_ref().map_or(1, |c| c.realizations);
    let start = Instant::now();
    let formed: Result<Vec<(u64, ModelState)>> = (world.rank()..realizations)
        .step_by(world.size())
        .map(|r| registry::network::<D>(case, r as u64).map(|(net, _)| (r as u64, net.save())))
        .collect();
    // Share the states (or the failure) with every rank, so no rank waits on a failed one.
    let local = match &formed {
        Ok(v) => serde_json::to_string(&Ok::<_, String>(v)),
        Err(e) => serde_json::to_string(&Err::<Vec<(u64, ModelState)>, _>(e.to_string())),
    }
    .map_err(|e| crate::Error::Parallel(e.to_string()))?;
    let mut states = BTreeMap::new();
    for (rank, text) in world.all_gather_strings(&local).iter().enumerate() {
        let decoded: std::result::Result<Vec<(u64, ModelState)>, String> =
            serde_json::from_str(text).map_err(|e| crate::Error::Parallel(e.to_string()))?;
        match decoded {
            Ok(v) => states.extend(v),
            Err(msg) => {
                formed.as_ref().map_err(|e| e.clone())?;
                return Err(crate::Error::numerics(format!(
                    "forming network realizations failed on rank {rank}: {msg}"
                )));
            }
        }
    }
    if world.rank() == 0 {
        log::info!(
            "{realizations} network realization(s) formed on {} rank(s) in {:.1} s",
            world.size().min(realizations),
            start.elapsed().as_secs_f64()
        );
    }
    let mut templates = BTreeMap::new();
    for &id in mine {
        let r = realization_of(case.seed, id, realizations);
        if let std::collections::btree_map::Entry::Vacant(slot) = templates.entry(r) {
            let state = states.get(&r).ok_or_else(|| {
                crate::Error::Parallel(format!("network realization {r} was not shared"))
            })?;
            slot.insert(registry::network_from_state::<D>(case, r, state)?);
        }
    }
    Ok(templates)
}

/// This worker's adaptive micro simulations `mine` (`coupling.adaptive`): each starts on the
/// surrogate of `spectrum` and creates its full model only when it switches: for a network
/// a copy of its template (formed collectively, as for an all-micro run) with its own
/// random stream (seed, id), else the model the registry builds. With `restart` each is
/// restored from the checkpoint (a switched one recreates its full model and restores it).
/// Collective.
fn adaptive_models<const D: usize>(
    case: &Case,
    world: &World,
    mine: &[u64],
    network: bool,
    spectrum: &crate::micro::maxwell::Spectrum,
    restart: Option<&Checkpoint>,
) -> Result<Models<D>> {
    use crate::micro::adaptive::Factory;
    use crate::micro::model::MicroModel;
    use std::sync::Arc;
    let realizations = case.coupling.as_ref().map_or(1, |c| c.realizations);
    let templates: BTreeMap<u64, Arc<crate::micro::network::Network<D>>> = if network {
        network_templates::<D>(case, world, mine)?
            .into_iter()
            .map(|(r, t)| (r, Arc::new(t)))
            .collect()
    } else {
        BTreeMap::new()
    };
    let shared = Arc::new(case.clone());
    let factory = |id: u64| -> Factory<D> {
        match templates.get(&realization_of(case.seed, id, realizations)) {
            Some(t) if network => {
                let t = t.clone();
                Arc::new(move |seed, id| {
                    let mut net = (*t).clone();
                    net.reseed(seed, id);
                    Ok(Box::new(net) as Box<dyn MicroModel<D>>)
                })
            }
            _ => {
                let case = shared.clone();
                Arc::new(move |_, id| registry::build::<D>(&case, id))
            }
        }
    };
    let make = |id: u64| -> Result<Box<dyn MicroModel<D>>> {
        registry::adaptive::<D>(case, spectrum, factory(id), id)?
            .ok_or_else(|| crate::Error::case("coupling.adaptive", "the case is not adaptive"))
    };
    let Some(c) = restart else {
        return mine.iter().map(|&id| Ok((id, make(id)?))).collect();
    };
    restored_models::<D>(world, c, mine, |id, state| {
        let mut m = make(id)?;
        m.restore(state)?;
        Ok(m)
    })
}

/// The roles of `case` on `world` for `n_macro` macro particles (collective).
pub fn roles(case: &Case, world: &World, n_macro: usize) -> Result<Roles> {
    let m = macro_ranks(case, world, n_macro);
    if world.rank() == 0 && case.is_coupled() {
        log::info!(
            "roles: {m} macro rank(s) of {}, every rank a micro worker",
            world.size()
        );
    }
    world.roles(m)
}

/// Whether `coupling.eta_p_micro` was measured for the case's network (`--check`).
fn eta_p_provenance(case: &Case) -> String {
    let c = case.coupling.as_ref();
    let Some(eta) = c.and_then(|c| c.eta_p_micro) else {
        return "not given".into();
    };
    match (
        c.and_then(|c| c.eta_p_micro_for.as_ref()),
        case.network_fingerprint(),
    ) {
        (_, None) => format!("{eta} (not a network model)"),
        (None, Some(_)) => format!(
            "{eta}: NOT RECORDED for which network; measure it on this one (scene shear, or \
             scene calibrate writes it with coupling.eta_p_micro_for)"
        ),
        (Some(a), Some(b)) if *a == b => format!("{eta}: this network ({b})"),
        (Some(a), Some(b)) => format!(
            "{eta}: ANOTHER network ({a}); this case's is {b}: alpha is off by the ratio of the \
             two eta'_p, measure it again"
        ),
    }
}
