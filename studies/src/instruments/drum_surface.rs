//! The rotating drum's free surface from particle positions, as pure functions: the interface
//! of one frame as a contour of the binned solid fraction, which follows steep and
//! overhanging faces; the flowing angle fitted over its middle part; the cohesive index from
//! its fluctuations between frames (GranuDrum; Lumay et al. 2012, "Measuring the flowing
//! properties of powders and grains", Powder Technol. 224, 19–27).
//!
//! Coordinates are those of the drum (`feedtwin-hoppers`): the axis is y through the origin,
//! z is up, and frames are the particles projected on the x–z plane, the plane of the
//! GranuDrum's images.
//!
//! **Solid fraction.** On a square grid of spacing c (`column_d` · d) covering the drum, the
//! local solid fraction at node (x, z) is the kernel estimate
//!
//! φ(x, z) = Σ_i V_i K_d(x_i − x) K_d(z_i − z) / L,  K_h(u) = max(0, 1 − |u|/h) / h,
//!
//! (V_i the particle volume, L the drum's inner width, d the particle diameter): hat kernels,
//! whose copies at a lattice spacing sum to one, so a packed bed has a flat φ below its
//! surface, and the same in every direction of the plane, so a face is found the same way at
//! any inclination. The bulk value φ_b is the median of φ over the nodes at least b (the
//! `wall_layer_d` boundary layer) inside the drum wall where φ exceeds a quarter of its
//! maximum.
//!
//! **Interface.** The contour φ = φ_b / 2 by marching squares (Lorensen & Cline 1987), with
//! the pieces that reach into the boundary layer (radius above R − b) left out; for a bed whose
//! solid fraction steps from φ_b to 0 across a face, the symmetric kernel puts the crossing on
//! the face, so the interface is the bed's volume-equivalent surface at any angle. The pieces
//! are joined end to end into lines and the longest line is the free surface (a cavity in the
//! bed or a cluster in flight makes a shorter, closed one). It is oriented with the solid on
//! its right: along +x for a horizontal surface with the bed below.
//!
//! **Flowing angle** (per frame): the line fitted to the interface's middle share f
//! (`fit_fraction`, by length along the interface) by orthogonal least squares (the principal
//! axis of the interface's points weighted by length, which has no preferred direction, so a
//! vertical face fits as well as a horizontal one), with direction u along the interface;
//! θ = atan2(−u_z, u_x). A drum turning with positive sense about +y lifts the bed on its −x
//! side, so a rolling bed has 0 < θ < 90°, a vertical face 90° and an overhanging one more.
//!
//! **Cohesive index**: probes cross a reference line (the speed's mean fitted line) along its
//! normal at stations c apart along it, inside the radius R − b; in each frame a probe's
//! position is the outermost crossing of the interface (the farthest from the bed), and
//! σ_f = (1/N_p) Σ_k sqrt( Σ_j (q_k^j − ⟨q_k⟩)² / (N_f − 1) ), the mean over the N_p probes
//! crossed in every one of the N_f frames of the sample standard deviation of the crossing.
//! Lumay et al. (2012) define the index as this standard deviation of the interface positions
//! over frames averaged along the interface; for a horizontal reference the probes are the
//! GranuDrum's image columns, and for a steep face they are horizontal. In mm, so it compares
//! with the instrument's length scale at any particle size.

use crate::analysis::Grid;
use std::collections::BTreeMap;

/// The grid and the wall layer of the interface detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceGrid {
    /// Drum inner radius R (m).
    pub radius_m: f64,
    /// Drum inner width L along the axis (m).
    pub width_m: f64,
    /// Particle diameter d (m): the kernels' half-width.
    pub particle_diameter_m: f64,
    /// Spacing c of the grid and of the cohesive index's probes (m).
    pub spacing_m: f64,
    /// Boundary layer b kept clear of the drum wall (m).
    pub wall_layer_m: f64,
}

