//! The machines a study file and `studies geometry` can name: the Brabender feeder and the
//! hoppers crate's vessels a feeder study can run ([`names`]), and the instruments' vessels
//! ([`instrument_names`]: the rotating drum and the rheometer, which `studies geometry`
//! shows but a feeder study refuses; an instrument study names its instrument by kind), each
//! by its builder's name, with its dimension overrides checked, built into an [`Assembly`];
//! and the facts a run reads from a built machine.

use feedtwin_geometry::{Assembly, Dimensions, Role};
use serde::{Deserialize, Serialize};

/// The machine of a study (`[geometry]`), or of a `studies geometry` command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeometrySpec {
    /// Builder name (one of [`names`]).
    pub name: String,
    /// The simplified (partial) domain with a dividing wall (Brabender only).
    pub simplified: bool,
    /// Screws as exact helical surfaces (`screws = "analytic"`) instead of triangle meshes.
    #[serde(default)]
    pub analytic_screws: bool,
    /// Dimension overrides, key → value in the key's unit.
    pub set: Vec<(String, f64)>,
}

/// The instruments' vessels with the instrument kind that runs each.
const INSTRUMENT_VESSELS: &[(&str, &str)] = &[
    ("drum", "drum"),
    (feedtwin_hoppers::rheometer::NAME, "rheometer"),
];

/// The machines a feeder study can name: the Brabender first, then the hoppers crate's
/// vessels in its order, without the instruments' vessels.
pub fn names() -> Vec<&'static str> {
    std::iter::once(feedtwin_brabender::NAME)
        .chain(
            feedtwin_hoppers::NAMES
                .iter()
                .copied()
                .filter(|n| !instrument_names().contains(n)),
        )
        .collect()
}

/// The instruments' vessels (the rotating drum, the rheometer's vessel), which
/// `studies geometry` shows and builds but a feeder study refuses.
pub fn instrument_names() -> Vec<&'static str> {
    INSTRUMENT_VESSELS.iter().map(|v| v.0).collect()
}

fn is_brabender(name: &str) -> bool {
    name == feedtwin_brabender::NAME
}

/// The default dimensions of machine `name`.
pub fn dimensions(name: &str) -> crate::Result<Dimensions> {
    if is_brabender(name) {
        Ok(feedtwin_brabender::dimensions())
    } else if feedtwin_hoppers::NAMES.contains(&name) {
        Ok(feedtwin_hoppers::dimensions(name)?)
    } else {
        Err(crate::Error::UnknownMachine {
            name: name.into(),
            feeders: names().join(", "),
            vessels: instrument_names().join(", "),
        })
    }
}

fn dims_of(spec: &GeometrySpec) -> crate::Result<Dimensions> {
    let mut d = dimensions(&spec.name)?;
    d.apply(spec.set.iter().map(|(k, v)| (k.as_str(), *v)))?;
    if spec.simplified && !is_brabender(&spec.name) {
        return Err(crate::Error::Geometry {
            key: None,
            message: format!(
                "the simplified domain applies to the {} geometry only",
                feedtwin_brabender::NAME
            ),
        });
    }
    Ok(d)
}

/// Checks a feeder study's machine: the name (an instrument's vessel is refused), the options
/// and the overrides, without building meshes.
pub fn check(spec: &GeometrySpec) -> crate::Result<()> {
    if let Some(&(name, kind)) = INSTRUMENT_VESSELS.iter().find(|v| v.0 == spec.name) {
        return Err(crate::Error::NotAFeeder {
            name: name.into(),
            feeders: names().join(", "),
            kind,
        });
    }
    dims_of(spec).map(|_| ())
}

/// Builds the machine for particles of diameter `particle_diameter_m`: clearances must exceed
/// a particle diameter where particles must pass (the builder names the pair otherwise), and
/// a mesh resolution the study does not set follows the particle size.
pub fn build(spec: &GeometrySpec, particle_diameter_m: f64) -> crate::Result<Assembly> {
    assemble(spec, Some(particle_diameter_m))
}

/// Builds the machine at its builder's own resolution and clearances, for no particular
/// particle size (what `studies geometry` shows without `--particle-mm`).
pub fn build_unsized(spec: &GeometrySpec) -> crate::Result<Assembly> {
    assemble(spec, None)
}

