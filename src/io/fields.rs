//! Field output for ParaView: one HDF5 file per snapshot and an XDMF 3 index of the whole
//! series that ParaView opens directly (`paraview fields.xdmf`, XDMF3 reader).
//!
//! - [`FieldSeries`]: particles with point data (the macroscale film). `fields-NNNN.h5`
//!   holds `/positions` (N x 3, z = 0 in 2D), `/vertices` (N, the Polyvertex connectivity
//!   0..N-1, which the XDMF3 reader needs to make a cell of every particle) and one dataset
//!   per field: scalars N, vectors N x 3, tensors N x 9 (the full 3 x 3, row by row,
//!   zero-padded in 2D); file attributes `time` and whatever the caller passes (`strain`).
//!   `fields.xdmf` is a temporal collection with one Polyvertex grid per snapshot.
//! - [`BoxSeries`] / [`MicroBoxes`]: micro simulation boxes (`output.micro_boxes`):
//!   `micro-<id>-NNNN.h5` with `/positions`, `/vertices`, `/velocity` (peculiar), `/kind`,
//!   `/bonds` (M x 2 particle indices) and the cell matrix as attribute `cell` (3 x 3,
//!   lattice vectors as columns, row by row); `micro-<id>.xdmf` has per snapshot a spatial
//!   collection of a Polyvertex grid (the particles) and a Polyline grid with two nodes per
//!   element (the bonds) on the same geometry. Positions are wrapped into the periodic
//!   cell, so a bond across the boundary shows as a long segment through the box.
//!
//! Datasets are written without modification times (`obj_track_times(false)`, also for
//! the root group), so the same data give byte-identical files; each `.h5` and the XDMF
//! index are written to a temporary name and renamed, so a reader never sees half a file.
//! Non-finite values are refused (naming the file and field), as for the VTK files. One
//! rank writes each file serially (default driver): the data are already gathered.

use super::output::VtkField;
use crate::micro::model::{BoxSnapshot, MicroModel};
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One `DataItem` of an XDMF grid: a dataset of the snapshot's HDF5 file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Item {
    /// Dataset name in the file (without the leading `/`).
    name: String,
    /// Its dimensions.
    dims: Vec<usize>,
    /// `Float` (f64) or `Int` (i32).
    float: bool,
}

impl Item {
    fn float(name: &str, dims: &[usize]) -> Self {
        Item {
            name: name.to_string(),
            dims: dims.to_vec(),
            float: true,
        }
    }

    fn int(name: &str, dims: &[usize]) -> Self {
        Item {
            float: false,
            ..Item::float(name, dims)
        }
    }

    fn xml(&self, out: &mut String, file: &str, indent: usize) {
        let dims: Vec<String> = self.dims.iter().map(|d| d.to_string()).collect();
        let (number, precision) = if self.float { ("Float", 8) } else { ("Int", 4) };
        let _ = writeln!(
            out,
            "{:indent$}<DataItem Dimensions=\"{}\" NumberType=\"{number}\" Precision=\"{precision}\" \
             Format=\"HDF\">{}:/{}</DataItem>",
            "",
            dims.join(" "),
            escape(file),
            escape(&self.name),
        );
    }
}

/// One uniform grid of a snapshot.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Grid {
    name: String,
    /// `Polyvertex` or `Polyline`.
    topology: String,
    elements: usize,
    nodes_per_element: usize,
    connectivity: Item,
    geometry: Item,
    /// (name, `Scalar`/`Vector`/`Tensor`, data).
    attributes: Vec<(String, String, Item)>,
}

