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
