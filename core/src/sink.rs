//! Sinks: regions that remove the particles entering them and log each one's id, mass and exit
//! time (the virtual catch scale).

use crate::Aabb;
use feedtwin_contact_sdk::vec3::Vec3;

/// Where a sink takes particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SinkRegion {
    /// Centres inside the box.
    Box(Aabb),
    /// Centres whose coordinate `axis` (0 = x, 1 = y, 2 = z) is below `value`.
    Below {
        /// Axis index.
        axis: usize,
        /// Threshold (m).
        value: f64,
    },
}

impl SinkRegion {
    /// True when the centre `p` is in the region.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        match *self {
            SinkRegion::Box(b) => b.contains(p),
            SinkRegion::Below { axis, value } => p[axis] < value,
        }
    }
}

/// A named sink.
#[derive(Debug, Clone, PartialEq)]
pub struct Sink {
    /// Name, e.g. `outlet`.
    pub name: String,
    /// Region.
    pub region: SinkRegion,
}

/// One particle taken by a sink.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinkRecord {
    /// Stable particle id.
    pub id: u32,
    /// Mass of the sphere (kg); a clump's members are logged one by one.
    pub mass: f64,
    /// Simulated time of removal (s).
    pub time: f64,
    /// The particle's tag.
    pub tag: u32,
    /// Index of the sink in the simulation.
    pub sink: u16,
}
