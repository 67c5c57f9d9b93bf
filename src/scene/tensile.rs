//! Scene `tensile`: the Newtonian (or constant-polymer-viscosity) film of
//! [`crate::continuum::tensile`] pulled between two walls. Writes `tensile.csv` with exactly
//! the contract columns `time,strain,stress,width_ratio,broken_bond_fraction` (+ `stress_mean`,
//! the stress averaged over each sample interval; with [units] last `time_s`, `stress_pa`,
//! `stress_mean_pa`), the
//! diagnostics `tensile-diagnostics.csv` (area, middle-slice stretch, planar-extension
//! estimate, closest pair, density range), field snapshots at the requested strains
//! (`output.fields`: `fields-NNNN.h5` with the ParaView index `fields.xdmf`, see
//! [`crate::io::fields`], and/or legacy VTK polydata `fields-NNNN.vtk`; velocity, density,
//! pressure, polymer stress, kind 0 fluid / 1 bottom wall / 2 top wall, micro broken-bond
//! fraction), and the final figures for `summary.json`.
//!
//! The medium is [sdpd] (eta, zeta, c, rho0, p_background, kernel); its h and mass are not
//! used (h = tensile.h_factor x dx, m = rho0 dx dy).

use super::checkpoints::{self, Checkpointer};
use super::coupled;
use super::film::{run_film, Observer, Progress, TensileRun};
use super::regions::Assignment;
use super::RunOptions;
use crate::continuum::comm::Comm;
use crate::continuum::decomp::Record;
use crate::continuum::tensile::{build, fluid_count, Film, RemedyChoice, Sample, TensileParams};
use crate::coupling::source::{CoupledPolymer, CoupledState, NewtonianPolymer, PolymerSource};
use crate::io::case::RemedyKind;
use crate::io::checkpoint::{Checkpoint, Part};
use crate::io::fields::FieldSeries;
use crate::io::output::{write_vtk_points, Csv, VtkField};
use crate::io::Case;
use crate::parallel::World;
use crate::sdpd::kernel::Kernel;
use crate::units::Units;
use crate::{Error, Result};
use serde_json::json;
use std::path::{Path, PathBuf};

/// The parameters of the film a case describes.
pub fn params(case: &Case) -> Result<TensileParams> {
    let t = case
        .tensile
        .as_ref()
        .ok_or_else(|| Error::case("tensile", "scene `tensile` needs [tensile]"))?;
    let sd = case.macro_medium();
    Ok(TensileParams {
        width: t.width,
        length: t.length,
        nx: t.nx,
        h_factor: t.h_factor,
        kernel: sd.kernel,
        eta: sd.eta,
        friction_share: t.friction_share,
        zeta: sd.zeta,
        eta_p: t.eta_p,
        eta_p_other: if case.is_coupled() {
            case.macro_polymer_viscosity().unwrap_or(0.0)
        } else {
            0.0
        },
        implicit_polymer: case.implicit_polymer(),
        rho0: sd.rho0,
        c: sd.c,
        p_background: sd.p_background,
        pull_speed: t.pull_speed,
        wall_layers: t.wall_layers,
        remedy: match t.remedy {
            RemedyKind::None => RemedyChoice::None,
            RemedyKind::ArtificialStress => RemedyChoice::ArtificialStress,
            RemedyKind::Shifting => RemedyChoice::Shifting,
        },
        epsilon: t.epsilon,
        exponent: t.exponent as i32,
        shift_coefficient: t.shift_coefficient,
        snapshot_strains: t.snapshot_strains.clone(),
        final_strain: t.final_strain,
        sample_strain: t.sample_strain,
        safety: case.time.dt_factor,
        min_distance: t.min_distance,
        density_range: [t.density_min, t.density_max],
        progress_seconds: case.output.progress_seconds,
        start_in_extension: t.start == crate::io::case::StartKind::Extension,
    })
}

