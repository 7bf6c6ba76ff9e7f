//! The vessel of a discharge as the bed builder and the measurements see it (its inside, its
//! orifice, its central volume), and a loose bed generated in it from a seed: a jittered
//! cubic lattice or a random sequential addition, filled from the floor up with as many
//! spheres as fill the vessel to a given height at random loose packing.

use feedtwin_core::Vec3;
use feedtwin_core::rng::SplitMix64;
use feedtwin_geometry::Dimensions;
use feedtwin_hoppers::bed::BedSphere;
use std::collections::HashMap;
use std::f64::consts::PI;

/// Solid fraction of a settled bed of equal spheres used to turn a fill height into a
/// sphere count (random loose packing is 0.55-0.60; Onoda & Liniger 1990, Phys. Rev. Lett.
/// 64, 2727).
pub const FILL_SOLID_FRACTION: f64 = 0.58;

/// A vessel standing on z = 0 with its orifice centred at x = y = 0 (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Vessel {
    /// A body of revolution: radius `r`, orifice radius `r0`, height `h`; a cone of
    /// `tan_half_angle` from the vertical up to `zc` (0 for a flat floor).
    Round {
        /// Inner radius.
        r: f64,
        /// Orifice radius.
        r0: f64,
        /// Total height.
        h: f64,
        /// Tangent of the cone's half-angle (0 without a cone).
        tan_half_angle: f64,
        /// Height of the cone's top (0 without a cone).
        zc: f64,
    },
    /// A flat-bottomed box of half-length `l` (x), half-width `w` (y), height `h`, with a slot
    /// of half-length `sl` and half-width `sw`.
    Slot {
        /// Half inner length.
        l: f64,
        /// Half inner width.
        w: f64,
        /// Height.
        h: f64,
        /// Half slot length.
        sl: f64,
        /// Half slot width.
        sw: f64,
    },
}

impl Vessel {
    /// The vessel of machine `name` (`cylindrical-bin`, `conical-hopper`, `slot-bin`).
    pub fn of(name: &str, d: &Dimensions) -> Option<Vessel> {
        let mm = |k: &str| 1e-3 * d.get(k);
        Some(match name {
            "cylindrical-bin" => Vessel::Round {
                r: 0.5 * mm("bin_diameter_mm"),
                r0: 0.5 * mm("orifice_diameter_mm"),
                h: mm("bin_height_mm"),
                tan_half_angle: 0.0,
                zc: 0.0,
            },
            "conical-hopper" => {
                let (r, r0) = (0.5 * mm("bin_diameter_mm"), 0.5 * mm("orifice_diameter_mm"));
                let t = d.get("half_angle_deg").to_radians().tan();
                let zc = (r - r0) / t;
                Vessel::Round {
                    r,
                    r0,
                    h: zc + mm("cylinder_height_mm"),
                    tan_half_angle: t,
                    zc,
                }
            }
            "slot-bin" => Vessel::Slot {
                l: 0.5 * mm("bin_length_mm"),
                w: 0.5 * mm("bin_width_mm"),
                h: mm("bin_height_mm"),
                sl: 0.5 * mm("slot_length_mm"),
                sw: 0.5 * mm("slot_width_mm"),
            },
            _ => return None,
        })
    }

    /// Height of the top (m).
    pub fn height(&self) -> f64 {
        match *self {
            Vessel::Round { h, .. } | Vessel::Slot { h, .. } => h,
        }
    }

    /// Wall radius at height `z` of a round vessel.
    fn wall_radius(r: f64, r0: f64, t: f64, zc: f64, z: f64) -> f64 {
        if t > 0.0 && z < zc { r0 + z * t } else { r }
    }

