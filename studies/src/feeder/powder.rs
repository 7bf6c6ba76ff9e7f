//! Powder and wall materials of a feeder scenario, and how they become the engine's material
//! table and contact law (species 0 = powder, species 1 = wall).

use super::fidelity::Fidelity;
use feedtwin_contact_sdk::{ContactLaw, Interaction, MaterialTable, Species};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Contact properties of one pair kind (particle–particle or particle–wall).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairProps {
    /// Coefficient of restitution.
    pub restitution: f64,
    /// Sliding (static) friction μs.
    pub sliding_friction: f64,
    /// Rolling friction μr (seed Eq. 16).
    pub rolling_friction: f64,
    /// JKR surface energy at the 1 mm reference size (J/m²); scaled by the fidelity's
    /// coarse-graining rule.
    pub surface_energy_j_m2: f64,
}

/// A powder: its law, intrinsic properties and pair properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Powder {
    /// Name (a design level, e.g. `poor`).
    pub name: String,
    /// Contact law spec (`hm_jkr+cdt`, `hertz_mindlin+effect:PATH{...}`, ...; see `laws`).
    pub law: String,
    /// Particle density (kg/m³).
    pub density_kg_m3: f64,
    /// Poisson ratio of the particles.
    pub poisson_ratio: f64,
    /// Particle–particle properties.
    pub particle: PairProps,
    /// Particle–wall properties.
    pub wall: PairProps,
    /// Wall Young's modulus (Pa); the walls are stiff steel in the machine, softened with the
    /// particles so the wall contact time stays resolved.
    pub wall_youngs_modulus_pa: f64,
    /// Wall Poisson ratio.
    pub wall_poisson_ratio: f64,
}

impl Powder {
    /// A pharmaceutical powder with median properties (seed Table 2 style: lactose-like
    /// density, μs 0.5, μr 0.1 against each other; steel walls μs 0.4, μr 0.05) and the given
    /// reference surface energy.
    pub fn median(name: &str, surface_energy_j_m2: f64) -> Self {
        Self {
            name: name.into(),
            law: "hm_jkr+cdt".into(),
            density_kg_m3: 1540.0,
            poisson_ratio: 0.25,
            particle: PairProps {
                restitution: 0.5,
                sliding_friction: 0.5,
                rolling_friction: 0.1,
                surface_energy_j_m2,
            },
            wall: PairProps {
                restitution: 0.5,
                sliding_friction: 0.4,
                rolling_friction: 0.05,
                surface_energy_j_m2: 0.5 * surface_energy_j_m2,
            },
            wall_youngs_modulus_pa: 0.0,
            wall_poisson_ratio: 0.3,
        }
    }

    /// The material table at `fidelity`: powder (0) and wall (1). A zero wall modulus takes
    /// twice the particles' (walls much stiffer than particles behave alike once the contact
    /// compliance is dominated by the particle).
    pub fn table(&self, fidelity: &Fidelity) -> crate::Result<MaterialTable> {
        let e = fidelity.youngs_modulus_pa;
        let wall_e = if self.wall_youngs_modulus_pa > 0.0 {
            self.wall_youngs_modulus_pa
        } else {
            2.0 * e
        };
        let cg = fidelity.cohesion_scale();
        let pair = |p: &PairProps| Interaction {
            restitution: p.restitution,
            sliding_friction: p.sliding_friction,
            rolling_friction: p.rolling_friction,
            surface_energy: p.surface_energy_j_m2 * cg,
            ..Default::default()
        };
        let pp = pair(&self.particle);
        let pw = pair(&self.wall);
        MaterialTable::new(
            vec![
                Species {
                    name: self.name.clone(),
                    youngs_modulus: e,
                    poisson_ratio: self.poisson_ratio,
                    density: self.density_kg_m3,
                },
                Species {
                    name: "wall".into(),
                    youngs_modulus: wall_e,
                    poisson_ratio: self.wall_poisson_ratio,
                    density: 7800.0,
                },
            ],
            vec![pp, pw, pw, pp],
        )
        .map_err(crate::Error::from)
    }

    /// The contact law over `table` at `fidelity`, plugin surface energies coarse-grained as
    /// the built-in one ([`crate::laws::build_scaled`]).
    pub fn law(
        &self,
        table: &MaterialTable,
        fidelity: &Fidelity,
    ) -> crate::Result<Arc<dyn ContactLaw>> {
        crate::laws::build_scaled(&self.law, table, fidelity.cohesion_scale())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_scales_cohesion_by_the_presets_rule() {
        let mut f = Fidelity::preset("quick").unwrap();
        let p = Powder::median("poor", 0.25);
        let t = p.table(&f).unwrap();
        assert_eq!(t.len(), 2);
        // 3 mm under the presets' k = 0.78: 3^0.78 × 0.25 J/m² between particles, half that
        // against walls.
        let s = 3f64.powf(0.78);
        assert!((t.interaction(0, 0).surface_energy - 0.25 * s).abs() < 1e-12);
        assert!((t.interaction(0, 1).surface_energy - 0.125 * s).abs() < 1e-12);
        // Under the bulk-strength rule k = 1: 3 × 0.25 J/m² between particles, 3 × 0.125
        // against walls.
        f.cohesion_exponent = 1.0;
        let t = p.table(&f).unwrap();
        assert!((t.interaction(0, 0).surface_energy - 0.75).abs() < 1e-12);
        assert!((t.interaction(0, 1).surface_energy - 0.375).abs() < 1e-12);
        assert!(p.law(&t, &f).is_ok());
        // Under the Bond rule k = 2: 9 × and 9 ×.
        f.cohesion_exponent = 2.0;
        let t = p.table(&f).unwrap();
        assert!((t.interaction(0, 0).surface_energy - 2.25).abs() < 1e-12);
        assert!((t.interaction(0, 1).surface_energy - 1.125).abs() < 1e-12);
    }
}