/// The micro model of each fluid particle from `micro.regions` and its initial position
/// (warnings for empty regions logged when `log`).
pub(crate) fn assignment(case: &Case, p: &TensileParams, log: bool) -> Result<Assignment> {
    let regions = case.micro.as_ref().map_or(&[][..], |m| &m.regions[..]);
    if regions.is_empty() {
        return Ok(Assignment::uniform());
    }
    let positions: Vec<[f64; 2]> = crate::continuum::tensile::fluid_positions::<2>(p)?
        .iter()
        .map(|x| [x[0], x[1]])
        .collect();
    Ok(Assignment::new(regions, &positions, log))
}

/// Derived quantities for `--check` and the start-up log.
pub fn plan_lines(case: &Case) -> Result<Vec<(String, String)>> {
    let p = params(case)?;
    let film = build::<2>(&p, Comm::single())?;
    let s = &film.system;
    let limits = s.limits();
    let (dt, which) = limits.min();
    let eta = p.eta + p.eta_p;
    let t_end = p.final_strain * p.length / p.pull_speed;
    let origin = super::setup::macro_step_origin(case, p.safety, dt, which);
    origin.check()?;
    origin.steps(t_end, "tensile.final_strain / tensile.pull_speed")?;
    let mut lines: Vec<(String, String)> = vec![
        ("scene".into(), "tensile".into()),
        (
            "particles (fluid, wall)".into(),
            format!("{}, {}", film.n_fluid, s.n_global() - film.n_fluid),
        ),
        (
            "lattice nx x ny, dx, dy".into(),
            format!(
                "{} x {}, {:.5}, {:.5}",
                film.lattice[0], film.lattice[1], film.spacing[0], film.spacing[1]
            ),
        ),
        (
            "kernel support h".into(),
            format!("{}", s.kernel().support()),
        ),
        ("wall layers".into(), film.wall_layers.to_string()),
        (
            "Reynolds rho V d0/(eta + eta_p)".into(),
            format!("{:.4}", p.rho0 * p.pull_speed * p.width / eta),
        ),
        ("Mach V/c".into(), format!("{:.4}", p.pull_speed / p.c)),
        ("remedy".into(), format!("{:?}", p.remedy)),
        (
            "dt limits at start".into(),
            format!(
                "cfl {:.4e}, viscous {:.4e}, force {:.4e}, polymer {:.4e}",
                limits.cfl, limits.viscous, limits.force, limits.polymer
            ),
        ),
        ("binding limit".into(), format!("{which} {dt:.4e}")),
        ("simulated time".into(), format!("{t_end:.4}")),
        (
            "steps (estimate)".into(),
            format!("{:.0}", t_end / (p.safety * dt)),
        ),
    ];
    lines.extend(physical_plan_lines(&case.units(), &p, t_end));
    if case.is_coupled() {
        let h = p.h_factor * p.width / p.nx as f64;
        let rate = p.pull_speed / p.length;
        lines.extend(coupled::plan_lines::<2>(
            case,
            h,
            p.rho0,
            rate,
            film.n_fluid,
            &assignment(case, &p, true)?,
        )?);
    }
    Ok(lines)
}

/// The film in physical units for `--check` (each line only when its units are given):
/// d0 and L0 in mm, the pull speed in mm/s, the nominal strain rate V/L0 in 1/s, the time
/// to the final strain in s, and what one model stress unit is in Pa.
fn physical_plan_lines(u: &Units, p: &TensileParams, t_end: f64) -> Vec<(String, String)> {
    let mm = |x: f64| u.length_m(x).map(|m| 1e3 * m);
    let mut lines = Vec::new();
    if let (Some(d0), Some(l0)) = (mm(p.width), mm(p.length)) {
        lines.push(("film d0, L0 [mm]".into(), format!("{d0:.6}, {l0:.6}")));
    }
    if let Some(v) = u.velocity_m_s(p.pull_speed) {
        lines.push(("pull speed V [mm/s]".into(), format!("{:.6}", 1e3 * v)));
    }
    if let Some(rate) = u.rate_per_s(p.pull_speed / p.length) {
        lines.push((
            "nominal strain rate V/L0 [1/s]".into(),
            format!("{rate:.6e}"),
        ));
    }
    if let Some(t) = u.time_s(t_end) {
        lines.push((
            format!("time to strain {} [s]", p.final_strain),
            format!("{t:.6e}"),
        ));
    }
    if let Some(pa) = u.stress_pa(1.0) {
        lines.push(("stress unit [Pa]".into(), format!("{pa:.6e}")));
    }
    lines
}

