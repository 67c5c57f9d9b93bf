//! MPI roles and transport.

pub mod coupling_comm;
pub mod macro_comm;

use crate::{Error, Result};
use mpi::topology::Communicator;

/// The process-wide MPI world. MPI can be initialised once per process.
pub struct World {
    universe: mpi::environment::Universe,
}

/// Initialise MPI (works without mpirun as a singleton of size 1). A failure only one rank
/// knows of (on several ranks), or one the libraries cannot clean up after, ends the job
/// through [`end_job`].
pub fn init() -> Result<World> {
    let world = mpi::initialize()
        .map(|universe| World { universe })
        .ok_or_else(|| Error::Parallel("MPI was already initialised in this process".into()))?;
    crate::error::set_end_job(end_job, world.rank(), world.size());
    Ok(world)
}

/// End every rank of the job with exit `code` (MPI_Abort: ranks blocked in a collective or
/// a receive are ended too).
fn end_job(code: i32) -> ! {
    mpi::topology::SimpleCommunicator::world().abort(code)
}

impl World {
    /// This rank's index.
    pub fn rank(&self) -> usize {
        self.universe.world().rank() as usize
    }
    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.universe.world().size() as usize
    }
    /// The world communicator.
    pub fn comm(&self) -> mpi::topology::SimpleCommunicator {
        self.universe.world()
    }
}

impl World {
    /// Gather one string per rank on rank 0 (point to point; other ranks get `None`).
    pub fn gather_strings(&self, local: &str) -> Option<Vec<String>> {
        use mpi::point_to_point::{Destination, Source};
        let comm = self.comm();
        if self.rank() == 0 {
            let mut all = vec![local.to_string()];
            for r in 1..self.size() {
                let (bytes, _status) = comm.process_at_rank(r as i32).receive_vec::<u8>();
                all.push(String::from_utf8_lossy(&bytes).into_owned());
            }
            Some(all)
        } else {
            comm.process_at_rank(0).send(local.as_bytes());
            None
        }
    }

    /// Every rank's string, in rank order, on every rank.
    pub fn all_gather_strings(&self, local: &str) -> Vec<String> {
        use mpi::collective::CommunicatorCollectives;
        use mpi::datatype::PartitionMut;
        let comm = self.comm();
        let bytes = local.as_bytes();
        let mut counts = vec![0 as mpi::Count; self.size()];
        comm.all_gather_into(&(bytes.len() as mpi::Count), &mut counts[..]);
        let displs: Vec<mpi::Count> = counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        let mut buf = vec![0u8; counts.iter().sum::<mpi::Count>() as usize];
        {
            let mut part = PartitionMut::new(&mut buf[..], counts.clone(), &displs[..]);
            comm.all_gather_varcount_into(bytes, &mut part);
        }
        counts
            .iter()
            .zip(&displs)
            .map(|(&c, &d)| {
                String::from_utf8_lossy(&buf[d as usize..(d + c) as usize]).into_owned()
            })
            .collect()
    }

    /// Wait until every rank is here.
    pub fn barrier(&self) {
        use mpi::collective::CommunicatorCollectives;
        self.comm().barrier();
    }

    /// Broadcast a status code from rank 0 to every rank.
    pub fn broadcast_status(&self, status: i32) -> i32 {
        use mpi::collective::Root;
        let mut s = status;
        self.comm().process_at_rank(0).broadcast_into(&mut s);
        s
    }
}

