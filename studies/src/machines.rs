//! The machines a study can name: each geometry builder by its name, with its dimension
//! overrides checked, built into an [`Assembly`].

use crate::study::GeometrySpec;
use feedtwin_geometry::{Assembly, Dimensions, GeometryError};

/// Why a machine could not be built.
#[derive(Debug, thiserror::Error)]
pub enum MachineError {
    /// No builder has that name.
    #[error("unknown geometry `{name}` (allowed: {})", MACHINES.join(", "))]
    Unknown {
        /// The name given.
        name: String,
    },
    /// The builder refused the dimensions.
    #[error("{message}")]
    Geometry {
        /// The dimension key at fault, when there is one.
        key: Option<String>,
        /// The builder's message.
        message: String,
    },
}

impl From<GeometryError> for MachineError {
    fn from(e: GeometryError) -> Self {
        let key = match &e {
            GeometryError::UnknownKey { key, .. } | GeometryError::OutOfRange { key, .. } => {
                Some(key.clone())
            }
            _ => None,
        };
        MachineError::Geometry {
            key,
            message: e.to_string(),
        }
    }
}

/// Names of the machines.
pub const MACHINES: &[&str] = &["brabender"];

/// The default dimensions of machine `name`.
pub fn dimensions(name: &str) -> Result<Dimensions, MachineError> {
    match name {
        "brabender" => Ok(feedtwin_brabender::dimensions()),
        _ => Err(MachineError::Unknown { name: name.into() }),
    }
}

fn dims_of(spec: &GeometrySpec) -> Result<Dimensions, MachineError> {
    let mut d = dimensions(&spec.name)?;
    d.apply(spec.set.iter().map(|(k, v)| (k.as_str(), *v)))?;
    Ok(d)
}

/// Checks the name and the overrides without building meshes.
pub fn check(spec: &GeometrySpec) -> Result<(), MachineError> {
    dims_of(spec).map(|_| ())
}

/// Builds the machine for particles of diameter `particle_diameter_m`: clearances must exceed
/// a particle diameter where particles must pass (the builder names the pair otherwise), and
/// a mesh resolution the study does not set follows the particle size.
pub fn build(spec: &GeometrySpec, particle_diameter_m: f64) -> Result<Assembly, MachineError> {
    let mut d = dims_of(spec)?;
    match spec.name.as_str() {
        "brabender" => {
            const SEGMENTS: &str = "screw_segments";
            if !spec.set.iter().any(|(k, _)| k == SEGMENTS) {
                let screw = 1e-3 * d.get("screw_diameter_mm");
                let n = feedtwin_brabender::segments_for(screw, particle_diameter_m);
                d.set(SEGMENTS, n)?;
            }
            // Moving parts must clear everything by at least half a particle, so no particle
            // can wedge into a gap it does not fit through.
            let opts = feedtwin_brabender::Options {
                simplified: spec.simplified,
                min_clearance_m: 0.5 * particle_diameter_m.min(1.0e-3),
                analytic_screws: spec.analytic_screws,
            };
            Ok(feedtwin_brabender::build(&d, &opts)?)
        }
        _ => Err(MachineError::Unknown {
            name: spec.name.clone(),
        }),
    }
}
