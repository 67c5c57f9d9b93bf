//! Parallel HDF5 over MPI-IO for checkpoints: every rank of a communicator writes its own
//! contiguous segment of each one-dimensional dataset in one collective call. The pitfall:
//! hdf5-metno's high-level writes (`write_slice`) use the default transfer property list, so
//! every rank writes independently; a collective write needs a dataset-transfer list with
//! `H5Pset_dxpl_mpio(.., H5FD_MPIO_COLLECTIVE)`, a hyperslab selection and `H5Dwrite`, done
//! here through hdf5-sys (docs/design.md, section 3). Each dataset `name` gets a
//! companion `name.segments` (u64, one row `offset, length, hash` per writing rank) so a
//! reader can verify every segment it reads: a flipped bit anywhere in the data is found,
//! not restarted from.
//!
//! Reading is independent (every rank opens the file read-only on its own and reads what it
//! needs), so a bad file fails on each rank without any collective call that could hang.

use crate::{Error, Result};
use hdf5::types::VarLenUnicode;
use hdf5::H5Type;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::{AsRaw, CommunicatorCollectives};
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// FNV-1a 64-bit hash of bytes (corruption detection, not security).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The bytes of a slice of plain numbers (f64, u64, u8).
fn bytes_of<T: H5Type + Copy>(v: &[T]) -> &[u8] {
    // SAFETY: T is a plain number type (H5Type scalars used here: f64, u64, u8) without
    // padding; the slice is valid for its byte length.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u8, std::mem::size_of_val(v)) }
}

/// File access without HDF5 file locks, for every file this code writes or reads. Each is
/// written under a temporary name and renamed into place (snapshots, indexes, checkpoints),
/// so no reader ever meets a file being written and a lock protects nothing. A lock does
/// harm: HDF5 opens files without close-on-exec, so a process spawned while a file is open
/// inherits the descriptor and holds its lock for its whole life, and the next open of that
/// file fails with EAGAIN ("unable to lock file"); parallel file systems (GPFS, Lustre)
/// often lack the locks altogether.
pub fn unlocked(
    fapl: &mut hdf5::plist::file_access::FileAccessBuilder,
) -> &mut hdf5::plist::file_access::FileAccessBuilder {
    fapl.file_locking(false)
}

/// How long a failing rank waits at an agreement for the others before it ends the job
/// itself: they are then stuck in a collective it has left (inside the MPI-IO layer), and
/// would wait for ever. Healthy ranks never time out; this only bounds a hang.
const AGREE_PATIENCE: std::time::Duration = std::time::Duration::from_secs(10);

/// Whether every rank of `comm` succeeded. A failure on any rank is an error on all: the
/// lowest failing rank (of the world) keeps its own error, every other rank returns
/// [`Error::Relayed`] naming it, so the message is printed once. Collective.
pub fn agree(comm: &SimpleCommunicator, local: Result<()>) -> Result<()> {
    let me = SimpleCommunicator::world().rank() as i64;
    // rank * 16 + exit code: the minimum names the lowest failing rank and its code.
    let mine = match &local {
        Ok(()) => i64::MAX,
        Err(e) => me * 16 + i64::from(e.exit_code()),
    };
    let first = all_min(comm, mine, local.as_ref().err());
    if first == i64::MAX {
        return Ok(());
    }
    crate::error::mark_shared();
    let (rank, code) = ((first / 16) as usize, (first % 16) as i32);
    match local {
        Err(e) if rank == me as usize => Err(e),
        Err(e) => {
            log::debug!("also failed on this rank (rank {rank} reports first): {e}");
            Err(Error::Relayed { code, rank })
        }
        Ok(()) => Err(Error::Relayed { code, rank }),
    }
}

