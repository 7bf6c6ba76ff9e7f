//! Fidelity presets: particle size and shape, stiffness, time step and durations, chosen so a
//! scenario's physics stays credible at the cost its purpose allows.
//!
//! Coarse-graining rule (stated once, used everywhere): particles are scaled up from the seed's
//! 1 mm reference, and the JKR surface energy is scaled by (d / d_ref)^k. The presets' k = 0.78
//! is measured: on the FT4-like rheometer the 1 mm bed of the paracetamol-like powder at the
//! paper stiffness (γ = 0.25 J/m²) has the flow energy that 3 mm spheres at the quick and
//! standard presets' stiffness give at γ = 0.587 J/m² (68 %: 0.535-0.644), 3^0.777 times the
//! 1 mm value (`examples/scale/README.md`). k = 1 would keep the bed's cohesive strength,
//! about F_pull-off / d² ∝ γ / d (F_pull-off = 1.5 π γ R*, seed Eq. 9), against the body-force
//! stress ρ g H of a hopper whose size H does not change with d; k = 2 the granular Bond
//! number Bo = F_pull-off / (m g) ∝ γ / (ρ g d²) (`cohesion_exponent` in a study's
//! `[fidelity]`). The rheometer refutes both at 3 mm: k = 1's 0.75 J/m² is about 3 standard
//! errors above the calibration, and k = 2 is 27 % high in flow energy against a 1.5 mm
//! reference. The exponent is one powder's: the intermediate powder's 1.5-3 mm step asks 0.54,
//! so a study that can takes a calibrated material (`studies calibrate`).
//!
//! Young's modulus is lowered to lengthen the contact time (the usual soft-particle practice); it is kept high enough that the mean overlap under
//! 0.1 m of bed stays below 1.5 % of the diameter (the quick bed is a few cm deep, where it
//! is about half that) (see [`Fidelity::overlap_check`]).
//! Particles never exceed 0.6 × the screw flight depth, so they do not jam the flights, and the
//! machine's gaps at moving parts are at least 1.1 particle diameters unless a study sets them
//! (`crate::machines::build`), so a flight or blade never squeezes a particle into a gap it
//! cannot pass. The
//! machine's meshes follow the particle size unless the study sets `screw_segments`: the
//! coarsest tessellation whose facets stay within 2 % of a particle diameter of the true
//! screw and trough circles (32 segments per turn for the 3 mm particles of `quick` and
//! `standard`, 52 for the 1 mm of `paper`; `feedtwin_brabender::segments_for`).
//!
//! The bed at feed start must cover the screws, or they are starved whatever the operating
//! point. The quick preset's 1 % fill is about 75 cm³ of bulk, less than the trough under the
//! hopper holds up to the agitator's blades (155 cm³ with the 3.3 mm gaps of 3 mm particles):
//! by volume a free-flowing powder needs about 2.5 %. A cohesive powder packs loosely and
//! reached the blades at 1 % under the bulk-strength rule k = 1: at k = 2 a third of the quick
//! bed of the `poor` powder reaches the trough and the rest hangs on the sloped walls
//! (`studies/STUDY.md` has the measured beds).

use serde::{Deserialize, Serialize};

/// Particle shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParticleShape {
    /// Spheres.
    Sphere,
    /// Rigid bi-spheres of two equal spheres whose centres are `spacing` diameters apart.
    Bisphere {
        /// Centre distance in sphere diameters (0.5 = half overlapping).
        spacing: f64,
    },
}

