//! `studies geometry`: export a geometry's parts as STL and VTK at a given time, or print its
//! dimensions, volumes, screw volumes per revolution, clearances and regions.

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use feedtwin_core::walls::mesh::{StlFormat, write_stl};
use feedtwin_core::walls::tessellate;
use feedtwin_core::{Simulation, SimulationBuilder};
use feedtwin_geometry::{Assembly, Role};
use feedtwin_studies::feeder::{Fidelity, Powder};
use feedtwin_studies::machines::{self, GeometrySpec};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The machine a geometry subcommand builds.
#[derive(clap::Args)]
pub struct MachineArgs {
    /// Geometry: a feeder machine a study can name (the Brabender feeder or a vessel) or an
    /// instrument's vessel (drum, rheometer); an unknown name lists both.
    name: String,
    /// Override a dimension, e.g. `--set screw_pitch_mm=25` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Brabender: the simplified domain with the dividing wall.
    #[arg(long)]
    simplified: bool,
    /// Brabender: mesh the screws and trough as a study with particles of this diameter
    /// (mm) does (the coarsest tessellation within 2 % of a diameter of the true circles)
    /// instead of the 64-segment default; `--set screw_segments=N` still wins.
    #[arg(long, value_name = "MM")]
    particle_mm: Option<f64>,
    /// Brabender: the screws as a study's `screws` key builds them: `analytic` (the default;
    /// exact helical surfaces, exported as a 64-segment tessellation of them) or `mesh`
    /// (triangle meshes).
    #[arg(long, value_name = "KIND", value_parser = ["analytic", "mesh"])]
    screws: Option<String>,
}

impl MachineArgs {
    /// Whether the screws are exact helical surfaces.
    fn analytic_screws(&self) -> bool {
        self.screws.as_deref() != Some("mesh")
    }
}

