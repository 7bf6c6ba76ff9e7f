//! A parametric Brabender DDSR20-like twin-screw loss-in-weight feeder (the seed study's
//! equipment): a bottom section over a trough, a straight extension, twin co-rotating screws of
//! constant pitch in a figure-eight trough and barrel, a six-blade vertical agitator and the
//! outlet at the barrel end, with the named regions the studies use. No CAD of the machine is
//! public; every size is a named dimension ([`dimensions`]) whose default says where it comes
//! from.
//!
//! # Coordinates
//!
//! Metres, right-handed, gravity along −z (`up = [0, 0, 1]`):
//!
//! - **x** along the screw axes, from the back wall of the hopper (x = 0) towards the outlet;
//!   the hopper spans 0 ≤ x ≤ `hopper_length_mm`, the barrel continues to the outlet plane
//!   x = hopper length + `barrel_length_mm`. `front` is the outlet half of the hopper (larger
//!   x), `back` the other half.
//! - **z** up; the screw axes lie at z = 0.
//! - **y** across. Left and right are as seen by an observer standing at the outlet and looking
//!   back along −x at the feeder's front (the seed's Fig. 7 front view): left is −y, right is
//!   +y. Screw 0 is the left screw (y = −a/2), screw 1 the right one (y = +a/2).
//!
//! Rotation senses, as the seed gives them: both screws turn the same way (co-rotating),
//! right-handed about +x (counter-clockwise seen from the outlet), with left-handed flights so
//! that they convey towards +x; the agitator turns counter-clockwise seen from above, i.e.
//! right-handed about +z. [`feedtwin_geometry::Part::omega`] applies these senses.
//!
//! # Parts
//!
//! `hopper` (sloped walls, extension, back and front walls), `lid` (the closed top), `trough` (the lower figure-eight
//! under the hopper with its vertical side walls), `barrel` (the closed figure-eight tube to
//! the outlet), `screw_0`, `screw_1`, `agitator`, and with [`Options::simplified`] the
//! `dividing_wall` (role [`Role::DividingWall`]: the seed gives it particle–particle
//! interaction parameters). All are triangle meshes ([`parts`]).

pub mod layout;
pub mod parts;

use feedtwin_core::sink::SinkRegion;
use feedtwin_core::walls::Shape;
use feedtwin_core::{Aabb, Sink, Vec3};
use feedtwin_geometry::clearance::{self, Clearance};
use feedtwin_geometry::mesh::MeshBuilder;
use feedtwin_geometry::{Assembly, Dimensions, GeometryError, Part, Region, Role, dim, region};
pub use layout::Layout;
use std::f64::consts::{PI, TAU};

/// Geometry name.
pub const NAME: &str = "brabender";

/// How to build the feeder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The seed's simplified domain: a dividing wall keeps the active part |y| ≤
    /// `dividing_halfwidth_mm` of the hopper.
    pub simplified: bool,
    /// Smallest clearance allowed between moving parts and anything else (m); a set of
    /// dimensions below it is refused, naming the pair.
    pub min_clearance_m: f64,
    /// Screws as exact helical surfaces ([`feedtwin_core::walls::HelicalScrew`]) instead of
    /// triangle meshes: the same core, flight and pitch, no facets, and two wall entries per
    /// nearby particle instead of several triangles.
    pub analytic_screws: bool,
}

impl Default for Options {
    /// The full domain; clearances of at least half the seed's 1 mm particle diameter.
    fn default() -> Self {
        Self {
            simplified: false,
            min_clearance_m: 0.5e-3,
            analytic_screws: false,
        }
    }
}

