//! Species (intrinsic properties) and interactions (pair properties), and the constants a law
//! precomputes per species pair (seed Eq. 10-14; docs/VERIFICATION.md "Conventions").
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | E*  | 1/E* = (1−νi²)/Ei + (1−νj²)/Ej | Pa |
//! | G*  | 1/G* = (2−νi)/Gi + (2−νj)/Gj, G = E/(2(1+ν)) | Pa |
//! | β   | ln e / √(ln²e + π²) (≤ 0; 0 for e = 1) | – |
//! | μs, μr | sliding and rolling friction coefficients | – |
//! | γ   | surface energy per surface (work of adhesion 2γ) | J/m² |

use std::fmt;

/// Intrinsic properties of one species (a particle material or a wall material).
#[derive(Debug, Clone, PartialEq)]
pub struct Species {
    /// Name used in study files and messages.
    pub name: String,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson ratio ν (–).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³); unused for walls.
    pub density: f64,
}

impl Species {
    /// The glass of the verification set (Chung & Ooi 2011): E = 4.8e10 Pa, ν = 0.2,
    /// ρ = 2800 kg/m³.
    pub fn glass() -> Self {
        Self {
            name: "glass".into(),
            youngs_modulus: 4.8e10,
            poisson_ratio: 0.2,
            density: 2800.0,
        }
    }

    /// Shear modulus G = E / (2(1+ν)) (Pa).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Properties of the interaction of two species. `#[repr(C)]`: the plugin ABI passes it as
/// it is (`abi::InteractionC`), so its fields and their order are part of the ABI.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interaction {
    /// Coefficient of restitution e in (0, 1].
    pub restitution: f64,
    /// Sliding (static) friction coefficient μs ≥ 0.
    pub sliding_friction: f64,
    /// Rolling friction coefficient μr ≥ 0 (seed Eq. 16).
    pub rolling_friction: f64,
    /// Surface energy γ ≥ 0 (J/m²), per surface (JKR).
    pub surface_energy: f64,
    /// Normal spring stiffness for linear laws (N/m); ignored by Hertzian laws.
    pub normal_stiffness: f64,
    /// Ratio of tangential to normal stiffness for linear laws (–).
    pub tangential_stiffness_ratio: f64,
}

impl Default for Interaction {
    fn default() -> Self {
        Self {
            restitution: 0.5,
            sliding_friction: 0.5,
            rolling_friction: 0.0,
            surface_energy: 0.0,
            normal_stiffness: 0.0,
            tangential_stiffness_ratio: 2.0 / 7.0,
        }
    }
}

/// Why a material table was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialError {
    /// A property lies outside its allowed range.
    OutOfRange {
        /// Where: species name or `a–b` pair.
        what: String,
        /// Property name.
        key: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The pair table does not have n² entries.
    PairTableSize {
        /// Number of species.
        species: usize,
        /// Entries given.
        entries: usize,
    },
    /// Unknown species name.
    UnknownSpecies(String),
}

impl fmt::Display for MaterialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MaterialError::OutOfRange {
                what,
                key,
                value,
                allowed,
            } => write!(
                f,
                "{what}: `{key}` = {value} is out of range (allowed: {allowed})"
            ),
            MaterialError::PairTableSize { species, entries } => write!(
                f,
                "pair table has {entries} entries but {species} species need {}",
                species * species
            ),
            MaterialError::UnknownSpecies(s) => write!(f, "unknown species `{s}`"),
        }
    }
}

impl std::error::Error for MaterialError {}

/// Species and the dense, symmetric table of their interactions.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialTable {
    species: Vec<Species>,
    pairs: Vec<Interaction>,
}

impl MaterialTable {
    /// One species interacting with itself.
    pub fn single(species: Species, interaction: Interaction) -> Result<Self, MaterialError> {
        Self::new(vec![species], vec![interaction])
    }

    /// Every pair of `species` gets `interaction`.
    pub fn uniform(species: Vec<Species>, interaction: Interaction) -> Result<Self, MaterialError> {
        let n = species.len();
        Self::new(species, vec![interaction; n * n])
    }

    /// Builds and validates a table; `pairs[i * n + j]` is the interaction of species i and j and
    /// must equal `pairs[j * n + i]` (the symmetric entry is enforced by [`MaterialTable::set`]).
    pub fn new(species: Vec<Species>, pairs: Vec<Interaction>) -> Result<Self, MaterialError> {
        let n = species.len();
        if pairs.len() != n * n {
            return Err(MaterialError::PairTableSize {
                species: n,
                entries: pairs.len(),
            });
        }
        let t = Self { species, pairs };
        t.validate()?;
        Ok(t)
    }

    /// Sets the interaction of species `i` and `j` (both orders).
    pub fn set(
        &mut self,
        i: usize,
        j: usize,
        interaction: Interaction,
    ) -> Result<(), MaterialError> {
        let n = self.species.len();
        self.pairs[i * n + j] = interaction;
        self.pairs[j * n + i] = interaction;
        self.validate()
    }

