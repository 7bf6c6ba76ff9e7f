//! Analytic screw walls: a closed core cylinder carrying a helical flight of rectangular axial
//! section, with the exact closest point on each, so a screw has no facets and costs two wall
//! entries per nearby particle where its mesh costs several triangles.
//!
//! # Closest point on the flight
//!
//! In the screw's frame (axial coordinate s along `axis` from `origin`, angle θ from `e1`
//! towards `e2 = axis × e1`) the flight is the union over θ ∈ [0, θ_max] of the rectangles
//! {r_c ≤ ρ ≤ R, |s − s_m(θ)| ≤ t/2} in the half-plane at angle θ, with the mid-surface
//! s_m(θ) = s₀ − hθ (h = p/2π, s₀ = L − t/2, θ_max = 2π(L − t)/p, so the flight ends flush with
//! both ends of the core). The squared distance from q = (s_q, ρ_q, φ_q) to the rectangle at
//! θ = φ_q + 2πk + Δ is
//!
//! f(Δ) = max(0, |s_q − s_m(θ)| − t/2)² + ρ_q² sin²Δ while ρ_q cos Δ lies in [r_c, R]
//! (otherwise the squared distance to the nearer end of the radial segment).
//!
//! Every point of a half-plane at angle Δ from q is at least ρ_q |sin Δ| from q, so a point of
//! the flight within `out` of q lies at |Δ| ≤ asin(out/ρ_q) of one of the turns; while that
//! window stays below π/4 both terms of f are convex on it (the first is the square of a
//! clamped linear function, the second has f'' = 2ρ_q² cos 2Δ ≥ 0 and convex pieces joined
//! with a continuous slope), so f has one minimum there, found by Newton's method safeguarded
//! by bisection. Turns whose axial gap over the window exceeds `out` are skipped; the flight's
//! end faces are the window clipped to [0, θ_max]. A window wider than π/4 (a centre within
//! 1.4 `out` of the axis, inside the core) is scanned before the same refinement.
//!
//! A flank point's normal is tilted from the axis by the helix angle atan(h/ρ), which is what
//! a mesh approximates facet by facet.

use crate::Error;
use feedtwin_contact_sdk::vec3::{self, Vec3};
use std::f64::consts::{FRAC_1_SQRT_2, PI, TAU};

/// Feature index of the core (lateral surface and end caps).
pub const CORE: u32 = 0;
/// Feature index of the flight.
pub const FLIGHT: u32 = 1;

/// A screw in its body frame: the core from `origin` along `axis` for `length`, the flight on
/// it ([module documentation](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct HelicalScrew {
    origin: Vec3,
    axis: Vec3,
    e1: Vec3,
    e2: Vec3,
    length: f64,
    core_radius: f64,
    radius: f64,
    pitch: f64,
    flight: f64,
    h: f64,
    s0: f64,
    theta_max: f64,
}

fn range_err(key: &str, value: f64, allowed: &str) -> Error {
    Error::OutOfRange {
        key: key.into(),
        value,
        allowed: allowed.into(),
    }
}