/// The feeder's dimensions with their defaults.
pub fn dimensions() -> Dimensions {
    Dimensions::new(
        NAME,
        vec![
            dim(
                "screw_diameter_mm",
                20.0,
                "mm",
                8.0,
                60.0,
                "outer diameter D of both screws; DDSR20 (the 20 is the screw size)",
            ),
            dim(
                "screw_core_diameter_mm",
                10.0,
                "mm",
                3.0,
                50.0,
                "core diameter d_c; about half of D as on DDSR20 concave screws (estimate)",
            ),
            dim(
                "screw_pitch_mm",
                20.0,
                "mm",
                5.0,
                80.0,
                "constant flight pitch p; seed: constant pitch of 20 mm",
            ),
            dim(
                "flight_thickness_mm",
                2.0,
                "mm",
                0.5,
                20.0,
                "axial flight thickness t; about 2 mm (estimate)",
            ),
            dim(
                "screw_centre_distance_mm",
                16.0,
                "mm",
                5.0,
                100.0,
                "distance a between the screw axes; (D + d_c)/2 + 1 mm so that the flights \
                 intermesh with 1 mm clearance to the other core",
            ),
            dim(
                "barrel_clearance_mm",
                1.0,
                "mm",
                0.1,
                10.0,
                "radial gap between flight tips and the trough/barrel (estimate)",
            ),
            dim(
                "screw_end_gap_mm",
                1.0,
                "mm",
                0.1,
                20.0,
                "gap between the screw ends and the hopper's back wall",
            ),
            dim(
                "hopper_length_mm",
                160.0,
                "mm",
                40.0,
                1000.0,
                "hopper length along the screws; with the widths and heights below it gives \
                 the seed's 2.5 L bottom section",
            ),
            dim(
                "trough_wall_height_mm",
                20.0,
                "mm",
                0.0,
                300.0,
                "height of the vertical trough side walls above the screw axes",
            ),
            dim(
                "bottom_height_mm",
                122.0,
                "mm",
                10.0,
                1000.0,
                "height of the sloped walls of the bottom section; chosen for the seed's 2.5 L",
            ),
            dim(
                "hopper_top_width_mm",
                200.0,
                "mm",
                20.0,
                1000.0,
                "hopper width across the screws at the top of the bottom section and in the \
                 extension",
            ),
            dim(
                "extension_height_mm",
                156.0,
                "mm",
                0.0,
                2000.0,
                "height of the straight extension (0 drops it); 156 mm gives the seed's 5 L",
            ),
            dim(
                "barrel_length_mm",
                100.0,
                "mm",
                5.0,
                1000.0,
                "barrel length from the hopper's front wall to the outlet (estimate)",
            ),
            dim(
                "agitator_blades",
                6.0,
                "-",
                1.0,
                12.0,
                "number of agitator blades; seed: six",
            ),
            dim(
                "agitator_screw_gap_mm",
                3.0,
                "mm",
                0.2,
                100.0,
                "gap between the blades' lower edge and the screw tips (blades end just above \
                 the screws)",
            ),
            dim(
                "agitator_wall_gap_mm",
                2.0,
                "mm",
                0.2,
                100.0,
                "horizontal gap between the blades' outer edge and the hopper walls",
            ),
            dim(
                "agitator_top_mm",
                80.0,
                "mm",
                5.0,
                2000.0,
                "height of the blades' upper edge above the screw axes",
            ),
            dim(
                "agitator_shaft_diameter_mm",
                12.0,
                "mm",
                2.0,
                100.0,
                "agitator shaft diameter",
            ),
            dim(
                "agitator_blade_thickness_mm",
                3.0,
                "mm",
                0.5,
                20.0,
                "agitator blade thickness",
            ),
            dim(
                "screw_segments",
                64.0,
                "-",
                16.0,
                256.0,
                "mesh segments per screw turn and around the trough (rounded to a multiple of \
                 4); 64 keeps facets within 0.012 mm of a 20 mm circle. A study that does not \
                 set it takes the coarsest mesh whose facets stay within 2 % of a particle \
                 diameter of the circle: 32 for 3 mm particles, 52 for 1 mm",
            ),
            dim(
                "dividing_halfwidth_mm",
                70.0,
                "mm",
                5.0,
                500.0,
                "simplified domain: the dividing walls at y = ±this keep the part swept by the \
                 agitator",
            ),
            dim(
                "outlet_length_mm",
                30.0,
                "mm",
                5.0,
                500.0,
                "length of the outlet box beyond the barrel end, where particles are removed",
            ),
            dim(
                "corner_box_mm",
                20.0,
                "mm",
                2.0,
                200.0,
                "size of the left and right bottom corner boxes (seed Fig. 7)",
            ),
        ],
    )
}