/// One particle projected on the plane normal to the axis: (x, z, volume), m and m³.
pub type Projected = (f64, f64, f64);

/// The interface of one frame: a line of points (x, z) in m with the solid on its right;
/// empty when no interface is found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Interface {
    /// The points in order along the line.
    pub points: Vec<(f64, f64)>,
}

/// The solid fraction of one frame on the detector's grid, with its bulk value.
#[derive(Debug, Clone)]
pub struct Field {
    /// φ at the nodes (x along the first axis, z along the second).
    pub grid: Grid,
    /// The bulk value φ_b.
    pub bulk: f64,
}

/// A straight line: a point on it and its unit direction (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// A point on the line.
    pub centre: (f64, f64),
    /// Unit direction, along the interface (solid on its right).
    pub dir: (f64, f64),
}

impl Line {
    /// The line through `centre` at flowing angle `theta_deg` (direction (cos θ, −sin θ)).
    pub fn at_angle(centre: (f64, f64), theta_deg: f64) -> Self {
        let t = theta_deg.to_radians();
        Line {
            centre,
            dir: (t.cos(), -t.sin()),
        }
    }

    /// Its flowing angle θ = atan2(−u_z, u_x) (degrees).
    pub fn angle_deg(&self) -> f64 {
        (-self.dir.1).atan2(self.dir.0).to_degrees()
    }
}

fn hat(u: f64, h: f64) -> f64 {
    (1.0 - u.abs() / h).max(0.0) / h
}

impl SurfaceGrid {
    /// The solid fraction of the frame `points` on the grid (module docs).
    pub fn field(&self, points: &[Projected]) -> Field {
        let (r, d, c) = (self.radius_m, self.particle_diameter_m, self.spacing_m);
        let n = (r / c).ceil() as i64 + 1;
        let axis: Vec<f64> = (-n..=n).map(|k| k as f64 * c).collect();
        let m = axis.len();
        let mut z = vec![0.0; m * m];
        let reach = (d / c).ceil() as i64;
        for &(px, pz, v) in points {
            let (i0, j0) = ((px / c).round() as i64 + n, (pz / c).round() as i64 + n);
            for j in (j0 - reach).max(0)..=(j0 + reach).min(m as i64 - 1) {
                let kz = hat(pz - axis[j as usize], d);
                if kz == 0.0 {
                    continue;
                }
                for i in (i0 - reach).max(0)..=(i0 + reach).min(m as i64 - 1) {
                    let kx = hat(px - axis[i as usize], d);
                    z[j as usize * m + i as usize] += v * kx * kz / self.width_m;
                }
            }
        }
        let grid = Grid {
            x: axis.clone(),
            y: axis,
            z,
        };
        let inner = r - self.wall_layer_m;
        let inside: Vec<f64> = (0..m)
            .flat_map(|j| (0..m).map(move |i| (i, j)))
            .filter(|&(i, j)| grid.x[i].hypot(grid.y[j]) <= inner)
            .map(|(i, j)| grid.at(i, j))
            .collect();
        let max = inside.iter().copied().fold(0.0, f64::max);
        let mut bulk: Vec<f64> = inside.into_iter().filter(|&p| p > 0.25 * max).collect();
        bulk.sort_by(f64::total_cmp);
        let bulk = bulk.get(bulk.len() / 2).copied().unwrap_or(0.0);
        Field { grid, bulk }
    }

