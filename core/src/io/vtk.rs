//! VTK output for ParaView: particles as legacy-format polydata vertices with id, radius,
//! velocity, angular velocity, species and tag; walls as triangle polydata. Files are written
//! through [`crate::io::atomic::write_atomic`], so a reader never sees a partial file.

use crate::error::Error;
use crate::io::atomic::write_atomic;
use crate::sim::Simulation;
use crate::walls::tessellate;
use std::fmt::Write as _;
use std::path::Path;

/// Writes the alive particles of `sim` to `path` (legacy VTK, ASCII polydata).
pub fn write_particles(sim: &Simulation, path: &Path) -> Result<(), Error> {
    let st = sim.particles();
    let rows: Vec<usize> = (0..st.len()).filter(|&k| st.alive[k] != 0).collect();
    let n = rows.len();
    let mut s = String::with_capacity(n * 160 + 512);
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\nfeedtwin particles t={:.9e}\nASCII\nDATASET POLYDATA",
        sim.time()
    );
    let _ = writeln!(s, "POINTS {n} double");
    for &k in &rows {
        let p = st.x[k];
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for v in 0..n {
        let _ = writeln!(s, "1 {v}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    let _ = writeln!(s, "SCALARS id int 1\nLOOKUP_TABLE default");
    for &k in &rows {
        let _ = writeln!(s, "{}", st.id[k]);
    }
    let _ = writeln!(s, "SCALARS radius double 1\nLOOKUP_TABLE default");
    for &k in &rows {
        let _ = writeln!(s, "{:e}", st.radius[k]);
    }
    let _ = writeln!(s, "SCALARS species int 1\nLOOKUP_TABLE default");
    for &k in &rows {
        let _ = writeln!(s, "{}", st.species[k]);
    }
    let _ = writeln!(s, "SCALARS tag int 1\nLOOKUP_TABLE default");
    for &k in &rows {
        let _ = writeln!(s, "{}", st.tag[k]);
    }
    let _ = writeln!(s, "SCALARS normal_force double 1\nLOOKUP_TABLE default");
    let fsum = sim.normal_force_sums();
    for &k in &rows {
        let _ = writeln!(s, "{:e}", fsum[k]);
    }
    for (name, col) in [("velocity", &st.v), ("omega", &st.omega)] {
        let _ = writeln!(s, "VECTORS {name} double");
        for &k in &rows {
            let v = col[k];
            let _ = writeln!(s, "{:e} {:e} {:e}", v[0], v[1], v[2]);
        }
    }
    write_atomic(path, s.as_bytes())
}

/// Writes every wall body of `sim`, at its current angle, to `path` as one triangle polydata
/// with a `body` cell scalar.
pub fn write_walls(sim: &Simulation, path: &Path) -> Result<(), Error> {
    let mut pts = Vec::new();
    let mut tris = Vec::new();
    let mut body_of = Vec::new();
    for (b, body) in sim.bodies().iter().enumerate() {
        let (v, t) = tessellate(body, sim.domain());
        let off = pts.len() as u32;
        pts.extend(v);
        for tri in t {
            tris.push(tri.map(|k| k + off));
            body_of.push(b);
        }
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# vtk DataFile Version 3.0\nfeedtwin walls t={:.9e}\nASCII\nDATASET POLYDATA",
        sim.time()
    );
    let _ = writeln!(s, "POINTS {} double", pts.len());
    for p in &pts {
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "POLYGONS {} {}", tris.len(), 4 * tris.len());
    for t in &tris {
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    let _ = writeln!(
        s,
        "CELL_DATA {}\nSCALARS body int 1\nLOOKUP_TABLE default",
        tris.len()
    );
    for b in &body_of {
        let _ = writeln!(s, "{b}");
    }
    write_atomic(path, s.as_bytes())
}
