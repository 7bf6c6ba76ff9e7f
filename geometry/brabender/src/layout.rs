//! The feeder's derived layout in metres: every length the builder and the reports need,
//! computed once from the [`Dimensions`] and checked for consistency.

use feedtwin_geometry::{Dimensions, GeometryError};

/// Lengths in metres derived from the dimensions (see [`crate::dimensions`] for each).
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Screw outer radius R.
    pub r: f64,
    /// Screw core radius r_c.
    pub rc: f64,
    /// Pitch p.
    pub pitch: f64,
    /// Axial flight thickness t.
    pub flight: f64,
    /// Centre distance a between the screw axes.
    pub a: f64,
    /// Trough and barrel radius R_t = R + barrel clearance.
    pub rt: f64,
    /// Hopper length along x.
    pub lh: f64,
    /// Height of the vertical trough side walls above the screw axes.
    pub zs: f64,
    /// Hopper top width (y).
    pub w: f64,
    /// Top of the bottom section (z).
    pub z_bottom: f64,
    /// Top of the extension (z); equals `z_bottom` without extension.
    pub z_top: f64,
    /// Screw start (x), a gap in front of the back wall.
    pub xs: f64,
    /// Barrel end and outlet plane (x).
    pub xe: f64,
    /// Agitator axis position (x); the axis is at y = 0.
    pub xa: f64,
    /// Lower edge of the agitator blades (z).
    pub za: f64,
    /// Upper edge of the agitator blades and top of its shaft (z).
    pub za_top: f64,
    /// Agitator shaft radius.
    pub shaft_r: f64,
    /// Blade thickness.
    pub blade_t: f64,
    /// Horizontal gap between blade edges and the hopper walls.
    pub wall_gap: f64,
    /// Number of blades.
    pub blades: usize,
    /// Segments per screw turn and around cylinders.
    pub segments: usize,
    /// Half-width of the simplified active domain (y).
    pub yd: f64,
    /// Outlet box length beyond the barrel end (x).
    pub outlet_len: f64,
    /// Size of the corner boxes.
    pub corner: f64,
}

impl Layout {
    /// The layout of `dims`, or the first inconsistency found.
    pub fn new(d: &Dimensions) -> Result<Self, GeometryError> {
        let mm = |k: &str| d.get(k) * 1e-3;
        let r = 0.5 * mm("screw_diameter_mm");
        let zs = mm("trough_wall_height_mm");
        let z_bottom = zs + mm("bottom_height_mm");
        let l = Layout {
            r,
            rc: 0.5 * mm("screw_core_diameter_mm"),
            pitch: mm("screw_pitch_mm"),
            flight: mm("flight_thickness_mm"),
            a: mm("screw_centre_distance_mm"),
            rt: r + mm("barrel_clearance_mm"),
            lh: mm("hopper_length_mm"),
            zs,
            w: mm("hopper_top_width_mm"),
            z_bottom,
            z_top: z_bottom + mm("extension_height_mm"),
            xs: mm("screw_end_gap_mm"),
            xe: mm("hopper_length_mm") + mm("barrel_length_mm"),
            xa: 0.5 * mm("hopper_length_mm"),
            za: r + mm("agitator_screw_gap_mm"),
            za_top: mm("agitator_top_mm"),
            shaft_r: 0.5 * mm("agitator_shaft_diameter_mm"),
            blade_t: mm("agitator_blade_thickness_mm"),
            wall_gap: mm("agitator_wall_gap_mm"),
            blades: d.get("agitator_blades").round() as usize,
            segments: (d.get("screw_segments") / 4.0).round() as usize * 4,
            yd: mm("dividing_halfwidth_mm"),
            outlet_len: mm("outlet_length_mm"),
            corner: mm("corner_box_mm"),
        };
        l.check(&d.geometry)?;
        Ok(l)
    }

