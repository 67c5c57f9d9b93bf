//! The memory a case needs, estimated from its keys alone (nothing is built), and the
//! machine's memory it must fit in.
//!
//! A case too large for the machine used to abort in the allocator (`box.cells = [31623,
//! 31623]`, `tensile.nx = 10000`), `--check` included, because the plan builds the system
//! to find its time step. [`estimate`] counts what the scene will hold on each rank: the
//! particles of an SDPD box or of the macroscale, their neighbour lists (the pairs within
//! the kernel radius, the Verlet candidates within radius plus skin, the cell list), the
//! micro simulations of a coupled run, each rank's share of the replicas or micro
//! simulations, and the copies the code makes (the time-step limits probe a clone of a
//! box; every macro rank receives the whole particle list before keeping its slab).
//! [`check`] refuses, as an input error naming the key that sizes the largest part, a case
//! whose estimate exceeds the memory available on a node ([`Machine`]).
//!
//! The bytes per particle and per pair below are the sizes of the structures they count
//! (`sdpd::system`, `continuum::system`); measured against the peak resident set size (see
//! README "Memory") the estimate is 1.0 to 1.4 times the peak for 2D and 3D boxes, 2D
//! films, a 3D channel, coupled network and dumbbell runs, on 1 and 2 ranks.

use super::tensile;
use crate::io::case::{ModelKind, SceneKind};
use crate::io::Case;
use crate::parallel::World;
use crate::sdpd::system::SKIN_FRACTION;
use crate::{Error, Result};
use std::f64::consts::PI;

/// One mebibyte [bytes].
const MIB: f64 = 1024.0 * 1024.0;
/// One gibibyte [bytes].
const GIB: f64 = 1024.0 * MIB;

/// Resident memory of a rank before a case is built: the binary, MPI and HDF5 (24 MB
/// measured for a one-rank run of a tiny box).
const BASE: f64 = 32.0 * MIB;

/// Vectors filled by `push` hold up to twice their length; on average about this much.
const GROWTH: f64 = 1.4;

/// The limit when the machine's memory cannot be read (no `/proc/meminfo`).
pub const FALLBACK_LIMIT: f64 = 16.0 * GIB;

/// Environment variable that replaces the memory available per node (e.g. `64GiB`), for a
/// `--check` on a login node of a cluster whose compute nodes differ.
pub const LIMIT_VARIABLE: &str = "LHMM_MEMORY_LIMIT";

/// Above this many macro fluid particles the micro simulations of a film with regions are
/// counted as one per particle (the upper bound) instead of placing every particle in its
/// region, which would allocate their positions.
const REGION_COUNT_LIMIT: usize = 1_000_000;

/// One part of a case's memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// What it is, for the plan and the refusal.
    pub what: String,
    /// The case key that sizes it.
    pub key: &'static str,
    /// Bytes on rank 0.
    pub rank0: f64,
    /// Bytes on the fullest other rank.
    pub other: f64,
}

/// The memory of a case on `ranks` ranks.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Ranks the estimate is for.
    pub ranks: usize,
    /// The parts (without the base of every process).
    pub parts: Vec<Part>,
}

impl Estimate {
    /// Bytes on rank 0.
    pub fn rank0(&self) -> f64 {
        BASE + self.parts.iter().map(|p| p.rank0).sum::<f64>()
    }

    /// Bytes on the fullest other rank (0 on one rank).
    pub fn other(&self) -> f64 {
        match self.ranks {
            1 => 0.0,
            _ => BASE + self.parts.iter().map(|p| p.other).sum::<f64>(),
        }
    }

    /// Bytes on the node of rank 0 when it holds `per_node` ranks.
    pub fn node(&self, per_node: usize) -> f64 {
        self.rank0() + (per_node.clamp(1, self.ranks) - 1) as f64 * self.other()
    }

    /// The largest part on rank 0's node.
    fn largest(&self, per_node: usize) -> Option<&Part> {
        let n = (per_node.clamp(1, self.ranks) - 1) as f64;
        self.parts
            .iter()
            .max_by(|a, b| (a.rank0 + n * a.other).total_cmp(&(b.rank0 + n * b.other)))
    }
}

/// The memory a node offers a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Machine {
    /// Ranks of the run.
    pub ranks: usize,
    /// Most ranks on one node.
    pub per_node: usize,
    /// Least memory available on a node [bytes].
    pub available: f64,
    /// Where `available` comes from.
    pub source: String,
}

