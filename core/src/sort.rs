//! Spatial sorting: rows are reordered by grid cell from time to time so that particles close in
//! space are close in memory, which keeps the pair loop's accesses to j cache-friendly as the
//! bed mixes. Sorting also compacts away the rows sinks have removed.

use crate::neighbors::CellGrid;
use crate::particles::ParticleStore;

/// Reorders `store` into the cell order of `grid` (alive rows only); returns the permutation
/// (new row k was old row `order[k]`).
pub fn by_cells(store: &mut ParticleStore, grid: &CellGrid) -> Vec<u32> {
    let order = grid.rows_by_cell().to_vec();
    store.permute(&order);
    order
}
