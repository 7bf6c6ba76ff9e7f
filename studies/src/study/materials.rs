//! The materials of a study: the built-in flowability levels and `[materials.NAME]` tables,
//! each a [`Powder`] scaled from the median powder at the 1 mm reference size, the wall's
//! surface energy following the particles' unless given, and a plugin law built once so that
//! its errors are the file's.

use super::checks::{Ctx, KeyTable, did_you_mean};
use super::schema::Point;
use crate::feeder::{Fidelity, Powder};
use std::collections::BTreeMap;

/// The built-in material levels of the seed's design (Table 5): free, intermediate and poor
/// flowing (ffc about 7, 3 and 1) through the JKR surface energy at the 1 mm reference size.
pub const BUILTIN_MATERIALS: &[(&str, f64)] =
    &[("free", 0.001), ("intermediate", 0.08), ("poor", 0.25)];

/// Material keys with ranges and units (particle–particle, then `wall_` particle–wall).
pub const MATERIAL_KEYS: &KeyTable = &[
    ("surface_energy_j_m2", 0.0, 10.0, "J/m²"),
    ("sliding_friction", 0.0, 2.0, ""),
    ("rolling_friction", 0.0, 1.0, ""),
    ("restitution", 0.01, 1.0, ""),
    ("wall_surface_energy_j_m2", 0.0, 10.0, "J/m²"),
    ("wall_sliding_friction", 0.0, 2.0, ""),
    ("wall_rolling_friction", 0.0, 1.0, ""),
    ("wall_restitution", 0.01, 1.0, ""),
    ("density_kg_m3", 100.0, 20000.0, "kg/m³"),
    ("poisson_ratio", 0.0, 0.49, ""),
    ("wall_youngs_modulus_pa", 0.0, 1.0e12, "Pa"),
];

/// The materials the design's points name, in name order; a `[materials.NAME]` table no
/// point uses is refused at its header.
pub(crate) fn resolve(
    ctx: &Ctx,
    points: &[Point],
    tables: &BTreeMap<String, BTreeMap<String, toml::Value>>,
) -> crate::Result<BTreeMap<String, Powder>> {
    let mut materials = BTreeMap::new();
    for p in points {
        if !materials.contains_key(&p.material) {
            let m = material(ctx, &p.material, tables.get(&p.material))?;
            materials.insert(p.material.clone(), m);
        }
    }
    for name in tables.keys() {
        if !materials.contains_key(name) {
            return Err(ctx.err(
                &format!("materials.{name}"),
                "",
                format!(
                    "[materials.{name}] is not used by the design (design materials: {})",
                    materials.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    }
    Ok(materials)
}

/// Material `name`: a built-in level, or its table applied over the median powder.
pub(crate) fn material(
    ctx: &Ctx,
    name: &str,
    keys: Option<&BTreeMap<String, toml::Value>>,
) -> crate::Result<Powder> {
    let table = format!("materials.{name}");
    let base = BUILTIN_MATERIALS
        .iter()
        .find(|m| m.0 == name)
        .map_or(0.001, |m| m.1);
    let mut p = Powder::median(name, base);
    let Some(keys) = keys else {
        if BUILTIN_MATERIALS.iter().any(|m| m.0 == name) {
            return Ok(p);
        }
        let hint = did_you_mean(name, BUILTIN_MATERIALS.iter().map(|m| m.0));
        return Err(ctx.err("design", "material", format!(
            "material `{name}` has no [materials.{name}] table and is not a built-in level (free, intermediate, poor){hint}"
        )));
    };
    apply(ctx, &table, &mut p, keys)?;
    Ok(p)
}

/// The keys of material table `[table]` (any of [`MATERIAL_KEYS`] and `law`) applied over
/// `p`; the wall's surface energy follows the particles' unless given, and a plugin law is
/// built once so that its errors are the file's.
pub(crate) fn apply(
    ctx: &Ctx,
    table: &str,
    p: &mut Powder,
    keys: &BTreeMap<String, toml::Value>,
) -> crate::Result<()> {
    let mut wall_gamma_set = false;
    for (k, v) in keys {
        if k == "law" {
            p.law = law_name(ctx, table, v)?;
            continue;
        }
        let x = ctx.keyed_number(table, k, v, MATERIAL_KEYS, "law")?;
        match k.as_str() {
            "surface_energy_j_m2" => p.particle.surface_energy_j_m2 = x,
            "sliding_friction" => p.particle.sliding_friction = x,
            "rolling_friction" => p.particle.rolling_friction = x,
            "restitution" => p.particle.restitution = x,
            "wall_surface_energy_j_m2" => {
                p.wall.surface_energy_j_m2 = x;
                wall_gamma_set = true;
            }
            "wall_sliding_friction" => p.wall.sliding_friction = x,
            "wall_rolling_friction" => p.wall.rolling_friction = x,
            "wall_restitution" => p.wall.restitution = x,
            "density_kg_m3" => p.density_kg_m3 = x,
            "poisson_ratio" => p.poisson_ratio = x,
            "wall_youngs_modulus_pa" => p.wall_youngs_modulus_pa = x,
            _ => unreachable!("every key of MATERIAL_KEYS is handled"),
        }
    }
    if !wall_gamma_set {
        p.wall.surface_energy_j_m2 = 0.5 * p.particle.surface_energy_j_m2;
    }
    if !crate::laws::BUILTIN.contains(&p.law.as_str()) {
        // A spec with plugins is built once here, so a missing library, an unknown parameter
        // or an ABI mismatch is reported with the file and key before any simulation.
        let f = Fidelity::preset("quick").expect("the quick preset");
        if let Err(e) = p.table(&f).and_then(|t| p.law(&t, &f).map(|_| ())) {
            return Err(ctx.err(table, "law", format!("[{table}] law = \"{}\": {e}", p.law)));
        }
    }
    Ok(())
}

/// The `law` key of `[table]`: a built-in law, a plugin, or either with effects.
fn law_name(ctx: &Ctx, table: &str, v: &toml::Value) -> crate::Result<String> {
    let toml::Value::String(s) = v else {
        return Err(ctx.err(table, "law", format!("[{table}] law must be a string")));
    };
    let unknown = |why: String| {
        ctx.err(
            table,
            "law",
            format!(
                "[{table}] law = \"{s}\" {why} (allowed: {}, each optionally followed by +limit:repulsive|net|thornton; plugin:PATH[+rolling|+cdt]; and any of them followed by +effect:PATH{{param = value}})",
                crate::laws::BUILTIN.join(", ")
            ),
        )
    };
    match crate::laws::LawSpec::parse(s) {
        Err(e) => return Err(unknown(format!("is not a valid law spec: {e}"))),
        Ok(spec) => {
            if let crate::laws::Base::Builtin(name) = &spec.base
                && !crate::laws::BUILTIN.contains(&name.as_str())
            {
                return Err(unknown("is not a known contact law".into()));
            }
        }
    }
    Ok(s.clone())
}
