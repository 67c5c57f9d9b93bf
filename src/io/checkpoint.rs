//! Checkpoints: one parallel HDF5 file per checkpoint holding everything a run needs to
//! continue bit for bit (DESIGN §6).
//!
//! Layout (format [`VERSION`]):
//! - root attributes: `format`, `version`, `case_hash`, `case_physics` (the resolved case
//!   without the keys that do not change the physics, see [`NON_PHYSICS`]), `case`, `scene`,
//!   `dim`, `time`, `step`, `ranks`, `macro_ranks`, `scene_state` (the scene loop's progress
//!   as JSON, exact for f64) with `scene_state_hash`, `complete` (written last);
//! - `macro/records`, `macro/dynamics`, `macro/globals` (f64): the owned particles of every
//!   macro rank, their forces and rates of the last evaluation, the walls and time;
//! - `micro/bytes` (u8) and `micro/index` (u64 rows `id, offset, length, hash`): the
//!   complete state of every micro simulation ([`crate::micro::model::ModelState`] bytes),
//!   each worker writing its own, and `micro/placement` (u64 rows `id, worker`).
//!
//! A checkpoint is written under `checkpoint-<step>.h5.tmp`, closed (all ranks' data on
//! disk), synced, then renamed by rank 0: a kill at any moment leaves either the previous
//! checkpoints or the new complete one, never a half file under a final name. The newest
//! `keep` are kept.

use super::h5::{fnv1a, ParallelFile, Reader};
use crate::{Error, Result};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::Root;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The `format` attribute of every checkpoint.
pub const FORMAT: &str = "lhmm-mpi checkpoint";
/// The layout version this build writes and reads.
pub const VERSION: u64 = 2;

/// Case keys (dotted prefixes) that do not change the physics of a run, so a restart may
/// change them: outputs, checkpoints, the rank layout, how long the run goes on and the
/// physical units the outputs are also written in, the measured curve they are compared with.
pub const NON_PHYSICS: &[&str] = &[
    "output",
    "checkpoint",
    "run.macro_ranks",
    "tensile.final_strain",
    "tensile.measured",
    "units",
];

/// What identifies a case for restarts.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseIdentity {
    /// The resolved case as TOML, with every default filled in.
    pub resolved: String,
    /// The same without [`NON_PHYSICS`] keys (canonical TOML, sorted keys).
    pub physics: String,
    /// FNV-1a hash of `physics`.
    pub hash: u64,
}

/// The identity of a resolved case (the TOML text [`crate::io::load_case`] returns).
pub fn identity(resolved: &str) -> Result<CaseIdentity> {
    let mut table: toml::Table = toml::from_str(resolved)
        .map_err(|e| Error::Io(format!("cannot read the resolved case: {e}")))?;
    for key in NON_PHYSICS {
        remove_dotted(&mut table, key);
    }
    let physics = toml::to_string(&table)
        .map_err(|e| Error::Io(format!("cannot write the resolved case: {e}")))?;
    Ok(CaseIdentity {
        resolved: resolved.to_string(),
        hash: fnv1a(physics.as_bytes()),
        physics,
    })
}

fn remove_dotted(table: &mut toml::Table, key: &str) {
    match key.split_once('.') {
        None => {
            table.remove(key);
        }
        Some((head, rest)) => {
            if let Some(toml::Value::Table(t)) = table.get_mut(head) {
                remove_dotted(t, rest);
            }
        }
    }
}

/// Every dotted key whose value differs between two physics TOML texts, as
/// `key: checkpoint value -> case value` (absent keys shown as `absent`).
pub fn differences(checkpoint: &str, case: &str) -> Vec<String> {
    fn flatten(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, x) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, x, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let parse = |s: &str| {
        let mut out = BTreeMap::new();
        if let Ok(t) = toml::from_str::<toml::Table>(s) {
            flatten("", &toml::Value::Table(t), &mut out);
        }
        out
    };
    let (a, b) = (parse(checkpoint), parse(case));
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    keys.into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| {
            let show = |m: &BTreeMap<String, String>| m.get(k).cloned().unwrap_or("absent".into());
            format!("{k}: {} -> {}", show(&a), show(&b))
        })
        .collect()
}

/// The checkpoint directory of a run and how many checkpoints it keeps.
#[derive(Debug, Clone)]
pub struct Store {
    /// Directory of the checkpoints (`<out>/checkpoints`).
    pub dir: PathBuf,
    /// Number of complete checkpoints kept (the newest).
    pub keep: usize,
}

