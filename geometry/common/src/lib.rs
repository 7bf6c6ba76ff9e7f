//! The vocabulary every geometry builder speaks: an [`Assembly`] of wall parts (static or driven
//! bodies) with named [`Region`]s, and a [`Dimensions`] set of named, documented, range-checked
//! values from which a builder makes the assembly. Simulations (`feedtwin-studies`) consume
//! assemblies without knowing which builder made them.

pub mod clearance;
pub mod mesh;

use feedtwin_core::walls::{Shape, TriMeshWall};
use feedtwin_core::{Aabb, Body, BodyHandle, Motion, Simulation, Sink, Vec3};
use std::sync::Arc;

/// An error building a geometry.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    /// A dimension key is not known to the builder.
    #[error("unknown dimension `{key}` for geometry `{geometry}`{}", suggestion(.nearest))]
    UnknownKey {
        /// Geometry name.
        geometry: String,
        /// The key given.
        key: String,
        /// The nearest known key, if any is close.
        nearest: Option<String>,
    },
    /// A dimension is outside its allowed range.
    #[error(
        "dimension `{key}` = {value} {unit} is out of range for geometry `{geometry}` (allowed: {min} to {max} {unit})"
    )]
    OutOfRange {
        /// Geometry name.
        geometry: String,
        /// Key.
        key: String,
        /// Value given.
        value: f64,
        /// Unit.
        unit: String,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// Two parts overlap or come closer than allowed.
    #[error(
        "parts `{a}` and `{b}` are {gap_mm:.3} mm apart, below the required {required_mm:.3} mm"
    )]
    Collision {
        /// First part.
        a: String,
        /// Second part.
        b: String,
        /// Smallest gap found (mm; negative when they intersect).
        gap_mm: f64,
        /// Required clearance (mm).
        required_mm: f64,
    },
    /// Dimensions that are each in range but inconsistent together.
    #[error("inconsistent dimensions for geometry `{geometry}`: {message}")]
    Inconsistent {
        /// Geometry name.
        geometry: String,
        /// What is wrong, naming the keys.
        message: String,
    },
    /// A particle file has a bad line.
    #[error("{path}:{line}:{column}: {message}")]
    Csv {
        /// File path.
        path: String,
        /// Line number (1-based).
        line: usize,
        /// Column number (1-based).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// File path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

fn suggestion(nearest: &Option<String>) -> String {
    match nearest {
        Some(n) => format!("; did you mean `{n}`?"),
        None => String::new(),
    }
}

/// One named dimension of a geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Dimension {
    /// Key as written in study files, with its unit in the name where not SI (`pitch_mm`).
    pub key: &'static str,
    /// Current value, in `unit`.
    pub value: f64,
    /// Unit as shown to users.
    pub unit: &'static str,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// One line saying what the dimension is and where the default comes from.
    pub doc: &'static str,
}

/// A dimension declaration (for builders' default lists).
pub fn dim(
    key: &'static str,
    value: f64,
    unit: &'static str,
    min: f64,
    max: f64,
    doc: &'static str,
) -> Dimension {
    Dimension {
        key,
        value,
        unit,
        min,
        max,
        doc,
    }
}

/// A builder's named dimensions: defaults, overridable one by one with range checks.
#[derive(Debug, Clone, PartialEq)]
pub struct Dimensions {
    /// Geometry name, for messages.
    pub geometry: String,
    items: Vec<Dimension>,
}

impl Dimensions {
    /// A set for `geometry` with the given defaults.
    pub fn new(geometry: &str, items: Vec<Dimension>) -> Self {
        Self {
            geometry: geometry.to_string(),
            items,
        }
    }

    /// All dimensions in declaration order.
    pub fn iter(&self) -> impl Iterator<Item = &Dimension> {
        self.items.iter()
    }

    /// The value of `key`.
    ///
    /// # Panics
    /// When the builder asks for a key it did not declare (a programming error).
    pub fn get(&self, key: &str) -> f64 {
        match self.items.iter().find(|d| d.key == key) {
            Some(d) => d.value,
            None => panic!("geometry `{}` has no dimension `{key}`", self.geometry),
        }
    }

    /// The value of `key`, if declared.
    pub fn try_get(&self, key: &str) -> Option<f64> {
        self.items.iter().find(|d| d.key == key).map(|d| d.value)
    }