/// Run the film decomposed in slabs over the macro ranks (`run.macro_ranks`, default all
/// ranks; the outputs are the same bits on any number); rank 0 writes the files and gets
/// the final figures.
///
/// With a [micro] model every fluid particle carries a micro simulation (the macro ranks
/// `run.macro_ranks`, default rank 0 alone, and every rank holds micro simulations).
pub fn run(case: &Case, world: &World, opts: &RunOptions) -> Result<Option<serde_json::Value>> {
    let out = opts.out_dir.as_path();
    let p = params(case)?;
    let n_fluid = fluid_count::<2>(&p)?;
    let roles = coupled::roles(case, world, n_fluid)?;
    let writes = world.rank() == 0;
    let coupled_run = case.is_coupled();
    // Every rank holding state writes its part of the checkpoints: all ranks of a coupled
    // run (each holds micro simulations), the macro ranks of a Newtonian one.
    let io = if coupled_run {
        Some(world.comm())
    } else {
        roles.macro_group
    };
    let Some(io) = io else {
        return Ok(None);
    };
    let layout = (world.size(), coupled::macro_ranks(case, world, n_fluid));
    let mut ck = Checkpointer::new(case, out, &opts.resolved_case_toml, io, "tensile", layout)?;
    let restart = match &opts.restart {
        Some(arg) => Some(ck.open(arg, opts.force)?),
        None => {
            if writes {
                ck.clear_earlier_run();
            }
            None
        }
    };
    let state = restart
        .as_ref()
        .map(|c| SceneState::parse(&c.header.scene_state))
        .transpose()?;
    if !coupled_run {
        let comm = roles
            .macro_comm
            .ok_or_else(|| crate::Error::Parallel("a macro rank without its group".into()))?;
        let resume = restart.as_ref().zip(state);
        let v = one(
            case,
            out,
            comm,
            writes,
            &mut NewtonianPolymer::default(),
            &mut ck,
            resume,
        )?;
        return Ok(writes.then_some(v));
    }
    coupled::check_coupling_interval(case, p.h_factor * p.width / p.nx as f64, p.rho0)?;
    let n_polymer = n_fluid as u64;
    let from = match (&restart, &state) {
        (Some(c), Some(st)) => Some((c, CoupledState::parse(&st.source)?)),
        _ => None,
    };
    let tau_m = case.coupling_scaling()?.tau_m;
    let regions = assignment(case, &p, writes)?;
    let mut coupler =
        coupled::coupler::<2>(case, world, roles.transport, n_polymer, out, from, &regions)?;
    coupler.stop_flag = Some(checkpoints::stop_flag());
    let Some(comm) = roles.macro_comm else {
        coupler.serve_until_stop(&mut |step, c| {
            let part = Part {
                micro: c.batch().states(),
                ..Part::default()
            };
            let header = ck.header(0.0, step, String::new());
            ck.write(&header, &part).map(|_| ())
        })?;
        coupled::micro_report(world, &coupler, tau_m, out, &regions)?;
        return Ok(None);
    };
    let mut source = CoupledPolymer::new(&mut coupler);
    let r = one(
        case,
        out,
        comm,
        writes,
        &mut source,
        &mut ck,
        restart.as_ref().zip(state),
    );
    let costs = source.costs();
    let source_noise = source.noise_summary();
    // A stop on a signal is a clean end for the workers.
    let clean = r.is_ok() || matches!(r, Err(crate::Error::Interrupted(_)));
    coupler.finish(match &r {
        Err(e) if !clean => Err(e),
        _ => Ok(()),
    });
    // The workers report after a clean end only.
    let report = match clean {
        true => coupled::micro_report(world, &coupler, tau_m, out, &regions)?,
        false => None,
    };
    let mut v = r?;
    v["coupling"] = serde_json::json!(costs);
    v["coupling_noise"] = source_noise;
    if let Some(report) = report {
        v["micro"] = report;
    }
    Ok(writes.then_some(v))
}

