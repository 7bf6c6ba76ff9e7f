//! Two small pieces every builder of this crate uses: a consistency condition of a machine's
//! dimensions, refused as a geometry error when it fails, and a named box region.

use feedtwin_core::{Aabb, Vec3};
use feedtwin_geometry::{GeometryError, Region};

/// `Ok` when `ok`, else the machine `name` is refused as inconsistent with `message`.
pub(crate) fn need(name: &str, ok: bool, message: &str) -> Result<(), GeometryError> {
    if ok {
        Ok(())
    } else {
        Err(GeometryError::Inconsistent {
            geometry: name.to_string(),
            message: message.to_string(),
        })
    }
}

/// The region `name`: the box from `min` to `max` (m).
pub(crate) fn region(name: &str, min: Vec3, max: Vec3) -> Region {
    Region {
        name: name.into(),
        aabb: Aabb::new(min, max),
    }
}