    /// The interface of `field` (module docs).
    pub fn interface(&self, field: &Field) -> Interface {
        if field.bulk <= 0.0 {
            return Interface::default();
        }
        let inner = self.radius_m - self.wall_layer_m;
        let segs: Vec<[(f64, f64); 2]> =
            crate::plot::contour_segments(&field.grid, 0.5 * field.bulk)
                .into_iter()
                .filter(|s| s.iter().all(|p| p.0.hypot(p.1) <= inner) && s[0] != s[1])
                .collect();
        let Some(mut line) = chains(&segs)
            .into_iter()
            .max_by(|a, b| length(a).total_cmp(&length(b)))
        else {
            return Interface::default();
        };
        // Solid on the right: the field is larger a step to the right of each piece.
        let h = 0.5 * self.spacing_m;
        let side: f64 = line
            .windows(2)
            .map(|w| {
                let (dx, dz) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
                let len = dx.hypot(dz);
                let (nx, nz) = (dz / len, -dx / len);
                let (mx, mz) = (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 + w[1].1));
                len * (field.at(mx + h * nx, mz + h * nz) - field.at(mx - h * nx, mz - h * nz))
            })
            .sum();
        if side < 0.0 {
            line.reverse();
        }
        Interface { points: line }
    }

    /// The interface of the frame `points`.
    pub fn interface_of(&self, points: &[Projected]) -> Interface {
        self.interface(&self.field(points))
    }
}

impl Field {
    /// φ at (x, z) by bilinear interpolation between the nodes (0 outside the grid).
    pub fn at(&self, x: f64, z: f64) -> f64 {
        let g = &self.grid;
        let c = g.x[1] - g.x[0];
        let (fx, fz) = ((x - g.x[0]) / c, (z - g.y[0]) / c);
        let (i, j) = (fx.floor(), fz.floor());
        if i < 0.0 || j < 0.0 || i as usize + 1 >= g.x.len() || j as usize + 1 >= g.y.len() {
            return 0.0;
        }
        let (tx, tz) = (fx - i, fz - j);
        let (i, j) = (i as usize, j as usize);
        (1.0 - tz) * ((1.0 - tx) * g.at(i, j) + tx * g.at(i + 1, j))
            + tz * ((1.0 - tx) * g.at(i, j + 1) + tx * g.at(i + 1, j + 1))
    }
}

fn key(p: (f64, f64)) -> (u64, u64) {
    (p.0.to_bits(), p.1.to_bits())
}

/// The segments joined end to end (marching squares gives the two cells sharing an edge the
/// same crossing, bit for bit) into lines, in the order of their first segment.
fn chains(segs: &[[(f64, f64); 2]]) -> Vec<Vec<(f64, f64)>> {
    let mut at: BTreeMap<(u64, u64), Vec<usize>> = BTreeMap::new();
    for (k, s) in segs.iter().enumerate() {
        at.entry(key(s[0])).or_default().push(k);
        at.entry(key(s[1])).or_default().push(k);
    }
    let mut used = vec![false; segs.len()];
    let mut out = Vec::new();
    for start in 0..segs.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let mut line = vec![segs[start][0], segs[start][1]];
        for forward in [true, false] {
            loop {
                let end = if forward {
                    line[line.len() - 1]
                } else {
                    line[0]
                };
                let next = at[&key(end)].iter().copied().find(|&k| !used[k]);
                let Some(k) = next else { break };
                used[k] = true;
                let s = segs[k];
                let far = if key(s[0]) == key(end) { s[1] } else { s[0] };
                if forward {
                    line.push(far);
                } else {
                    line.insert(0, far);
                }
            }
        }
        out.push(line);
    }
    out
}

fn length(line: &[(f64, f64)]) -> f64 {
    line.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// The part of `line` between the lengths `a` and `b` along it (a < b).
fn part(line: &[(f64, f64)], a: f64, b: f64) -> Vec<(f64, f64)> {
    let lerp =
        |p: (f64, f64), q: (f64, f64), t: f64| (p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1));
    let mut out = Vec::new();
    let mut s = 0.0;
    for w in line.windows(2) {
        let len = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        let (s0, s1) = (s, s + len);
        s = s1;
        if s1 < a || s0 > b || len == 0.0 {
            continue;
        }
        if out.is_empty() {
            out.push(lerp(w[0], w[1], ((a - s0) / len).max(0.0)));
        }
        out.push(lerp(w[0], w[1], ((b - s0) / len).min(1.0)));
    }
    out
}