impl Store {
    /// The store of output directory `out`.
    pub fn new(out: &Path, keep: usize) -> Self {
        Store {
            dir: out.join("checkpoints"),
            keep: keep.max(1),
        }
    }

    /// The final name of the checkpoint at macro step `step`.
    pub fn path_for(&self, step: u64) -> PathBuf {
        self.dir.join(format!("checkpoint-{step:012}.h5"))
    }

    /// Complete checkpoints (final names only), oldest first.
    pub fn list(&self) -> Vec<PathBuf> {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        let mut found: Vec<(u64, PathBuf)> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                let step = name
                    .strip_prefix("checkpoint-")?
                    .strip_suffix(".h5")?
                    .parse::<u64>()
                    .ok()?;
                Some((step, e.path()))
            })
            .collect();
        found.sort();
        found.into_iter().map(|(_, p)| p).collect()
    }

    /// Remove all but the newest `keep` checkpoints and any leftover temporary file
    /// (rank 0, after a checkpoint was renamed into place).
    fn prune(&self) {
        let all = self.list();
        for old in &all[..all.len().saturating_sub(self.keep)] {
            if let Err(e) = std::fs::remove_file(old) {
                log::warn!("cannot remove old checkpoint `{}`: {e}", old.display());
            }
        }
        if let Ok(entries) = std::fs::read_dir(&self.dir) {
            for e in entries.filter_map(|e| e.ok()) {
                if e.file_name().to_string_lossy().ends_with(".h5.tmp") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// The header of a checkpoint: the same on every rank (rank 0's values are broadcast).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Header {
    /// Scene name.
    pub scene: String,
    /// Dimension.
    pub dim: usize,
    /// Macro time [time].
    pub time: f64,
    /// Macro steps done.
    pub step: u64,
    /// Ranks of the writing run.
    pub ranks: usize,
    /// Macro ranks of the writing run.
    pub macro_ranks: usize,
    /// The scene loop's progress (JSON).
    pub scene_state: String,
}

pub use crate::state::MicroStates;

/// One rank's part of a checkpoint. Worker-only ranks leave the macro parts empty.
#[derive(Debug, Clone, Default)]
pub struct Part {
    /// Packed records of the owned macro particles.
    pub records: Vec<f64>,
    /// Forces and rates of the owned macro particles.
    pub dynamics: Vec<f64>,
    /// Walls and time (macro rank 0 only).
    pub globals: Vec<f64>,
    /// This rank's micro simulations: (macro particle id, state bytes).
    pub micro: MicroStates,
}

/// Broadcast rank 0's string to every rank of `comm`.
fn broadcast_string(comm: &SimpleCommunicator, s: &str) -> String {
    let root = comm.process_at_rank(0);
    let mut len = s.len() as u64;
    root.broadcast_into(&mut len);
    let mut buf = if comm.rank() == 0 {
        s.as_bytes().to_vec()
    } else {
        vec![0u8; len as usize]
    };
    root.broadcast_into(&mut buf[..]);
    String::from_utf8_lossy(&buf).into_owned()
}

pub use super::h5::agree;

/// Write one checkpoint collectively over `comm` (every rank passes its own `part`; rank 0
/// the header). Returns the final path.
pub fn write(
    store: &Store,
    comm: &SimpleCommunicator,
    case: &CaseIdentity,
    header: &Header,
    part: &Part,
) -> Result<PathBuf> {
    let header: Header = serde_json::from_str(&broadcast_string(
        comm,
        &serde_json::to_string(header).map_err(|e| Error::Io(e.to_string()))?,
    ))
    .map_err(|e| Error::Io(format!("checkpoint header: {e}")))?;
    let path = store.path_for(header.step);
    let tmp = path.with_extension("h5.tmp");
    if comm.rank() == 0 {
        let made = std::fs::create_dir_all(&store.dir).map_err(|e| {
            Error::Io(format!(
                "cannot create the checkpoint directory `{}`: {e}",
                store.dir.display()
            ))
        });
        agree(comm, made)?;
    } else {
        agree(comm, Ok(()))?;
    }
    let written = write_file(&tmp, comm, case, &header, part);
    agree(comm, written)?;
    let renamed = if comm.rank() == 0 {
        (|| -> Result<()> {
            super::fault::check("checkpoint-rename", &path)?;
            // The data are on disk before the name says so.
            std::fs::File::open(&tmp)?.sync_all()?;
            std::fs::rename(&tmp, &path)?;
            if let Ok(d) = std::fs::File::open(&store.dir) {
                let _ = d.sync_all();
            }
            store.prune();
            Ok(())
        })()
        .map_err(|e| e.context(&format!("cannot finish checkpoint `{}`", path.display())))
    } else {
        Ok(())
    };
    agree(comm, renamed)?;
    Ok(path)
}

fn write_file(
    tmp: &Path,
    comm: &SimpleCommunicator,
    case: &CaseIdentity,
    header: &Header,
    part: &Part,
) -> Result<()> {
    let f = ParallelFile::create(tmp, comm)?;
    f.attr_str("format", FORMAT)?;
    f.attr("version", VERSION)?;
    f.attr_str("case_hash", &format!("{:016x}", case.hash))?;
    f.attr_str("case_physics", &case.physics)?;
    f.attr_str("case", &case.resolved)?;
    f.attr_str("scene", &header.scene)?;
    f.attr("dim", header.dim as u64)?;
    f.attr("time", header.time)?;
    f.attr("step", header.step)?;
    f.attr("ranks", header.ranks as u64)?;
    f.attr("macro_ranks", header.macro_ranks as u64)?;
    f.attr_str("scene_state", &header.scene_state)?;
    f.attr("scene_state_hash", fnv1a(header.scene_state.as_bytes()))?;
    f.group("macro")?;
    f.group("micro")?;
    f.segments("macro/records", &part.records)?;
    f.segments("macro/dynamics", &part.dynamics)?;
    f.segments("macro/globals", &part.globals)?;
    let bytes: Vec<u8> = part
        .micro
        .iter()
        .flat_map(|(_, b)| b.iter().copied())
        .collect();
    let base = f.segments("micro/bytes", &bytes)?;
    let mut index = Vec::with_capacity(4 * part.micro.len());
    let mut at = base;
    for (id, b) in &part.micro {
        index.extend([*id, at, b.len() as u64, fnv1a(b)]);
        at += b.len() as u64;
    }
    f.segments("micro/index", &index)?;
    // The placement when written (micro simulation, worker): informative, since a restart
    // places them anew for its own ranks.
    let rank = comm.rank() as u64;
    let placement: Vec<u64> = part.micro.iter().flat_map(|(id, _)| [*id, rank]).collect();
    f.segments("micro/placement", &placement)?;
    f.attr("complete", 1u64)?;
    f.close()
}

/// An opened, checked checkpoint.
pub struct Checkpoint {
    reader: Reader,
    /// Its header.
    pub header: Header,
}

impl Checkpoint {
    /// Open `path` and check that this build and `case` can continue it: format, version,
    /// completeness and the case (a different physics is refused unless `force`, with the
    /// keys that differ).
    pub fn open(path: &Path, case: &CaseIdentity, force: bool) -> Result<Self> {
        let reader = Reader::open(path)?;
        let not_ours = |what: &str| {
            Error::Io(format!(
                "`{}` is not an lhmm-mpi checkpoint ({what})",
                path.display()
            ))
        };
        let format = reader
            .attr_str("format")
            .map_err(|_| not_ours("no format"))?;
        if format != FORMAT {
            return Err(not_ours(&format!("format `{format}`")));
        }
        let version: u64 = reader.attr("version")?;
        if version != VERSION {
            return Err(Error::Io(format!(
                "checkpoint `{}` has format version {version}; this build reads version \
                 {VERSION} only: continue it with the lhmm-mpi that wrote it",
                path.display()
            )));
        }
        if reader.attr::<u64>("complete").ok() != Some(1) {
            return Err(Error::Io(format!(
                "checkpoint `{}` is incomplete (its writer stopped before the end)",
                path.display()
            )));
        }
        let hash = reader.attr_str("case_hash")?;
        if hash != format!("{:016x}", case.hash) {
            let theirs = reader.attr_str("case_physics")?;
            let diff = differences(&theirs, &case.physics);
            let listed = if diff.is_empty() {
                "the case text differs".to_string()
            } else {
                diff.join("; ")
            };
            if !force {
                return Err(Error::case(
                    "--restart",
                    format!(
                        "checkpoint `{}` was written by a different case ({listed}); restart \
                         it with the case that wrote it (its copy is in the checkpoint's \
                         `case` attribute), or pass --force to continue with the new values \
                         (the continuation is then not the run that was never interrupted)",
                        path.display()
                    ),
                ));
            }
            log::warn!(
                "--force: continuing `{}` with changed physics: {listed}",
                path.display()
            );
        }
        let scene_state = reader.attr_str("scene_state")?;
        if reader.attr::<u64>("scene_state_hash")? != fnv1a(scene_state.as_bytes()) {
            return Err(Error::Io(format!(
                "checkpoint `{}` is corrupt: its scene_state does not match its hash; use an \
                 older checkpoint",
                path.display()
            )));
        }
        let header = Header {
            scene: reader.attr_str("scene")?,
            dim: reader.attr::<u64>("dim")? as usize,
            time: reader.attr("time")?,
            step: reader.attr("step")?,
            ranks: reader.attr::<u64>("ranks")? as usize,
            macro_ranks: reader.attr::<u64>("macro_ranks")? as usize,
            scene_state,
        };
        Ok(Checkpoint { reader, header })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        self.reader.path()
    }

    /// Packed macro records of all particles (verified).
    pub fn records(&self) -> Result<Vec<f64>> {
        self.reader.read_all("macro/records")
    }

    /// Forces and rates of all macro particles (verified).
    pub fn dynamics(&self) -> Result<Vec<f64>> {
        self.reader.read_all("macro/dynamics")
    }

    /// Walls and time (verified).
    pub fn globals(&self) -> Result<Vec<f64>> {
        self.reader.read_all("macro/globals")
    }

    /// Where each micro simulation's state lies: id -> (offset, length, hash).
    pub fn micro_index(&self) -> Result<BTreeMap<u64, [u64; 3]>> {
        let raw: Vec<u64> = self.reader.read_all("micro/index")?;
        if raw.len() % 4 != 0 {
            return Err(Error::Io(format!(
                "checkpoint `{}` is corrupt: micro/index has a bad shape",
                self.path().display()
            )));
        }
        Ok(raw
            .chunks_exact(4)
            .map(|c| (c[0], [c[1], c[2], c[3]]))
            .collect())
    }

    /// The saved state of one micro simulation (verified against its hash).
    pub fn micro_state(&self, entry: [u64; 3]) -> Result<Vec<u8>> {
        let [offset, len, hash] = entry;
        self.reader.read_range("micro/bytes", offset, len, hash)
    }
}

/// The checkpoint `--restart` names: a file (which must exist), or `latest`: the newest
/// complete checkpoint of `store` whose every dataset matches its hashes; a newer one that
/// cannot be opened or fails a hash is skipped with a warning naming it. (So `latest`
/// reads the datasets it opens once more than a restart from a file does.)
pub fn resolve(arg: &str, store: &Store, case: &CaseIdentity, force: bool) -> Result<Checkpoint> {
    if arg != "latest" {
        let path = Path::new(arg);
        if !path.exists() {
            return Err(Error::case(
                "--restart",
                format!(
                    "checkpoint `{arg}` does not exist (give a checkpoint file, or `latest` for \
                     the newest in `{}`)",
                    store.dir.display()
                ),
            ));
        }
        return Checkpoint::open(path, case, force);
    }
    let all = store.list();
    if all.is_empty() {
        return Err(Error::case(
            "--restart",
            format!(
                "`latest`: no checkpoint in `{}` (a run writes them there; see [checkpoint])",
                store.dir.display()
            ),
        ));
    }
    let verified = |c: &Checkpoint| -> Result<()> {
        c.records()?;
        c.dynamics()?;
        c.globals()?;
        c.micro_index()?;
        c.reader.read_all::<u8>("micro/bytes")?;
        Ok(())
    };
    let mut last_err = None;
    for path in all.iter().rev() {
        match Checkpoint::open(path, case, force).and_then(|c| verified(&c).map(|_| c)) {
            Ok(c) => return Ok(c),
            // A different case is the user's mistake, not a damaged file: no fallback.
            Err(e @ Error::Case { .. }) => return Err(e),
            Err(e) => {
                log::warn!(
                    "--restart latest: skipping checkpoint `{}` ({e}); trying the one before",
                    path.display()
                );
                last_err = Some(e);
            }
        }
    }
    Err(last_err.unwrap_or_else(|| Error::Io("no usable checkpoint".into())))
}
