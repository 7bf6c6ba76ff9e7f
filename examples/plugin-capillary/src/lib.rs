//! Liquid-bridge (pendular) capillary cohesion as a contact-law plugin: an example of a
//! third-party *effect* that depends only on `feedtwin-contact-sdk`. It adds an attractive
//! normal force to a base law (`hertz_mindlin+effect:PATH` in a law spec); alone it has no
//! repulsion.
//!
//! Force on i (along −n, so i is pulled towards j), for separation S = max(−δ, 0):
//!
//! F = 2π R γ cos θ / (1 + 2.1 Ŝ + 10.0 Ŝ²),   Ŝ = (S/2) √(R/V)
//!
//! the closed-form approximation for equal spheres of Willett, Adams, Johnson & Seville (2000),
//! Langmuir 16:9396-9405, used for unequal spheres with the Derjaguin radius R = 2R*
//! (R* = R1R2/(R1+R2); a sphere on a wall has R* = R1, so R = 2R1, the sphere–plane limit
//! 4πR1γ cos θ). While the surfaces touch or overlap (S = 0) the force is its maximum
//! 2πRγ cos θ. The bridge forms when the surfaces touch and ruptures beyond
//!
//! S_c = (1 + θ/2) V^{1/3}   (Lian, Thornton & Adams 1993, J. Colloid Interface Sci. 161:138),
//!
//! so the law carries one history slot (bridge formed) and reaches S_c beyond touching.
//! Viscous bridge forces are neglected (quasi-static bridge).
//!
//! | symbol | parameter | unit |
//! |---|---|---|
//! | V | `liquid_volume`, liquid volume per bridge | m³ |
//! | γ | `surface_tension` of the liquid (the effect's strength) | N/m |
//! | θ | `contact_angle`, solid–liquid contact angle | rad |
//!
//! In a feeder study the host multiplies `surface_tension` (declared in N/m, a surface energy's
//! unit) by the cohesion coarse-graining factor, as it does the JKR surface energy, so a study
//! gives it at the 1 mm reference size; the plugin receives the scaled value.

use feedtwin_contact_sdk::abi::{EffectInfo, ParamInfo};
use feedtwin_contact_sdk::vec3;
use feedtwin_contact_sdk::{
    ContactBatch, ContactLaw, ContactOutput, ContactPlugin, MaterialTable, Params,
};
use std::f64::consts::PI;
use std::ffi::CStr;

/// History slot (the only one, so the stride is 1): 1 while a bridge exists.
const FORMED: usize = 0;

/// The capillary-bridge law for one liquid (the same for every species pair).
#[derive(Debug, Clone, PartialEq)]
pub struct Capillary {
    /// Liquid volume per bridge V (m³).
    pub volume: f64,
    /// γ cos θ (N/m).
    pub gamma_cos: f64,
    /// Rupture distance S_c (m).
    pub rupture: f64,
    species: usize,
}

impl Capillary {
    /// The law for volume `v` (m³), surface tension `gamma` (N/m), contact angle `theta` (rad).
    pub fn new(v: f64, gamma: f64, theta: f64, species: usize) -> Self {
        Self {
            volume: v,
            gamma_cos: gamma * theta.cos(),
            rupture: (1.0 + 0.5 * theta) * v.cbrt(),
            species,
        }
    }

    /// Magnitude of the attractive force (N) at separation `s` ≥ 0 for effective radius
    /// `r_eff` (Willett et al. 2000 with R = 2R*).
    #[inline]
    pub fn force(&self, s: f64, r_eff: f64) -> f64 {
        let r = 2.0 * r_eff;
        let s_hat = 0.5 * s * (r / self.volume).sqrt();
        2.0 * PI * r * self.gamma_cos / (1.0 + 2.1 * s_hat + 10.0 * s_hat * s_hat)
    }
}