impl HelicalScrew {
    /// A screw whose core runs from `origin` along unit `axis` for `length` (m) with radius
    /// `core_radius`, and whose flight (tip radius `radius`, pitch `pitch`, axial thickness
    /// `flight`) starts at the far end at angle 0 (along unit `e1`, perpendicular to `axis`) and
    /// descends towards `origin` as the angle grows from `e1` towards `axis × e1`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        origin: Vec3,
        axis: Vec3,
        e1: Vec3,
        length: f64,
        core_radius: f64,
        radius: f64,
        pitch: f64,
        flight: f64,
    ) -> Result<Self, Error> {
        if (vec3::norm(axis) - 1.0).abs() > 1e-9 || (vec3::norm(e1) - 1.0).abs() > 1e-9 {
            return Err(range_err(
                "screw axis and e1",
                vec3::norm(axis),
                "unit vectors",
            ));
        }
        if vec3::dot(axis, e1).abs() > 1e-9 {
            return Err(range_err(
                "screw e1 · axis",
                vec3::dot(axis, e1),
                "0 (perpendicular)",
            ));
        }
        if !(core_radius > 0.0 && core_radius.is_finite()) {
            return Err(range_err("screw core radius", core_radius, "> 0 m"));
        }
        if !(radius > core_radius && radius.is_finite()) {
            return Err(range_err("screw radius", radius, "above the core radius"));
        }
        if !(flight > 0.0 && pitch > flight && pitch.is_finite()) {
            return Err(range_err(
                "screw pitch",
                pitch,
                "above the flight thickness, which is > 0",
            ));
        }
        if !(length > flight && length.is_finite()) {
            return Err(range_err(
                "screw length",
                length,
                "above the flight thickness",
            ));
        }
        Ok(Self {
            origin,
            axis,
            e1,
            e2: vec3::cross(axis, e1),
            length,
            core_radius,
            radius,
            pitch,
            flight,
            h: pitch / TAU,
            s0: length - 0.5 * flight,
            theta_max: TAU * (length - flight) / pitch,
        })
    }

    /// Core radius, tip radius, pitch, flight thickness and length (m).
    pub fn dimensions(&self) -> [f64; 5] {
        [
            self.core_radius,
            self.radius,
            self.pitch,
            self.flight,
            self.length,
        ]
    }

    /// Origin, axis and angle-zero direction.
    pub fn frame(&self) -> [Vec3; 3] {
        [self.origin, self.axis, self.e1]
    }

    /// The words a body fingerprint hashes.
    pub(crate) fn fingerprint_words(&self) -> impl Iterator<Item = u64> + '_ {
        self.origin
            .iter()
            .chain(&self.axis)
            .chain(&self.e1)
            .chain(&[
                self.length,
                self.core_radius,
                self.radius,
                self.pitch,
                self.flight,
            ])
            .map(|c| c.to_bits())
            .collect::<Vec<_>>()
            .into_iter()
    }

    /// The two ends of the axis.
    fn ends(&self) -> [Vec3; 2] {
        [self.origin, vec3::axpy(self.origin, self.length, self.axis)]
    }

    /// Largest distance of the surface from the axis through `origin` along unit `axis`, and
    /// the extent along it: the cylinder the screw sweeps turning about that axis.
    pub(crate) fn swept(&self, origin: Vec3, axis: Vec3) -> (f64, (f64, f64)) {
        let tilt = vec3::norm(vec3::cross(self.axis, axis));
        let (mut rmax, mut lo, mut hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
        for p in self.ends() {
            let d = vec3::sub(p, origin);
            let s = vec3::dot(d, axis);
            rmax = rmax.max(vec3::norm(vec3::axpy(d, -s, axis)));
            lo = lo.min(s);
            hi = hi.max(s);
        }
        // A point of the screw is within R of its axis segment, in a disc tilted by `tilt`.
        (
            rmax + self.radius,
            (lo - tilt * self.radius, hi + tilt * self.radius),
        )
    }

    /// When the axis through `origin` along unit `axis` is the screw's own: its lead per
    /// radian, the positions of its two ends along that axis (ascending) and its flight
    /// thickness.
    pub(crate) fn own_axis_lead(&self, origin: Vec3, axis: Vec3) -> Option<(f64, (f64, f64), f64)> {
        let d = vec3::sub(self.origin, origin);
        let off = vec3::norm(vec3::axpy(d, -vec3::dot(d, axis), axis));
        let tilt = vec3::norm(vec3::cross(self.axis, axis));
        if tilt > 1e-12 || off > 1e-12 * self.radius.max(self.length) {
            return None;
        }
        let a = vec3::dot(d, axis);
        let b = a + self.length * vec3::dot(self.axis, axis);
        Some((self.h, (a.min(b), a.max(b)), self.flight))
    }

    /// Box around the screw (body frame).
    pub(crate) fn bounds(&self) -> (Vec3, Vec3) {
        let [a, b] = self.ends();
        let pad = |k: usize| self.radius * (1.0 - self.axis[k] * self.axis[k]).max(0.0).sqrt();
        (
            [0, 1, 2].map(|k| a[k].min(b[k]) - pad(k)),
            [0, 1, 2].map(|k| a[k].max(b[k]) + pad(k)),
        )
    }

    /// Appends each feature within `out` of body-frame point `q` with its signed distance.
    pub(crate) fn candidates(&self, q: Vec3, out: f64, found: &mut Vec<(u32, f64)>) {
        for f in [CORE, FLIGHT] {
            if let Some((gap, _, _)) = self.nearest(f, q, out) {
                found.push((f, gap));
            }
        }
    }

    /// The closest point of feature `feature` to body-frame point `q` if it is within `out`:
    /// (signed distance, unit normal from the surface towards `q`, surface point). A point
    /// inside the solid has a negative distance to the nearest face, with that face's outward
    /// normal.
    pub fn nearest(&self, feature: u32, q: Vec3, out: f64) -> Option<(f64, Vec3, Vec3)> {
        let d = vec3::sub(q, self.origin);
        let s = vec3::dot(d, self.axis);
        let (x1, x2) = (vec3::dot(d, self.e1), vec3::dot(d, self.e2));
        let rho = (x1 * x1 + x2 * x2).sqrt();
        if s < -out || s > self.length + out {
            return None;
        }
        let local = Local { s, x1, x2, rho };
        match feature {
            CORE => self.core(&local, q, out),
            _ => self.flight_point(&local, q, out),
        }
    }

    /// Unit radial direction of `q` (e1 on the axis).
    fn radial(&self, l: &Local) -> Vec3 {
        if l.rho > 0.0 {
            vec3::scale(
                vec3::add(vec3::scale(self.e1, l.x1), vec3::scale(self.e2, l.x2)),
                1.0 / l.rho,
            )
        } else {
            self.e1
        }
    }

    fn core(&self, l: &Local, q: Vec3, out: f64) -> Option<(f64, Vec3, Vec3)> {
        let (rc, len) = (self.core_radius, self.length);
        if l.rho > rc + out {
            return None;
        }
        let u = self.radial(l);
        if (0.0..=len).contains(&l.s) && l.rho <= rc {
            // Inside: the nearest of the lateral surface and the two caps.
            let (depth, n) = [
                (rc - l.rho, u),
                (l.s, vec3::neg(self.axis)),
                (len - l.s, self.axis),
            ]
            .into_iter()
            .fold((f64::INFINITY, u), |b, c| if c.0 < b.0 { c } else { b });
            return Some((-depth, n, vec3::axpy(q, depth, n)));
        }
        let point = vec3::axpy(
            vec3::axpy(self.origin, l.s.clamp(0.0, len), self.axis),
            l.rho.min(rc),
            u,
        );
        surface(q, point, out)
    }

    /// (f, f', f'') of the squared distance at angle offset `dl` from turn `k`, whose axial
    /// offset at Δ = 0 is `uk` = s − s_m(θ_k).
    #[inline]
    fn eval(&self, l: &Local, uk: f64, dl: f64) -> (f64, f64, f64) {
        let (sn, c) = sin_cos(dl);
        let u = uk + self.h * dl;
        let ex = u.abs() - 0.5 * self.flight;
        let (g, g1, g2) = if ex > 0.0 {
            (
                ex * ex,
                2.0 * ex * u.signum() * self.h,
                2.0 * self.h * self.h,
            )
        } else {
            (0.0, 0.0, 0.0)
        };
        let (rho, proj) = (l.rho, l.rho * c);
        let (r, r1, r2) = if proj > self.radius || proj < self.core_radius {
            let e = if proj > self.radius {
                self.radius
            } else {
                self.core_radius
            };
            (
                e * e - 2.0 * e * proj + rho * rho,
                2.0 * e * rho * sn,
                2.0 * e * proj,
            )
        } else {
            let r2 = rho * rho;
            (
                r2 * sn * sn,
                2.0 * r2 * sn * c,
                2.0 * r2 * (c * c - sn * sn),
            )
        };
        (g + r, g1 + r1, g2 + r2)
    }

    /// The minimum of f over Δ ∈ [lo, hi] (convex there unless `scan`), from `x0`: (Δ, f).
    fn minimise(&self, l: &Local, uk: f64, lo: f64, hi: f64, x0: f64, scan: bool) -> (f64, f64) {
        let (mut a, mut b) = (lo, hi);
        let mut x = x0.clamp(lo, hi);
        if scan {
            // Not convex over the whole window: start from the best of a fine scan and keep
            // to the cell around it.
            const N: usize = 64;
            let w = (hi - lo) / N as f64;
            let (mut best, mut fb) = (lo, f64::INFINITY);
            for i in 0..=N {
                let t = lo + w * i as f64;
                let f = self.eval(l, uk, t).0;
                if f < fb {
                    (best, fb) = (t, f);
                }
            }
            (a, b, x) = ((best - w).max(lo), (best + w).min(hi), best);
        }
        for _ in 0..60 {
            let (f, f1, f2) = self.eval(l, uk, x);
            if f1 == 0.0 || b - a < 1e-13 {
                return (x, f);
            }
            if f1 > 0.0 {
                b = x;
                if x == lo {
                    return (x, f);
                }
            } else {
                a = x;
                if x == hi {
                    return (x, f);
                }
            }
            let newton = x - f1 / f2;
            let next = if f2 > 0.0 && newton > a && newton < b {
                newton
            } else if f1 > 0.0 && a == lo && newton <= lo {
                lo
            } else if f1 < 0.0 && b == hi && newton >= hi {
                hi
            } else {
                0.5 * (a + b)
            };
            // NOTE: a step this small moves the point by less than 10⁻¹³ of the radius, so the
            // angle and f where it was taken stand for the minimum without evaluating again.
            if (next - x).abs() < 1e-13 {
                return (x, f);
            }
            x = next;
        }
        (x, self.eval(l, uk, x).0)
    }

    fn flight_point(&self, l: &Local, q: Vec3, out: f64) -> Option<(f64, Vec3, Vec3)> {
        let (rt, t, h) = (self.radius, self.flight, self.h);
        if l.rho > rt + out {
            return None;
        }
        let phi = l.x2.atan2(l.x1);
        let ratio = if l.rho > 0.0 {
            out / l.rho
        } else {
            f64::INFINITY
        };
        // tan(asin x) = x/√(1 − x²) bounds the window from above without the arcsine, and stays
        // within π/4 up to x = sin(atan(π/4)) = 0.617.
        let (dmax, scan) = if ratio < 0.6 {
            (ratio / (1.0 - ratio * ratio).sqrt(), false)
        } else if ratio < FRAC_1_SQRT_2 {
            (ratio.asin() * (1.0 + 1e-9), false)
        } else {
            (PI, true)
        };
        // Turn k has θ_k = φ + 2πk; its mid-surface passes s at k*.
        let kc = (((self.s0 - l.s) / h - phi) / TAU).floor() as i64;
        let mut best: Option<(f64, f64, f64)> = None; // (f, Δ, θ_k)
        for k in kc - 1..=kc + 2 {
            let tk = phi + TAU * k as f64;
            let (lo, hi) = ((-dmax).max(-tk), dmax.min(self.theta_max - tk));
            if lo > hi {
                continue;
            }
            let uk = l.s - self.s0 + h * tk;
            let (ua, ub) = (uk + h * lo, uk + h * hi);
            let umin = if ua <= 0.0 && ub >= 0.0 {
                0.0
            } else {
                ua.abs().min(ub.abs())
            };
            if umin - 0.5 * t > out {
                continue;
            }
            // Over a window within π/4, |sin Δ| ≥ (2√2/π)|Δ|, so f ≥ (|u_k + hΔ| − t/2)₊² + c²Δ²
            // with c = (2√2/π)ρ, whose least value is e²c²/(h² + c²) for e = |u_k| − t/2 > 0
            // (the helicoid's normal distance, nearly): a turn past that bound is out of reach.
            // Its minimiser, with ρ for c, starts Newton's method next to the root.
            let e = uk.abs() - 0.5 * t;
            let x0 = if e > 0.0 {
                if !scan {
                    let c = (2.0 * std::f64::consts::SQRT_2 / PI) * l.rho;
                    if e * e * c * c > out * out * (h * h + c * c) * (1.0 + 1e-9) {
                        continue;
                    }
                }
                -uk.signum() * h * e / (h * h + l.rho * l.rho)
            } else {
                0.0
            };
            let (dl, f) = self.minimise(l, uk, lo, hi, x0, scan);
            if best.is_none_or(|b| f < b.0) {
                best = Some((f, dl, tk));
            }
        }
        let (f, dl, tk) = best?;
        if f > out * out * (1.0 + 1e-9) {
            return None;
        }
        let (sn, c) = sin_cos(dl);
        let dir = if l.rho > 0.0 {
            vec3::add(
                vec3::scale(self.e1, (l.x1 * c - l.x2 * sn) / l.rho),
                vec3::scale(self.e2, (l.x2 * c + l.x1 * sn) / l.rho),
            )
        } else {
            let (st, ct) = (tk + dl).sin_cos();
            vec3::add(vec3::scale(self.e1, ct), vec3::scale(self.e2, st))
        };
        let u = l.s - self.s0 + h * (tk + dl);
        let sp = if u.abs() <= 0.5 * t {
            l.s
        } else {
            l.s - u + u.signum() * 0.5 * t
        };
        let rr = (l.rho * c).clamp(self.core_radius, rt);
        let point = vec3::axpy(vec3::axpy(self.origin, sp, self.axis), rr, dir);
        if f > 1e-24 * rt * rt {
            return surface(q, point, out);
        }
        // The centre is inside the flight (dl = 0 there): the nearest of the two flanks, along
        // the helicoid's normal, and the tip.
        let u = l.s - self.s0 + h * tk;
        let radial = self.radial(l);
        let tangent = vec3::cross(self.axis, radial);
        let tilt = (l.rho * l.rho + h * h).sqrt().max(1e-300);
        let flank_n = vec3::scale(
            vec3::add(
                vec3::scale(self.axis, l.rho / tilt),
                vec3::scale(tangent, h / tilt),
            ),
            u.signum(),
        );
        let flank = ((0.5 * t - u.abs()) * l.rho / tilt, flank_n);
        let tip = (rt - l.rho, radial);
        let (depth, n) = if tip.0 < flank.0 { tip } else { flank };
        Some((-depth, n, vec3::axpy(q, depth, n)))
    }

    /// A closed triangle soup of the screw with `segments` per turn and `radial` bands across
    /// each flank, for export and tests.
    pub fn tessellate(&self, segments: usize, radial: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let n = segments.max(8);
        let mut v: Vec<Vec3> = Vec::new();
        let mut tri = Vec::new();
        let at = |s: f64, rho: f64, th: f64| {
            let (sn, c) = th.sin_cos();
            vec3::add(
                vec3::axpy(self.origin, s, self.axis),
                vec3::add(
                    vec3::scale(self.e1, rho * c),
                    vec3::scale(self.e2, rho * sn),
                ),
            )
        };
        // Core: rings at both ends and the cap centres.
        for s in [0.0, self.length] {
            for j in 0..n {
                v.push(at(s, self.core_radius, TAU * j as f64 / n as f64));
            }
        }
        let (c0, c1) = (v.len() as u32, v.len() as u32 + 1);
        v.push(self.origin);
        v.push(vec3::axpy(self.origin, self.length, self.axis));
        let n32 = n as u32;
        for j in 0..n32 {
            let k = (j + 1) % n32;
            tri.push([j, k, n32 + k]);
            tri.push([j, n32 + k, n32 + j]);
            tri.push([c0, k, j]);
            tri.push([c1, n32 + j, n32 + k]);
        }
        // Flight: its axial section swept along the helix, each flank split into `radial`
        // bands (a flank quad is twisted: split once, it is off the helicoid by up to
        // hΔρΔθ/4ρ).
        let steps = ((self.theta_max / TAU) * n as f64).ceil().max(1.0) as usize;
        let base = v.len() as u32;
        let m = radial.max(1);
        let mut section = Vec::new();
        for j in 0..=m {
            section.push((
                self.core_radius + (self.radius - self.core_radius) * j as f64 / m as f64,
                -0.5,
            ));
        }
        for j in (0..=m).rev() {
            section.push((
                self.core_radius + (self.radius - self.core_radius) * j as f64 / m as f64,
                0.5,
            ));
        }
        let ring = section.len() as u32;
        for k in 0..=steps {
            let th = self.theta_max * k as f64 / steps as f64;
            let sm = self.s0 - self.h * th;
            for &(rho, side) in &section {
                v.push(at(sm + side * self.flight, rho, th));
            }
        }
        for k in 0..steps as u32 {
            let (a, b) = (base + ring * k, base + ring * (k + 1));
            for j in 0..ring {
                let jn = (j + 1) % ring;
                tri.push([a + j, b + j, b + jn]);
                tri.push([a + j, b + jn, a + jn]);
            }
        }
        // End faces: quads between the two sides' points at the same radius.
        let (last, m) = (base + ring * steps as u32, m as u32);
        for e in [base, last] {
            for j in 0..m {
                let (a0, a1, b0, b1) = (e + j, e + j + 1, e + 2 * m + 1 - j, e + 2 * m - j);
                tri.push([a0, a1, b1]);
                tri.push([a0, b1, b0]);
            }
        }
        (v, tri)
    }
}