/// Everything about a run's resolution and length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fidelity {
    /// Preset name (`quick`, `standard`, `paper`, or `custom`).
    pub name: String,
    /// Sphere diameter (m).
    pub particle_diameter_m: f64,
    /// Shape.
    pub shape: ParticleShape,
    /// Particle Young's modulus used in the contact law (Pa).
    pub youngs_modulus_pa: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Initial hopper fill level (% of the full hopper, seed Eq. 2).
    pub fill_pct: f64,
    /// Longest settling after the last insertion (s): settling ends as soon as the bed's
    /// kinetic energy is below `feeder::setup::SETTLED_KE_PER_MGD` M g d, and a bed that has
    /// not come to rest by this time is fed as it is, with a warning (`Settling` in the
    /// summary records which).
    pub settle_s: f64,
    /// Longest priming (s): with priming, the screws and agitator start after settling and the
    /// catch scale is tared when the first particle leaves the outlet, so `feed_s` counts from
    /// primed screws (as the experiments do); 0 measures from the start, the seed's DEM
    /// procedure.
    pub prime_max_s: f64,
    /// Barrel lengths the flights must have advanced (one pitch per revolution) before an exit
    /// ends the priming ([`crate::feeder::scenario::earliest_prime_s`]); 0 ends it at the
    /// first exit. Absent from a stored fidelity, and not written when 0, so the fingerprints
    /// of studies that do not set it are those they had without it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub prime_min_barrels: f64,
    /// Mass the outlet must have delivered over the last screw revolution (g, so a feed
    /// factor in g/rev) before an exit ends the priming ([`crate::feeder::scenario::flowing`]):
    /// a few spheres dribbling out ahead of the conveyed front are weighed with the priming,
    /// and the catch scale is tared when the front arrives; 0 ends it at the first exit.
    /// Absent from a stored fidelity and not written when 0, as `prime_min_barrels`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub prime_min_g_rev: f64,
    /// Feeding time, screws and agitator running (s).
    pub feed_s: f64,
    /// Observable sampling interval (s).
    pub sample_s: f64,
    /// Window of the mass-flow difference, seed Eq. 1 (s).
    pub flow_window_s: f64,
    /// Start-up time excluded from mean and deviation of the mass flow (s after the start).
    pub startup_s: f64,
    /// Simulated time between checkpoints (s); 0 disables them.
    pub checkpoint_s: f64,
    /// Simulated time between VTK snapshots (s); 0 writes only the feed start and the end.
    pub vtk_s: f64,
    /// Number of initial-height bands used as colour layers and tracers.
    pub bands: u32,
    /// Largest particle count a scenario may create (a guard against a mistyped fill level).
    pub max_particles: usize,
    /// Exponent k of the cohesion coarse-graining rule γ = γ_ref (d / d_ref)^k: the presets'
    /// 0.78 is measured on the rheometer, 1 keeps the bed's cohesive strength, 2 the Bond
    /// number, 0 takes a material's γ as given at the study's size (module docs). A stored
    /// fidelity without the key was made when the Bond rule was the only one, and reads as 2.
    #[serde(default = "bond_exponent")]
    pub cohesion_exponent: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The Bond-number rule, k = 2: what a stored fidelity without the key was made with.
fn bond_exponent() -> f64 {
    2.0
}

/// The presets' exponent, measured from 1 to 3 mm on the rheometer (module docs).
const PRESET_EXPONENT: f64 = 0.78;

/// Names of the presets.
pub const PRESETS: &[&str] = &["quick", "standard", "paper"];