impl Grid {
    fn xml(&self, out: &mut String, file: &str, time: Option<f64>, indent: usize) {
        let pad = "";
        let _ = writeln!(
            out,
            "{pad:indent$}<Grid Name=\"{}\" GridType=\"Uniform\">",
            escape(&self.name)
        );
        let inner = indent + 2;
        if let Some(t) = time {
            let _ = writeln!(out, "{pad:inner$}<Time Value=\"{t}\"/>");
        }
        let _ = writeln!(
            out,
            "{pad:inner$}<Topology TopologyType=\"{}\" NumberOfElements=\"{}\" \
             NodesPerElement=\"{}\">",
            self.topology, self.elements, self.nodes_per_element
        );
        self.connectivity.xml(out, file, inner + 2);
        let _ = writeln!(out, "{pad:inner$}</Topology>");
        let _ = writeln!(out, "{pad:inner$}<Geometry GeometryType=\"XYZ\">");
        self.geometry.xml(out, file, inner + 2);
        let _ = writeln!(out, "{pad:inner$}</Geometry>");
        for (name, kind, item) in &self.attributes {
            let _ = writeln!(
                out,
                "{pad:inner$}<Attribute Name=\"{}\" AttributeType=\"{kind}\" Center=\"Node\">",
                escape(name)
            );
            item.xml(out, file, inner + 2);
            let _ = writeln!(out, "{pad:inner$}</Attribute>");
        }
        let _ = writeln!(out, "{pad:indent$}</Grid>");
    }
}

/// One time step of a series: its file and grids (one grid: a uniform grid; more: a
/// spatial collection of them).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Step {
    name: String,
    time: f64,
    file: String,
    grids: Vec<Grid>,
}

/// The XDMF 3 text of a temporal collection of `steps`.
fn xdmf(collection: &str, steps: &[Step]) -> String {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n");
    s.push_str("<Xdmf Version=\"3.0\">\n  <Domain>\n");
    let _ = writeln!(
        s,
        "    <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"Temporal\">",
        escape(collection)
    );
    for st in steps {
        if let [g] = st.grids.as_slice() {
            g.xml(&mut s, &st.file, Some(st.time), 6);
        } else {
            let _ = writeln!(
                s,
                "      <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"Spatial\">",
                escape(&st.name)
            );
            let _ = writeln!(s, "        <Time Value=\"{}\"/>", st.time);
            for g in &st.grids {
                g.xml(&mut s, &st.file, None, 8);
            }
            s.push_str("      </Grid>\n");
        }
    }
    s.push_str("    </Grid>\n  </Domain>\n</Xdmf>\n");
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Write `text` to `path` through a temporary name and a rename.
fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = tmp_name(path);
    std::fs::write(&tmp, text)
        .map_err(|e| Error::Io(format!("cannot write `{}`: {e}", tmp.display())))?;
    rename(&tmp, path)
}