/// What the tensile scene saves in a checkpoint besides the particles and the micro
/// simulations.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SceneState {
    /// The loop's progress.
    pub progress: Progress,
    /// The polymer source's own progress (JSON, see [`PolymerSource::checkpoint`]).
    pub source: String,
    /// The snapshots written so far (for `summary.json`).
    pub snapshots: Vec<serde_json::Value>,
    /// The HDF5 + XDMF field series so far (see [`FieldSeries::save`]).
    pub series: Option<serde_json::Value>,
}

impl SceneState {
    fn parse(text: &str) -> Result<Self> {
        serde_json::from_str(text)
            .map_err(|e| crate::Error::Io(format!("checkpoint: unreadable tensile progress: {e}")))
    }
}

/// The tables rank 0 writes.
struct Files {
    /// The physical units of the columns after the model ones.
    units: Units,
    csv: Csv,
    diag: Csv,
}

/// The physical columns `tensile.csv` gains after the model ones (README "Physical
/// units"): `time_s` with units.time, `stress_pa,stress_mean_pa` with units.stress.
fn physical_columns(u: &Units) -> Vec<&'static str> {
    let mut c = Vec::new();
    if u.time.is_some() {
        c.push("time_s");
    }
    if u.stress.is_some() {
        c.extend(["stress_pa", "stress_mean_pa"]);
    }
    c
}

struct Writer<'a> {
    files: Option<Files>,
    dir: PathBuf,
    snapshots: Vec<serde_json::Value>,
    checkpoints: &'a mut Checkpointer,
    /// The HDF5 + XDMF series (`output.fields` = `xdmf` or `both`).
    series: Option<FieldSeries>,
    /// Whether legacy VTK files are written too (`output.fields` = `vtk` or `both`).
    vtk: bool,
}

impl Files {
    /// `tensile.csv` and `tensile-diagnostics.csv` in `out`, with the samples of `resumed`
    /// again (the tables of a restart are the same bits as if the run never stopped).
    fn create(out: &Path, units: Units, resumed: Option<&Progress>) -> Result<Self> {
        let mut header = vec![
            "time",
            "strain",
            "stress",
            "width_ratio",
            "broken_bond_fraction",
            "stress_mean",
        ];
        header.extend(physical_columns(&units));
        let mut files = Files {
            units,
            csv: Csv::create(&out.join("tensile.csv"), &header)?,
            diag: Csv::create(
                &out.join("tensile-diagnostics.csv"),
                &[
                    "time",
                    "strain",
                    "stress_estimate",
                    "area",
                    "mid_stretch",
                    "min_width_particles",
                    "min_pair_distance",
                    "density_min",
                    "density_max",
                    "polymer_stress_rms",
                    "polymer_noise_rms",
                ],
            )?,
        };
        for s in resumed.map_or(&[][..], |pr| &pr.samples) {
            files.row(s)?;
        }
        Ok(files)
    }