impl Machine {
    /// The machine as every rank sees it (collective): the most ranks sharing a node and
    /// the least memory available on any node, the same on every rank so that every rank
    /// decides alike.
    pub fn probe(world: &World) -> Self {
        use mpi::topology::Communicator;
        let node = world.comm().split_shared(world.rank() as i32);
        let (available, source) = available();
        let mine = format!("{} {available} {source}", node.size());
        let mut m = Machine {
            ranks: world.size(),
            per_node: 1,
            available: f64::INFINITY,
            source: String::new(),
        };
        for text in world.all_gather_strings(&mine) {
            let mut it = text.splitn(3, ' ');
            let per_node = it.next().and_then(|s| s.parse().ok()).unwrap_or(1);
            let avail = it.next().and_then(|s| s.parse().ok()).unwrap_or(0.0);
            m.per_node = m.per_node.max(per_node);
            if avail < m.available {
                m.available = avail;
                m.source = it.next().unwrap_or("").to_string();
            }
        }
        m
    }

    /// This node alone, holding all `ranks` (no MPI).
    pub fn local(ranks: usize) -> Self {
        let (available, source) = available();
        Machine {
            ranks,
            per_node: ranks,
            available,
            source,
        }
    }
}

/// Memory available to this process's node and where the figure comes from:
/// [`LIMIT_VARIABLE`] if set, else the least of MemAvailable (`/proc/meminfo`) and the
/// room left under the cgroup's `memory.max` (a batch job's share), else
/// [`FALLBACK_LIMIT`].
pub fn available() -> (f64, String) {
    if let Ok(text) = std::env::var(LIMIT_VARIABLE) {
        if let Some(b) = parse_bytes(&text) {
            return (b, format!("{LIMIT_VARIABLE}={}", text.trim()));
        }
        log::warn!("{LIMIT_VARIABLE}={text} is not a size like 64GiB; ignored");
    }
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let field = |name: &str| {
        meminfo.as_deref().and_then(|t| {
            t.lines()
                .find(|l| l.starts_with(name))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
                .map(|kb| kb * 1024.0)
        })
    };
    let from_meminfo = field("MemAvailable:")
        .map(|b| (b, "MemAvailable in /proc/meminfo"))
        .or_else(|| field("MemTotal:").map(|b| (b, "MemTotal in /proc/meminfo")));
    let mut best = from_meminfo.map(|(b, s)| (b, s.to_string()));
    if let Some(room) = cgroup_room() {
        if best.as_ref().is_none_or(|(b, _)| room < *b) {
            best = Some((room, "the cgroup's memory.max".into()));
        }
    }
    best.unwrap_or((
        FALLBACK_LIMIT,
        "the default limit (no /proc/meminfo)".into(),
    ))
}

/// Room left under this process's cgroup v2 `memory.max` (None: no limit or no cgroup v2).
fn cgroup_room() -> Option<f64> {
    let cgroup = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let path = cgroup.lines().find_map(|l| l.strip_prefix("0::"))?.trim();
    let dir = std::path::Path::new("/sys/fs/cgroup").join(path.trim_start_matches('/'));
    let max: f64 = std::fs::read_to_string(dir.join("memory.max"))
        .ok()?
        .trim()
        .parse()
        .ok()?;
    let current: f64 = std::fs::read_to_string(dir.join("memory.current"))
        .ok()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or(0.0);
    Some((max - current).max(0.0))
}

/// `64GiB`, `512M`, `1.5T` or plain bytes (binary units; `B`, `iB` optional).
pub fn parse_bytes(text: &str) -> Option<f64> {
    let t = text.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, scale) = match t.chars().last()? {
        'K' | 'k' => (&t[..t.len() - 1], 1024.0),
        'M' | 'm' => (&t[..t.len() - 1], MIB),
        'G' | 'g' => (&t[..t.len() - 1], GIB),
        'T' | 't' => (&t[..t.len() - 1], 1024.0 * GIB),
        _ => (t, 1.0),
    };
    let v: f64 = num.trim().parse().ok()?;
    (v.is_finite() && v > 0.0).then_some(v * scale)
}

/// A size for messages: `812 MiB`, `3.4 GiB`.
pub fn human(bytes: f64) -> String {
    if bytes >= 1024.0 * GIB {
        format!("{:.1} TiB", bytes / (1024.0 * GIB))
    } else if bytes >= GIB {
        format!("{:.1} GiB", bytes / GIB)
    } else {
        format!("{:.0} MiB", bytes / MIB)
    }
}