/// Geometry subcommands.
#[derive(Subcommand)]
pub enum GeometryCmd {
    /// Write every part as STL and VTK (rotating parts at their angle at --time), and the
    /// regions as boxes (regions.vtk), for ParaView.
    ///
    /// Example: `studies geometry export brabender --time 0.1 --screw-rpm 243 --out geo`
    Export {
        #[command(flatten)]
        machine: MachineArgs,
        /// Time (s) at which rotating parts are drawn.
        #[arg(long, default_value_t = 0.0)]
        time: f64,
        /// Screw speed (rpm).
        #[arg(long, default_value_t = 243.0)]
        screw_rpm: f64,
        /// Screw:agitator speed ratio.
        #[arg(long, default_value_t = 15.0)]
        ratio: f64,
        /// Drum speed (rpm).
        #[arg(long, default_value_t = 10.0)]
        rotor_rpm: f64,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print dimensions (with units, ranges and sources), volumes, screw volumes per
    /// revolution, smallest clearances with the pair, and region sizes.
    ///
    /// Example: `studies geometry info brabender --set screw_centre_distance_mm=17`
    Info {
        #[command(flatten)]
        machine: MachineArgs,
    },
}

/// The overrides as (key, value) pairs.
fn parse_sets(sets: &[String]) -> Result<Vec<(String, f64)>> {
    sets.iter()
        .map(|s| {
            let (k, v) = s
                .split_once('=')
                .with_context(|| format!("--set `{s}`: expected KEY=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("--set `{s}`: `{v}` is not a number"))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

/// The machine of the arguments, from the studies' machine list: with `--particle-mm` as a
/// study with particles of that size builds it, otherwise at the builder's own resolution.
fn assembly(m: &MachineArgs) -> Result<Assembly> {
    let brabender = m.name == feedtwin_brabender::NAME;
    for (set, flag) in [
        (m.particle_mm.is_some(), "--particle-mm"),
        (m.screws.is_some(), "--screws"),
        (m.simplified, "--simplified"),
    ] {
        if set && !brabender {
            bail!("{flag} applies to the brabender geometry only");
        }
    }
    let spec = GeometrySpec {
        name: m.name.clone(),
        simplified: m.simplified,
        analytic_screws: m.analytic_screws(),
        set: parse_sets(&m.sets)?,
    };
    match m.particle_mm {
        Some(dp) => {
            if !(dp.is_finite() && (0.05..=20.0).contains(&dp)) {
                bail!("--particle-mm {dp}: expected a particle diameter in 0.05-20 mm");
            }
            Ok(machines::build(&spec, 1e-3 * dp)?)
        }
        None => Ok(machines::build_unsized(&spec)?),
    }
}

/// An engine holding only `body`, so that core's wall writer draws it.
fn engine_of(body: feedtwin_core::Body, domain: feedtwin_core::Aabb) -> Result<Simulation> {
    let f = Fidelity::preset("quick").context("the quick fidelity preset")?;
    let powder = Powder::median("free", 0.001);
    let table = powder.table(&f)?;
    let law = powder.law(&table, &f)?;
    let mut sim = SimulationBuilder::new(table, law, domain, f.dt_s).build()?;
    sim.add_body(body)?;
    Ok(sim)
}

/// Runs a geometry subcommand.
pub fn run(cmd: GeometryCmd) -> Result<()> {
    match cmd {
        GeometryCmd::Export {
            machine,
            time,
            screw_rpm,
            ratio,
            rotor_rpm,
            out,
        } => {
            let a = assembly(&machine)?;
            std::fs::create_dir_all(&out).with_context(|| format!("{}", out.display()))?;
            for p in &a.parts {
                let omega = p.omega(screw_rpm, ratio, rotor_rpm);
                let mut body = p.body(0, omega);
                body.set_angle(omega * time);
                let (v, t) = tessellate(&body, &a.domain);
                let stl = out.join(format!("{}.stl", p.name));
                write_stl(&stl, &v, &t, StlFormat::Binary)?;
                let vtk = out.join(format!("{}.vtk", p.name));
                feedtwin_core::io::vtk::write_walls(&engine_of(body, a.domain)?, &vtk)?;
                println!(
                    "{} ({} triangles, angle {:.4} rad)",
                    stl.display(),
                    t.len(),
                    omega * time
                );
            }
            write_regions(&out.join("regions.vtk"), &a)?;
            println!("{}", out.join("regions.vtk").display());
            Ok(())
        }
        GeometryCmd::Info { machine } => {
            let a = assembly(&machine)?;
            print!("{}", info(&a, machine.simplified)?);
            Ok(())
        }
    }
}

/// Regions as hexahedra with a `region` cell index, named in the file's title line order.
fn write_regions(path: &Path, a: &Assembly) -> Result<()> {
    let names: Vec<&str> = a.regions.iter().map(|r| r.name.as_str()).collect();
    let mut s = format!(
        "# vtk DataFile Version 3.0\nfeedtwin regions: {}\nASCII\nDATASET UNSTRUCTURED_GRID\n",
        names.join(" ")
    );
    let _ = writeln!(s, "POINTS {} double", 8 * a.regions.len());
    for r in &a.regions {
        let (lo, hi) = (r.aabb.min, r.aabb.max);
        for (i, j, k) in [
            (0, 0, 0),
            (1, 0, 0),
            (1, 1, 0),
            (0, 1, 0),
            (0, 0, 1),
            (1, 0, 1),
            (1, 1, 1),
            (0, 1, 1),
        ] {
            let c = |b: usize, m: usize| if b == 1 { hi[m] } else { lo[m] };
            let _ = writeln!(s, "{:e} {:e} {:e}", c(i, 0), c(j, 1), c(k, 2));
        }
    }
    let n = a.regions.len();
    let _ = writeln!(s, "CELLS {n} {}", 9 * n);
    for r in 0..n {
        let b = 8 * r;
        let _ = writeln!(
            s,
            "8 {} {} {} {} {} {} {} {}",
            b,
            b + 1,
            b + 2,
            b + 3,
            b + 4,
            b + 5,
            b + 6,
            b + 7
        );
    }
    let _ = writeln!(s, "CELL_TYPES {n}");
    for _ in 0..n {
        s.push_str("12\n");
    }
    let _ = writeln!(
        s,
        "CELL_DATA {n}\nSCALARS region int 1\nLOOKUP_TABLE default"
    );
    for r in 0..n {
        let _ = writeln!(s, "{r}");
    }
    feedtwin_core::io::atomic::write_atomic(path, s.as_bytes())?;
    Ok(())
}

fn info(a: &Assembly, simplified: bool) -> Result<String> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "geometry {}{}",
        a.name,
        if simplified {
            " (simplified domain)"
        } else {
            ""
        }
    );
    let _ = writeln!(s, "\ndimensions:");
    for d in a.dims.iter() {
        let _ = writeln!(
            s,
            "  {:<28} {:>10} {:<4} [{} .. {}]  {}",
            d.key, d.value, d.unit, d.min, d.max, d.doc
        );
    }
    let _ = writeln!(s, "\nparts:");
    for p in &a.parts {
        let surface = match &p.shape {
            feedtwin_core::Shape::Mesh(m) => format!("{} triangles", m.triangles().len()),
            feedtwin_core::Shape::Screw(_) => "exact helical surface".into(),
            feedtwin_core::Shape::Plane { .. } => "plane".into(),
            feedtwin_core::Shape::Cylinder { .. } => "cylinder".into(),
        };
        let _ = writeln!(s, "  {:<14} {:?}, {surface}", p.name, p.role);
    }
    let _ = writeln!(s, "\nvolumes:");
    let _ = writeln!(
        s,
        "  full (fill-level reference)  {:.4} L",
        a.full_volume_m3 * 1e3
    );
    if a.name == feedtwin_brabender::NAME {
        let l = feedtwin_brabender::Layout::new(&a.dims)?;
        let half = if simplified { l.yd } else { 0.5 * l.w };
        let v = feedtwin_brabender::volumes(&l, half);
        let _ = writeln!(
            s,
            "  bottom section               {:.4} L",
            v.bottom_m3 * 1e3
        );
        let _ = writeln!(
            s,
            "  extension                    {:.4} L",
            v.extension_m3 * 1e3
        );
        let _ = writeln!(
            s,
            "  barrel (screws included)     {:.4} L",
            v.barrel_m3 * 1e3
        );
        let sv = feedtwin_brabender::screw_volumes(&l);
        let _ = writeln!(s, "\nper screw and revolution:");
        let _ = writeln!(
            s,
            "  swept (π/4)(D²−dc²)p         {:.4} cm³",
            sv.swept_m3 * 1e6
        );
        let _ = writeln!(
            s,
            "  flight                       {:.4} cm³",
            sv.flight_m3 * 1e6
        );
        let _ = writeln!(
            s,
            "  free (from the mesh)         {:.4} cm³ (both screws {:.4} cm³)",
            sv.free_m3 * 1e6,
            2.0 * sv.free_m3 * 1e6
        );
    }
    // The clearance search reads the Brabender's layout: the other machines (the wedge screw,
    // the bins, the drum, the rheometer) have none.
    let c = if a.name == feedtwin_brabender::NAME {
        feedtwin_brabender::clearances(a)
    } else {
        Vec::new()
    };
    if !c.is_empty() {
        let _ = writeln!(
            s,
            "\nclearances (moving parts; agitator over one blade period):"
        );
        let mut c = c;
        c.sort_by(|x, y| x.gap_m.total_cmp(&y.gap_m));
        for x in &c {
            if x.gap_m.is_finite() {
                let _ = writeln!(s, "  {:<10} – {:<14} {:.3} mm", x.a, x.b, x.gap_m * 1e3);
            } else {
                let _ = writeln!(s, "  {:<10} – {:<14} > 6 mm", x.a, x.b);
            }
        }
    }
    let _ = writeln!(s, "\nregions (m):");
    for r in &a.regions {
        let e = r.aabb.extent();
        let _ = writeln!(
            s,
            "  {:<13} [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}]  {:.1} × {:.1} × {:.1} mm",
            r.name,
            r.aabb.min[0],
            r.aabb.min[1],
            r.aabb.min[2],
            r.aabb.max[0],
            r.aabb.max[1],
            r.aabb.max[2],
            e[0] * 1e3,
            e[1] * 1e3,
            e[2] * 1e3
        );
    }
    for k in &a.sinks {
        let _ = writeln!(s, "  sink {:<8} {:?}", k.name, k.region);
    }
    let d = a.domain;
    let _ = writeln!(
        s,
        "  domain        [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}]",
        d.min[0], d.min[1], d.min[2], d.max[0], d.max[1], d.max[2]
    );
    if a.parts.iter().any(|p| p.role == Role::Gate) {
        let _ = writeln!(s, "  gate opens at {:?} s", a.gate_open_time());
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use feedtwin_core::walls::Shape;

    fn triangles(a: &Assembly, part: &str) -> usize {
        let p = a.parts.iter().find(|p| p.name == part).unwrap();
        match &p.shape {
            Shape::Mesh(m) => m.triangles().len(),
            _ => panic!("{part} is not a mesh"),
        }
    }

    fn args(name: &str, sets: &[&str], particle_mm: Option<f64>) -> MachineArgs {
        MachineArgs {
            name: name.into(),
            sets: sets.iter().map(|s| s.to_string()).collect(),
            simplified: false,
            particle_mm,
            screws: Some("mesh".into()),
        }
    }

    fn build(sets: &[&str], particle_mm: Option<f64>) -> Result<Assembly> {
        assembly(&args("brabender", sets, particle_mm))
    }

    /// Every machine but the Brabender is shown without the Brabender's clearance search:
    /// the instruments' vessels (the rheometer's blade a rotor), the bins and the wedge screw.
    #[test]
    fn every_machine_is_shown() {
        let names = machines::names()
            .into_iter()
            .chain(machines::instrument_names());
        for name in names.filter(|&n| n != feedtwin_brabender::NAME) {
            let a = assembly(&MachineArgs {
                screws: None,
                ..args(name, &[], None)
            })
            .unwrap();
            let text = info(&a, false).unwrap();
            assert!(text.starts_with(&format!("geometry {name}")), "{text}");
            assert!(!text.contains("clearances"), "{text}");
        }
    }

    #[test]
    fn a_particle_size_exports_the_mesh_a_run_uses() {
        // 3 mm particles on the 20 mm screws: 32 segments per turn (segments_for), the mesh
        // of a quick or standard run; without a size the 64-segment default. A size also
        // widens the gaps at moving parts to 1.1 particle diameters (machines::build), so the
        // unsized builds compared with it are given the same gaps.
        let sized = build(&[], Some(3.0)).unwrap();
        let gaps: Vec<String> = [
            "barrel_clearance_mm",
            "screw_centre_distance_mm",
            "screw_end_gap_mm",
            "agitator_screw_gap_mm",
            "agitator_wall_gap_mm",
        ]
        .iter()
        .map(|k| format!("{k}={}", sized.dims.get(k)))
        .collect();
        let with_gaps = |segments: &str| {
            let mut sets: Vec<&str> = gaps.iter().map(String::as_str).collect();
            sets.push(segments);
            build(&sets, None).unwrap()
        };
        let explicit = with_gaps("screw_segments=32");
        let default = with_gaps("screw_segments=64");
        for part in ["screw_0", "trough"] {
            assert_eq!(
                triangles(&sized, part),
                triangles(&explicit, part),
                "{part}"
            );
        }
        assert!(triangles(&default, "screw_0") > triangles(&sized, "screw_0"));
        // An explicit resolution wins over the particle size.
        let both = build(&["screw_segments=64"], Some(3.0)).unwrap();
        assert_eq!(triangles(&both, "screw_0"), triangles(&default, "screw_0"));
        let e = build(&[], Some(300.0)).unwrap_err().to_string();
        assert!(
            e.contains("--particle-mm 300") && e.contains("0.05-20 mm"),
            "{e}"
        );
        let e = assembly(&args("drum", &[], Some(3.0))).unwrap_err();
        assert!(e.to_string().contains("brabender geometry only"), "{e}");
        // Exact screws export as the tessellation of their surface, with or without a size.
        for dp in [None, Some(3.0)] {
            let a = assembly(&MachineArgs {
                screws: None,
                ..args("brabender", &[], dp)
            })
            .unwrap();
            let p = a.part("screw_0").unwrap();
            assert!(matches!(p.shape, Shape::Screw(_)));
            let (_, t) = tessellate(&p.body(0, 1.0), &a.domain);
            assert!(t.len() > 1000, "{} triangles", t.len());
        }
        // `info` says which kind of surface each screw is.
        let line = |a: &Assembly| {
            info(a, false)
                .unwrap()
                .lines()
                .find(|l| l.trim_start().starts_with("screw_0"))
                .unwrap()
                .to_string()
        };
        let exact = assembly(&MachineArgs {
            screws: None,
            ..args("brabender", &[], None)
        })
        .unwrap();
        assert!(
            line(&exact).ends_with("exact helical surface"),
            "{}",
            line(&exact)
        );
        assert!(line(&default).ends_with("triangles"), "{}", line(&default));
    }
}