/// Run tasks `0..n` round-robin over the ranks (task t on rank t mod size) and bring every
/// result to rank 0 in task order (`Some` there, `None` elsewhere). If a task fails on any
/// rank, every rank returns an error with the failing task's exit code; the failing rank's
/// own error carries the full message, rank 0 logs the others'.
pub fn distribute<T, F>(world: &World, n: usize, mut task: F) -> Result<Option<Vec<T>>>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
    F: FnMut(usize) -> Result<T>,
{
    type Payload<T> = std::result::Result<Vec<(usize, T)>, (i32, String)>;
    let local: Result<Vec<(usize, T)>> = (world.rank()..n)
        .step_by(world.size())
        .map(|t| task(t).map(|v| (t, v)))
        .collect();
    let (payload, local_err) = match local {
        Ok(v) => (serde_json::to_string(&Payload::<T>::Ok(v)), None),
        Err(e) => (
            serde_json::to_string(&Payload::<T>::Err((e.exit_code(), e.to_string()))),
            Some(e),
        ),
    };
    let payload = payload.map_err(|e| Error::Parallel(e.to_string()))?;
    // The lowest failing rank and its exit code: its own error there, Relayed elsewhere,
    // so the message is printed once.
    let mut first: Option<(usize, i32)> = None;
    let mut undecodable = None;
    let mut results = None;
    if let Some(all) = world.gather_strings(&payload) {
        let mut out = Vec::with_capacity(n);
        for (rank, text) in all.iter().enumerate() {
            match serde_json::from_str::<Payload<T>>(text) {
                Ok(Ok(v)) => out.extend(v),
                Ok(Err((code, _))) => drop(first.get_or_insert((rank, code))),
                Err(e) => {
                    undecodable = Some(format!("the result of rank {rank} is undecodable: {e}"));
                    first.get_or_insert((0, 4));
                }
            }
        }
        out.sort_by_key(|(t, _)| *t);
        results = Some(out.into_iter().map(|(_, v)| v).collect());
    }
    let status = world.broadcast_status(first.map_or(0, |(r, c)| r as i32 * 16 + c));
    if status == 0 {
        return Ok(results);
    }
    crate::error::mark_shared();
    let (rank, code) = ((status / 16) as usize, status % 16);
    Err(match (local_err, undecodable) {
        (Some(e), _) if rank == world.rank() => e,
        (_, Some(m)) if rank == world.rank() => Error::Parallel(m),
        _ => Error::Relayed { code, rank },
    })
}

impl World {
    /// The macro group's communicator for the continuum when every rank is a macro rank.
    pub fn macro_comm(&self) -> crate::continuum::comm::Comm {
        crate::continuum::comm::Comm::new(macro_comm::MpiMacroComm::new(self.comm()))
    }

    /// The roles of a coupled run: the first `macro_ranks` ranks form the macro group (their
    /// communicator is returned to them, `None` elsewhere) and every rank is a worker. A
    /// collective call.
    pub fn roles(&self, macro_ranks: usize) -> Result<Roles> {
        use mpi::topology::Color;
        let size = self.size();
        if macro_ranks == 0 || macro_ranks > size {
            return Err(Error::case(
                "run.macro_ranks",
                format!("must be in 1..={size} (the number of ranks), got {macro_ranks}"),
            ));
        }
        let is_macro = self.rank() < macro_ranks;
        let color = if is_macro {
            Color::with_value(0)
        } else {
            Color::undefined()
        };
        let group = self.comm().split_by_color(color);
        let macro_group = group.as_ref().map(|g| g.duplicate());
        let macro_comm =
            group.map(|c| crate::continuum::comm::Comm::new(macro_comm::MpiMacroComm::new(c)));
        Ok(Roles {
            macro_comm,
            macro_group,
            transport: Box::new(coupling_comm::MpiCoupling::new(self.comm(), macro_ranks)),
        })
    }
}

/// What a rank does in a coupled run.
pub struct Roles {
    /// The macro group's communicator (`Some` on macro ranks).
    pub macro_comm: Option<crate::continuum::comm::Comm>,
    /// The same group as a raw MPI communicator, for collective file I/O (`Some` on macro
    /// ranks).
    pub macro_group: Option<mpi::topology::SimpleCommunicator>,
    /// The coupling's messages (every rank is a worker).
    pub transport: Box<dyn crate::coupling::transport::CouplingTransport>,
}