    fn row(&mut self, s: &Sample) -> Result<()> {
        let u = &self.units;
        let mut row = vec![
            s.time,
            s.strain,
            s.stress,
            s.width_ratio,
            s.broken_bond_fraction,
            s.stress_mean,
        ];
        row.extend(u.time_s(s.time));
        row.extend(u.stress_pa(s.stress));
        row.extend(u.stress_pa(s.stress_mean));
        self.csv.row(&row)?;
        self.diag.row(&[
            s.time,
            s.strain,
            s.stress_estimate,
            s.area_volume,
            s.mid_stretch,
            s.min_width_particles,
            s.min_pair_distance,
            s.density_range[0],
            s.density_range[1],
            s.polymer_stress_rms,
            s.polymer_noise_rms,
        ])
    }
}

impl Observer<2> for Writer<'_> {
    fn sample(&mut self, _film: &Film<2>, s: &Sample) -> Result<()> {
        match self.files.as_mut() {
            Some(f) => f.row(s),
            None => Ok(()),
        }
    }

    fn after_step(
        &mut self,
        film: &Film<2>,
        progress: &Progress,
        source: &mut dyn PolymerSource<2>,
        last: bool,
    ) -> Result<()> {
        let sys = &film.system;
        let (write, stop) =
            self.checkpoints
                .decide(sys.comm(), sys.time, last, source.stop_requested());
        if !write {
            return Ok(());
        }
        let (micro, source_state) = source.checkpoint(progress.steps)?;
        let (records, dynamics, globals) = sys.checkpoint_part();
        let state = SceneState {
            progress: progress.clone(),
            source: source_state,
            snapshots: self.snapshots.clone(),
            series: self.series.as_ref().map(FieldSeries::save),
        };
        let text = serde_json::to_string(&state).map_err(|e| crate::Error::Io(e.to_string()))?;
        // The tables on disk never lag behind a checkpoint.
        if let Some(f) = self.files.as_mut() {
            f.csv.flush()?;
            f.diag.flush()?;
        }
        let header = self.checkpoints.header(sys.time, progress.steps, text);
        let part = Part {
            records,
            dynamics,
            globals,
            micro,
        };
        let path = self.checkpoints.write(&header, &part)?;
        if stop {
            return Err(Checkpointer::interrupted(&path, sys.time));
        }
        Ok(())
    }

    fn snapshot(&mut self, film: &Film<2>, s: &Sample, index: usize) -> Result<()> {
        // Collective gather; rank 0 writes.
        let records = film.system.gather();
        if self.files.is_none() {
            return Ok(());
        }
        let a = FieldArrays::new(film, &records, s.strain);
        let mut files = Vec::new();
        if let Some(series) = self.series.as_mut() {
            files.push(series.write(
                s.time,
                &[
                    ("strain", s.strain),
                    ("stress", s.stress),
                    ("width_ratio", s.width_ratio),
                ],
                &a.points,
                &a.fields(),
            )?);
        }
        if self.vtk {
            let name = format!("fields-{index:04}.vtk");
            write_fields(&self.dir.join(&name), film, &records, s)?;
            files.push(name);
        }
        log::info!("snapshot {} at strain {:.4}", files.join(", "), s.strain);
        self.snapshots.push(json!({
            "file": files.first(),
            "files": files,
            "strain": s.strain,
            "time": s.time,
            "stress": s.stress,
            "width_ratio": s.width_ratio,
        }));
        Ok(())
    }
}

/// One legacy VTK file of the film's particles (fluid and walls), from the records of all
/// ranks sorted by global id.
pub fn write_fields(path: &Path, film: &Film<2>, records: &[Record<2>], s: &Sample) -> Result<()> {
    let a = FieldArrays::new(film, records, s.strain);
    write_vtk_points(
        path,
        &format!("lhmm tensile film, t = {}, strain = {}", s.time, s.strain),
        &a.points,
        &a.fields(),
    )
}