/// The memory of `case` on `ranks` ranks, from its keys alone.
pub fn estimate(case: &Case, ranks: usize) -> Result<Estimate> {
    let mut e = Estimate {
        ranks: ranks.max(1),
        parts: Vec::new(),
    };
    match case.scene {
        SceneKind::Tensile => film(case, &mut e)?,
        SceneKind::Channel => channel(case, &mut e)?,
        _ => periodic(case, &mut e)?,
    }
    Ok(e)
}

/// Refuse a case whose estimate exceeds what a node of `machine` offers, naming the key of
/// its largest part.
pub fn check(e: &Estimate, machine: &Machine) -> Result<()> {
    let need = e.node(machine.per_node);
    if need <= machine.available {
        return Ok(());
    }
    let Some(part) = e.largest(machine.per_node) else {
        return Ok(());
    };
    let place = match machine.per_node.min(e.ranks) {
        1 => "on rank 0".to_string(),
        n => format!(
            "on the node of rank 0 ({} on rank 0 and {} on each of the {} other ranks there)",
            human(e.rank0()),
            human(e.other()),
            n - 1
        ),
    };
    Err(Error::case(
        part.key,
        format!(
            "the case needs about {} of memory {place}, more than the {} available ({}); its \
             largest part is {}: reduce `{}` (or, if the run will not be on this node, set \
             {LIMIT_VARIABLE} to a node's memory)",
            human(need),
            human(machine.available),
            machine.source,
            part.what,
            part.key,
        ),
    ))
}

/// This process's peak resident set size so far (`VmHWM` in `/proc/self/status`) [bytes].
pub fn peak_resident() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kb * 1024.0)
}

/// The plan's memory lines.
pub fn plan_lines(e: &Estimate, machine: &Machine) -> Vec<(String, String)> {
    let per_rank = match e.ranks {
        1 => format!("~{} (1 rank)", human(e.rank0())),
        n => format!(
            "~{} on rank 0, {} on each other rank ({n} ranks)",
            human(e.rank0()),
            human(e.other())
        ),
    };
    let mut lines = vec![("memory (estimate)".into(), per_rank)];
    if let Some(p) = e.largest(machine.per_node) {
        lines.push((
            "memory, largest part".into(),
            format!("{} (`{}`)", p.what, p.key),
        ));
    }
    lines.push((
        "memory available per node".into(),
        format!(
            "{} ({}), {} rank(s) per node",
            human(machine.available),
            machine.source,
            machine.per_node
        ),
    ));
    lines
}

/// Volume of the D-ball of radius `r`.
fn ball(d: usize, r: f64) -> f64 {
    match d {
        2 => PI * r * r,
        _ => 4.0 / 3.0 * PI * r * r * r,
    }
}

/// Bytes of one periodic SDPD box of `n` particles at number density `density` with
/// kernel support `h`: (the box as it runs, the copy the time-step limits probe).
///
/// Per particle: position, velocity, force (D each), mass, density, pressure, the Verlet
/// displacement (D) and the cell list's bin, order and sorted position (2 u32 + D). Per
/// candidate pair within h (1 + skin): two u32 and an image index, plus the pair list,
/// which `select` sizes to the candidates (two u32, r_ij (D), r); per pair within h: F_ij.
fn sdpd_box(n: f64, d: usize, h: f64, density: f64) -> (f64, f64) {
    let df = d as f64;
    let particle = 8.0 * (5.0 * df + 4.0);
    let near = |r: f64| (density * ball(d, r)).min((n - 1.0).max(0.0)) / 2.0;
    let candidates = n * near(h * (1.0 + SKIN_FRACTION));
    let candidate = 26.0 + 8.0 * df;
    let pairs = n * near(h) * 8.0;
    let live = n * particle + candidates * candidate * GROWTH + pairs;
    let probe = n * particle + candidates * candidate + pairs;
    (live, probe)
}

/// Bytes per particle of a gel network's bonds: the partner list (a vector of at most c_d
/// u32 each), the bond list and the gel flag.
const BOND_BYTES: f64 = 72.0;

/// Bytes per particle of the macroscale and per pair at number density `density`, kernel
/// support `h`: the fields of `ContinuumSystem` (positions, velocities, forces and the
/// polymer force (D each), the polymer stress, its gradient scratch and the remedy's
/// tensor (D x D), the stress gradient (D^3), ten scalars) and per pair within h the pair
/// list (two u32, r_ij, r), F and W.
fn macro_particle(d: usize, h: f64, density: f64) -> f64 {
    let df = d as f64;
    let fields = 8.0 * (4.0 * df + 3.0 * df * df + df.powi(3) + 10.0);
    let pairs = density * ball(d, h) / 2.0;
    fields + pairs * (32.0 + 8.0 * df) * GROWTH
}