    /// True when a sphere centred at `p` keeps `c` from every wall, the floor and the top.
    pub fn inside(&self, p: Vec3, c: f64) -> bool {
        if p[2] < c || p[2] > self.height() - c {
            return false;
        }
        match *self {
            Vessel::Round {
                r,
                r0,
                tan_half_angle: t,
                zc,
                ..
            } => {
                let rho = p[0].hypot(p[1]);
                // Horizontal clearance c / cos(a) keeps c normal to a slanted wall.
                let slant = c * (1.0 + t * t).sqrt();
                let rw = Self::wall_radius(r, r0, t, zc, p[2]);
                rho <= r - c && (p[2] >= zc || t == 0.0 || rho <= rw - slant)
            }
            Vessel::Slot { l, w, .. } => p[0].abs() <= l - c && p[1].abs() <= w - c,
        }
    }

    /// True when a sphere of radius `radius` at `p` is over the orifice, farther than its
    /// radius from the orifice's edge (so the floor cannot hold it), at a height between
    /// −radius and two orifice sizes: such a sphere at rest is held by others (an arch).
    pub fn over_orifice(&self, p: Vec3, radius: f64) -> bool {
        let size = self.orifice_size();
        if p[2] < -radius || p[2] > 2.0 * size {
            return false;
        }
        match *self {
            Vessel::Round { r0, .. } => p[0].hypot(p[1]) < r0 - radius,
            Vessel::Slot { sl, sw, .. } => p[0].abs() < sl - radius && p[1].abs() < sw - radius,
        }
    }

    /// True when the centre `p` lies over the opening in plan (inside the orifice's circle or
    /// the slot's rectangle), whatever its height.
    pub fn over_opening(&self, p: Vec3) -> bool {
        match *self {
            Vessel::Round { r0, .. } => p[0].hypot(p[1]) < r0,
            Vessel::Slot { sl, sw, .. } => p[0].abs() < sl && p[1].abs() < sw,
        }
    }

    /// The opening's area in plan (m²).
    pub fn opening_area(&self) -> f64 {
        match *self {
            Vessel::Round { r0, .. } => PI * r0 * r0,
            Vessel::Slot { sl, sw, .. } => 4.0 * sl * sw,
        }
    }

    /// The orifice diameter (round) or slot width (m).
    pub fn orifice_size(&self) -> f64 {
        match *self {
            Vessel::Round { r0, .. } => 2.0 * r0,
            Vessel::Slot { sw, .. } => 2.0 * sw,
        }
    }

    /// The cavity's volume below height `z` (m³).
    pub fn volume_below(&self, z: f64) -> f64 {
        let z = z.clamp(0.0, self.height());
        match *self {
            Vessel::Round {
                r,
                r0,
                tan_half_angle: t,
                zc,
                ..
            } => {
                let frustum = |h: f64| {
                    let rw = r0 + h * t;
                    PI * h * (r0 * r0 + r0 * rw + rw * rw) / 3.0
                };
                if t > 0.0 && z < zc {
                    frustum(z)
                } else if t > 0.0 {
                    frustum(zc) + PI * r * r * (z - zc)
                } else {
                    PI * r * r * z
                }
            }
            Vessel::Slot { l, w, .. } => 4.0 * l * w * z,
        }
    }

    /// The central volume the bulk density is measured in: horizontally the middle half of the
    /// vessel (radius r/2, or half the length and width of a box), vertically from two
    /// particle diameters `d` above the floor or cone to three below the highest centre in
    /// it. Returns (whether `p` is inside it horizontally, its horizontal area, its floor).
    pub fn central(&self, d: f64) -> (Box<dyn Fn(Vec3) -> bool>, f64, f64) {
        match *self {
            Vessel::Round {
                r,
                r0,
                tan_half_angle: t,
                zc,
                ..
            } => {
                let rm = 0.5 * r;
                let floor = if t > 0.0 {
                    ((rm - r0) / t).clamp(0.0, zc)
                } else {
                    0.0
                };
                (
                    Box::new(move |p: Vec3| p[0].hypot(p[1]) < rm),
                    PI * rm * rm,
                    floor + 2.0 * d,
                )
            }
            Vessel::Slot { l, w, .. } => (
                Box::new(move |p: Vec3| p[0].abs() < 0.5 * l && p[1].abs() < 0.5 * w),
                l * w,
                2.0 * d,
            ),
        }
    }