/// The point data of a field snapshot, from the records of all ranks sorted by global id.
struct FieldArrays {
    points: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    density: Vec<f64>,
    pressure: Vec<f64>,
    pi: Vec<[f64; 9]>,
    kind: Vec<f64>,
    broken: Vec<f64>,
    /// The film's engineering strain at the snapshot, on every point: ParaView colours and
    /// thresholds by point data, not by a file attribute.
    strain: Vec<f64>,
    /// Each particle's global id, the `<id>` of `output.micro_boxes` and `micro-<id>.xdmf`.
    id: Vec<f64>,
}

impl FieldArrays {
    fn new(film: &Film<2>, records: &[Record<2>], strain: f64) -> Self {
        let eos = film.system.material().eos;
        let points: Vec<[f64; 3]> = records.iter().map(|r| [r.pos[0], r.pos[1], 0.0]).collect();
        let vel: Vec<[f64; 3]> = records.iter().map(|r| [r.vel[0], r.vel[1], 0.0]).collect();
        let density: Vec<f64> = records.iter().map(|r| r.density).collect();
        let pressure: Vec<f64> = records
            .iter()
            .map(|r| eos.pressure(r.mass * r.density))
            .collect();
        let pi: Vec<[f64; 9]> = records
            .iter()
            .map(|r| {
                let m = r.polymer_stress;
                [
                    m[(0, 0)],
                    m[(0, 1)],
                    0.0,
                    m[(1, 0)],
                    m[(1, 1)],
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                ]
            })
            .collect();
        let kind: Vec<f64> = records
            .iter()
            .map(|r| r.wall.map_or(0.0, |w| w as f64 + 1.0))
            .collect();
        let broken: Vec<f64> = records.iter().map(|r| r.broken_fraction).collect();
        FieldArrays {
            strain: vec![strain; records.len()],
            id: records.iter().map(|r| r.gid as f64).collect(),
            points,
            vel,
            density,
            pressure,
            pi,
            kind,
            broken,
        }
    }

    fn fields(&self) -> [VtkField<'_>; 8] {
        [
            VtkField::Vector("velocity", &self.vel),
            VtkField::Scalar("density", &self.density),
            VtkField::Scalar("pressure", &self.pressure),
            VtkField::Tensor("polymer_stress", &self.pi),
            VtkField::Scalar("kind", &self.kind),
            VtkField::Scalar("broken_bond_fraction", &self.broken),
            VtkField::Scalar("strain", &self.strain),
            VtkField::Scalar("id", &self.id),
        ]
    }
}

fn one(
    case: &Case,
    out: &Path,
    comm: Comm,
    writes: bool,
    source: &mut dyn PolymerSource<2>,
    checkpoints: &mut Checkpointer,
    resume: Option<(&Checkpoint, SceneState)>,
) -> Result<serde_json::Value> {
    let p = params(case)?;
    if writes {
        warn_pair_friction(case, &p);
    }
    let mut film = build::<2>(&p, comm)?;
    let (progress, snapshots, series_state) = match resume {
        Some((c, st)) => {
            restore(&mut film, source, checkpoints, c, &st.source, writes)?;
            (Some(st.progress), st.snapshots, st.series)
        }
        None => (None, Vec::new(), None),
    };
    let units = case.units();
    let files = match writes {
        true => Some(Files::create(out, units, progress.as_ref())?),
        false => None,
    };
    let format = case.output.fields;
    let series = match &series_state {
        Some(v) => Some(FieldSeries::resume(out, "fields", v)?),
        None => format.xdmf().then(|| FieldSeries::new(out, "fields")),
    };
    let mut w = Writer {
        files,
        dir: out.to_path_buf(),
        snapshots,
        checkpoints,
        series,
        vtk: format.vtk(),
    };
    let start = std::time::Instant::now();
    let res = run_film(&mut film, &mut w, source, progress)?;
    if let Some(f) = w.files.as_mut() {
        f.csv.flush()?;
        f.diag.flush()?;
    }
    let mut v = figures(&p, &res, &units, start.elapsed().as_secs_f64());
    v["snapshots"] = json!(w.snapshots);
    v["checkpoints"] = w.checkpoints.summary();
    if let Some(m) = case.tensile.as_ref().and_then(|t| t.measured.as_ref()) {
        v["measured_comparison"] = measured_comparison(m, &curve_points(&res.samples), &units)?;
    }
    Ok(v)
}