/// The minimum of `mine` over `comm`. A rank that failed (`err`) waits at most
/// [`AGREE_PATIENCE`] for the others, then ends the job with its error. (Every rank uses
/// the nonblocking reduction: a blocking one would not match it.)
fn all_min(comm: &SimpleCommunicator, mine: i64, err: Option<&Error>) -> i64 {
    let mut first = i64::MAX;
    let start = std::time::Instant::now();
    mpi::request::scope(|scope| {
        let op = mpi::collective::SystemOperation::min();
        let mut req = comm.immediate_all_reduce_into(scope, &mine, &mut first, op);
        let Some(err) = err else {
            req.wait_without_status();
            return;
        };
        loop {
            match req.test() {
                Ok(_) => break,
                Err(r) if start.elapsed() < AGREE_PATIENCE => req = r,
                Err(_) => crate::error::end_job(err),
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    });
    first
}

fn h5err(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Io(format!("checkpoint `{}`: {what}: {e}", path.display()))
}

/// `r`, the outcome of one collective call of a parallel file on this rank, agreed by every
/// rank of `comm`. After a failure HDF5 cannot close a parallel file reliably (its ranks
/// part ways inside the close, one truncating, one flushing, and wait for each other for
/// ever; a file created on some ranks only would be closed by those alone), so the job ends
/// here, the failing rank's message printed first.
fn agreed<T>(comm: &SimpleCommunicator, r: Result<T>) -> Result<T> {
    match agree(comm, r.as_ref().map(|_| ()).map_err(Error::clone)) {
        Ok(()) => r,
        Err(e) => Err(crate::error::end_job_shared(e, || comm.barrier())),
    }
}

/// A file being written collectively by every rank of a communicator. Every collective
/// call is followed by an agreement, so a call that failed on one rank (a full disk) fails
/// on all at the same call: no rank goes on to the next collective while another has left
/// (which hangs every rank), and all close the file together.
pub struct ParallelFile<'c> {
    file: hdf5::File,
    comm: &'c SimpleCommunicator,
    path: PathBuf,
}

impl<'c> ParallelFile<'c> {
    /// Create (truncate) `path` with the MPI-IO driver over `comm`. Collective.
    pub fn create(path: &Path, comm: &'c SimpleCommunicator) -> Result<Self> {
        let file = hdf5::File::with_options()
            .with_fapl(|p| unlocked(p).mpio(comm.as_raw(), None))
            .create(path)
            .map_err(|e| h5err(path, "cannot create", e));
        Ok(ParallelFile {
            file: agreed(comm, file)?,
            comm,
            path: path.to_path_buf(),
        })
    }

    /// Create group `name` (collective).
    pub fn group(&self, name: &str) -> Result<()> {
        agreed(
            self.comm,
            self.file
                .create_group(name)
                .map(|_| ())
                .map_err(|e| h5err(&self.path, &format!("cannot create group {name}"), e)),
        )
    }

    /// A string attribute of the root (collective; the same value on every rank).
    pub fn attr_str(&self, name: &str, value: &str) -> Result<()> {
        let v = VarLenUnicode::from_str(value)
            .map_err(|e| h5err(&self.path, &format!("attribute {name}"), e))?;
        agreed(
            self.comm,
            self.file
                .new_attr::<VarLenUnicode>()
                .shape(())
                .create(name)
                .and_then(|a| a.write_scalar(&v))
                .map_err(|e| h5err(&self.path, &format!("cannot write attribute {name}"), e)),
        )
    }

    /// A scalar attribute of the root (collective; the same value on every rank).
    pub fn attr<T: H5Type>(&self, name: &str, value: T) -> Result<()> {
        agreed(
            self.comm,
            self.file
                .new_attr::<T>()
                .shape(())
                .create(name)
                .and_then(|a| a.write_scalar(&value))
                .map_err(|e| h5err(&self.path, &format!("cannot write attribute {name}"), e)),
        )
    }

    /// Write the one-dimensional dataset `name` as the concatenation of every rank's `local`
    /// in rank order (collective), with its `name.segments` table. Returns this rank's
    /// offset in the dataset.
    pub fn segments<T: H5Type + Copy>(&self, name: &str, local: &[T]) -> Result<u64> {
        let p = self.comm.size() as usize;
        let mut lens = vec![0u64; p];
        self.comm
            .all_gather_into(&(local.len() as u64), &mut lens[..]);
        let me = self.comm.rank() as usize;
        let offset: u64 = lens[..me].iter().sum();
        let total: u64 = lens.iter().sum();
        self.write_collective(name, total as usize, offset, local)?;
        let row = [offset, local.len() as u64, fnv1a(bytes_of(local))];
        self.write_collective(&format!("{name}.segments"), 3 * p, 3 * me as u64, &row[..])?;
        Ok(offset)
    }

    fn write_collective<T: H5Type + Copy>(
        &self,
        name: &str,
        total: usize,
        offset: u64,
        local: &[T],
    ) -> Result<()> {
        use hdf5_sys::h5d::{H5Dget_space, H5Dwrite};
        use hdf5_sys::h5p::{H5FD_mpio_xfer_t, H5Pclose, H5Pcreate, H5Pset_dxpl_mpio};
        use hdf5_sys::h5s::{H5S_seloper_t, H5Sclose, H5Screate_simple, H5Sselect_hyperslab};
        use hdf5_sys::h5s::{H5Sselect_all, H5Sselect_none};
        let ds = agreed(
            self.comm,
            self.file
                .new_dataset::<T>()
                .obj_track_times(false)
                .shape(total)
                .create(name)
                .map_err(|e| h5err(&self.path, &format!("cannot create dataset {name}"), e)),
        )?;
        if total == 0 {
            return Ok(());
        }
        let dtype = agreed(
            self.comm,
            hdf5::Datatype::from_type::<T>().map_err(|e| h5err(&self.path, "datatype", e)),
        )?;
        let status = hdf5::sync::sync(|| unsafe {
            let dxpl = H5Pcreate(*hdf5::globals::H5P_DATASET_XFER);
            let mut ok =
                dxpl >= 0 && H5Pset_dxpl_mpio(dxpl, H5FD_mpio_xfer_t::H5FD_MPIO_COLLECTIVE) >= 0;
            let file_space = H5Dget_space(ds.id());
            let count = [local.len() as u64];
            let start = [offset];
            let mem_space = H5Screate_simple(1, count.as_ptr(), std::ptr::null());
            if local.is_empty() {
                ok &= H5Sselect_none(file_space) >= 0 && H5Sselect_none(mem_space) >= 0;
            } else {
                ok &= H5Sselect_hyperslab(
                    file_space,
                    H5S_seloper_t::H5S_SELECT_SET,
                    start.as_ptr(),
                    std::ptr::null(),
                    count.as_ptr(),
                    std::ptr::null(),
                ) >= 0
                    && H5Sselect_all(mem_space) >= 0;
            }
            // Every rank takes part in the collective write, also with nothing to write.
            let written = H5Dwrite(
                ds.id(),
                dtype.id(),
                mem_space,
                file_space,
                dxpl,
                local.as_ptr() as *const std::ffi::c_void,
            );
            ok &= written >= 0;
            H5Sclose(mem_space);
            H5Sclose(file_space);
            H5Pclose(dxpl);
            ok
        });
        let written = match status {
            true => super::fault::check("checkpoint-write", &self.path),
            false => Err(h5err(
                &self.path,
                &format!("collective write of {name} failed"),
                "H5Dwrite",
            )),
        };
        agreed(self.comm, written)
    }

    /// Close the file (collective: every rank's data reach the file).
    pub fn close(self) -> Result<()> {
        let (path, comm) = (self.path.clone(), self.comm);
        let closed = self
            .file
            .close()
            .map_err(|e| h5err(&path, "cannot close", e));
        agree(comm, closed)
    }
}

/// A checkpoint opened for reading by one rank.
pub struct Reader {
    file: hdf5::File,
    path: PathBuf,
}

impl Reader {
    /// Open `path` read-only (independently of other ranks).
    pub fn open(path: &Path) -> Result<Self> {
        let file = hdf5::File::with_options()
            .with_fapl(unlocked)
            .open(path)
            .map_err(|e| {
                Error::Io(format!(
                    "checkpoint `{}` cannot be opened as HDF5 (truncated or not a checkpoint): {e}",
                    path.display()
                ))
            })?;
        Ok(Reader {
            file,
            path: path.to_path_buf(),
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A string attribute of the root.
    pub fn attr_str(&self, name: &str) -> Result<String> {
        self.file
            .attr(name)
            .and_then(|a| a.read_scalar::<VarLenUnicode>())
            .map(|v| v.as_str().to_string())
            .map_err(|e| {
                h5err(
                    &self.path,
                    &format!("attribute {name} missing or unreadable"),
                    e,
                )
            })
    }

    /// A scalar attribute of the root.
    pub fn attr<T: H5Type>(&self, name: &str) -> Result<T> {
        self.file
            .attr(name)
            .and_then(|a| a.read_scalar::<T>())
            .map_err(|e| {
                h5err(
                    &self.path,
                    &format!("attribute {name} missing or unreadable"),
                    e,
                )
            })
    }

    /// The segments table of dataset `name`: (offset, length, hash) per writing rank.
    fn table(&self, name: &str) -> Result<Vec<[u64; 3]>> {
        let raw: Vec<u64> = self.raw(&format!("{name}.segments"), None)?;
        if raw.len() % 3 != 0 {
            return Err(self.corrupt(name, "its segments table has a bad shape"));
        }
        Ok(raw.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }

    fn corrupt(&self, name: &str, why: &str) -> Error {
        Error::Io(format!(
            "checkpoint `{}` is corrupt: dataset {name}: {why}; use an older checkpoint",
            self.path.display()
        ))
    }

    fn raw<T: H5Type + Copy>(&self, name: &str, range: Option<(u64, u64)>) -> Result<Vec<T>> {
        let ds = self
            .file
            .dataset(name)
            .map_err(|e| h5err(&self.path, &format!("dataset {name} missing"), e))?;
        let n = ds.size() as u64;
        let read = match range {
            None => ds.read_raw::<T>(),
            Some((start, len)) => {
                if start + len > n {
                    return Err(self.corrupt(name, "a segment lies beyond its end"));
                }
                if len == 0 {
                    return Ok(Vec::new());
                }
                ds.read_slice_1d::<T, _>(start as usize..(start + len) as usize)
                    .map(|a| a.to_vec())
            }
        };
        read.map_err(|e| h5err(&self.path, &format!("cannot read dataset {name}"), e))
    }

    /// The whole dataset `name`, every segment verified against its hash.
    pub fn read_all<T: H5Type + Copy>(&self, name: &str) -> Result<Vec<T>> {
        let data: Vec<T> = self.raw(name, None)?;
        let mut covered = 0u64;
        for [offset, len, hash] in self.table(name)? {
            if offset != covered || offset + len > data.len() as u64 {
                return Err(self.corrupt(name, "its segments do not tile it"));
            }
            let seg = &data[offset as usize..(offset + len) as usize];
            if fnv1a(bytes_of(seg)) != hash {
                return Err(self.corrupt(name, "a segment does not match its hash"));
            }
            covered += len;
        }
        if covered != data.len() as u64 {
            return Err(self.corrupt(name, "its segments do not tile it"));
        }
        Ok(data)
    }

    /// `len` elements of dataset `name` from `start`, checked against `hash` (e.g. from an
    /// index the writer stored).
    pub fn read_range<T: H5Type + Copy>(
        &self,
        name: &str,
        start: u64,
        len: u64,
        hash: u64,
    ) -> Result<Vec<T>> {
        let data: Vec<T> = self.raw(name, Some((start, len)))?;
        if fnv1a(bytes_of(&data)) != hash {
            return Err(self.corrupt(name, &format!("the record at {start} fails its hash")));
        }
        Ok(data)
    }
}