    /// Sets `key` to `value`, checking the key and the range.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), GeometryError> {
        let geometry = self.geometry.clone();
        let Some(d) = self.items.iter_mut().find(|d| d.key == key) else {
            let nearest = self.nearest(key);
            return Err(GeometryError::UnknownKey {
                geometry,
                key: key.to_string(),
                nearest,
            });
        };
        if !(value.is_finite() && value >= d.min && value <= d.max) {
            return Err(GeometryError::OutOfRange {
                geometry,
                key: key.to_string(),
                value,
                unit: d.unit.to_string(),
                min: d.min,
                max: d.max,
            });
        }
        d.value = value;
        Ok(())
    }

    /// Applies `key=value` overrides in order.
    pub fn apply<'a>(
        &mut self,
        overrides: impl IntoIterator<Item = (&'a str, f64)>,
    ) -> Result<(), GeometryError> {
        for (k, v) in overrides {
            self.set(k, v)?;
        }
        Ok(())
    }

    /// The declared key closest to `key` by edit distance, if it is reasonably close.
    pub fn nearest(&self, key: &str) -> Option<String> {
        nearest(key, self.items.iter().map(|d| d.key)).map(str::to_string)
    }
}

/// The name in `known` closest to `key` by edit distance, if it is reasonably close (within a
/// third of the longer name, at least 2 edits): the one rule of every "did you mean".
pub fn nearest<'a>(key: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    known
        .into_iter()
        .map(|k| (edit_distance(k, key), k))
        .min()
        .filter(|(d, k)| *d <= (k.len().max(key.len()) / 3).max(2))
        .map(|(_, k)| k)
}

/// Levenshtein distance between two strings (for "did you mean" suggestions).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// What a part does in the machine, which decides how a scenario drives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A static wall (hopper, trough, barrel, bin).
    Wall,
    /// A wall that keeps the active part of a simplified domain; it takes particle–particle
    /// contact parameters (seed: "interaction coefficients ... as those given for
    /// particle-particle interactions").
    DividingWall,
    /// Screw `index` (0 or 1); turns at the screw speed with sense `sense` (+1 right-handed
    /// about its axis, −1 the other way).
    Screw {
        /// Which screw.
        index: u8,
        /// Sense of rotation about the part's axis.
        sense: i8,
    },
    /// The agitator; turns at screw speed / ratio with sense `sense` about its axis.
    Agitator {
        /// Sense of rotation about the part's axis.
        sense: i8,
    },
    /// A gate closing an orifice until the scenario opens it ([`open_gate`] empties its
    /// surface; the dimension `open_time_s` says when, see [`Assembly::gate_open_time`]).
    Gate,
    /// A drum or vessel wall turning at a speed set directly by the scenario (rpm).
    Rotor {
        /// Sense of rotation about the part's axis.
        sense: i8,
    },
}

/// One wall surface of an assembly.
#[derive(Debug, Clone)]
pub struct Part {
    /// Name (unique in the assembly), used for bodies, files and messages.
    pub name: String,
    /// Surface in the part's frame (world frame at angle zero).
    pub shape: Shape,
    /// Role.
    pub role: Role,
    /// For driven parts, a point on the rotation axis (m); unused for static parts.
    pub origin: Vec3,
    /// For driven parts, the unit rotation axis; unused for static parts.
    pub axis: Vec3,
}

impl Part {
    /// The core body of this part, on wall species `species`, turning at `omega` rad/s
    /// (ignored for static roles).
    pub fn body(&self, species: u16, omega: f64) -> Body {
        let b = Body::new(&self.name, self.shape.clone(), species);
        match self.role {
            Role::Wall | Role::DividingWall | Role::Gate => b,
            Role::Screw { .. } | Role::Agitator { .. } | Role::Rotor { .. } => {
                b.with_motion(Motion::Rotating {
                    origin: self.origin,
                    axis: self.axis,
                    omega,
                })
            }
        }
    }

    /// Signed angular speed (rad/s) of this part for a screw speed (rpm) and screw:agitator
    /// ratio; rotors turn at `rotor_rpm`. Zero for static parts.
    pub fn omega(&self, screw_rpm: f64, ratio: f64, rotor_rpm: f64) -> f64 {
        let rpm_to_rad = std::f64::consts::TAU / 60.0;
        match self.role {
            Role::Screw { sense, .. } => f64::from(sense) * screw_rpm * rpm_to_rad,
            Role::Agitator { sense } => f64::from(sense) * screw_rpm / ratio * rpm_to_rad,
            Role::Rotor { sense } => f64::from(sense) * rotor_rpm * rpm_to_rad,
            Role::Wall | Role::DividingWall | Role::Gate => 0.0,
        }
    }
}

/// A named region of space.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Name, e.g. `factory`, `left_corner`.
    pub name: String,
    /// Extent.
    pub aabb: Aabb,
}