/// Warn when most of the film's viscosity is the SPH pair friction, whose traction at a free
/// surface is about two thirds of the Newtonian one.
fn warn_pair_friction(case: &Case, p: &TensileParams) {
    let eta_p = if case.is_coupled() {
        case.macro_polymer_viscosity().unwrap_or(f64::INFINITY)
    } else {
        p.eta_p
    };
    let friction = p.friction_share * p.eta;
    if friction <= eta_p + p.eta - friction {
        return;
    }
    // The film's medium is [macro] when the case has one, else [sdpd].
    let key = if case.macro_.is_some() {
        "macro.eta"
    } else {
        "sdpd.eta"
    };
    log::warn!(
        "tensile: most of the viscosity is the SPH pair friction (tensile.friction_share x \
         {key} = {} x {} > the rest, {}); its traction at a free surface is not the Newtonian \
         one (measured: a solvent-only film carries 0.62-0.72 of 4 eta V/L with all of it in \
         the friction); lower tensile.friction_share (default {})",
        p.friction_share,
        p.eta,
        eta_p + p.eta - friction,
        crate::continuum::tensile::FRICTION_SHARE
    );
}

/// The film and its polymer source as checkpoint `c` saved them (`source_state` the
/// source's own progress).
fn restore(
    film: &mut Film<2>,
    source: &mut dyn PolymerSource<2>,
    checkpoints: &mut Checkpointer,
    c: &Checkpoint,
    source_state: &str,
    writes: bool,
) -> Result<()> {
    film.system
        .restore(&c.records()?, &c.dynamics()?, &c.globals()?)?;
    source.resume(source_state)?;
    checkpoints.restored();
    if writes {
        log::info!(
            "restarted from {} at t = {:.6}, strain {:.4}, step {} (written on {} rank(s))",
            c.path().display(),
            c.header.time,
            film.strain(),
            c.header.step,
            c.header.ranks
        );
    }
    Ok(())
}

/// The stress–strain curve of the samples (the stress averaged over each sample interval).
fn curve_points(samples: &[Sample]) -> Vec<crate::continuum::curve::Point> {
    samples
        .iter()
        .map(|s| crate::continuum::curve::Point {
            strain: s.strain,
            stress: s.stress_mean,
            width_ratio: s.width_ratio,
            broken_bond_fraction: s.broken_bond_fraction,
            narrowest: s.min_width_particles,
        })
        .collect()
}

