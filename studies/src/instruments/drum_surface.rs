//! The rotating drum's observables from particle positions, as pure functions: the free
//! surface of one frame, the flowing angle fitted over its central part and the cohesive
//! index from its fluctuations between frames (GranuDrum; Lumay et al. 2012, "Measuring the
//! flowing properties of powders and grains", Powder Technol. 224, 19–27).
//!
//! Coordinates are those of the drum (`feedtwin-hoppers`): the axis is y through the origin,
//! z is up, and frames are the particles projected on the x–z plane, the plane of the
//! GranuDrum's images.
//!
//! **Interface.** The plane is cut into columns of width w centred at x_k = k w (|x_k| ≤ R − b,
//! b the boundary layer kept clear of the drum wall). In column k the local solid fraction at
//! height z is the kernel estimate
//!
//! φ_k(z) = Σ_i V_i K_w(x_i − x_k) K_d(z_i − z) / L,  K_h(u) = max(0, 1 − |u|/h) / h,
//!
//! (V_i the particle volume, L the drum's inner width, d the particle diameter): hat kernels,
//! whose copies at a lattice spacing sum to one, so a packed bed has a flat φ_k below its
//! surface. The column's bulk value φ_b is the median of φ_k over the heights from b above the
//! drum wall to one diameter below the column's topmost particle centre; the interface h_k is
//! the highest height where φ_k falls to φ_b / 2 (linear between grid points d/8 apart). For a
//! bed whose solid fraction steps from φ_b to 0 at a height H, the symmetric kernel puts that
//! crossing at H: the interface of a smoothed bed is its volume-equivalent surface. Interface
//! points within b of the drum wall are dropped.
//!
//! **Flowing angle** (per frame): θ = atan(−s) with s the least-squares slope dh/dx of the
//! interface over the columns with |x_k| ≤ f R (f = `fit_fraction`, the middle f of the
//! diameter; the GranuDrum software fits the interface around the drum's centre). A drum
//! turning with positive sense about +y lifts the bed on its −x side, so a rolling bed has
//! θ > 0. The instrument reports the mean over frames and the sample standard deviation.
//!
//! **Cohesive index**: σ_f = (1/N_c) Σ_k sqrt( Σ_j (h_k^j − ⟨h_k⟩)² / (N_f − 1) ), the mean
//! over the N_c columns whose interface is found in every one of the N_f frames of the
//! sample standard deviation of the interface height (Lumay et al. 2012 define it from these
//! fluctuations); in mm, so it compares with the instrument's length scale at any particle
//! size.

/// The columns and kernels of the interface detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceGrid {
    /// Drum inner radius R (m).
    pub radius_m: f64,
    /// Drum inner width L along the axis (m).
    pub width_m: f64,
    /// Particle diameter d (m): the vertical kernel half-width.
    pub particle_diameter_m: f64,
    /// Column width w (m): the horizontal kernel half-width and the spacing of the columns.
    pub column_m: f64,
    /// Boundary layer b kept clear of the drum wall (m).
    pub wall_layer_m: f64,
}

/// One particle projected on the plane normal to the axis: (x, z, volume), m and m³.
pub type Projected = (f64, f64, f64);

/// The interface of one frame: column centres and the height found in each (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Interface {
    /// Column centres x_k (m), increasing.
    pub x: Vec<f64>,
    /// Interface heights h_k (m), `None` where no interface is found or it lies in the wall's
    /// boundary layer.
    pub h: Vec<Option<f64>>,
}

fn hat(u: f64, h: f64) -> f64 {
    (1.0 - u.abs() / h).max(0.0) / h
}

impl SurfaceGrid {
    /// The column centres x_k = k w with |x_k| ≤ R − b.
    pub fn columns(&self) -> Vec<f64> {
        let reach = self.radius_m - self.wall_layer_m;
        let k = (reach / self.column_m).floor() as i64;
        (-k..=k).map(|k| k as f64 * self.column_m).collect()
    }

