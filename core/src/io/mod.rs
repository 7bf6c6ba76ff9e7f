//! What the engine writes to and reads from disk: VTK views for ParaView ([`vtk`]),
//! checkpoints that restore a run bit for bit ([`checkpoint`]), and the atomic write both use
//! ([`atomic`]).

pub mod atomic;
pub mod checkpoint;
pub mod vtk;