/// The final figures of a run of `seconds` for `summary.json` (but the snapshots, the
/// checkpoints and the measured comparison), with the deviations from the closed forms
/// (reported, not judged: tests judge).
fn figures(p: &TensileParams, res: &TensileRun, units: &Units, seconds: f64) -> serde_json::Value {
    let particles = (res.particles[0] + res.particles[1]) as f64;
    let worst = |keep: &dyn Fn(&Sample) -> bool, err: &dyn Fn(&Sample) -> f64| {
        res.samples
            .iter()
            .filter(|s| keep(s))
            .map(|s| err(s).abs())
            .fold(0.0, f64::max)
    };
    let area_error = worst(&|_| true, &|s| s.area_volume - 1.0);
    let necking_error = worst(&|s| s.strain <= 1.0 + 1e-9, &|s| {
        s.width_ratio * (1.0 + s.strain) - 1.0
    });
    let stress_error = worst(&|s| s.strain >= 0.1 - 1e-9, &|s| {
        s.stress / s.stress_estimate - 1.0
    });
    let last = res.samples.last().copied();
    log::info!(
        "tensile: {} steps in {seconds:.1} s ({:.2} steps/s in the stepping loop); max \
         |area - 1| {area_error:.2e}, max |d/d0 L/L0 - 1| to strain 1 {necking_error:.3}, \
         max |stress/estimate - 1| from strain 0.1 {stress_error:.3}",
        res.steps,
        res.steps as f64 / res.stepping_seconds
    );
    let curve = crate::continuum::curve::CurveFigures::of(&curve_points(&res.samples));
    let physical = physical_figures(units, &res.samples, curve.as_ref(), last.as_ref());
    let mut v = json!({
        "steps": res.steps,
        "particles": res.particles,
        "dt_range": res.dt_range,
        "remedy": format!("{:?}", p.remedy),
        "final_strain": last.map(|s| s.strain),
        "final_stress": last.map(|s| s.stress),
        "final_width_ratio": last.map(|s| s.width_ratio),
        "max_area_error": area_error,
        "max_necking_error_to_strain_1": necking_error,
        "max_stress_error_from_strain_0.1": stress_error,
        "min_pair_distance": res.min_pair_distance,
        "resolution_limited_from_strain": res.resolution_limited_from,
        "density_range": res.density_range,
        "max_gradient_fallbacks": res.max_gradient_fallbacks,
        "curve": curve,
        "cost_particle_steps": res.steps as f64 * particles,
        "stepping_seconds": res.stepping_seconds,
        "macro_steps_per_second": res.steps as f64 / res.stepping_seconds,
        "particle_steps_per_second": res.steps as f64 * particles / res.stepping_seconds,
    });
    if let Some(physical) = physical {
        v["physical"] = physical;
    }
    v
}

/// The curve `points` against the measured curve in file `m` (`tensile.measured`), logged
/// and for `summary.json`.
fn measured_comparison(
    m: &str,
    points: &[crate::continuum::curve::Point],
    units: &Units,
) -> Result<serde_json::Value> {
    let measured = crate::io::measured::read_tensile_curve(Path::new(m), units)?;
    let c = crate::continuum::compare::compare(points, &measured);
    if let Some(c) = &c {
        log::info!(
            "against the measured curve `{m}`: L2 {:.3} over {} points, peak {:+.1}% (at \
             strain {} against {}), failure strain {:?} against {:?}",
            c.l2,
            c.points,
            100.0 * c.peak_stress_error,
            c.strain_at_peak,
            c.measured_strain_at_peak,
            c.failure_strain,
            c.measured_failure_strain
        );
    }
    Ok(json!({
        "file": m,
        "comparison": c,
        "peak_stress_pa": c.and_then(|c| units.stress_pa(c.peak_stress)),
        "measured_peak_stress_pa": c.and_then(|c| units.stress_pa(c.measured_peak_stress)),
    }))
}

/// The figures of `summary.json` in SI units (`final.physical`; `None` without [units]):
/// the peak of the curve figures in Pa and the time of the sample it was read at in s, the
/// final stress and time, each only when its unit is given.
fn physical_figures(
    u: &Units,
    samples: &[Sample],
    curve: Option<&crate::continuum::curve::CurveFigures>,
    last: Option<&Sample>,
) -> Option<serde_json::Value> {
    if u.is_empty() {
        return None;
    }
    // The curve figures are read off the samples' own strains, so the peak is one of them.
    let at_peak = curve.and_then(|c| samples.iter().find(|s| s.strain == c.strain_at_peak));
    Some(json!({
        "peak_stress_pa": curve.and_then(|c| u.stress_pa(c.peak_stress)),
        "strain_at_peak": curve.map(|c| c.strain_at_peak),
        "time_at_peak_s": at_peak.and_then(|s| u.time_s(s.time)),
        "final_stress_pa": last.and_then(|s| u.stress_pa(s.stress)),
        "final_stress_mean_pa": last.and_then(|s| u.stress_pa(s.stress_mean)),
        "final_time_s": last.and_then(|s| u.time_s(s.time)),
    }))
}