    /// Index of the species named `name`.
    pub fn index_of(&self, name: &str) -> Result<usize, MaterialError> {
        self.species
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| MaterialError::UnknownSpecies(name.to_string()))
    }

    /// The species.
    pub fn species(&self) -> &[Species] {
        &self.species
    }

    /// The interaction of species i and j.
    pub fn interaction(&self, i: usize, j: usize) -> &Interaction {
        &self.pairs[i * self.species.len() + j]
    }

    /// Number of species.
    pub fn len(&self) -> usize {
        self.species.len()
    }

    /// True when there is no species.
    pub fn is_empty(&self) -> bool {
        self.species.is_empty()
    }

    /// Precomputed constants for every pair, in `si * n + sj` order.
    pub fn pair_constants(&self) -> Vec<PairConstants> {
        let n = self.species.len();
        let mut out = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                out.push(PairConstants::new(
                    &self.species[i],
                    &self.species[j],
                    self.interaction(i, j),
                ));
            }
        }
        out
    }

    fn validate(&self) -> Result<(), MaterialError> {
        fn check(
            what: &str,
            key: &'static str,
            value: f64,
            ok: bool,
            allowed: &'static str,
        ) -> Result<(), MaterialError> {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(MaterialError::OutOfRange {
                    what: what.to_string(),
                    key,
                    value,
                    allowed,
                })
            }
        }
        for s in &self.species {
            check(
                &s.name,
                "youngs_modulus",
                s.youngs_modulus,
                s.youngs_modulus > 0.0,
                "> 0 Pa",
            )?;
            check(
                &s.name,
                "poisson_ratio",
                s.poisson_ratio,
                s.poisson_ratio > -1.0 && s.poisson_ratio < 0.5,
                "(-1, 0.5)",
            )?;
            check(&s.name, "density", s.density, s.density > 0.0, "> 0 kg/m3")?;
        }
        let n = self.species.len();
        for i in 0..n {
            for j in 0..n {
                let p = self.interaction(i, j);
                let what = format!("{}–{}", self.species[i].name, self.species[j].name);
                check(
                    &what,
                    "restitution",
                    p.restitution,
                    p.restitution > 0.0 && p.restitution <= 1.0,
                    "(0, 1]",
                )?;
                check(
                    &what,
                    "sliding_friction",
                    p.sliding_friction,
                    p.sliding_friction >= 0.0,
                    ">= 0",
                )?;
                check(
                    &what,
                    "rolling_friction",
                    p.rolling_friction,
                    p.rolling_friction >= 0.0,
                    ">= 0",
                )?;
                check(
                    &what,
                    "surface_energy",
                    p.surface_energy,
                    p.surface_energy >= 0.0,
                    ">= 0 J/m2",
                )?;
                check(
                    &what,
                    "normal_stiffness",
                    p.normal_stiffness,
                    p.normal_stiffness >= 0.0,
                    ">= 0 N/m",
                )?;
                check(
                    &what,
                    "tangential_stiffness_ratio",
                    p.tangential_stiffness_ratio,
                    p.tangential_stiffness_ratio >= 0.0,
                    ">= 0",
                )?;
            }
        }
        Ok(())
    }
}

/// Constants of one species pair, precomputed at set-up so kernels do no divisions by material
/// properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairConstants {
    /// Effective Young's modulus E* (Pa).
    pub e_star: f64,
    /// Effective shear modulus G* (Pa).
    pub g_star: f64,
    /// Restitution coefficient e.
    pub restitution: f64,
    /// β = ln e / √(ln²e + π²) (≤ 0).
    pub beta: f64,
    /// Sliding friction μs.
    pub mu_s: f64,
    /// Rolling friction μr.
    pub mu_r: f64,
    /// Surface energy γ (J/m²).
    pub gamma: f64,
    /// Linear normal stiffness (N/m).
    pub k_n: f64,
    /// Linear tangential stiffness (N/m).
    pub k_t: f64,
    /// γ/E* (m), which sets the JKR cut-off gap.
    pub gamma_over_e: f64,
    /// k² = 4πγ/E* (m) of the JKR overlap–radius relation δ = a²/R* − k√a.
    pub jkr_k2: f64,
    /// k = √(4πγ/E*) (m^½).
    pub jkr_k: f64,
}

impl PairConstants {
    /// Constants of the pair (a, b) with interaction `p`.
    pub fn new(a: &Species, b: &Species, p: &Interaction) -> Self {
        let inv_e = (1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
            + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus;
        let inv_g = (2.0 - a.poisson_ratio) / a.shear_modulus()
            + (2.0 - b.poisson_ratio) / b.shear_modulus();
        let e_star = 1.0 / inv_e;
        let jkr_k2 = 4.0 * std::f64::consts::PI * p.surface_energy / e_star;
        Self {
            e_star,
            g_star: 1.0 / inv_g,
            restitution: p.restitution,
            beta: beta(p.restitution),
            mu_s: p.sliding_friction,
            mu_r: p.rolling_friction,
            gamma: p.surface_energy,
            k_n: p.normal_stiffness,
            k_t: p.normal_stiffness * p.tangential_stiffness_ratio,
            gamma_over_e: p.surface_energy / e_star,
            jkr_k2,
            jkr_k: jkr_k2.sqrt(),
        }
    }
}

/// β = ln e / √(ln²e + π²) (seed Eq. 10, with the sign that makes the damping force oppose the
/// relative velocity when multiplied by −2√(5/6)√(S m*)); 0 for e = 1.
pub fn beta(e: f64) -> f64 {
    let l = e.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}