/// The line fitted to the middle `fit_fraction` of the interface by length (module docs), or
/// `None` when that part is shorter than a hundredth of its length or degenerate.
pub fn fit(iface: &Interface, fit_fraction: f64) -> Option<Line> {
    let total = length(&iface.points);
    if total <= 0.0 {
        return None;
    }
    let mid = part(
        &iface.points,
        0.5 * (1.0 - fit_fraction) * total,
        0.5 * (1.0 + fit_fraction) * total,
    );
    let len = length(&mid);
    if mid.len() < 2 || len < 0.01 * total {
        return None;
    }
    // Moments of the line as a uniform density along each piece: ∫ p ds and ∫ p pᵀ ds.
    let (mut sx, mut sz, mut sxx, mut szz, mut sxz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for w in mid.windows(2) {
        let (a, b) = (w[0], w[1]);
        let l = (b.0 - a.0).hypot(b.1 - a.1);
        sx += l * 0.5 * (a.0 + b.0);
        sz += l * 0.5 * (a.1 + b.1);
        let second =
            |p: f64, q: f64, r: f64, s: f64| l * (2.0 * p * r + p * s + q * r + 2.0 * q * s) / 6.0;
        sxx += second(a.0, b.0, a.0, b.0);
        szz += second(a.1, b.1, a.1, b.1);
        sxz += second(a.0, b.0, a.1, b.1);
    }
    let (cx, cz) = (sx / len, sz / len);
    let (vxx, vzz, vxz) = (
        sxx / len - cx * cx,
        szz / len - cz * cz,
        sxz / len - cx * cz,
    );
    let phi = 0.5 * (2.0 * vxz).atan2(vxx - vzz);
    let mut dir = (phi.cos(), phi.sin());
    let chord = (
        mid[mid.len() - 1].0 - mid[0].0,
        mid[mid.len() - 1].1 - mid[0].1,
    );
    if dir.0 * chord.0 + dir.1 * chord.1 < 0.0 {
        dir = (-dir.0, -dir.1);
    }
    Some(Line {
        centre: (cx, cz),
        dir,
    })
}

/// The flowing angle of one frame (degrees; module docs), `None` without a fit.
pub fn frame_angle_deg(iface: &Interface, fit_fraction: f64) -> Option<f64> {
    fit(iface, fit_fraction).map(|l| l.angle_deg())
}

/// Mean and sample standard deviation of `v` (the deviation is 0 for fewer than two values).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

/// The mean of `lines` (their centres, and their directions as angles), `None` for none.
pub fn mean_line(lines: &[Line]) -> Option<Line> {
    if lines.is_empty() {
        return None;
    }
    let n = lines.len() as f64;
    let cx = lines.iter().map(|l| l.centre.0).sum::<f64>() / n;
    let cz = lines.iter().map(|l| l.centre.1).sum::<f64>() / n;
    let (ux, uz) = lines
        .iter()
        .fold((0.0, 0.0), |a, l| (a.0 + l.dir.0, a.1 + l.dir.1));
    let norm = ux.hypot(uz);
    (norm > 0.0).then(|| Line {
        centre: (cx, cz),
        dir: (ux / norm, uz / norm),
    })
}

/// The outermost crossing of `iface` with the probe through `p` along the outward normal
/// `n` of the reference: the largest q with p + q n on the interface.
fn crossing(iface: &Interface, p: (f64, f64), n: (f64, f64)) -> Option<f64> {
    // In the probe's frame: a = along the reference (u = (−n_z, n_x)... any unit normal to n),
    // q along n; a piece crosses the probe where its along-coordinate changes sign.
    let t = (n.1, -n.0);
    let local = |q: (f64, f64)| {
        let (dx, dz) = (q.0 - p.0, q.1 - p.1);
        (dx * t.0 + dz * t.1, dx * n.0 + dz * n.1)
    };
    iface
        .points
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (local(w[0]), local(w[1]));
            if (a.0 > 0.0) == (b.0 > 0.0) {
                return None;
            }
            let s = a.0 / (a.0 - b.0);
            Some(a.1 + s * (b.1 - a.1))
        })
        .max_by(f64::total_cmp)
}