fn tmp_name(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

fn rename(from: &Path, to: &Path) -> Result<()> {
    std::fs::rename(from, to)
        .map_err(|e| Error::Io(format!("cannot rename to `{}`: {e}", to.display())))
}

/// An HDF5 file being written (under a temporary name until [`H5::finish`]).
struct H5 {
    file: hdf5::File,
    tmp: PathBuf,
    path: PathBuf,
}

impl H5 {
    fn create(path: &Path) -> Result<Self> {
        let tmp = tmp_name(path);
        let file = hdf5::File::with_options()
            .with_fcpl(|p| p.obj_track_times(false))
            .with_fapl(super::h5::unlocked)
            .create(&tmp)
            .map_err(|e| Error::Io(format!("cannot create `{}`: {e}", tmp.display())))?;
        Ok(H5 {
            file,
            tmp,
            path: path.to_path_buf(),
        })
    }

    fn err(&self, what: &str, e: hdf5::Error) -> Error {
        Error::Io(format!(
            "cannot write `{what}` to `{}`: {e}",
            self.path.display()
        ))
    }

    fn floats(&self, name: &str, shape: &[usize], data: &[f64]) -> Result<Item> {
        debug_assert_eq!(shape.iter().product::<usize>(), data.len());
        if data.iter().any(|x| !x.is_finite()) {
            return Err(Error::numerics(format!(
                "non-finite value in `{name}` of `{}`; refusing to write it",
                self.path.display()
            )));
        }
        self.file
            .new_dataset::<f64>()
            .obj_track_times(false)
            .shape(shape)
            .create(name)
            .and_then(|ds| ds.write_raw(data))
            .map_err(|e| self.err(name, e))?;
        Ok(Item::float(name, shape))
    }

    fn ints(&self, name: &str, shape: &[usize], data: &[i32]) -> Result<Item> {
        debug_assert_eq!(shape.iter().product::<usize>(), data.len());
        self.file
            .new_dataset::<i32>()
            .obj_track_times(false)
            .shape(shape)
            .create(name)
            .and_then(|ds| ds.write_raw(data))
            .map_err(|e| self.err(name, e))?;
        Ok(Item::int(name, shape))
    }

    fn attr(&self, name: &str, value: f64) -> Result<()> {
        self.file
            .new_attr::<f64>()
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(|e| self.err(name, e))
    }

    fn attr_array(&self, name: &str, shape: &[usize], data: &[f64]) -> Result<()> {
        self.file
            .new_attr::<f64>()
            .shape(shape)
            .create(name)
            .and_then(|a| a.write_raw(data))
            .map_err(|e| self.err(name, e))
    }

    fn finish(self) -> Result<()> {
        let H5 { file, tmp, path } = self;
        file.close()
            .map_err(|e| Error::Io(format!("cannot close `{}`: {e}", tmp.display())))?;
        rename(&tmp, &path)
    }
}

/// Connectivity 0..n-1 of n vertices.
fn vertices(n: usize) -> Result<Vec<i32>> {
    let n = i32::try_from(n)
        .map_err(|_| Error::Io(format!("{n} points are too many for 32-bit indices")))?;
    Ok((0..n).collect())
}

/// A time series of particle snapshots: `STEM-NNNN.h5` files and `STEM.xdmf`.
#[derive(Debug, Clone)]
pub struct FieldSeries {
    dir: PathBuf,
    stem: String,
    steps: Vec<Step>,
}

impl FieldSeries {
    /// An empty series writing `STEM-NNNN.h5` and `STEM.xdmf` into `dir`.
    pub fn new(dir: &Path, stem: &str) -> Self {
        FieldSeries {
            dir: dir.to_path_buf(),
            stem: stem.to_string(),
            steps: Vec::new(),
        }
    }

    /// Snapshots written so far.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// The series so far, for a checkpoint.
    pub fn save(&self) -> serde_json::Value {
        serde_json::json!(self.steps)
    }

    /// Continue a series saved by [`Self::save`] (its next snapshot takes the next number,
    /// and the index keeps listing the earlier ones).
    pub fn resume(dir: &Path, stem: &str, saved: &serde_json::Value) -> Result<Self> {
        let steps = serde_json::from_value(saved.clone())
            .map_err(|e| Error::Io(format!("checkpoint: unreadable {stem} series: {e}")))?;
        Ok(FieldSeries {
            dir: dir.to_path_buf(),
            stem: stem.to_string(),
            steps,
        })
    }

    /// Whether none was written.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// Path of the XDMF index.
    pub fn xdmf_path(&self) -> PathBuf {
        self.dir.join(format!("{}.xdmf", self.stem))
    }

    /// Write the next snapshot at `time` (points and one value, vector or tensor per point
    /// for each field; `attrs` become file attributes beside `time`) and rewrite the XDMF
    /// index. Returns the file name of the snapshot. Only this rank writes it, so a failure
    /// ends the job here ([`crate::error::local`]).
    pub fn write(
        &mut self,
        time: f64,
        attrs: &[(&str, f64)],
        points: &[[f64; 3]],
        fields: &[VtkField],
    ) -> Result<String> {
        crate::error::local(self.try_write(time, attrs, points, fields))
    }

    fn try_write(
        &mut self,
        time: f64,
        attrs: &[(&str, f64)],
        points: &[[f64; 3]],
        fields: &[VtkField],
    ) -> Result<String> {
        let n = points.len();
        let file = format!("{}-{:04}.h5", self.stem, self.steps.len());
        super::fault::check("field-snapshot", &self.dir.join(&file))?;
        let h5 = H5::create(&self.dir.join(&file))?;
        h5.attr("time", time)?;
        for (name, v) in attrs {
            h5.attr(name, *v)?;
        }
        let geometry = h5.floats("positions", &[n, 3], points.as_flattened())?;
        let connectivity = h5.ints("vertices", &[n], &vertices(n)?)?;
        let mut attributes = Vec::with_capacity(fields.len());
        for f in fields {
            let (name, kind, item) = match f {
                VtkField::Scalar(name, v) => {
                    assert_eq!(v.len(), n, "one value per point");
                    (name, "Scalar", h5.floats(name, &[n], v)?)
                }
                VtkField::Vector(name, v) => {
                    assert_eq!(v.len(), n, "one vector per point");
                    (name, "Vector", h5.floats(name, &[n, 3], v.as_flattened())?)
                }
                VtkField::Tensor(name, v) => {
                    assert_eq!(v.len(), n, "one tensor per point");
                    (name, "Tensor", h5.floats(name, &[n, 9], v.as_flattened())?)
                }
            };
            attributes.push((name.to_string(), kind.to_string(), item));
        }
        h5.finish()?;
        self.steps.push(Step {
            name: file.trim_end_matches(".h5").to_string(),
            time,
            file: file.clone(),
            grids: vec![Grid {
                name: file.trim_end_matches(".h5").to_string(),
                topology: "Polyvertex".into(),
                elements: n,
                nodes_per_element: 1,
                connectivity,
                geometry,
                attributes,
            }],
        });
        write_atomic(&self.xdmf_path(), &xdmf(&self.stem, &self.steps))?;
        Ok(file)
    }
}

/// Pad a D-vector to three components.
fn pad3(x: &[f64]) -> [f64; 3] {
    std::array::from_fn(|k| x.get(k).copied().unwrap_or(0.0))
}

/// A time series of one micro box: `micro-<id>-NNNN.h5` and `micro-<id>.xdmf`.
#[derive(Debug, Clone)]
pub struct BoxSeries {
    dir: PathBuf,
    stem: String,
    steps: Vec<Step>,
}

/// The index entry of box snapshot `file` at `time` with `n` particles and `m` bonds.
fn box_step(file: &str, time: f64, n: usize, m: usize) -> Step {
    let geometry = Item::float("positions", &[n, 3]);
    let mut grids = vec![Grid {
        name: "particles".into(),
        topology: "Polyvertex".into(),
        elements: n,
        nodes_per_element: 1,
        connectivity: Item::int("vertices", &[n]),
        geometry: geometry.clone(),
        attributes: vec![
            (
                "velocity".into(),
                "Vector".into(),
                Item::float("velocity", &[n, 3]),
            ),
            ("kind".into(), "Scalar".into(), Item::float("kind", &[n])),
        ],
    }];
    // A grid without elements upsets readers: no bonds, no bond grid (the dataset `/bonds`
    // of shape 0 x 2 is still in the file).
    if m > 0 {
        grids.push(Grid {
            name: "bonds".into(),
            topology: "Polyline".into(),
            elements: m,
            nodes_per_element: 2,
            connectivity: Item::int("bonds", &[m, 2]),
            geometry,
            attributes: Vec::new(),
        });
    }
    Step {
        name: file.trim_end_matches(".h5").to_string(),
        time,
        file: file.to_string(),
        grids,
    }
}

impl BoxSeries {
    /// The series of the box of macro particle `id` continued after a restart at `time`:
    /// the snapshots already in `dir` up to `time` are listed again (from their files) and
    /// the next one takes the next number (later ones, from after the checkpoint, are
    /// overwritten as the run writes them again).
    pub fn resume(dir: &Path, id: u64, time: f64) -> Self {
        let mut s = BoxSeries::new(dir, id);
        loop {
            let file = format!("{}-{:04}.h5", s.stem, s.steps.len());
            let Some(step) = read_box_step(&dir.join(&file), &file) else {
                break;
            };
            if step.time > time * (1.0 + 1e-12) {
                break;
            }
            s.steps.push(step);
        }
        s
    }

    /// An empty series of the box of macro particle `id`, written into `dir`.
    pub fn new(dir: &Path, id: u64) -> Self {
        BoxSeries {
            dir: dir.to_path_buf(),
            stem: format!("micro-{id}"),
            steps: Vec::new(),
        }
    }

    /// Snapshots written so far.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether none was written.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// Path of the XDMF index.
    pub fn xdmf_path(&self) -> PathBuf {
        self.dir.join(format!("{}.xdmf", self.stem))
    }

    /// Write the next snapshot of the box at (macro) `time` and rewrite the XDMF index.
    /// Returns the file name. (A failure reaches the macro ranks as the worker's failure in
    /// the coupling interval, so every rank stops.)
    pub fn write<const D: usize>(&mut self, time: f64, snap: &BoxSnapshot<D>) -> Result<String> {
        let n = snap.positions.len();
        let m = snap.bonds.len();
        assert_eq!(snap.kind.len(), n, "one kind per particle");
        assert_eq!(snap.velocity.len(), n, "one velocity per particle");
        let file = format!("{}-{:04}.h5", self.stem, self.steps.len());
        super::fault::check("micro-box", &self.dir.join(&file))?;
        let h5 = H5::create(&self.dir.join(&file))?;
        h5.attr("time", time)?;
        h5.attr("micro_time", snap.time)?;
        let cell: Vec<f64> = (0..3)
            .flat_map(|a| {
                (0..3).map(move |b| {
                    if a < D && b < D {
                        snap.cell[(a, b)]
                    } else {
                        0.0
                    }
                })
            })
            .collect();
        h5.attr_array("cell", &[3, 3], &cell)?;
        let pos: Vec<[f64; 3]> = snap.positions.iter().map(|x| pad3(x.as_slice())).collect();
        let vel: Vec<[f64; 3]> = snap.velocity.iter().map(|x| pad3(x.as_slice())).collect();
        h5.floats("positions", &[n, 3], pos.as_flattened())?;
        h5.ints("vertices", &[n], &vertices(n)?)?;
        h5.floats("velocity", &[n, 3], vel.as_flattened())?;
        h5.floats("kind", &[n], &snap.kind)?;
        let bonds: Vec<i32> = snap
            .bonds
            .iter()
            .flatten()
            .map(|&i| {
                if (i as usize) < n {
                    Ok(i as i32)
                } else {
                    Err(Error::numerics(format!(
                        "micro box of `{file}`: bond index {i} is not below the particle \
                         count {n}"
                    )))
                }
            })
            .collect::<Result<_>>()?;
        h5.ints("bonds", &[m, 2], &bonds)?;
        h5.finish()?;
        self.steps.push(box_step(&file, time, n, m));
        write_atomic(&self.xdmf_path(), &xdmf(&self.stem, &self.steps))?;
        Ok(file)
    }
}

/// The index entry of an existing box snapshot file (`None` if absent or unreadable).
fn read_box_step(path: &Path, file: &str) -> Option<Step> {
    let f = hdf5::File::with_options()
        .with_fapl(super::h5::unlocked)
        .open(path)
        .ok()?;
    let time = f.attr("time").ok()?.read_scalar::<f64>().ok()?;
    let n = f.dataset("positions").ok()?.shape().first().copied()?;
    let m = f.dataset("bonds").ok()?.shape().first().copied()?;
    Some(box_step(file, time, n, m))
}

/// The micro box snapshots a worker writes (`output.micro_boxes`, `output.micro_box_every`):
/// after a coupling interval (t0, t0 + span] that crosses a multiple of `every`, each listed
/// micro simulation held here writes its box.
#[derive(Debug, Clone)]
pub struct MicroBoxes {
    every: f64,
    series: BTreeMap<u64, BoxSeries>,
}

impl MicroBoxes {
    /// Snapshots of the boxes of `ids` every `every` [time] into `dir`.
    pub fn new(dir: &Path, ids: &[u64], every: f64) -> Self {
        MicroBoxes {
            every,
            series: ids
                .iter()
                .map(|&id| (id, BoxSeries::new(dir, id)))
                .collect(),
        }
    }

    /// The snapshots of `ids` continued after a restart at `time` (see
    /// [`BoxSeries::resume`]).
    pub fn resume(dir: &Path, ids: &[u64], every: f64, time: f64) -> Self {
        MicroBoxes {
            every,
            series: ids
                .iter()
                .map(|&id| (id, BoxSeries::resume(dir, id, time)))
                .collect(),
        }
    }

    /// Whether an interval from `t0` of length `span` crosses a multiple of `every`.
    pub fn crosses(&self, t0: f64, span: f64) -> bool {
        // A relative tolerance so that t0 = k every exactly (in floating point up to
        // round-off) counts as the end of the previous interval, not as a crossing.
        let k = |t: f64| (t / self.every * (1.0 + 1e-12) + 1e-12).floor();
        k(t0 + span) > k(t0)
    }
}

impl<const D: usize> crate::coupling::batch::BoxSink<D> for MicroBoxes {
    /// Write the box of `id` if it is listed and the interval crossed a multiple of
    /// `every`. A model without a box ([`MicroModel::snapshot`] is `None`) writes nothing.
    fn after_interval(
        &mut self,
        id: u64,
        model: &dyn MicroModel<D>,
        t0: f64,
        span: f64,
    ) -> Result<()> {
        if !self.series.contains_key(&id) || !self.crosses(t0, span) {
            return Ok(());
        }
        let Some(snap) = model.snapshot() else {
            return Ok(());
        };
        let series = self.series.get_mut(&id).expect("listed");
        let file = series.write(t0 + span, &snap)?;
        log::debug!("micro box {file} at t = {}", t0 + span);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CI failure of stop 13: a test spawned a process while another test's snapshot
    /// was open, the child inherited the descriptor with its lock, and reopening the
    /// finished file failed with EAGAIN. Our files carry no lock, so the open succeeds
    /// while the child lives.
    #[test]
    fn a_process_spawned_while_a_file_is_written_does_not_lock_it() {
        let dir = std::env::temp_dir().join(format!("lhmm-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("f.h5");
        let h5 = H5::create(&path).unwrap();
        h5.attr("time", 1.0).unwrap();
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        h5.finish().unwrap();
        // A default (locking) open, as ParaView or h5py would do it.
        let opened = hdf5::File::open(&path).map(|f| f.attr("time").is_ok());
        child.kill().unwrap();
        child.wait().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(opened, Ok(true)), "{opened:?}");
    }

    #[test]
    fn xdmf_of_two_grids_is_a_spatial_collection() {
        let g = Grid {
            name: "p".into(),
            topology: "Polyvertex".into(),
            elements: 2,
            nodes_per_element: 1,
            connectivity: Item::int("vertices", &[2]),
            geometry: Item::float("positions", &[2, 3]),
            attributes: vec![],
        };
        let one = xdmf(
            "s",
            &[Step {
                name: "a".into(),
                time: 0.5,
                file: "a.h5".into(),
                grids: vec![g.clone()],
            }],
        );
        assert!(one.contains("<Time Value=\"0.5\"/>"), "{one}");
        assert!(!one.contains("Spatial"));
        assert!(one.contains(">a.h5:/positions</DataItem>"));
        let two = xdmf(
            "s",
            &[Step {
                name: "a".into(),
                time: 0.5,
                file: "a.h5".into(),
                grids: vec![g.clone(), g],
            }],
        );
        assert!(two.contains("CollectionType=\"Spatial\""));
        assert_eq!(two.matches("<Time ").count(), 1);
    }

    #[test]
    fn crossing_a_multiple_of_every() {
        let b = MicroBoxes::new(Path::new("."), &[0], 0.1);
        assert!(!b.crosses(0.0, 0.05));
        assert!(b.crosses(0.05, 0.05));
        assert!(!b.crosses(0.1, 0.05));
        assert!(b.crosses(0.0, 0.3));
        // Accumulated round-off: 3 x 0.1 is 0.30000000000000004.
        assert!(!b.crosses(0.1 + 0.1 + 0.1, 0.05));
    }
}