fn assemble(spec: &GeometrySpec, particle_m: Option<f64>) -> crate::Result<Assembly> {
    let mut d = dims_of(spec)?;
    if !is_brabender(&spec.name) {
        return Ok(feedtwin_hoppers::build(&spec.name, &d)?);
    }
    let mut opts = feedtwin_brabender::Options {
        simplified: spec.simplified,
        analytic_screws: spec.analytic_screws,
        ..Default::default()
    };
    if let Some(dp) = particle_m {
        const SEGMENTS: &str = "screw_segments";
        if !spec.set.iter().any(|(k, _)| k == SEGMENTS) {
            let screw = 1e-3 * d.get("screw_diameter_mm");
            let n = feedtwin_brabender::segments_for(screw, dp);
            d.set(SEGMENTS, n)?;
        }
        // A gap between a moving part and another surface that is narrower than a particle
        // squeezes the particle the part drives into it (it cannot pass, and a soft contact
        // lets the part ride over it): overlaps of a third of a diameter, forces 10⁴ times
        // the weight, released as speeds of metres per second. Real powder is far finer than
        // these gaps and flows through them, so each gap the study does not set is at least
        // CLEAR_SHARE particle diameters.
        for (key, base) in CLEARANCES {
            if spec.set.iter().any(|(k, _)| k == key) {
                continue;
            }
            let min_mm = CLEAR_SHARE * dp * 1e3;
            let gap = d.get(key) - base(&d);
            if gap < min_mm {
                d.set(key, base(&d) + min_mm)?;
            }
        }
        // Moving parts must clear everything by at least half a particle, so no particle
        // can wedge into a gap it does not fit through.
        opts.min_clearance_m = 0.5 * dp.min(1.0e-3);
    }
    let asm = feedtwin_brabender::build(&d, &opts)?;
    match particle_m {
        Some(dp) if !spec.set.iter().any(|(k, _)| k == BLADE_WALL_GAP) => {
            blades_clear_the_walls(asm, d, &opts, dp)
        }
        _ => Ok(asm),
    }
}

/// The key of the blades' gap to the hopper walls.
const BLADE_WALL_GAP: &str = "agitator_wall_gap_mm";

/// `asm` with the agitator's blades at least [`CLEAR_SHARE`] particle diameters `dp` from the
/// hopper. Their gap is set horizontally, and the hopper's walls slope, so the true clearance
/// between a blade's edge and a wall is about 0.84 of it (2.78 mm for the 3.3 mm of 3 mm
/// particles): a sphere a blade drives there is squeezed, and at 81 rpm (243 rpm, ratio 3)
/// such spheres were flung 90 mm above the bed at 2.2 m/s. The gap is widened in proportion
/// until the measured clearance is reached (the clearance is close to linear in it).
fn blades_clear_the_walls(
    mut asm: Assembly,
    mut d: Dimensions,
    opts: &feedtwin_brabender::Options,
    dp: f64,
) -> crate::Result<Assembly> {
    let want = CLEAR_SHARE * dp;
    for _ in 0..4 {
        let gap = feedtwin_brabender::clearances(&asm)
            .into_iter()
            .filter(|c| {
                (c.a == "hopper" && c.b == "agitator") || (c.a == "agitator" && c.b == "hopper")
            })
            .map(|c| c.gap_m)
            .fold(f64::INFINITY, f64::min);
        if !gap.is_finite() || gap >= want * (1.0 - 1e-6) {
            break;
        }
        let now = d.get(BLADE_WALL_GAP);
        // Rounded up to a hundredth of a millimetre, as a study would write it.
        d.set(BLADE_WALL_GAP, (now * want / gap * 100.0).ceil() / 100.0)?;
        asm = feedtwin_brabender::build(&d, opts)?;
    }
    Ok(asm)
}

/// Gaps at moving parts in particle diameters, when the study does not set them ([`build`]).
pub const CLEAR_SHARE: f64 = 1.1;

/// The Brabender's gaps at moving parts: each key with the part of its value that is not gap
/// (mm), so the gap is the value minus it: the flight tips to the trough and barrel, the
/// flight tips to the other screw's core, the screw ends to the back wall, the blades to the
/// screw tips and to the hopper walls.
type Base = fn(&Dimensions) -> f64;
const CLEARANCES: [(&str, Base); 5] = [
    ("barrel_clearance_mm", |_| 0.0),
    ("screw_centre_distance_mm", |d| {
        0.5 * (d.get("screw_diameter_mm") + d.get("screw_core_diameter_mm"))
    }),
    ("screw_end_gap_mm", |_| 0.0),
    ("agitator_screw_gap_mm", |_| 0.0),
    ("agitator_wall_gap_mm", |_| 0.0),
];