    /// The interface of the frame `points` (module docs).
    pub fn interface(&self, points: &[Projected]) -> Interface {
        let xs = self.columns();
        let (r, d, w, b) = (
            self.radius_m,
            self.particle_diameter_m,
            self.column_m,
            self.wall_layer_m,
        );
        let dz = d / 8.0;
        let h = xs
            .iter()
            .map(|&xk| {
                let near: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| (p.0 - xk).abs() < w)
                    .map(|p| (p.1, p.2 * hat(p.0 - xk, w) / self.width_m))
                    .collect();
                let top = near.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
                if !top.is_finite() {
                    return None;
                }
                let floor = -(r * r - xk * xk).max(0.0).sqrt();
                let phi = |z: f64| near.iter().map(|p| p.1 * hat(p.0 - z, d)).sum::<f64>();
                let n_bulk = ((top - d - (floor + b)) / dz).floor();
                if n_bulk < 2.0 {
                    return None;
                }
                let mut bulk: Vec<f64> = (0..=n_bulk as usize)
                    .map(|j| phi(floor + b + j as f64 * dz))
                    .collect();
                bulk.sort_by(f64::total_cmp);
                let half = 0.5 * bulk[bulk.len() / 2];
                if half <= 0.0 {
                    return None;
                }
                // Down from above the top particle to the first height at half the bulk value.
                let mut z_hi = top + d;
                let mut f_hi = phi(z_hi);
                while z_hi > floor {
                    let z = z_hi - dz;
                    let f = phi(z);
                    if f >= half {
                        let z_cross = z + dz * (f - half) / (f - f_hi);
                        let inside = (xk * xk + z_cross * z_cross).sqrt() <= r - b;
                        return inside.then_some(z_cross);
                    }
                    (z_hi, f_hi) = (z, f);
                }
                None
            })
            .collect();
        Interface { x: xs, h }
    }
}

/// The least-squares slope of `(x, h)` over the points with |x| ≤ `half_span`, or `None` with
/// fewer than three.
fn slope(iface: &Interface, half_span: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = iface
        .x
        .iter()
        .zip(&iface.h)
        .filter_map(|(&x, h)| h.filter(|_| x.abs() <= half_span + 1e-12).map(|h| (x, h)))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let mh = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxh: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - mh)).sum();
    (sxx > 0.0).then(|| sxh / sxx)
}

/// The flowing angle of one frame (degrees; module docs): the interface fitted over
/// |x| ≤ `fit_fraction` × `radius_m`. `None` when fewer than three columns there have an
/// interface.
pub fn frame_angle_deg(iface: &Interface, radius_m: f64, fit_fraction: f64) -> Option<f64> {
    slope(iface, fit_fraction * radius_m).map(|s| (-s).atan().to_degrees())
}

