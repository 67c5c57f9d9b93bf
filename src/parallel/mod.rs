//! MPI roles and transport.