/// A screw along +x from `origin` with a 5 mm core, 20 mm pitch and 2 mm flight, for tests.
#[cfg(test)]
pub(crate) fn test_screw(
    origin: Vec3,
    e1: Vec3,
    length: f64,
    radius: f64,
) -> Result<HelicalScrew, Error> {
    HelicalScrew::new(
        origin,
        [1.0, 0.0, 0.0],
        e1,
        length,
        0.005,
        radius,
        0.02,
        0.002,
    )
}

/// sin and cos of `x`: Taylor series to the 17th order within π/4 (truncation below 2·10⁻¹⁷,
/// under an ulp of the result), the library's elsewhere. Newton's iterations on the flight
/// evaluate them several times per query, where the library's pair costs more than the rest
/// of the iteration.
#[inline]
fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > std::f64::consts::FRAC_PI_4 {
        return x.sin_cos();
    }
    let x2 = x * x;
    let s = x
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0
                    + x2 * (-1.0 / 5040.0
                        + x2 * (1.0 / 362_880.0
                            + x2 * (-1.0 / 39_916_800.0
                                + x2 * (1.0 / 6_227_020_800.0
                                    + x2 * (-1.0 / 1_307_674_368_000.0))))))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0
                    + x2 * (1.0 / 40_320.0
                        + x2 * (-1.0 / 3_628_800.0
                            + x2 * (1.0 / 479_001_600.0
                                + x2 * (-1.0 / 87_178_291_200.0
                                    + x2 * (1.0 / 20_922_789_888_000.0))))))));
    (s, c)
}

/// The query point in the screw's frame.
struct Local {
    s: f64,
    x1: f64,
    x2: f64,
    rho: f64,
}

/// The contact of `q` with surface point `point` if within `out`.
#[inline]
fn surface(q: Vec3, point: Vec3, out: f64) -> Option<(f64, Vec3, Vec3)> {
    let diff = vec3::sub(q, point);
    let d2 = vec3::norm2(diff);
    if d2 > out * out * (1.0 + 1e-9) {
        return None;
    }
    let dist = d2.sqrt();
    if dist < 1e-300 {
        return None;
    }
    Some((dist, vec3::scale(diff, 1.0 / dist), point))
}

#[cfg(test)]
mod tests;