    /// Half-extents in x and y.
    pub(crate) fn half_extent(&self) -> (f64, f64) {
        match *self {
            Vessel::Round { r, .. } => (r, r),
            Vessel::Slot { l, w, .. } => (l, w),
        }
    }
}

/// How a generated bed's spheres are placed before settling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// A cubic lattice of spacing 2.2 radii, each centre moved by up to ±0.1 radius per
    /// coordinate (so no two spheres touch), filled layer by layer from the floor; the spheres
    /// of the last, partial layer are chosen at random.
    Lattice,
    /// Random sequential addition: uniform candidates in the vessel below 2.4 fill heights,
    /// each kept when it touches no earlier sphere.
    Random,
}

/// The number of spheres of radius `radius` that fill `vessel` to `fill_h` (m) at
/// [`FILL_SOLID_FRACTION`].
pub fn fill_count(vessel: &Vessel, fill_h: f64, radius: f64) -> usize {
    let v = 4.0 / 3.0 * PI * radius.powi(3);
    (FILL_SOLID_FRACTION * vessel.volume_below(fill_h) / v).round() as usize
}

/// A loose bed of `n` spheres of `radius` in `vessel`, placed by `placement` from `seed`.
pub fn generate(
    vessel: &Vessel,
    placement: Placement,
    n: usize,
    radius: f64,
    seed: u64,
) -> crate::Result<Vec<BedSphere>> {
    let mut rng = SplitMix64::new(seed);
    let c = 1.05 * radius;
    let (hx, hy) = vessel.half_extent();
    let mut out = Vec::with_capacity(n);
    match placement {
        Placement::Lattice => {
            let step = 2.2 * radius;
            let (nx, ny) = ((hx / step) as i64 + 1, (hy / step) as i64 + 1);
            let mut z = c + 0.1 * radius;
            while out.len() < n {
                if z > vessel.height() - c {
                    return Err(crate::Error::Conditions(format!(
                        "the loose lattice of {n} spheres does not fit in the vessel ({} placed \
                         below its top at {:.1} mm); raise its height or lower fill_height_mm",
                        out.len(),
                        vessel.height() * 1e3
                    )));
                }
                let mut layer = Vec::new();
                for i in -nx..=nx {
                    for j in -ny..=ny {
                        let mut jit = || rng.range(-0.1, 0.1) * radius;
                        let p = [i as f64 * step + jit(), j as f64 * step + jit(), z + jit()];
                        if vessel.inside(p, c) {
                            layer.push(p);
                        }
                    }
                }
                let want = n - out.len();
                if layer.len() > want {
                    // Fisher–Yates: the partial top layer's spheres at random.
                    for k in (1..layer.len()).rev() {
                        let j = (rng.next_u64() % (k as u64 + 1)) as usize;
                        layer.swap(k, j);
                    }
                    layer.truncate(want);
                }
                out.extend(
                    layer
                        .into_iter()
                        .map(|position| BedSphere { position, radius }),
                );
                z += step;
            }
        }
        Placement::Random => {
            let top = vessel.height() - c;
            let fill_h = (1..=1000)
                .map(|k| top * k as f64 / 1000.0)
                .find(|&h| fill_count(vessel, h, radius) >= n)
                .unwrap_or(top);
            let z_max = (2.4 * fill_h).min(top);
            let cell = 2.0 * radius;
            let key = |p: Vec3| {
                (
                    (p[0] / cell).floor() as i64,
                    (p[1] / cell).floor() as i64,
                    (p[2] / cell).floor() as i64,
                )
            };
            let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
            let mut tries = 0usize;
            while out.len() < n {
                tries += 1;
                if tries > 500 * n.max(1) {
                    return Err(crate::Error::Conditions(format!(
                        "random placement found room for {} of {n} spheres below {:.1} mm; \
                         raise the vessel's height or use placement = \"lattice\"",
                        out.len(),
                        z_max * 1e3
                    )));
                }
                let p = [rng.range(-hx, hx), rng.range(-hy, hy), rng.range(c, z_max)];
                if !vessel.inside(p, c) {
                    continue;
                }
                let (i, j, k) = key(p);
                let clear = (-1..=1).all(|a| {
                    (-1..=1).all(|b| {
                        (-1..=1).all(|e| {
                            grid.get(&(i + a, j + b, k + e)).is_none_or(|v| {
                                v.iter().all(|&q| {
                                    let o: &BedSphere = &out[q];
                                    let dx = [
                                        o.position[0] - p[0],
                                        o.position[1] - p[1],
                                        o.position[2] - p[2],
                                    ];
                                    (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt()
                                        > 2.05 * radius
                                })
                            })
                        })
                    })
                });
                if clear {
                    grid.entry((i, j, k)).or_default().push(out.len());
                    out.push(BedSphere {
                        position: p,
                        radius,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// A bed as CSV text in the format `feedtwin_hoppers::bed` reads (header, then x,y,z,radius in
/// metres with every digit, so it reads back exactly).
pub fn to_csv(bed: &[BedSphere]) -> String {
    let mut s = String::from("x,y,z,radius\n");
    for b in bed {
        s.push_str(&format!(
            "{},{},{},{}\n",
            b.position[0], b.position[1], b.position[2], b.radius
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bin() -> Vessel {
        let d = feedtwin_hoppers::dimensions("cylindrical-bin").unwrap();
        Vessel::of("cylindrical-bin", &d).unwrap()
    }

    #[test]
    fn generated_beds_fill_the_vessel_without_overlap_and_follow_the_seed() {
        let v = bin();
        let r = 1.5e-3;
        let n = fill_count(&v, 0.03, r);
        // 0.58 × π (50 mm)² × 30 mm over the sphere volume.
        let expect = 0.58 * PI * 0.05f64.powi(2) * 0.03 / (4.0 / 3.0 * PI * r.powi(3));
        assert_eq!(n, expect.round() as usize);
        for placement in [Placement::Lattice, Placement::Random] {
            let a = generate(&v, placement, n, r, 7).unwrap();
            assert_eq!(a.len(), n);
            assert!(a.iter().all(|s| v.inside(s.position, r)), "{placement:?}");
            let mut closest = f64::INFINITY;
            for i in 0..a.len().min(800) {
                for j in 0..a.len() {
                    if i != j {
                        let p = a[i].position;
                        let q = a[j].position;
                        let d =
                            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                                .sqrt();
                        closest = closest.min(d);
                    }
                }
            }
            assert!(closest >= 2.0 * r - 1e-12, "{placement:?}: {closest}");
            assert_eq!(a, generate(&v, placement, n, r, 7).unwrap());
            assert_ne!(a, generate(&v, placement, n, r, 8).unwrap());
        }
        let e = generate(&v, Placement::Lattice, 100 * n, r, 1).unwrap_err();
        assert!(e.to_string().contains("does not fit"), "{e}");
    }

    #[test]
    fn the_cone_volume_is_the_frustum_and_a_csv_bed_reads_back() {
        let mut d = feedtwin_hoppers::dimensions("conical-hopper").unwrap();
        d.set("half_angle_deg", 45.0).unwrap();
        let v = Vessel::of("conical-hopper", &d).unwrap();
        // r0 = 10 mm, r = 50 mm, 45°: the cone ends at 40 mm; frustum π h (R² + R r + r²)/3.
        let cone = PI * 0.04 * (0.05f64.powi(2) + 0.05 * 0.01 + 0.01f64.powi(2)) / 3.0;
        assert!((v.volume_below(0.04) / cone - 1.0).abs() < 1e-12);
        assert!((v.volume_below(0.05) - cone - PI * 0.05f64.powi(2) * 0.01).abs() < 1e-12);
        let bed = generate(&v, Placement::Lattice, 50, 1e-3, 3).unwrap();
        let back = feedtwin_hoppers::bed::parse("b.csv", &to_csv(&bed)).unwrap();
        assert_eq!(back, bed);
    }
}