/// The particle list every macro rank receives before it keeps its slab (position,
/// velocity, mass of each particle).
fn particle_list(d: usize) -> f64 {
    8.0 * (2.0 * d as f64 + 1.0)
}

/// What rank 0 gathers of every particle to write a field snapshot (positions, velocity,
/// stress (3 x 3), density, pressure, kind, broken fraction) when the macroscale is spread.
const GATHER_BYTES: f64 = 8.0 * 20.0;

/// Ranks of the macro group for a run on `ranks` (as [`super::coupled::macro_ranks`]).
fn macro_ranks(case: &Case, ranks: usize, n_macro: usize) -> usize {
    super::coupled::macro_ranks_of(case, ranks, n_macro)
}

/// The macroscale of `n` particles (2D or 3D) with `per` bytes each: the plan builds it
/// whole on rank 0; each macro rank then holds the whole particle list and its slab.
fn macroscale(e: &mut Estimate, case: &Case, n: f64, d: usize, per: f64, key: &'static str) {
    let m = macro_ranks(case, e.ranks, n as usize).max(1) as f64;
    let list = n * particle_list(d);
    let whole = n * per + list;
    let share = list + n / m * per;
    let gather = if m > 1.0 { n * GATHER_BYTES } else { 0.0 };
    e.parts.push(Part {
        what: format!("the macroscale: {n:.0} particles on {m} macro rank(s)"),
        key,
        rank0: whole.max(share + gather),
        other: if m > 1.0 { share } else { 0.0 },
    });
}

/// Scene `tensile`: the film, then its micro simulations.
fn film(case: &Case, e: &mut Estimate) -> Result<()> {
    let p = tensile::params(case)?;
    let n_fluid = crate::continuum::tensile::fluid_count::<2>(&p)?;
    let nw = crate::continuum::tensile::wall_layers(&p)?;
    let n = (n_fluid + 2 * nw * p.nx) as f64;
    let dx = p.width / p.nx as f64;
    let dy = p.length * p.nx as f64 / n_fluid.max(1) as f64;
    let per = macro_particle(2, p.h_factor * dx, 1.0 / (dx * dy));
    macroscale(e, case, n, 2, per, "tensile.nx");
    if case.is_coupled() {
        let sims = if n_fluid <= REGION_COUNT_LIMIT {
            tensile::assignment(case, &p, false)?.full_count(n_fluid as u64)
        } else {
            n_fluid
        };
        micro_simulations(case, e, sims, "tensile.nx")?;
    }
    Ok(())
}

/// Scene `channel`: the channel, then its micro simulations.
fn channel(case: &Case, e: &mut Estimate) -> Result<()> {
    let d = case.dim;
    let (n_fluid, n_wall, h, dx) = super::channel::counts(case, d)?;
    let per = macro_particle(d, h, dx.powi(-(d as i32)));
    macroscale(e, case, (n_fluid + n_wall) as f64, d, per, "channel.ny");
    if case.is_coupled() {
        micro_simulations(case, e, n_fluid, "channel.ny")?;
    }
    Ok(())
}

/// Bytes of one micro simulation of the case's model and the key that sizes it.
fn micro_simulation(case: &Case) -> (f64, &'static str, String) {
    let d = case.dim;
    let model = case.micro.as_ref().map(|m| m.model);
    match model {
        Some(ModelKind::Network) => {
            let (n, density) = box_size(case);
            let (live, _) = sdpd_box(n, d, case.sdpd.h, density);
            (
                live + n * BOND_BYTES,
                "box.cells",
                format!("{n:.0}-particle networks"),
            )
        }
        Some(ModelKind::Dumbbell) => {
            let count = case
                .micro
                .as_ref()
                .and_then(|m| m.dumbbell.as_ref())
                .map_or(0, |b| b.count) as f64;
            // The connector and this step's noise (D each; the control variate's
            // equilibrium ensemble, off in every case, would add another D).
            (
                count * 16.0 * d as f64,
                "micro.dumbbell.count",
                format!("{count:.0}-dumbbell ensembles"),
            )
        }
        _ => (2048.0, "micro.model", "closed-form models".into()),
    }
}

