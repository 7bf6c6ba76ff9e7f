//! Study files: the TOML schema of `studies/STUDY.md` ([`schema`]), loaded and checked in
//! full ([`checks`], [`materials`]: unknown keys with the nearest known one, wrong types,
//! values out of range, missing files, each named by file, line and column) before any
//! simulation starts, and expanded into scenarios.

pub mod checks;
pub mod materials;
pub mod schema;

pub use checks::{FIDELITY_KEYS, Located};
pub use materials::{BUILTIN_MATERIALS, MATERIAL_KEYS};
pub use schema::{GeometrySpec, Outputs, Point, Requirements};

use crate::feeder::{Fidelity, Powder, Scenario};
use checks::Ctx;
use schema::{FileDesign, FileStudy};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The embedded default study (`examples/quick.toml`), run by `studies run` without a file.
pub const DEFAULT_STUDY: &str = include_str!("../../../examples/quick.toml");

/// A checked study, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Study name.
    pub name: String,
    /// One-paragraph description.
    pub description: String,
    /// Where it came from (file path, or `<embedded quick study>`).
    pub source: String,
    /// Machine.
    pub geometry: GeometrySpec,
    /// Fidelity (preset plus overrides).
    pub fidelity: Fidelity,
    /// Materials by name.
    pub materials: BTreeMap<String, Powder>,
    /// Design points in order.
    pub points: Vec<Point>,
    /// Replicate seeds.
    pub seeds: Vec<u64>,
    /// Window requirements.
    pub requirements: Requirements,
    /// Outputs.
    pub outputs: Outputs,
    /// Fidelity override keys given in the file (reapplied when the preset changes).
    fidelity_overrides: BTreeMap<String, toml::Value>,
}

/// Loads and checks the study file at `path`.
pub fn load_study(path: &Path) -> crate::Result<Study> {
    parse_study(&read_study_file(path)?, &path.display().to_string())
}

/// The text of the study file at `path`, or why it cannot be read.
pub fn read_study_file(path: &Path) -> crate::Result<String> {
    checks::read_text(path, "study file")
}

/// The embedded quick study.
pub fn default_study() -> Study {
    parse_study(DEFAULT_STUDY, "<embedded quick study>").expect("the embedded study is valid")
}

/// Parses and checks study text; `file` names it in errors. The checks run in the file's
/// order of dependence, so the first error reported is the first a reader would fix.
pub fn parse_study(text: &str, file: &str) -> crate::Result<Study> {
    let ctx = Ctx { text, file };
    // 1. The schema: tables, keys and types.
    let raw: FileStudy = ctx.parse()?;
    let seeds = checks::seeds(&ctx, raw.study.seeds.as_deref(), raw.study.replicates)?;
    // 2. The design's points, each in range.
    let points = design_points(&ctx, &raw.design)?;
    // 3. The materials the points name.
    let materials = materials::resolve(&ctx, &points, &raw.materials)?;
    // 4. The fidelity: preset, then overrides.
    let fidelity = checks::fidelity(&ctx, &raw.fidelity)?;
    // 5. The requirements of the favourable window.
    checks::requirements(&ctx, &raw.requirements)?;
    // 6. The machine.
    let geometry = checks::geometry(&ctx, &raw.geometry)?;
    Ok(Study {
        name: raw.study.name,
        description: raw.study.description,
        source: file.to_string(),
        geometry,
        fidelity,
        materials,
        points,
        seeds,
        requirements: raw.requirements,
        outputs: raw.outputs,
        fidelity_overrides: raw.fidelity,
    })
}

/// The points of `[design]`: every combination of a full-factorial design (materials, then
/// fill levels, screw speeds and ratios), or the explicit points; each checked in range.
fn design_points(ctx: &Ctx, d: &FileDesign) -> crate::Result<Vec<Point>> {
    let points = match d.kind.as_str() {
        "full-factorial" => full_factorial(ctx, d)?,
        "points" => {
            if d.points.is_empty() {
                return Err(ctx.err(
                    "design",
                    "points",
                    "[design] kind = \"points\" needs a non-empty points list".into(),
                ));
            }
            if !d.fill_pct.is_empty() {
                return Err(ctx.err(
                    "design",
                    "fill_pct",
                    "[design] fill_pct is a full-factorial level list; with kind = \"points\" give fill_pct in each point".into(),
                ));
            }
            d.points.clone()
        }
        other => {
            return Err(ctx.err(
                "design",
                "kind",
                format!(
                    "[design] kind = \"{other}\" is not known (allowed: full-factorial, points)"
                ),
            ));
        }
    };
    for p in &points {
        ctx.range("design", "screw_rpm", p.screw_rpm, 1.0, 600.0, "rpm")?;
        ctx.range("design", "ratio", p.ratio, 0.5, 200.0, "")?;
        if let Some(f) = p.fill_pct {
            ctx.range("design", "fill_pct", f, 0.1, 100.0, "%")?;
        }
    }
    Ok(points)
}