/// Largest distance of a facet from the true screw circle, as a share of the particle
/// diameter, that [`segments_for`] allows.
pub const FACET_SAG_SHARE: f64 = 0.02;

/// The fewest segments per turn (a multiple of 4, within the key's 16-256) for which the
/// facets of a circle of `diameter_m` stay within [`FACET_SAG_SHARE`] of `particle_diameter_m`
/// of it: the sag of a chord over 2π/n is R (1 − cos(π/n)).
///
/// A mesh much finer than the particles does not make contacts more accurate once the facets
/// lie well inside the contact overlap scale, but every particle near a wall then tests many
/// more triangles: 3 mm particles on the 20 mm screws need 32 segments, not 64, for half the
/// triangles.
pub fn segments_for(diameter_m: f64, particle_diameter_m: f64) -> f64 {
    let r = 0.5 * diameter_m;
    let sag = (FACET_SAG_SHARE * particle_diameter_m).min(r);
    let n = std::f64::consts::PI / (1.0 - sag / r).acos();
    ((n / 4.0).ceil() * 4.0).clamp(16.0, 256.0)
}

/// Builds the feeder.
pub fn build(dims: &Dimensions, opts: &Options) -> Result<Assembly, GeometryError> {
    let l = Layout::new(dims)?;
    let half = if opts.simplified { l.yd } else { 0.5 * l.w };
    let mut parts = vec![
        parts::hopper(&l).into_part("hopper", Role::Wall)?,
        parts::trough(&l).into_part("trough", Role::Wall)?,
        parts::barrel(&l).into_part("barrel", Role::Wall)?,
    ];
    for i in 0..2 {
        let name = format!("screw_{i}");
        let shape = if opts.analytic_screws {
            Shape::Screw(std::sync::Arc::new(parts::analytic_screw(&l, i)?))
        } else {
            Shape::Mesh(parts::screw(&l, i).into_wall(&name)?)
        };
        parts.push(Part {
            shape,
            name,
            role: Role::Screw {
                index: i as u8,
                sense: 1,
            },
            origin: [0.0, l.screw_y(i), 0.0],
            axis: [1.0, 0.0, 0.0],
        });
    }
    parts.push(Part {
        name: "agitator".into(),
        shape: Shape::Mesh(parts::agitator(&l).into_wall("agitator")?),
        role: Role::Agitator { sense: 1 },
        origin: [l.xa, 0.0, 0.0],
        axis: [0.0, 0.0, 1.0],
    });
    // The hopper's lid (a loss-in-weight hopper is closed, refilled through a valve): it keeps
    // a particle flung up by the agitator inside the domain.
    let mut lid = MeshBuilder::new();
    let (hw, zt) = (0.5 * l.w, l.z_top);
    let c = [
        lid.vertex([0.0, -hw, zt]),
        lid.vertex([l.lh, -hw, zt]),
        lid.vertex([l.lh, hw, zt]),
        lid.vertex([0.0, hw, zt]),
    ];
    lid.quad(c[0], c[1], c[2], c[3]);
    parts.push(lid.into_part("lid", Role::Wall)?);
    if opts.simplified {
        parts.push(parts::dividing_wall(&l).into_part("dividing_wall", Role::DividingWall)?);
    }
    let assembly = Assembly {
        name: NAME.into(),
        dims: dims.clone(),
        domain: domain(&l),
        regions: regions(&l, half),
        sinks: vec![Sink {
            name: region::OUTLET.into(),
            region: SinkRegion::Box(outlet(&l)),
        }],
        full_volume_m3: volumes(&l, half).hopper(),
        up: [0.0, 0.0, 1.0],
        parts,
    };
    for c in clearances(&assembly) {
        if c.gap_m < opts.min_clearance_m {
            return Err(GeometryError::Collision {
                a: c.a,
                b: c.b,
                gap_mm: c.gap_m * 1e3,
                required_mm: opts.min_clearance_m * 1e3,
            });
        }
    }
    Ok(assembly)
}

