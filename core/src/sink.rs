//! Sinks: regions that remove the particles entering them and log each one's id, mass and exit
//! time (the virtual catch scale).

use crate::Aabb;
use crate::clumps::ClumpSet;
use crate::particles::{NO_CLUMP, ParticleStore};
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

/// Takes every alive particle whose centre lies in one of `sinks` (the first that holds it),
/// with all the members of its clump, and logs each sphere at `time`. Taken rows stay in the
/// store, dead, until the next rebuild compacts them away. Returns how many spheres it took.
pub(crate) fn apply(
    sinks: &[Sink],
    store: &mut ParticleStore,
    clumps: &mut ClumpSet,
    time: f64,
    log: &mut Vec<SinkRecord>,
) -> usize {
    if sinks.is_empty() {
        return 0;
    }
    let mut taken = Vec::new();
    let before = log.len();
    for k in 0..store.len() {
        if store.alive[k] == 0 {
            continue;
        }
        if let Some(s) = sinks.iter().position(|s| s.region.contains(store.x[k])) {
            taken.push((k, s));
        }
    }
    for (k, s) in taken {
        let c = store.clump[k];
        let rows: Vec<usize> = if c == NO_CLUMP {
            vec![k]
        } else {
            let cl = &mut clumps.clumps[c as usize];
            cl.removed = true;
            cl.members.iter().filter_map(|&id| store.row(id)).collect()
        };
        for r in rows {
            if store.alive[r] == 0 {
                continue;
            }
            store.alive[r] = 0;
            log.push(SinkRecord {
                id: store.id[r],
                mass: store.own_mass[r],
                time,
                tag: store.tag[r],
                sink: s as u16,
            });
        }
    }
    log.len() - before
}
