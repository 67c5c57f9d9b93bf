//! MPI roles and transport.

use crate::{Error, Result};
use mpi::topology::Communicator;

/// The process-wide MPI world. MPI can be initialised once per process.
pub struct World {
    universe: mpi::environment::Universe,
}

/// Initialise MPI (works without mpirun as a singleton of size 1).
pub fn init() -> Result<World> {
    mpi::initialize()
        .map(|universe| World { universe })
        .ok_or_else(|| Error::Parallel("MPI was already initialised in this process".into()))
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

    /// Broadcast a status code from rank 0 to every rank.
    pub fn broadcast_status(&self, status: i32) -> i32 {
        use mpi::collective::Root;
        let mut s = status;
        self.comm().process_at_rank(0).broadcast_into(&mut s);
        s
    }
}