fn outlet(l: &Layout) -> Aabb {
    Aabb::new(
        [l.xe, -l.trough_half_width() - 0.02, -l.rt - 0.06],
        [
            l.xe + l.outlet_len,
            l.trough_half_width() + 0.02,
            l.rt + 0.01,
        ],
    )
}

fn domain(l: &Layout) -> Aabb {
    let o = outlet(l);
    Aabb::new(
        [-0.01, -0.5 * l.w - 0.01, o.min[2] - 0.01],
        [o.max[0] + 0.01, 0.5 * l.w + 0.01, l.z_top + 0.03],
    )
}

fn regions(l: &Layout, half: f64) -> Vec<Region> {
    let r = |name: &str, min: Vec3, max: Vec3| Region {
        name: name.into(),
        aabb: Aabb::new(min, max),
    };
    let (h0, c) = (l.trough_half_width(), l.corner);
    // The factory sits above the agitator, inside the walls at its lowest level.
    let z_lo = (l.za_top + 0.015).min(l.z_top - 0.01);
    let fy = l.half_width(z_lo).min(half) - 0.005;
    vec![
        r(
            region::FACTORY,
            [0.005, -fy, z_lo],
            [l.lh - 0.005, fy, l.z_top - 0.005],
        ),
        r(region::OUTLET, outlet(l).min, outlet(l).max),
        r(
            region::LEFT_CORNER,
            [0.0, -h0 - c, l.zs],
            [l.lh, -h0, l.zs + c],
        ),
        r(
            region::RIGHT_CORNER,
            [0.0, h0, l.zs],
            [l.lh, h0 + c, l.zs + c],
        ),
        r(
            region::FRONT,
            [0.5 * l.lh, -half, -l.rt],
            [l.lh, half, l.z_top],
        ),
        r(
            region::BACK,
            [0.0, -half, -l.rt],
            [0.5 * l.lh, half, l.z_top],
        ),
        r(region::HOPPER, [0.0, -half, -l.rt], [l.lh, half, l.z_top]),
    ]
}

/// Volumes from the closed cavity meshes (m³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Volumes {
    /// Bottom section: the trough under the hopper up to the top of the sloped walls.
    pub bottom_m3: f64,
    /// Straight extension.
    pub extension_m3: f64,
    /// Barrel (the figure-eight tube, screws included).
    pub barrel_m3: f64,
}

impl Volumes {
    /// The hopper: bottom section and extension (the fill-level reference).
    pub fn hopper(&self) -> f64 {
        self.bottom_m3 + self.extension_m3
    }
}

/// Volumes of the cavities limited to |y| ≤ `half`, by signed tetrahedra of the closed meshes.
pub fn volumes(l: &Layout, half: f64) -> Volumes {
    let barrel = feedtwin_geometry::mesh::prism(&parts::barrel_ring(l), |p, s| {
        [l.lh + s * (l.xe - l.lh), p[0], p[1]]
    });
    Volumes {
        bottom_m3: parts::bottom_cavity(l, half).signed_volume(),
        extension_m3: parts::extension_cavity(l, half).signed_volume(),
        barrel_m3: barrel.signed_volume(),
    }
}

/// Per-revolution volumes of one screw (m³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScrewVolumes {
    /// Swept annulus per revolution, (π/4)(D² − d_c²) p.
    pub swept_m3: f64,
    /// Flight volume per pitch, from the flight mesh.
    pub flight_m3: f64,
    /// Free volume per revolution from the meshes: the cylinder of the tips over one pitch
    /// minus core and flight over one pitch.
    pub free_m3: f64,
}

/// Screw volumes per revolution from the mesh of screw 0: the core and flight volumes per
/// pitch come from the mesh's closed components (core cylinder, helical flight).
pub fn screw_volumes(l: &Layout) -> ScrewVolumes {
    let core = parts::outward(feedtwin_geometry::mesh::cylinder(
        [l.xs, 0.0, 0.0],
        [l.xe, 0.0, 0.0],
        l.rc,
        l.segments,
    ));
    let whole = parts::screw(l, 0);
    let core_v = core.signed_volume();
    let flight_v = whole.signed_volume() - core_v;
    let turns = (l.xe - l.xs - l.flight) / l.pitch;
    let core_per_pitch = core_v / (l.xe - l.xs) * l.pitch;
    let flight_per_pitch = flight_v / turns;
    ScrewVolumes {
        swept_m3: PI / 4.0 * (4.0 * l.r * l.r - 4.0 * l.rc * l.rc) * l.pitch,
        flight_m3: flight_per_pitch,
        free_m3: PI * l.r * l.r * l.pitch - core_per_pitch - flight_per_pitch,
    }
}