    fn check(&self, geometry: &str) -> Result<(), GeometryError> {
        let fail = |message: String| {
            Err(GeometryError::Inconsistent {
                geometry: geometry.to_string(),
                message,
            })
        };
        if self.rc >= self.r {
            return fail(format!(
                "screw_core_diameter_mm ({:.3}) must be below screw_diameter_mm ({:.3})",
                2e3 * self.rc,
                2e3 * self.r
            ));
        }
        if self.flight >= 0.5 * self.pitch {
            return fail(format!(
                "flight_thickness_mm ({:.3}) must be below half of screw_pitch_mm ({:.3}) so that \
                 the flights of the two screws interleave",
                1e3 * self.flight,
                1e3 * self.pitch
            ));
        }
        if self.a >= 2.0 * self.rt {
            return fail(format!(
                "screw_centre_distance_mm ({:.3}) must be below twice the trough radius \
                 (screw_diameter_mm + 2 barrel_clearance_mm = {:.3}) for a figure-eight trough",
                1e3 * self.a,
                2e3 * self.rt
            ));
        }
        if 0.5 * self.w <= self.trough_half_width() {
            return fail(format!(
                "hopper_top_width_mm ({:.3}) must exceed the trough width ({:.3})",
                1e3 * self.w,
                2e3 * self.trough_half_width()
            ));
        }
        if self.za_top <= self.za + 0.002 || self.za_top > self.z_top {
            return fail(format!(
                "agitator_top_mm ({:.3}) must lie between the blade lower edge ({:.3}) + 2 mm and \
                 the hopper top ({:.3})",
                1e3 * self.za_top,
                1e3 * self.za,
                1e3 * self.z_top
            ));
        }
        if self.blade_radius(self.za) <= self.shaft_r + self.blade_t {
            return fail(format!(
                "the agitator blades would be shorter than the shaft radius: trough half-width \
                 {:.3} mm minus agitator_wall_gap_mm leaves {:.3} mm",
                1e3 * self.trough_half_width(),
                1e3 * self.blade_radius(self.za)
            ));
        }
        if self.yd <= self.trough_half_width() || self.yd > 0.5 * self.w {
            return fail(format!(
                "dividing_halfwidth_mm ({:.3}) must lie between the trough half-width ({:.3}) and \
                 half of hopper_top_width_mm ({:.3})",
                1e3 * self.yd,
                1e3 * self.trough_half_width(),
                0.5e3 * self.w
            ));
        }
        if self.xs + self.flight >= self.lh {
            return fail("screw_end_gap_mm leaves no screw under the hopper".into());
        }
        Ok(())
    }

    /// Half-width (y) of the trough at the screw axes: a/2 + R_t.
    pub fn trough_half_width(&self) -> f64 {
        0.5 * self.a + self.rt
    }

    /// Half-width (y) of the hopper cavity at height z (m), above the screw axes.
    pub fn half_width(&self, z: f64) -> f64 {
        let h0 = self.trough_half_width();
        if z <= self.zs {
            h0
        } else if z >= self.z_bottom {
            0.5 * self.w
        } else {
            h0 + (z - self.zs) * (0.5 * self.w - h0) / (self.z_bottom - self.zs)
        }
    }

    /// Outer radius of the agitator blades at height z: clear of the side walls by the wall
    /// gap, and of the front and back walls.
    pub fn blade_radius(&self, z: f64) -> f64 {
        (self.half_width(z) - self.wall_gap).min(self.xa - self.wall_gap)
    }

    /// Half-height of the cusps where the two trough circles meet (at y = 0).
    pub fn cusp(&self) -> f64 {
        (self.rt * self.rt - 0.25 * self.a * self.a).sqrt()
    }

    /// Angle of the upper cusp seen from the centre of screw 0.
    pub fn cusp_angle(&self) -> f64 {
        self.cusp().atan2(0.5 * self.a)
    }

    /// The y position of screw `i` (0 on the left, −y; 1 on the right, +y).
    pub fn screw_y(&self, i: usize) -> f64 {
        if i == 0 { -0.5 * self.a } else { 0.5 * self.a }
    }
}