/// The cohesive index σ_f (module docs) of `frames` about the reference line `reference`, with
/// probes `spacing` apart inside the radius `reach` of the axis; with it the number of probes
/// averaged. `None` without two frames or a probe crossed in all of them.
pub fn cohesive_index(
    frames: &[Interface],
    reference: &Line,
    spacing: f64,
    reach: f64,
) -> Option<(f64, usize)> {
    if frames.len() < 2 {
        return None;
    }
    let (c, u) = (reference.centre, reference.dir);
    // Outward: away from the solid, which is on the right of u.
    let n = (-u.1, u.0);
    // The reference inside the radius: |c + s u|² = reach² → s² + 2 s (c·u) + |c|² − reach².
    let cu = c.0 * u.0 + c.1 * u.1;
    let disc = cu * cu - (c.0 * c.0 + c.1 * c.1 - reach * reach);
    if disc <= 0.0 {
        return None;
    }
    let (s0, s1) = (-cu - disc.sqrt(), -cu + disc.sqrt());
    let k0 = (s0 / spacing).ceil() as i64;
    let k1 = (s1 / spacing).floor() as i64;
    let sds: Vec<f64> = (k0..=k1)
        .filter_map(|k| {
            let s = k as f64 * spacing;
            let p = (c.0 + s * u.0, c.1 + s * u.1);
            let q: Option<Vec<f64>> = frames.iter().map(|f| crossing(f, p, n)).collect();
            q.map(|q| mean_sd(&q).1)
        })
        .collect();
    (!sds.is_empty()).then(|| (sds.iter().sum::<f64>() / sds.len() as f64, sds.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use feedtwin_core::rng::SplitMix64;

    const R: f64 = 0.042;
    const L: f64 = 0.02;

    fn grid(d: f64) -> SurfaceGrid {
        SurfaceGrid {
            radius_m: R,
            width_m: L,
            particle_diameter_m: d,
            spacing_m: 0.5 * d,
            wall_layer_m: 2.0 * d,
        }
    }

    /// Points of a simple cubic lattice of spacing `a` (x, z) filling the drum where
    /// `solid(x, z)`, `layers` deep along the axis, each of the volume of a sphere of
    /// diameter `d`.
    fn lattice(a: f64, d: f64, layers: usize, solid: impl Fn(f64, f64) -> bool) -> Vec<Projected> {
        let v = std::f64::consts::PI * d.powi(3) / 6.0;
        let n = (R / a).ceil() as i64;
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (x, z) = (i as f64 * a, j as f64 * a);
                if x * x + z * z <= (R - 0.5 * d).powi(2) && solid(x, z) {
                    out.extend(std::iter::repeat_n((x, z, v), layers));
                }
            }
        }
        out
    }

    /// The solid side of the line through the origin at flowing angle θ: the right of its
    /// direction u = (cos θ, −sin θ), where p · (u_z, −u_x) ≥ 0 (a lattice point on the line,
    /// within rounding, counts as solid on all of it).
    fn below(theta_deg: f64) -> impl Fn(f64, f64) -> bool {
        let t = theta_deg.to_radians();
        move |x, z| x * (-t.sin()) + z * (-t.cos()) >= -1e-12
    }

    /// A packed bed: spheres of d = 3 mm on a simple cubic lattice of spacing d with its top
    /// layer of centres at z = 6 mm. Its volume-equivalent surface is half a layer above the
    /// top centres, z = 7.5 mm (each layer holds the solid of a slab d thick); below the top
    /// layer's centres the hat kernels sum exactly to the bulk value and above them φ falls
    /// linearly, so every interface point is at 7.5 mm within 0.02 d, and the interface runs
    /// along the surface's chord inside R − b (within two grid spacings at each end) from −x
    /// to +x (solid on its right).
    #[test]
    fn the_interface_of_a_packed_bed_is_its_volume_equivalent_surface() {
        let d = 0.003;
        let top = 2.0 * d;
        let bed = lattice(d, d, 6, |_, z| z <= top + 1e-9);
        let g = grid(d);
        let iface = g.interface_of(&bed);
        let h = top + 0.5 * d;
        for &(x, z) in &iface.points {
            assert!((z - h).abs() < 0.02 * d, "x = {x}: z = {z}");
        }
        let chord = 2.0 * ((R - 2.0 * d).powi(2) - h * h).sqrt();
        let p = &iface.points;
        assert!(p[0].0 < p[p.len() - 1].0, "oriented along +x");
        let span = p[p.len() - 1].0 - p[0].0;
        assert!(
            (span - chord).abs() < 2.0 * g.spacing_m,
            "{span} vs {chord}"
        );
        assert!(frame_angle_deg(&iface, 0.5).unwrap().abs() < 0.1);
        // No interface without particles.
        assert!(g.interface_of(&[]).points.is_empty());
    }

    /// Beds whose face through the drum's centre stands at a known angle, from a rolling
    /// surface to a vertical and an overhanging face (35°, 80°, 90°, 110°) and mirrored
    /// (−35°): lattices of spacing d/4 filling the solid side of the face. The fit over the
    /// middle 50 % of the interface recovers each angle within 0.5° (the reference is the
    /// plane itself; the remainder is the lattice's staircase). A random bed of 150 000
    /// uniformly placed centres under the 35° plane, a rougher estimate, also within 0.5°.
    #[test]
    fn the_flowing_angle_of_a_planar_face_is_its_angle_at_any_steepness() {
        let d = 0.002;
        let g = grid(d);
        for theta in [35.0, 80.0, 90.0, 110.0, -35.0] {
            let bed = lattice(0.25 * d, d, 1, below(theta));
            let iface = g.interface_of(&bed);
            let fitted = frame_angle_deg(&iface, 0.5).unwrap();
            println!("planar face at {theta}°: fitted {fitted:.3}°");
            assert!((fitted - theta).abs() < 0.5, "{theta}: {fitted}");
        }
        let mut rng = SplitMix64::new(7);
        let v = 2.0 * R * R * L * 0.55 / 150_000.0;
        let solid = below(35.0);
        let mut bed = Vec::new();
        while bed.len() < 150_000 {
            let (x, z) = (rng.range(-R, R), rng.range(-R, R));
            if x * x + z * z <= R * R && solid(x, z) {
                bed.push((x, z, v));
            }
        }
        let fitted = frame_angle_deg(&g.interface_of(&bed), 0.5).unwrap();
        println!("random bed under a 35° plane: fitted {fitted:.3}°");
        assert!((fitted - 35.0).abs() < 0.5, "{fitted}");
    }

    /// A cohesive bed's shape: a bed against the −x side of the drum whose top is a rolling
    /// surface at 30° (the solid below the 30° line through the centre) ending in a face that
    /// overhangs at 120° (the solid on the right of the 120° line through (−10 mm, 0)), the
    /// two meeting at (−7.5, 4.3) mm. Heights over columns are single-valued in x and cannot
    /// hold the overhang; the contour follows it: a vertical line at x = −12 mm crosses the
    /// interface twice (the solid between), the first quarter of the interface (on the 30°
    /// surface, 29 mm long) fits 30° within 1° and its last quarter (on the 37 mm face) 120°
    /// within 1°, the corner rounded by the kernels over about a diameter lying in neither.
    #[test]
    fn the_interface_follows_an_overhanging_face() {
        let d = 0.002;
        let g = grid(d);
        let surface = below(30.0);
        let face = |x: f64, z: f64| below(120.0)(x + 0.01, z);
        let bed = lattice(0.25 * d, d, 1, |x, z| surface(x, z) && face(x, z));
        let iface = g.interface_of(&bed);
        let total = length(&iface.points);
        let quarter = |a: f64| {
            let p = Interface {
                points: part(&iface.points, a * total, (a + 0.25) * total),
            };
            frame_angle_deg(&p, 1.0).unwrap()
        };
        let (first, last) = (quarter(0.0), quarter(0.75));
        println!("overhang: first quarter {first:.2}°, last quarter {last:.2}°");
        assert!((first - 30.0).abs() < 1.0, "{first}");
        assert!((last - 120.0).abs() < 1.0, "{last}");
        // Under the overhang a vertical line at x = −12 mm crosses the interface twice.
        let crossings = iface
            .points
            .windows(2)
            .filter(|w| (w[0].0 > -0.012) != (w[1].0 > -0.012))
            .count();
        assert_eq!(crossings, 2);
    }

    fn normal(rng: &mut SplitMix64) -> f64 {
        let (u, v) = (rng.uniform().max(1e-300), rng.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// Interfaces through the points c + s_k u + σ n_kj n̂ of a reference line at flowing
    /// angle θ (n_kj independent standard normal numbers, Box–Muller; n̂ the outward normal),
    /// σ = 0.4 mm, 400 frames of 51 points 2 mm apart (the line crosses the drum, so every
    /// probe inside the radius R lies between two points): the probes at the points measure
    /// σ n_kj exactly, so the cohesive index is σ up to sampling. The sample deviation of 400
    /// normal values scatters by σ / √798 = 3.5 % per probe and by about 0.55 % averaged over
    /// the 42 probes; the tolerance is 3 %. At 20° (a rolling surface), 75° and 115° (an overhanging
    /// face). A surface that only shifts by ±δ along the normal has the index √2 δ.
    #[test]
    fn the_cohesive_index_is_the_mean_sd_of_the_interface() {
        let sigma = 0.4e-3;
        let spacing = 2e-3;
        for theta in [20.0, 75.0, 115.0] {
            let reference = Line::at_angle((0.002, -0.001), theta);
            let (c, u) = (reference.centre, reference.dir);
            let n = (-u.1, u.0);
            let mut rng = SplitMix64::new(11);
            let frames: Vec<Interface> = (0..400)
                .map(|_| Interface {
                    points: (-25..=25)
                        .map(|k| {
                            let (s, q) = (k as f64 * spacing, sigma * normal(&mut rng));
                            (c.0 + s * u.0 + q * n.0, c.1 + s * u.1 + q * n.1)
                        })
                        .collect(),
                })
                .collect();
            let (ci, probes) = cohesive_index(&frames, &reference, spacing, R).unwrap();
            println!("{theta}°: cohesive index {:.4} mm for σ = 0.4 mm", ci * 1e3);
            let inside = (-25..=25)
                .filter(|&k| {
                    let s = k as f64 * spacing;
                    (c.0 + s * u.0).hypot(c.1 + s * u.1) <= R
                })
                .count();
            assert_eq!(probes, inside, "{theta}");
            assert!((ci / sigma - 1.0).abs() < 0.03, "{theta}: {ci}");
        }
        let reference = Line::at_angle((0.0, 0.0), 0.0);
        let delta = 0.5e-3;
        let shifted: Vec<Interface> = [delta, -delta]
            .iter()
            .map(|&q| Interface {
                points: vec![(-0.031, q), (0.031, q)],
            })
            .collect();
        let (ci, probes) = cohesive_index(&shifted, &reference, spacing, R).unwrap();
        assert_eq!(probes, 31);
        assert!((ci - 2f64.sqrt() * delta).abs() < 1e-12, "{ci}");
        assert!(cohesive_index(&shifted[..1], &reference, spacing, R).is_none());
    }
}
