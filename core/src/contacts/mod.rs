//! Contact forces: the pair stage (every pair of the neighbour list evaluated once, in batches,
//! with Newton's third law), the wall stage (every particle–wall candidate likewise), and the
//! merge that completes each particle's sum in a fixed order.
//!
//! The list is cut into blocks of whole rows with about equal entries: at least `TASK`
//! entries, about `PAIR_TASKS` blocks, a partition fixed by the list and not by the thread
//! count. A block adds each contact at once to both particles when they lie in its own rows or
//! the next block's, where the partners of spatially sorted rows almost all are; a term for a
//! row further on is held in a per-(block, owner) buffer. Even blocks run first, then odd
//! ones, so the blocks that run together never write the same row. The merge then adds, per
//! particle, the held terms in block order and its wall contacts in list order. Every particle
//! thus sums the same terms in the same order however rayon schedules the blocks, so 1 and 2
//! threads give bit-identical trajectories, and no pass over all pairs follows the pair stage.

pub mod batch;
pub mod merge;
pub mod pairs;
pub mod walls;

pub use batch::{BATCH, ForceBuffer};
pub use merge::merge;
pub use pairs::{PairBuffer, Spill, pair_stage, prepare};
