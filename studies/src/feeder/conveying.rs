//! How the screws move the particles while feeding, watched step by step: the fastest
//! particle in the trough and barrel against the flight tip speed, the highest rise above the
//! bed, and the largest overlaps and wall forces where the screws intermesh. These are the
//! figures of a conveying that does not launch particles: a screw drives a particle at most at
//! its tip speed ω R, so a particle in the trough or barrel moving much faster than that, or
//! flying well above the bed, was released by a contact it was squeezed into, not conveyed.

use feedtwin_core::particles::NO_CLUMP;
use feedtwin_core::sdk::vec3;
use feedtwin_core::{Error, Simulation};
use feedtwin_geometry::Assembly;

/// What [`watch`] saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Conveying {
    /// Flight tip speed ω R (m/s).
    pub tip_speed_m_s: f64,
    /// Fastest particle in the trough and barrel (below the top of the trough walls, not past
    /// the outlet plane), any direction (m/s).
    pub fastest_m_s: f64,
    /// The same leaving out downward speed: horizontal and upward (m/s). A particle that drops
    /// into a void the screws opened falls under gravity, which is no launch.
    pub fastest_not_falling_m_s: f64,
    /// Highest particle above the highest particle of the bed when watching began (m).
    pub highest_rise_m: f64,
    /// Largest particle–particle overlap in the intermeshing zone (m).
    pub intermesh_pair_overlap_m: f64,
    /// Largest normal force of a wall entry on a particle in the intermeshing zone (N).
    pub intermesh_wall_force_n: f64,
    /// The part that exerted it (empty when there was none).
    pub intermesh_wall_part: String,
    /// Fastest particle in the intermeshing zone (m/s).
    pub intermesh_fastest_m_s: f64,
}

/// The intermeshing zone of a twin-screw machine: between the two screw axes (|y| ≤ a/2),
/// within a screw radius of their plane (|z| ≤ R), along the screws. `None` for a machine
/// without `screw_centre_distance_mm` and `screw_diameter_mm`.
fn intermesh(asm: &Assembly) -> Option<(f64, f64, f64)> {
    let d = &asm.dims;
    let end = d.try_get("hopper_length_mm")? + d.try_get("barrel_length_mm")?;
    Some((
        0.5e-3 * d.try_get("screw_centre_distance_mm")?,
        0.5e-3 * d.try_get("screw_diameter_mm")?,
        1e-3 * end,
    ))
}

/// Steps `sim` (a Brabender-like machine `asm` with screws at `screw_rpm`) `steps` times,
/// checking every particle at every step.
pub fn watch(
    sim: &mut Simulation,
    asm: &Assembly,
    screw_rpm: f64,
    steps: u64,
) -> Result<Conveying, Error> {
    let d = &asm.dims;
    let trough_top = 1e-3 * d.try_get("trough_wall_height_mm").unwrap_or(f64::MAX);
    let (half_a, r_screw, x_end) = intermesh(asm).unwrap_or((0.0, 0.0, f64::MAX));
    let tip = std::f64::consts::TAU * screw_rpm / 60.0 * r_screw;
    let alive_top = |sim: &Simulation| {
        let p = sim.particles();
        (0..p.len())
            .filter(|&i| p.alive[i] != 0)
            .map(|i| p.x[i][2])
            .fold(f64::MIN, f64::max)
    };
    let top = alive_top(sim);
    let mut c = Conveying {
        tip_speed_m_s: tip,
        fastest_m_s: 0.0,
        fastest_not_falling_m_s: 0.0,
        highest_rise_m: f64::MIN,
        intermesh_pair_overlap_m: 0.0,
        intermesh_wall_force_n: 0.0,
        intermesh_wall_part: String::new(),
        intermesh_fastest_m_s: 0.0,
    };
    let in_zone = |x: [f64; 3]| x[1].abs() <= half_a && x[2].abs() <= r_screw && x[0] <= x_end;
    for _ in 0..steps {
        sim.step()?;
        c.highest_rise_m = c.highest_rise_m.max(alive_top(sim) - top);
        let p = sim.particles();
        for i in (0..p.len()).filter(|&i| p.alive[i] != 0) {
            let (x, v) = (p.x[i], p.v[i]);
            if x[2] < trough_top && x[0] <= x_end {
                c.fastest_m_s = c.fastest_m_s.max(vec3::norm(v));
                c.fastest_not_falling_m_s =
                    c.fastest_not_falling_m_s
                        .max(vec3::norm([v[0], v[1], v[2].max(0.0)]));
            }
            if in_zone(x) {
                c.intermesh_fastest_m_s = c.intermesh_fastest_m_s.max(vec3::norm(v));
            }
        }
        for (i, j) in sim.neighbor_pairs_now(0.0) {
            let (i, j) = (i as usize, j as usize);
            if !(in_zone(p.x[i]) || in_zone(p.x[j]))
                || (p.clump[i] != NO_CLUMP && p.clump[i] == p.clump[j])
            {
                continue;
            }
            let overlap = p.radius[i] + p.radius[j] - vec3::norm(vec3::sub(p.x[i], p.x[j]));
            c.intermesh_pair_overlap_m = c.intermesh_pair_overlap_m.max(overlap);
        }
        for (row, body, f) in sim.wall_contacts() {
            if in_zone(p.x[row]) && f > c.intermesh_wall_force_n {
                c.intermesh_wall_force_n = f;
                c.intermesh_wall_part = asm
                    .parts
                    .get(body as usize)
                    .map(|pt| pt.name.clone())
                    .unwrap_or_default();
            }
        }
    }
    c.highest_rise_m = c.highest_rise_m.max(0.0);
    Ok(c)
}