fn full_factorial(ctx: &Ctx, d: &FileDesign) -> crate::Result<Vec<Point>> {
    for (k, v) in [
        ("screw_rpm", d.screw_rpm.len()),
        ("ratio", d.ratio.len()),
        ("material", d.material.len()),
    ] {
        if v == 0 {
            return Err(ctx.err(
                "design",
                k,
                format!("[design] {k} needs at least one level for a full-factorial design"),
            ));
        }
    }
    // Without a fill factor every point takes the fidelity's fill level.
    let fills: Vec<Option<f64>> = if d.fill_pct.is_empty() {
        vec![None]
    } else {
        d.fill_pct.iter().map(|&f| Some(f)).collect()
    };
    let mut pts = Vec::new();
    for m in &d.material {
        for &fill_pct in &fills {
            for &s in &d.screw_rpm {
                for &r in &d.ratio {
                    pts.push(Point {
                        screw_rpm: s,
                        ratio: r,
                        material: m.clone(),
                        fill_pct,
                    });
                }
            }
        }
    }
    Ok(pts)
}

impl Study {
    /// Switches to preset `name` (the `--fidelity` option); the file's other fidelity keys are
    /// dropped, because they were chosen for the file's own preset.
    pub fn with_fidelity(mut self, name: &str) -> crate::Result<Self> {
        self.fidelity = Fidelity::preset(name).ok_or_else(|| Located {
            file: "--fidelity".into(),
            line: 0,
            column: 0,
            message: checks::unknown_preset(name),
        })?;
        self.fidelity_overrides.clear();
        Ok(self)
    }

    /// The study's scenarios, in order: every design point for every seed, so scenario `i` is
    /// replicate `i / points.len()` of point `i % points.len()`; `threads` is the thread count
    /// each scenario gets.
    pub fn scenarios(&self, threads: usize) -> Vec<Scenario> {
        let mut out = Vec::new();
        for (rep, &seed) in self.seeds.iter().enumerate() {
            for p in &self.points {
                let mut fidelity = self.fidelity.clone();
                if let Some(f) = p.fill_pct {
                    fidelity.fill_pct = f;
                }
                out.push(Scenario {
                    name: scenario_name(p, rep),
                    powder: self.materials[&p.material].clone(),
                    screw_rpm: p.screw_rpm,
                    ratio: p.ratio,
                    fidelity,
                    seed,
                    threads,
                });
            }
        }
        out
    }

    /// The response-surface group of a scenario: its material, or `<material>_f<fill>` when the
    /// design varies that material's fill level (the surfaces are over screw speed and ratio,
    /// so the fill must be fixed within a group).
    pub fn group_of(&self, s: &Scenario) -> String {
        if self.fills_of(&s.powder.name).len() < 2 {
            s.powder.name.clone()
        } else {
            format!("{}_f{}", s.powder.name, num_label(s.fidelity.fill_pct))
        }
    }

    /// The groups of `group_of`, materials in name order, fill levels ascending.
    pub fn groups(&self) -> Vec<String> {
        let mut out = Vec::new();
        for m in self.materials.keys() {
            let fills = self.fills_of(m);
            if fills.len() < 2 {
                out.push(m.clone());
            } else {
                out.extend(fills.iter().map(|&f| format!("{m}_f{}", num_label(f))));
            }
        }
        out
    }

    fn fills_of(&self, material: &str) -> Vec<f64> {
        let mut fills: Vec<f64> = self
            .points
            .iter()
            .filter(|p| p.material == material)
            .map(|p| p.fill_pct.unwrap_or(self.fidelity.fill_pct))
            .collect();
        fills.sort_by(f64::total_cmp);
        fills.dedup();
        fills
    }

    /// Replicates of every design point: one per seed.
    pub fn replicates(&self) -> usize {
        self.seeds.len()
    }

    /// Default output directory: `results/<study name>`.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("results").join(file_name(&self.name))
    }
}