/// The agitator's blade count of a built machine; `None` when it has no agitator.
pub fn agitator_blades(asm: &Assembly) -> Option<u32> {
    let has_agitator = asm
        .parts
        .iter()
        .any(|p| matches!(p.role, Role::Agitator { .. }));
    let blades = asm.dims.try_get("agitator_blades")?;
    has_agitator.then(|| blades.round().max(1.0) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(name: &str, set: &[(&str, f64)]) -> GeometrySpec {
        GeometrySpec {
            name: name.into(),
            simplified: false,
            analytic_screws: true,
            set: set.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        }
    }

    /// The feeder machines are the Brabender and the hoppers crate's vessels but the
    /// instruments'; every one checks. The drum and the rheometer are refused as feeders
    /// with the instrument kind that runs them, and still build for `studies geometry`.
    #[test]
    fn every_machine_is_named_and_checks() {
        let all = names();
        assert_eq!(
            all,
            [
                "brabender",
                "cylindrical-bin",
                "conical-hopper",
                "slot-bin",
                "wedge-screw"
            ]
        );
        assert_eq!(instrument_names(), ["drum", "rheometer"]);
        for name in &all {
            check(&spec(name, &[])).unwrap();
        }
        let e = check(&spec("hopper", &[])).unwrap_err().to_string();
        assert!(e.contains("allowed: brabender, cylindrical-bin"), "{e}");
        assert!(e.contains("instrument vessels: drum, rheometer"), "{e}");
        for (name, kind) in [("drum", "drum"), ("rheometer", "rheometer")] {
            let e = check(&spec(name, &[])).unwrap_err().to_string();
            assert!(e.contains("not a feeder"), "{e}");
            assert!(e.contains(&format!("kind = \"{kind}\"")), "{e}");
            build_unsized(&spec(name, &[])).unwrap();
        }
        let e = build_unsized(&GeometrySpec {
            simplified: true,
            ..spec("cylindrical-bin", &[])
        })
        .unwrap_err();
        assert!(e.to_string().contains("brabender geometry only"), "{e}");
    }

    #[test]
    fn the_blade_count_is_the_assemblys() {
        let four = build(&spec("brabender", &[("agitator_blades", 4.0)]), 3e-3).unwrap();
        assert_eq!(agitator_blades(&four), Some(4));
        let six = build(&spec("brabender", &[]), 3e-3).unwrap();
        assert_eq!(agitator_blades(&six), Some(6));
        let bin = build(&spec("cylindrical-bin", &[]), 3e-3).unwrap();
        assert_eq!(agitator_blades(&bin), None);
    }

    /// The blades clear the sloped hopper walls by 1.1 particle diameters in true distance,
    /// not only in the horizontal gap the key sets (3.3 mm of which left 2.78 mm for 3 mm
    /// spheres), in the whole and the simplified domain; a gap the study sets is kept.
    #[test]
    fn the_agitator_clears_the_hopper_by_the_particle_share() {
        for simplified in [false, true] {
            let mut sp = spec("brabender", &[]);
            sp.simplified = simplified;
            let asm = build(&sp, 3.0e-3).unwrap();
            let gap = feedtwin_brabender::clearances(&asm)
                .into_iter()
                .filter(|c| c.a.contains("agitator") ^ c.b.contains("agitator"))
                .filter(|c| c.a == "hopper" || c.b == "hopper")
                .map(|c| c.gap_m)
                .fold(f64::INFINITY, f64::min);
            assert!(
                (CLEAR_SHARE * 3.0e-3 * (1.0 - 1e-6)..1.05 * CLEAR_SHARE * 3.0e-3).contains(&gap),
                "simplified {simplified}: {gap}"
            );
            assert!(asm.dims.get(BLADE_WALL_GAP) > CLEAR_SHARE * 3.0);
        }
        let set = build(&spec("brabender", &[(BLADE_WALL_GAP, 3.3)]), 3.0e-3).unwrap();
        assert_eq!(set.dims.get(BLADE_WALL_GAP), 3.3);
    }
}