impl Fidelity {
    /// The preset `name`.
    pub fn preset(name: &str) -> Option<Fidelity> {
        Some(match name {
            // Minutes on 2 cores, for CI and demos: 3 mm spheres (3× the seed's surface energy
            // by the bulk-strength rule), soft (contact time about 20 steps at 1 m/s), a shallow bed over the
            // screws, 1.5 s from primed screws. Trends with screw speed and emptying are
            // resolved; absolute feed factors are coarse.
            "quick" => Fidelity {
                name: "quick".into(),
                particle_diameter_m: 3.0e-3,
                shape: ParticleShape::Sphere,
                youngs_modulus_pa: 2.0e6,
                dt_s: 2.5e-5,
                fill_pct: 1.0,
                settle_s: 0.6,
                prime_max_s: 8.0,
                prime_min_barrels: 0.0,
                prime_min_g_rev: 0.0,
                feed_s: 1.5,
                sample_s: 0.01,
                flow_window_s: 0.25,
                startup_s: 0.25,
                checkpoint_s: 0.25,
                vtk_s: 0.0,
                bands: 4,
                max_particles: 20_000,
                cohesion_exponent: PRESET_EXPONENT,
            },
            // About 8e9 particle-steps a scenario (paracetamol): the quick particle size and
            // stiffness, but bi-spheres (shape and interlocking) and a bed deep enough to cover
            // the screws, the corner regions and the agitator (the paracetamol bed's top settles
            // about 95 mm over the screw axes), so the screws are fed by the hopper as in the
            // experiments and the medium-fill feed factor and the corner forces mean something.
            // 3 s from primed screws, the first second excluded.
            "standard" => Fidelity {
                name: "standard".into(),
                particle_diameter_m: 3.0e-3,
                shape: ParticleShape::Bisphere { spacing: 0.5 },
                youngs_modulus_pa: 2.0e6,
                dt_s: 2.5e-5,
                fill_pct: 10.0,
                settle_s: 1.0,
                prime_max_s: 8.0,
                prime_min_barrels: 0.0,
                prime_min_g_rev: 0.0,
                feed_s: 3.0,
                sample_s: 0.01,
                flow_window_s: 0.5,
                startup_s: 1.0,
                checkpoint_s: 0.5,
                vtk_s: 1.0,
                bands: 5,
                max_particles: 100_000,
                cohesion_exponent: PRESET_EXPONENT,
            },
            // The seed's: 1 mm bi-spheres, 1.5e-6 s, 60 s from medium fill; for clusters.
            "paper" => Fidelity {
                name: "paper".into(),
                particle_diameter_m: 1.0e-3,
                shape: ParticleShape::Bisphere { spacing: 0.5 },
                youngs_modulus_pa: 5.0e7,
                dt_s: 1.5e-6,
                fill_pct: 50.0,
                settle_s: 0.5,
                prime_max_s: 0.0,
                prime_min_barrels: 0.0,
                prime_min_g_rev: 0.0,
                feed_s: 60.0,
                sample_s: 0.01,
                flow_window_s: 0.5,
                startup_s: 2.0,
                checkpoint_s: 1.0,
                vtk_s: 0.5,
                bands: 6,
                max_particles: 20_000_000,
                cohesion_exponent: PRESET_EXPONENT,
            },
            _ => return None,
        })
    }

    /// The seed's reference particle diameter (m) for the cohesion coarse-graining rule.
    pub const REFERENCE_DIAMETER_M: f64 = 1.0e-3;

    /// The factor applied to a reference (1 mm) surface energy at this particle size.
    pub fn cohesion_scale(&self) -> f64 {
        (self.particle_diameter_m / Self::REFERENCE_DIAMETER_M).powf(self.cohesion_exponent)
    }

    /// The engine's particle template for this size and shape at `density` (kg/m³); a
    /// bi-sphere registers its clump template in `sim`.
    pub fn particle_template(
        &self,
        sim: &mut feedtwin_core::Simulation,
        density: f64,
    ) -> feedtwin_core::ParticleTemplate {
        let r = 0.5 * self.particle_diameter_m;
        match self.shape {
            ParticleShape::Sphere => feedtwin_core::ParticleTemplate::Sphere {
                radius: r,
                spread: 0.0,
                density,
            },
            ParticleShape::Bisphere { spacing } => {
                let t = sim.add_clump_template(feedtwin_core::clumps::ClumpTemplate::bisphere(
                    r,
                    spacing * self.particle_diameter_m,
                    density,
                ));
                feedtwin_core::ParticleTemplate::Clump { template: t }
            }
        }
    }

    /// Volume (m³) and equivalent radius of one particle.
    pub fn particle_volume_m3(&self) -> f64 {
        let r = 0.5 * self.particle_diameter_m;
        let sphere = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        match self.shape {
            ParticleShape::Sphere => sphere,
            ParticleShape::Bisphere { spacing } => {
                // Two spheres minus the lens they share (centre distance s = spacing · d).
                let s = spacing * self.particle_diameter_m;
                let lens = if s < 2.0 * r {
                    std::f64::consts::PI * (4.0 * r + s) * (2.0 * r - s).powi(2) / 12.0
                } else {
                    0.0
                };
                2.0 * sphere - lens
            }
        }
    }

