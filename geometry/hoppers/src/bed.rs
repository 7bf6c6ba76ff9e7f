//! A particle bed from a CSV file (x, y, z, radius in metres, one sphere a line; an optional
//! header line naming those four columns), so that a discharge can start from a bed settled
//! elsewhere, by another code, and be reproduced exactly.

use feedtwin_core::{Simulation, SphereSpec, Vec3};
use feedtwin_geometry::GeometryError;
use std::path::Path;

/// One sphere of a bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedSphere {
    /// Centre (m).
    pub position: Vec3,
    /// Radius (m).
    pub radius: f64,
}

const COLUMNS: [&str; 4] = ["x", "y", "z", "radius"];

/// Parses CSV text; `path` names the source in errors.
pub fn parse(path: &str, text: &str) -> Result<Vec<BedSphere>, GeometryError> {
    let err = |line: usize, column: usize, message: String| GeometryError::Csv {
        path: path.to_string(),
        line,
        column,
        message,
    };
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim();
        if s.is_empty() || s.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = s.split(',').map(str::trim).collect();
        if out.is_empty() && fields.iter().any(|f| f.parse::<f64>().is_err()) {
            // A header: it must name the four columns in order.
            let names: Vec<String> = fields.iter().map(|f| f.to_ascii_lowercase()).collect();
            if let Some(c) = (0..4).find(|&c| names.get(c).map(String::as_str) != Some(COLUMNS[c]))
            {
                return Err(err(
                    line,
                    c + 1,
                    format!(
                        "expected the header `x,y,z,radius` (metres) or a number, found `{}`",
                        fields.get(c).unwrap_or(&"")
                    ),
                ));
            }
            continue;
        }
        if fields.len() != 4 {
            return Err(err(
                line,
                fields.len().min(4) + 1,
                format!("expected 4 columns x,y,z,radius, found {}", fields.len()),
            ));
        }
        let mut v = [0.0; 4];
        for (c, f) in fields.iter().enumerate() {
            v[c] = f
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        c + 1,
                        format!("`{f}` is not a finite number ({})", COLUMNS[c]),
                    )
                })?;
        }
        if v[3] <= 0.0 {
            return Err(err(line, 4, format!("radius {} must be positive", v[3])));
        }
        out.push(BedSphere {
            position: [v[0], v[1], v[2]],
            radius: v[3],
        });
    }
    Ok(out)
}

/// Reads a bed file.
pub fn read(path: impl AsRef<Path>) -> Result<Vec<BedSphere>, GeometryError> {
    let p = path.as_ref();
    let text = std::fs::read_to_string(p).map_err(|e| GeometryError::Io {
        path: p.display().to_string(),
        message: e.to_string(),
    })?;
    parse(&p.display().to_string(), &text)
}

/// Adds the bed's spheres at rest, in file order (so ids follow the file), with `density`
/// (kg/m³) and `species`; returns how many were added.
pub fn place(
    sim: &mut Simulation,
    bed: &[BedSphere],
    density: f64,
    species: u16,
) -> Result<usize, GeometryError> {
    sim.reserve(bed.len());
    for (k, s) in bed.iter().enumerate() {
        sim.add_sphere(&SphereSpec::at_rest(s.position, s.radius, density, species))
            .map_err(|e| GeometryError::Inconsistent {
                geometry: "bed".into(),
                message: format!("sphere {} (data line {}): {e}", k, k + 1),
            })?;
    }
    Ok(bed.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_bed_with_header_and_names_bad_cells() {
        let ok = parse(
            "bed.csv",
            "x,y,z,radius\n0,0,0.01,0.001\n# comment\n0.002,0,0.01,1e-3\n",
        )
        .unwrap();
        assert_eq!(ok.len(), 2);
        assert_eq!(ok[1].position, [0.002, 0.0, 0.01]);
        let e = parse("bed.csv", "x,y,z,radius\n0,0,0.01,0.001\n0,zz,0,0.001\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "bed.csv:3:2: `zz` is not a finite number (y)"
        );
        let e = parse("bed.csv", "0,0,0.01\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "bed.csv:1:4: expected 4 columns x,y,z,radius, found 3"
        );
        let e = parse("bed.csv", "x,y,r,radius\n").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("bed.csv:1:3: expected the header"),
            "{e}"
        );
        let e = parse("bed.csv", "0,0,0,-1\n").unwrap_err();
        assert!(e.to_string().starts_with("bed.csv:1:4: radius -1"), "{e}");
        let e = read("/nonexistent/bed.csv").unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/bed.csv: "), "{e}");
    }
}