impl ContactLaw for Capillary {
    fn name(&self) -> &str {
        "capillary"
    }
    fn history_len(&self) -> usize {
        1
    }
    fn reach(&self, _r_eff_max: f64) -> f64 {
        self.rupture
    }
    fn species_count(&self) -> usize {
        self.species
    }
    fn compute(&self, b: &ContactBatch<'_>, history: &mut [f64], out: &mut ContactOutput<'_>) {
        for k in 0..b.len() {
            let delta = b.delta[k];
            let h = &mut history[k + FORMED];
            if delta >= 0.0 {
                *h = 1.0;
            } else if *h == 0.0 || -delta > self.rupture {
                *h = 0.0;
            }
            let (f, keep) = if *h != 0.0 {
                (self.force((-delta).max(0.0), b.r_eff[k]), 1)
            } else {
                (0.0, 0)
            };
            out.force[k] = vec3::scale(b.normal[k], -f);
            out.torque_i[k] = vec3::ZERO;
            out.torque_j[k] = vec3::ZERO;
            out.f_normal[k] = -f;
            out.keep[k] = keep;
        }
    }
}

/// The exported plugin.
pub struct Plugin;

impl ContactPlugin for Plugin {
    type Law = Capillary;
    const NAME: &'static CStr = c"capillary";
    const VERSION: &'static CStr = c"0.1.0";
    const DESCRIPTION: &'static CStr =
        c"pendular liquid-bridge cohesion, Willett et al. (2000) with Lian et al. (1993) rupture";
    const PARAMS: &'static [ParamInfo] = &[
        ParamInfo::new(
            c"liquid_volume",
            c"m^3",
            1e-12,
            1e-18,
            1e-6,
            c"liquid volume per bridge",
        ),
        ParamInfo::new(
            c"surface_tension",
            c"N/m",
            0.072,
            0.0,
            1.0,
            c"surface tension of the liquid (0.072 for water at 25 C)",
        ),
        ParamInfo::new(
            c"contact_angle",
            c"rad",
            0.0,
            0.0,
            1.5,
            c"solid-liquid contact angle (0 = perfectly wetting)",
        ),
    ];
    const EFFECT: EffectInfo = EffectInfo::new(c"capillary", c"surface_tension");

    fn create(params: &Params, materials: &MaterialTable) -> Result<Capillary, String> {
        Ok(Capillary::new(
            params.get("liquid_volume"),
            params.get("surface_tension"),
            params.get("contact_angle"),
            materials.len(),
        ))
    }
}

feedtwin_contact_sdk::export_contact_plugin!(Plugin);

#[cfg(test)]
mod tests {
    use super::*;
    use feedtwin_contact_sdk::export::{effect_of, param_specs};
    use feedtwin_contact_sdk::{Interaction, Species};

    fn table() -> MaterialTable {
        let s = Species {
            name: "sand".into(),
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            density: 2600.0,
        };
        MaterialTable::single(s, Interaction::default()).unwrap()
    }

    /// One contact at overlap `delta` (R* = 0.5 mm) from history `h`; (force z, keep).
    fn one(law: &Capillary, delta: f64, h: &mut [f64]) -> (f64, u8) {
        let (mut f, mut ti, mut tj, mut fnn, mut keep) =
            ([[9.0; 3]], [[9.0; 3]], [[9.0; 3]], [9.0], [9u8]);
        law.compute(
            &ContactBatch {
                delta: &[delta],
                normal: &[[0.0, 0.0, 1.0]],
                v_rel: &[[0.0; 3]],
                w_rel: &[[0.0; 3]],
                r_eff: &[0.5e-3],
                m_eff: &[1e-6],
                arm_i: &[1e-3],
                arm_j: &[1e-3],
                inv_inertia_i: &[1.0],
                inv_inertia_j: &[1.0],
                pair: &[0],
                dt: 1e-6,
            },
            h,
            &mut ContactOutput {
                force: &mut f,
                torque_i: &mut ti,
                torque_j: &mut tj,
                f_normal: &mut fnn,
                keep: &mut keep,
            },
        );
        assert_eq!((ti[0], tj[0]), ([0.0; 3], [0.0; 3]));
        assert_eq!(fnn[0], f[0][2]);
        (f[0][2], keep[0])
    }