    /// Loose random packing solid fraction used to convert a fill level to a particle count.
    pub fn solid_fraction(&self) -> f64 {
        match self.shape {
            ParticleShape::Sphere => 0.58,
            ParticleShape::Bisphere { .. } => 0.60,
        }
    }

    /// Mean Hertz overlap relative to the diameter under a bed pressure of `pressure_pa`,
    /// for the consistency check of the soft-particle choice: contact force ≈ p d² / φ_c with
    /// about 6 contacts sharing it, δ = (3F / (4 E* √R*))^(2/3) (Hertz 1882).
    pub fn overlap_check(&self, pressure_pa: f64, poisson: f64) -> f64 {
        let d = self.particle_diameter_m;
        let f = pressure_pa * d * d;
        let e_star = self.youngs_modulus_pa / (2.0 * (1.0 - poisson * poisson));
        let r_star = 0.25 * d;
        let delta = (3.0 * f / (4.0 * e_star * r_star.sqrt())).powf(2.0 / 3.0);
        delta / d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_exist_and_resolve_their_time_step() {
        for name in PRESETS {
            let f = Fidelity::preset(name).unwrap();
            assert_eq!(&f.name, name);
            // At least 25 steps per sample and per flow window, so both are resolved.
            assert!(f.sample_s / f.dt_s >= 25.0, "{name}");
            assert!(f.flow_window_s >= f.sample_s, "{name}");
        }
        assert!(Fidelity::preset("fast").is_none());
    }

    #[test]
    fn bisphere_volume_matches_the_lens_formula() {
        let mut f = Fidelity::preset("paper").unwrap();
        // Spacing 1: two touching spheres, exactly twice the sphere.
        f.shape = ParticleShape::Bisphere { spacing: 1.0 };
        let v1 = 4.0 / 3.0 * std::f64::consts::PI * 0.5e-3_f64.powi(3);
        assert!((f.particle_volume_m3() - 2.0 * v1).abs() < 1e-18);
        // Spacing 0: the spheres coincide, one sphere.
        f.shape = ParticleShape::Bisphere { spacing: 0.0 };
        assert!((f.particle_volume_m3() - v1).abs() < 1e-18);
    }

    #[test]
    fn soft_particles_keep_overlaps_small_under_the_bed_weight() {
        // Bed of 0.1 m at solid fraction 0.6 and 1500 kg/m³: p = 883 Pa at the bottom.
        for name in PRESETS {
            let f = Fidelity::preset(name).unwrap();
            let rel = f.overlap_check(0.6 * 1500.0 * 9.81 * 0.1, 0.25);
            assert!(rel < 0.015, "{name}: overlap {rel}");
        }
    }

    #[test]
    fn cohesion_scale_is_the_measured_power_or_a_rule() {
        let mut f = Fidelity::preset("quick").unwrap();
        // 3 mm against 1 mm, the presets' k = 0.78: the 1 mm reference's 0.25 J/m² becomes
        // 0.589 J/m², inside the 0.535-0.644 its calibration gives at 3 mm.
        assert!((0.25 * f.cohesion_scale() - 0.589).abs() < 5e-4);
        assert!((0.535..0.644).contains(&(0.25 * f.cohesion_scale())));
        // k = 1: 3× keeps the strength γ / d.
        f.cohesion_exponent = 1.0;
        assert!((f.cohesion_scale() - 3.0).abs() < 1e-12);
        // k = 2: 9× keeps Bo ∝ γ / d².
        f.cohesion_exponent = 2.0;
        assert!((f.cohesion_scale() - 9.0).abs() < 1e-12);
        // A stored fidelity from before the key existed was made with the Bond rule.
        let mut v = serde_json::to_value(Fidelity::preset("quick").unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("cohesion_exponent");
        let old: Fidelity = serde_json::from_value(v).unwrap();
        assert_eq!(old.cohesion_exponent, 2.0);
        assert_eq!(
            Fidelity {
                cohesion_exponent: 0.78,
                ..old
            },
            Fidelity::preset("quick").unwrap()
        );
    }
}