/// Region names the studies rely on. Builders provide the ones that make sense for them
/// (a hopper has no screws, so no `left_corner`/`right_corner` under the agitator).
pub mod region {
    /// Where the factory inserts particles (above the agitator in the feeder).
    pub const FACTORY: &str = "factory";
    /// The outlet: particles whose centres enter it are removed and weighed.
    pub const OUTLET: &str = "outlet";
    /// Left bottom corner box (seed Fig. 7, where material accumulates).
    pub const LEFT_CORNER: &str = "left_corner";
    /// Right bottom corner box (seed Fig. 7).
    pub const RIGHT_CORNER: &str = "right_corner";
    /// Front half of the hopper (towards the outlet side, seed Fig. 5b).
    pub const FRONT: &str = "front";
    /// Back half of the hopper.
    pub const BACK: &str = "back";
    /// The hopper volume that counts as "in the feeder" for the fill level.
    pub const HOPPER: &str = "hopper";
}

/// A machine ready to simulate: parts, regions, the outlet and the fill-level reference.
#[derive(Debug, Clone)]
pub struct Assembly {
    /// Geometry name (`brabender`, `conical-hopper`, ...).
    pub name: String,
    /// The dimensions it was built from.
    pub dims: Dimensions,
    /// Simulation domain: every particle must stay inside (m).
    pub domain: Aabb,
    /// Wall parts.
    pub parts: Vec<Part>,
    /// Named regions ([`region`]).
    pub regions: Vec<Region>,
    /// Sinks (the outlet), removing and logging what leaves.
    pub sinks: Vec<Sink>,
    /// Bulk volume of the full hopper (m³): the fill-level reference, 100 % (seed Eq. 2 uses
    /// the maximum net weight; with a bulk density it is this volume's mass).
    pub full_volume_m3: f64,
    /// Gravity direction's opposite: the unit "up" vector (fill heights and bands use it).
    pub up: Vec3,
}

impl Assembly {
    /// The region named `name`.
    pub fn region(&self, name: &str) -> Option<&Region> {
        self.regions.iter().find(|r| r.name == name)
    }

    /// The part named `name`.
    pub fn part(&self, name: &str) -> Option<&Part> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// When the gates open (s), from the dimension `open_time_s` of builders that have gates.
    pub fn gate_open_time(&self) -> Option<f64> {
        self.parts
            .iter()
            .any(|p| p.role == Role::Gate)
            .then(|| self.dims.try_get("open_time_s"))
            .flatten()
    }
}

/// Opens a gate during a run: the body keeps its handle (handles of later bodies and contact
/// histories stay valid) but its surface becomes an empty mesh, which no particle touches.
pub fn open_gate(sim: &mut Simulation, gate: BodyHandle) {
    let empty =
        TriMeshWall::new(Vec::new(), Vec::new()).expect("an empty mesh has no invalid triangle");
    sim.body_mut(gate).shape = Shape::Mesh(Arc::new(empty));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims() -> Dimensions {
        Dimensions::new(
            "test",
            vec![Dimension {
                key: "pitch_mm",
                value: 20.0,
                unit: "mm",
                min: 5.0,
                max: 60.0,
                doc: "screw pitch",
            }],
        )
    }

    #[test]
    fn set_checks_range_and_suggests_keys() {
        let mut d = dims();
        d.set("pitch_mm", 25.0).unwrap();
        assert_eq!(d.get("pitch_mm"), 25.0);
        let e = d.set("pitch_mm", 100.0).unwrap_err();
        assert!(e.to_string().contains("allowed: 5 to 60 mm"), "{e}");
        let e = d.set("pich_mm", 20.0).unwrap_err();
        assert!(e.to_string().contains("did you mean `pitch_mm`"), "{e}");
        let e = d.set("agitator_blades", 6.0).unwrap_err();
        assert!(!e.to_string().contains("did you mean"), "{e}");
    }

    #[test]
    fn omega_follows_screw_speed_and_ratio() {
        let part = Part {
            name: "agitator".into(),
            shape: Shape::Plane {
                point: [0.0; 3],
                normal: [0.0, 0.0, 1.0],
            },
            role: Role::Agitator { sense: 1 },
            origin: [0.0; 3],
            axis: [0.0, 0.0, 1.0],
        };
        // 243 rpm / 15 = 16.2 rpm = 1.6965 rad/s.
        let w = part.omega(243.0, 15.0, 0.0);
        assert!((w - 16.2 * std::f64::consts::TAU / 60.0).abs() < 1e-12);
    }
}