/// `s243_r15_poor_rep0`, or `s243_r15_poor_f3_rep0` when the design sets the fill level: the
/// point's name ([`point_name`]) and the replicate.
pub fn scenario_name(p: &Point, rep: usize) -> String {
    format!("{}_rep{rep}", point_name(p))
}

/// `s243_r15_poor`, or `s243_r15_poor_f3` when the design sets the fill level: the name of a
/// design point, which its replicates' scenario names extend with `_rep<k>`.
pub fn point_name(p: &Point) -> String {
    let fill = p
        .fill_pct
        .map_or(String::new(), |f| format!("_f{}", num_label(f)));
    format!(
        "s{}_r{}_{}{fill}",
        num_label(p.screw_rpm),
        num_label(p.ratio),
        file_name(&p.material)
    )
}

/// A number as a name part: `243`, `0p6`.
fn num_label(x: f64) -> String {
    if x.fract() == 0.0 {
        format!("{x:.0}")
    } else {
        format!("{x}").replace('.', "p")
    }
}

/// `s` with every character but ASCII letters, digits, `-` and `_` replaced by `_`: a name
/// safe as a file or directory name.
pub fn file_name(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[study]
name = "t"
seeds = [1, 2]

[design]
kind = "full-factorial"
screw_rpm = [96, 243]
ratio = [15]
material = ["poor", "mine"]

[materials.mine]
surface_energy_j_m2 = 0.05
wall_sliding_friction = 0.3

[fidelity]
preset = "quick"
feed_s = 0.5
"#;

    #[test]
    fn a_good_file_expands_into_its_scenarios() {
        let s = parse_study(GOOD, "good.toml").unwrap();
        // 2 speeds × 1 ratio × 2 materials × 2 seeds.
        let sc = s.scenarios(1);
        assert_eq!(sc.len(), 8);
        assert_eq!(sc[0].name, "s96_r15_poor_rep0");
        assert_eq!(sc[7].name, "s243_r15_mine_rep1");
        assert_eq!(s.materials["mine"].particle.surface_energy_j_m2, 0.05);
        // The wall surface energy follows the particles' when not given.
        assert_eq!(s.materials["mine"].wall.surface_energy_j_m2, 0.025);
        assert_eq!(s.materials["mine"].wall.sliding_friction, 0.3);
        assert_eq!(s.fidelity.feed_s, 0.5);
        assert_eq!(s.fidelity.name, "quick+custom");
        // --fidelity replaces the preset and drops the overrides.
        let q = s.with_fidelity("standard").unwrap();
        assert_eq!(q.fidelity, Fidelity::preset("standard").unwrap());
    }

    #[test]
    fn a_fill_factor_multiplies_the_design_and_sets_each_scenarios_fill() {
        let text = GOOD.replace("ratio = [15]", "ratio = [15]\nfill_pct = [0.6, 3]");
        let s = parse_study(&text, "fill.toml").unwrap();
        let sc = s.scenarios(1);
        // 2 speeds × 1 ratio × 2 fills × 2 materials × 2 seeds.
        assert_eq!(sc.len(), 16);
        assert_eq!(sc[0].name, "s96_r15_poor_f0p6_rep0");
        assert_eq!(sc[0].fidelity.fill_pct, 0.6);
        assert_eq!(sc[2].name, "s96_r15_poor_f3_rep0");
        assert_eq!(sc[2].fidelity.fill_pct, 3.0);
        // Everything else of the fidelity is the study's.
        assert_eq!(sc[2].fidelity.feed_s, 0.5);
        // Response surfaces are per material and fill.
        assert_eq!(s.groups(), ["mine_f0p6", "mine_f3", "poor_f0p6", "poor_f3"]);
        assert_eq!(s.group_of(&sc[2]), "poor_f3");
        // Without the factor the names, fill and groups are as before.
        let plain = parse_study(GOOD, "good.toml").unwrap();
        assert_eq!(plain.groups(), ["mine", "poor"]);
        assert_eq!(
            plain.scenarios(1)[0].fidelity.fill_pct,
            plain.fidelity.fill_pct
        );
    }

    #[test]
    fn explicit_points_may_set_their_own_fill() {
        let text = GOOD.replace(
            "kind = \"full-factorial\"\nscrew_rpm = [96, 243]\nratio = [15]\nmaterial = [\"poor\", \"mine\"]",
            "kind = \"points\"\npoints = [{ screw_rpm = 243, ratio = 10, material = \"mine\", fill_pct = 3 }, { screw_rpm = 243, ratio = 10, material = \"mine\" }]",
        );
        let s = parse_study(&text, "pts.toml").unwrap();
        let sc = s.scenarios(1);
        assert_eq!(sc[0].name, "s243_r10_mine_f3_rep0");
        assert_eq!(sc[0].fidelity.fill_pct, 3.0);
        assert_eq!(sc[1].name, "s243_r10_mine_rep0");
        assert_eq!(sc[1].fidelity.fill_pct, s.fidelity.fill_pct);
        let bad = text.replace("fill_pct = 3", "fill_pct = 300");
        let e = parse_study(&bad, "pts.toml")
            .unwrap_err()
            .located()
            .cloned()
            .unwrap();
        assert!(e.message.contains("fill_pct = 300 is out of range"), "{e}");
        let mixed = text.replace("kind = \"points\"", "kind = \"points\"\nfill_pct = [1]");
        let e = parse_study(&mixed, "pts.toml")
            .unwrap_err()
            .located()
            .cloned()
            .unwrap();
        assert!(e.message.contains("give fill_pct in each point"), "{e}");
    }

    fn err(text: &str) -> Located {
        parse_study(text, "bad.toml")
            .unwrap_err()
            .located()
            .cloned()
            .unwrap()
    }

    #[test]
    fn replicates_stand_for_seeds_one_to_n_and_are_checked() {
        let with = |line: &str| GOOD.replace("seeds = [1, 2]", line);
        let s = parse_study(&with("replicates = 3"), "r.toml").unwrap();
        assert_eq!(s.seeds, [1, 2, 3]);
        assert_eq!(s.replicates(), 3);
        // Same scenarios as the long form.
        let long = parse_study(&with("seeds = [1, 2, 3]"), "r.toml").unwrap();
        assert_eq!(s.scenarios(1), long.scenarios(1));
        // Neither key: one replicate, seed 1.
        assert_eq!(parse_study(&with(""), "r.toml").unwrap().seeds, [1]);
        // The error names the key's line (4) and column, and the allowed range.
        for bad in ["replicates = 0", "replicates = 101", "replicates = -2"] {
            let e = err(&with(bad));
            assert_eq!((e.line, e.column), (4, 1), "{e}");
            assert!(
                e.message.contains("out of range (allowed: 1 to 100)"),
                "{e}"
            );
        }
        let e = err(&with("seeds = [1, 2]\nreplicates = 2"));
        assert_eq!((e.line, e.column), (5, 1), "{e}");
        assert!(e.message.contains("either seeds or replicates"), "{e}");
        let e = err(&with("replicates = 2.5"));
        assert_eq!(e.line, 4, "{e}");
        assert!(e.message.contains("invalid type"), "{e}");
        let e = err(&with("seeds = []"));
        assert!(e.message.contains("at least one seed"), "{e}");
        let e = err(&with("seeds = [3, 5, 3]"));
        assert_eq!(e.line, 4, "{e}");
        assert!(e.message.contains("lists 3 twice"), "{e}");
        // The point name is the scenario name without its replicate.
        assert_eq!(point_name(&s.points[0]), "s96_r15_poor");
        assert_eq!(s.scenarios(1)[0].name, "s96_r15_poor_rep0");
    }

    #[test]
    fn a_law_spec_is_checked_with_its_limit_basis() {
        let with = |law: &str| {
            GOOD.replace(
                "wall_sliding_friction = 0.3",
                &format!("wall_sliding_friction = 0.3\nlaw = \"{law}\""),
            )
        };
        let s = parse_study(&with("hm_jkr+cdt+limit:thornton"), "t.toml").unwrap();
        assert_eq!(s.materials["mine"].law, "hm_jkr+cdt+limit:thornton");
        let text = with("hm_jkr+cdt+limit:coulomb");
        let line = text.lines().position(|l| l.starts_with("law = ")).unwrap() + 1;
        let e = err(&text);
        assert_eq!((e.line, e.column), (line, 1), "{e}");
        assert!(e.message.contains("`+limit:coulomb` is unknown"), "{e}");
        let e = err(&with("hertz+cdt"));
        assert!(e.message.contains("is not a known contact law"), "{e}");
    }

    #[test]
    fn an_unused_material_table_is_named_at_its_header() {
        let text = format!("{GOOD}\n[materials.spare]\nsurface_energy_j_m2 = 0.1\n");
        let header = text.lines().position(|l| l == "[materials.spare]").unwrap() + 1;
        let e = err(&text);
        assert_eq!((e.line, e.column), (header, 1), "{e}");
        assert!(
            e.message
                .contains("[materials.spare] is not used by the design"),
            "{e}"
        );
    }

    #[test]
    fn unknown_keys_name_the_nearest_known_one_with_line_and_column() {
        let e = err(&GOOD.replace("seeds = [1, 2]", "seed = [1, 2]"));
        assert_eq!((e.file.as_str(), e.line), ("bad.toml", 4), "{e}");
        assert!(e.message.contains("unknown field `seed`"), "{e}");
        assert!(e.message.contains("did you mean `seeds`"), "{e}");
        let e = err(&GOOD.replace("feed_s = 0.5", "feed_sec = 0.5"));
        assert_eq!(e.line, 18, "{e}");
        assert!(e.message.contains("did you mean `feed_s`"), "{e}");
        let e = err(&GOOD.replace("wall_sliding_friction", "wall_slidng_friction"));
        assert_eq!(e.line, 14, "{e}");
        assert!(
            e.message.contains("did you mean `wall_sliding_friction`"),
            "{e}"
        );
    }

    #[test]
    fn wrong_types_and_ranges_are_refused_with_the_allowed_values() {
        let e = err(&GOOD.replace("feed_s = 0.5", "feed_s = \"long\""));
        assert!(e.message.contains("must be a number, found string"), "{e}");
        assert_eq!(e.line, 18);
        let e = err(&GOOD.replace("surface_energy_j_m2 = 0.05", "surface_energy_j_m2 = -1"));
        assert!(e.message.contains("allowed: 0 to 10 J/m²"), "{e}");
        assert_eq!(e.line, 13);
        let e = err(&GOOD.replace("ratio = [15]", "ratio = [0]"));
        assert!(e.message.contains("ratio = 0 is out of range"), "{e}");
        let e = err(&GOOD.replace("preset = \"quick\"", "preset = \"fast\""));
        assert!(e.message.contains("allowed: quick, standard, paper"), "{e}");
        let e = err(&GOOD.replace("\"mine\"]", "\"mien\"]"));
        assert!(
            e.message.contains("[materials.mine] is not used") || e.message.contains("mien"),
            "{e}"
        );
        let e = err(&GOOD.replace("ratio = [15]", "ratio = 15"));
        assert!(e.message.contains("invalid type"), "{e}");
        assert_eq!(e.line, 9);
        let e = load_study(Path::new("/nonexistent/study.toml")).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/study.toml"), "{e}");
        let e = err(&format!("{GOOD}\n[geometry]\nscrews = \"smooth\"\n"));
        assert!(
            e.message.contains("screws = \"smooth\"")
                && e.message.contains("allowed: mesh, analytic"),
            "{e}"
        );
        let s = parse_study(
            &format!("{GOOD}\n[geometry]\nscrews = \"mesh\"\n"),
            "a.toml",
        )
        .unwrap();
        assert!(!s.geometry.analytic_screws);
        assert!(
            parse_study(GOOD, "a.toml")
                .unwrap()
                .geometry
                .analytic_screws,
            "exact screws are the default"
        );
    }

    #[test]
    fn the_example_studies_parse() {
        let q = default_study();
        // The quick preset with its measured cohesion exponent, a bed over the screws and the
        // tare at the conveyed front (examples/quick.toml).
        assert_eq!(q.fidelity.name, "quick+custom");
        assert_eq!(q.fidelity.cohesion_exponent, 0.78);
        assert_eq!(q.fidelity.fill_pct, 4.0);
        assert_eq!(q.fidelity.prime_min_g_rev, 0.1);
        let ff = parse_study(
            include_str!("../../../examples/full-factorial.toml"),
            "full-factorial.toml",
        )
        .unwrap();
        assert_eq!(ff.scenarios(1).len(), 27);
        assert_eq!(ff.materials.len(), 3);
        let two = parse_study(
            include_str!("../../../examples/hidden-effect/two-fills.toml"),
            "two-fills.toml",
        )
        .unwrap();
        let fills: Vec<f64> = two
            .scenarios(1)
            .iter()
            .map(|s| s.fidelity.fill_pct)
            .collect();
        assert_eq!(fills, [0.6, 3.0]);
    }
}