    #[test]
    fn touching_force_is_two_pi_r_gamma_cos_theta() {
        // R = 2R* = 1 mm, γ = 0.072 N/m, θ = 0: F = 2π · 1e-3 · 0.072 = 4.524e-4 N, attractive.
        let law = Capillary::new(1e-12, 0.072, 0.0, 1);
        let (f, keep) = one(&law, 1e-6, &mut [0.0]);
        assert!((f + 2.0 * PI * 1e-3 * 0.072).abs() < 1e-15, "f = {f}");
        assert_eq!(keep, 1);
    }

    #[test]
    fn force_decays_with_the_willett_denominator() {
        // At Ŝ = 0.1, i.e. S = 0.2 √(V/R) = 0.2 · √(1e-12/1e-3) = 6.32e-6 m, the force is
        // 1/(1 + 0.21 + 0.1) of the touching force (hand calculation of the closed form).
        let law = Capillary::new(1e-12, 0.072, 0.0, 1);
        let s = 0.2 * (1e-12f64 / 1e-3).sqrt();
        let (f, keep) = one(&law, -s, &mut [1.0]);
        let f0 = 2.0 * PI * 1e-3 * 0.072;
        assert!((f + f0 / 1.31).abs() < 1e-12 * f0, "f = {f}");
        assert_eq!(keep, 1);
    }

    #[test]
    fn bridge_forms_on_touch_and_ruptures_beyond_s_c() {
        // θ = 0.4 rad, V = 1e-12 m³: S_c = 1.2 · 1e-4 m.
        let law = Capillary::new(1e-12, 0.072, 0.4, 1);
        assert!((law.reach(1.0) - 1.2e-4).abs() < 1e-16);
        // Approaching in a gap without a bridge: no force.
        assert_eq!(one(&law, -1e-5, &mut [0.0]), (-0.0, 0));
        let mut h = [0.0];
        one(&law, 0.0, &mut h);
        assert_eq!(h[0], 1.0);
        // Pulled apart: still bridged inside S_c, broken beyond it, and stays broken.
        assert!(one(&law, -1.1e-4, &mut h).0 < 0.0);
        assert_eq!(one(&law, -1.3e-4, &mut h), (-0.0, 0));
        assert_eq!(one(&law, -1.1e-4, &mut h), (-0.0, 0));
    }

    #[test]
    fn declares_the_capillary_effect_with_its_strength_parameter() {
        let specs = param_specs::<Plugin>();
        let names: Vec<&str> = specs.iter().map(|p| p.name).collect();
        assert_eq!(names, ["liquid_volume", "surface_tension", "contact_angle"]);
        assert!(
            specs
                .iter()
                .all(|p| p.min <= p.default && p.default <= p.max)
        );
        let defaults = Params::parse("", &specs).unwrap();
        let law = Plugin::create(&defaults, &table()).unwrap();
        assert_eq!(law.gamma_cos, 0.072);
        let p = Params::parse("surface_tension = 0.02\ncontact_angle = 1", &specs).unwrap();
        let law = Plugin::create(&p, &table()).unwrap();
        assert!((law.gamma_cos - 0.02 * 1f64.cos()).abs() < 1e-18);
        let err = Params::parse("surface_tension = 5.0", &specs).unwrap_err();
        assert!(
            err.contains("surface_tension") && err.contains("out of range"),
            "{err}"
        );
        let err = Params::parse("viscosity = 1e-3", &specs).unwrap_err();
        assert!(err.contains("unknown parameter `viscosity`"), "{err}");
        assert!(
            err.contains("liquid_volume, surface_tension, contact_angle"),
            "{err}"
        );
        assert_eq!(
            effect_of::<Plugin>(),
            Some(("capillary", "surface_tension"))
        );
    }
}
