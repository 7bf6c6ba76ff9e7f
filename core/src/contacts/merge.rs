//! The merge: each particle's sum completed after the pair and wall stages, in a fixed order.

use crate::contacts::pairs::{PairBuffer, split_at_bounds};
use crate::contacts::walls::WallList;
use crate::particles::ParticleStore;
use feedtwin_contact_sdk::vec3;
use rayon::prelude::*;

/// Completes each particle's sum after the pair and wall stages: what other blocks held for
/// it, in block order, then its wall contacts in list order.
pub fn merge(store: &mut ParticleStore, pairs: &PairBuffer, walls: &WallList) {
    let ParticleStore {
        force,
        torque,
        alive,
        ..
    } = store;
    let alive = &alive[..];
    let bounds: Vec<usize> = pairs.owned.iter().map(|&r| r as usize).collect();
    let spill = &pairs.spill;
    split_at_bounds(&mut force[..], &bounds, 1)
        .into_par_iter()
        .zip(split_at_bounds(&mut torque[..], &bounds, 1))
        .enumerate()
        .for_each(|(u, (f, t))| {
            let r0 = bounds[u];
            for from in spill {
                for s in &from[u] {
                    let k = s.row as usize - r0;
                    f[k] = vec3::add(f[k], s.force);
                    t[k] = vec3::add(t[k], s.torque);
                }
            }
            if walls.start.is_empty() {
                return;
            }
            for (k, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                let i = r0 + k;
                if alive[i] == 0 {
                    continue;
                }
                for e in walls.start[i] as usize..walls.start[i + 1] as usize {
                    if walls.out.keep[e] != 0 {
                        *f = vec3::add(*f, walls.out.force[e]);
                        *t = vec3::add(*t, walls.out.torque_i[e]);
                    }
                }
            }
        });
}