/// The fitted line h = a + s x over the same columns as [`frame_angle_deg`], as (a, s).
pub fn fitted_line(iface: &Interface, radius_m: f64, fit_fraction: f64) -> Option<(f64, f64)> {
    let half = fit_fraction * radius_m;
    let s = slope(iface, half)?;
    let pts: Vec<(f64, f64)> = iface
        .x
        .iter()
        .zip(&iface.h)
        .filter_map(|(&x, h)| h.filter(|_| x.abs() <= half + 1e-12).map(|h| (x, h)))
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let mh = pts.iter().map(|p| p.1).sum::<f64>() / n;
    Some((mh - s * mx, s))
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

/// The cohesive index σ_f (module docs) of `frames`, all on the same columns, in the unit of
/// the heights; with it the number of columns averaged. `None` without two frames or a
/// column found in all of them.
pub fn cohesive_index(frames: &[Interface]) -> Option<(f64, usize)> {
    let first = frames.first()?;
    if frames.len() < 2 || frames.iter().any(|f| f.x.len() != first.x.len()) {
        return None;
    }
    let sds: Vec<f64> = (0..first.x.len())
        .filter_map(|k| {
            let h: Option<Vec<f64>> = frames.iter().map(|f| f.h[k]).collect();
            h.map(|h| mean_sd(&h).1)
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
            column_m: d,
            wall_layer_m: 2.0 * d,
        }
    }

    /// Points of a simple cubic lattice of spacing `a` (x, z) filling the drum below the
    /// surface `below(x, z)`, `layers` deep along the axis, each of the volume of a sphere
    /// of diameter `d`.
    fn lattice(a: f64, d: f64, layers: usize, below: impl Fn(f64, f64) -> bool) -> Vec<Projected> {
        let v = std::f64::consts::PI * d.powi(3) / 6.0;
        let n = (R / a).ceil() as i64;
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (x, z) = (i as f64 * a, j as f64 * a);
                if x * x + z * z <= (R - 0.5 * d).powi(2) && below(x, z) {
                    out.extend(std::iter::repeat_n((x, z, v), layers));
                }
            }
        }
        out
    }

    /// A packed bed: spheres of d = 3 mm on a simple cubic lattice of spacing d with its top
    /// layer of centres at z = 6 mm. Its volume-equivalent surface is half a layer above the
    /// top centres, z = 7.5 mm (each layer holds the solid of a slab d thick); the detector
    /// finds it in every column clear of the wall within 0.02 d (the hat kernels are exact on
    /// the lattice, so the remainder is the linear interpolation).
    #[test]
    fn the_interface_of_a_packed_bed_is_its_volume_equivalent_surface() {
        let d = 0.003;
        let top = 2.0 * d;
        let bed = lattice(d, d, 6, |_, z| z <= top + 1e-9);
        let g = grid(d);
        let iface = g.interface(&bed);
        let found: Vec<(f64, f64)> = iface
            .x
            .iter()
            .zip(&iface.h)
            .filter_map(|(&x, h)| h.map(|h| (x, h)))
            .collect();
        // Every column within 0.6 R of the centre is far from the wall at this height.
        for (x, h) in iface.x.iter().zip(&iface.h) {
            assert!(x.abs() > 0.6 * R || h.is_some(), "x = {x}");
        }
        for (x, h) in &found {
            assert!((h - (top + 0.5 * d)).abs() < 0.02 * d, "x = {x}: h = {h}");
        }
        // No interface where the column holds no particle.
        assert!(g.interface(&[]).h.iter().all(Option::is_none));
    }

    /// A bed with a planar free surface at 35° (rising towards −x), the drum half full: a
    /// lattice of spacing d/4 with every point below z = −tan 35° x. The fit over the middle
    /// 50 % of the diameter recovers 35° within 0.5° (the reference is the plane itself), and
    /// the mirrored bed gives −35°.
    #[test]
    fn the_flowing_angle_of_a_planar_surface_is_its_slope() {
        let d = 0.002;
        let g = grid(d);
        for sign in [1.0, -1.0] {
            let t = (sign * 35f64).to_radians().tan();
            let bed = lattice(0.25 * d, d, 1, |x, z| z <= -t * x);
            let iface = g.interface(&bed);
            let theta = frame_angle_deg(&iface, R, 0.5).unwrap();
            println!("planar surface at {}°: fitted {theta:.3}°", sign * 35.0);
            assert!((theta - sign * 35.0).abs() < 0.5, "{theta}");
        }
        // The random version: 150 000 uniformly placed centres below the plane, a rougher
        // estimate of the same surface.
        let t = 35f64.to_radians().tan();
        let mut rng = SplitMix64::new(7);
        let v = 2.0 * R * R * L * 0.55 / 150_000.0;
        let mut bed = Vec::new();
        while bed.len() < 150_000 {
            let (x, z) = (rng.range(-R, R), rng.range(-R, R));
            if x * x + z * z <= R * R && z <= -t * x {
                bed.push((x, z, v));
            }
        }
        let theta = frame_angle_deg(&g.interface(&bed), R, 0.5).unwrap();
        println!("random bed under a 35° plane: fitted {theta:.3}°");
        assert!((theta - 35.0).abs() < 0.5, "{theta}");
    }

    /// Surfaces h_k^j = 0.01 − 0.7 x_k + σ n_kj with n_kj independent standard normal
    /// numbers (Box–Muller), σ = 0.4 mm, 400 frames of 31 columns: the cohesive index is σ.
    /// The sample deviation of 400 normal values scatters by σ / √798 = 3.5 % per column and
    /// by 0.64 % averaged over 31 columns; the tolerance is 3 %. A surface that only tilts
    /// from frame to frame by a known angle has the index of that tilt's height changes.
    #[test]
    fn the_cohesive_index_is_the_mean_sd_of_the_interface() {
        let sigma = 0.4e-3;
        let mut rng = SplitMix64::new(11);
        let mut normal = || {
            let (u, v) = (rng.uniform().max(1e-300), rng.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let x: Vec<f64> = (-15..=15).map(|k| k as f64 * 2e-3).collect();
        let frames: Vec<Interface> = (0..400)
            .map(|_| Interface {
                x: x.clone(),
                h: x.iter()
                    .map(|&x| Some(0.01 - 0.7 * x + sigma * normal()))
                    .collect(),
            })
            .collect();
        let (ci, n) = cohesive_index(&frames).unwrap();
        println!("cohesive index {:.4} mm for σ = 0.4 mm", ci * 1e3);
        assert_eq!(n, 31);
        assert!((ci / sigma - 1.0).abs() < 0.03, "{ci}");
        // Two frames tilted by ±s about x = 0: column k moves by ±s x_k, its sample sd is
        // √2 s |x_k|, the index is √2 s mean |x_k|. A column missing in one frame is dropped.
        let s = 0.05;
        let mut tilt: Vec<Interface> = [s, -s]
            .iter()
            .map(|&s| Interface {
                x: x.clone(),
                h: x.iter().map(|&x| Some(s * x)).collect(),
            })
            .collect();
        tilt[1].h[0] = None;
        let (ci, n) = cohesive_index(&tilt).unwrap();
        let expect = 2f64.sqrt() * s * x[1..].iter().map(|x| x.abs()).sum::<f64>() / 30.0;
        assert_eq!(n, 30);
        assert!(
            (ci - expect).abs() < 1e-12 * expect.max(1.0),
            "{ci} vs {expect}"
        );
        assert!(cohesive_index(&frames[..1]).is_none());
    }
}