/// Smallest clearances between every moving part and everything else, screws at angle zero
/// (two co-rotating screws of equal pitch keep their relative position as they turn, and a
/// helix turning in a cylinder keeps its gap), the agitator over one blade period.
pub fn clearances(a: &Assembly) -> Vec<Clearance> {
    const RANGE: f64 = 0.006;
    let blades = a
        .dims
        .try_get("agitator_blades")
        .unwrap_or(1.0)
        .round()
        .max(1.0);
    let angles: Vec<f64> = (0..24).map(|k| TAU / blades * k as f64 / 24.0).collect();
    // Gaps are measured between meshes: analytic screws are measured as their meshes (the
    // same surfaces, within the facets' sag).
    let layout = Layout::new(&a.dims).ok();
    let parts: Vec<Part> = a
        .parts
        .iter()
        .map(|p| match (&p.shape, p.role, &layout) {
            (Shape::Screw(_), Role::Screw { index, .. }, Some(l)) => {
                match parts::screw(l, index as usize).into_wall(&p.name) {
                    Ok(m) => Part {
                        shape: Shape::Mesh(m),
                        ..p.clone()
                    },
                    Err(_) => p.clone(),
                }
            }
            _ => p.clone(),
        })
        .collect();
    let mut out = Vec::new();
    for (i, pa) in parts.iter().enumerate() {
        let moving_a = !matches!(pa.role, Role::Wall | Role::DividingWall | Role::Gate);
        for pb in &parts[i + 1..] {
            let moving_b = !matches!(pb.role, Role::Wall | Role::DividingWall | Role::Gate);
            if !moving_a && !moving_b {
                continue;
            }
            let sweep = matches!(pa.role, Role::Agitator { .. })
                || matches!(pb.role, Role::Agitator { .. });
            let list: &[f64] = if sweep { &angles } else { &[0.0] };
            let gap = list
                .iter()
                .map(|&t| {
                    let (ta, tb) = (
                        if matches!(pa.role, Role::Agitator { .. }) {
                            t
                        } else {
                            0.0
                        },
                        if matches!(pb.role, Role::Agitator { .. }) {
                            t
                        } else {
                            0.0
                        },
                    );
                    clearance::gap(pa, ta, pb, tb, RANGE)
                })
                .fold(f64::INFINITY, f64::min);
            out.push(Clearance {
                a: pa.name.clone(),
                b: pb.name.clone(),
                gap_m: gap,
            });
        }
    }
    out
}

/// True when a particle centre `p` lies inside the feeder's walls: in the hopper cavity
/// (|y| ≤ `half`), in the barrel, or in the outlet box.
pub fn inside_walls(l: &Layout, half: f64, p: Vec3) -> bool {
    let q = [p[1], p[2]];
    let in_hopper = p[0] >= 0.0
        && p[0] <= l.lh
        && p[1].abs() <= half
        && (parts::in_polygon(&parts::bottom_ring(l, half), q)
            || (p[2] >= l.z_bottom && p[2] <= l.z_top));
    let in_barrel = p[0] >= l.lh && p[0] <= l.xe && parts::in_polygon(&parts::barrel_ring(l), q);
    in_hopper || in_barrel || outlet(l).contains(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_meshes_are_closed_and_oriented() {
        let l = Layout::new(&dimensions()).unwrap();
        for (name, m) in [
            ("bottom", parts::bottom_cavity(&l, 0.5 * l.w)),
            ("extension", parts::extension_cavity(&l, 0.5 * l.w)),
            ("screw", parts::screw(&l, 0)),
            ("agitator", parts::agitator(&l)),
        ] {
            assert_eq!(m.open_edges(), 0, "{name} is not closed");
            assert!(m.signed_volume() > 0.0, "{name} is inside out");
        }
    }
}