/// The micro simulations of a coupled run: `sims` of them spread evenly over every rank
/// (each rank is a worker), plus the network realizations they start from.
fn micro_simulations(
    case: &Case,
    e: &mut Estimate,
    sims: usize,
    count_key: &'static str,
) -> Result<()> {
    let (bytes, size_key, what) = micro_simulation(case);
    let per_rank = sims.div_ceil(e.ranks) as f64;
    let realizations = match case.micro.as_ref().map(|m| m.model) {
        Some(ModelKind::Network) => {
            case.coupling.as_ref().map_or(1, |c| c.realizations) as f64 * bytes
        }
        _ => 0.0,
    };
    let each = per_rank * bytes + realizations;
    // The key to change: the size of each simulation when it is large, else their count.
    let key = if bytes > 64.0 * 1024.0 {
        size_key
    } else {
        count_key
    };
    e.parts.push(Part {
        what: format!("{sims} micro simulations ({what}), {per_rank:.0} per rank"),
        key,
        rank0: each,
        other: each,
    });
    Ok(())
}

/// Particles and number density of the case's periodic box.
fn box_size(case: &Case) -> (f64, f64) {
    let n = case.box_.cells.iter().map(|&c| c as f64).product::<f64>();
    (n, case.box_.spacing.powi(-(case.dim as i32)))
}

/// Tasks of a periodic scene, spread round robin over the ranks.
fn tasks(case: &Case) -> usize {
    let reps = case.run.replicas.max(1);
    match (&case.scene, &case.saos) {
        (SceneKind::Saos | SceneKind::Calibrate, Some(s)) => {
            let omegas = s.frequencies().map_or(1, |w| w.len());
            let amps = s.amplitudes.as_ref().map_or(0, |a| a.len());
            reps * (omegas + amps).max(1)
        }
        _ => reps,
    }
}

/// Periodic scenes: the plan builds replica 0's box (and probes its clone for the
/// time-step limits) on rank 0; each rank then runs its tasks one at a time, holding one
/// box (a network: with its bonds; the SAOS scenes cache one model per realization they
/// see).
fn periodic(case: &Case, e: &mut Estimate) -> Result<()> {
    let d = case.dim;
    let (n, density) = box_size(case);
    let (live, probe) = sdpd_box(n, d, case.sdpd.h, density);
    let plan = live + probe;
    let model = case.micro.as_ref().map(|m| m.model);
    let (sim, key, what) = match model {
        None | Some(ModelKind::None) => (plan, "box.cells", format!("{n:.0}-particle box")),
        Some(ModelKind::Network) => (
            live + probe + n * BOND_BYTES,
            "box.cells",
            format!("{n:.0}-particle network"),
        ),
        _ => micro_simulation(case),
    };
    let tasks = tasks(case);
    let per_rank = tasks.div_ceil(e.ranks);
    let cached = match case.scene {
        SceneKind::Saos | SceneKind::Calibrate => per_rank.min(case.run.replicas.max(1)),
        _ => 1,
    } as f64;
    let held = sim * cached;
    e.parts.push(Part {
        what: format!("one {what} at a time per rank ({tasks} task(s), {per_rank} per rank)"),
        key,
        rank0: held.max(plan),
        other: if tasks > 1 { held } else { 0.0 },
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_bytes("64GiB"), Some(64.0 * GIB));
        assert_eq!(parse_bytes("512M"), Some(512.0 * MIB));
        assert_eq!(parse_bytes("1000"), Some(1000.0));
        assert_eq!(parse_bytes("lots"), None);
        assert_eq!(parse_bytes("-1G"), None);
        assert_eq!(human(3.4 * GIB), "3.4 GiB");
        assert_eq!(human(812.0 * MIB), "812 MiB");
    }

    #[test]
    fn a_box_grows_with_its_particles_and_its_neighbours() {
        let (a, _) = sdpd_box(1e4, 2, 3.0, 1.0);
        let (b, _) = sdpd_box(2e4, 2, 3.0, 1.0);
        assert!((b / a - 2.0).abs() < 1e-9);
        let (c, _) = sdpd_box(1e4, 3, 3.0, 1.0);
        assert!(c > 3.0 * a, "3D has about four times the neighbours");
        // A box smaller than its kernel has at most n - 1 neighbours.
        let (tiny, _) = sdpd_box(4.0, 3, 30.0, 1.0);
        assert!(tiny < 4.0 * 2000.0);
    }
}
