//! Contour lines of a gridded field by marching squares (the 2-D case of Lorensen & Cline
//! 1987, "Marching cubes", SIGGRAPH Comput. Graph. 21(4), 163-169).
//!
//! Each grid cell is classified by which of its four corners lie at or above the level
//! (16 cases); the crossing on each cut edge is placed by linear interpolation. The two saddle
//! cases (opposite corners above) are resolved by the mean of the four corners, the usual
//! "asymptotic-free" choice: above the level, the high corners are joined. Cells with a
//! non-finite corner are skipped. The output is unordered segments, which is all a plot needs.

use crate::analysis::Grid;

/// A line piece between two points in grid coordinates (x, y).
pub type Segment = [(f64, f64); 2];

/// The segments of the contour `z = level` of `grid`.
pub fn contour_segments(grid: &Grid, level: f64) -> Vec<Segment> {
    let (nx, ny) = (grid.x.len(), grid.y.len());
    let mut out = Vec::new();
    if nx < 2 || ny < 2 || grid.z.len() != nx * ny {
        return out;
    }
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            // Corners counter-clockwise from bottom-left: (i,j), (i+1,j), (i+1,j+1), (i,j+1).
            let c = [
                (grid.x[i], grid.y[j], grid.at(i, j)),
                (grid.x[i + 1], grid.y[j], grid.at(i + 1, j)),
                (grid.x[i + 1], grid.y[j + 1], grid.at(i + 1, j + 1)),
                (grid.x[i], grid.y[j + 1], grid.at(i, j + 1)),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let above = |k: usize| c[k].2 >= level;
            let case = (0..4).fold(0u8, |acc, k| acc | (u8::from(above(k)) << k));
            // Crossing on edge e, interpolated from its lower-left end so that the two cells
            // sharing an edge compute bit-identical points.
            let cross = |e: usize| {
                const ENDS: [(usize, usize); 4] = [(0, 1), (1, 2), (3, 2), (0, 3)];
                let (a, b) = (c[ENDS[e].0], c[ENDS[e].1]);
                let t = (level - a.2) / (b.2 - a.2);
                (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
            };
            let mut seg = |e1: usize, e2: usize| out.push([cross(e1), cross(e2)]);
            // Edges: 0 bottom, 1 right, 2 top, 3 left.
            match case {
                0 | 15 => {}
                1 | 14 => seg(3, 0),
                2 | 13 => seg(0, 1),
                3 | 12 => seg(3, 1),
                4 | 11 => seg(1, 2),
                6 | 9 => seg(0, 2),
                7 | 8 => seg(2, 3),
                5 | 10 => {
                    let centre = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    // Case 5: corners 0 and 2 above. If the centre is above too, the high
                    // corners connect through the middle and the lows are cut off.
                    let high_joined = centre >= level;
                    if (case == 5) == high_joined {
                        seg(3, 2);
                        seg(0, 1);
                    } else {
                        seg(3, 0);
                        seg(1, 2);
                    }
                }
                _ => unreachable!("four corner bits"),
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::linspace;

    fn circle_field(n: usize) -> Grid {
        Grid::from_fn(linspace(-2.0, 2.0, n), linspace(-2.0, 2.0, n), |x, y| {
            x * x + y * y
        })
    }

    #[test]
    fn circle_contour_has_the_right_radius_and_length() {
        // z = x² + y², level 1: the unit circle. Linear interpolation of a quadratic along an
        // edge of length h = 0.05 misplaces the crossing by at most h²/8 · |z''| / |z'| =
        // 0.05²/8 · 2/2 ≈ 3e-4, so radius within 1e-3; the polygon's length is within
        // 1e-3 of 2π (chord error ~ h²/r per unit length).
        let segs = contour_segments(&circle_field(81), 1.0);
        assert!(segs.len() > 100);
        let mut length = 0.0;
        for [a, b] in &segs {
            for p in [a, b] {
                let r = (p.0 * p.0 + p.1 * p.1).sqrt();
                assert!((r - 1.0).abs() < 1e-3, "radius {r}");
            }
            length += ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
        }
        assert!(
            (length - 2.0 * std::f64::consts::PI).abs() < 1e-3 * 2.0 * std::f64::consts::PI,
            "length {length}"
        );
    }

    #[test]
    fn closed_contour_every_endpoint_shared() {
        // A closed curve: every segment end point is the end point of exactly one other
        // segment (bit-identical, as neighbouring cells interpolate the same edge).
        let segs = contour_segments(&circle_field(21), 1.5);
        let ends: Vec<(f64, f64)> = segs.iter().flat_map(|s| [s[0], s[1]]).collect();
        for p in &ends {
            let n = ends.iter().filter(|q| *q == p).count();
            assert_eq!(n, 2, "end point {p:?}");
        }
    }

    #[test]
    fn saddle_follows_the_centre_value() {
        // Corners 1 at (0,0) and (1,1), 0 elsewhere, centre 0.5: at level 0.4 the centre is
        // above, so the high corners join and the two cuts isolate the low corners.
        let g = Grid {
            x: vec![0.0, 1.0],
            y: vec![0.0, 1.0],
            z: vec![1.0, 0.0, 0.0, 1.0],
        };
        let s = contour_segments(&g, 0.4);
        assert_eq!(s.len(), 2);
        // Each segment cuts off one low corner: (1,0) or (0,1).
        for [a, b] in &s {
            let mid = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
            let near_low = (mid.0 > 0.5 && mid.1 < 0.5) || (mid.0 < 0.5 && mid.1 > 0.5);
            assert!(near_low, "{a:?} {b:?}");
        }
        // At level 0.6 the centre is below: the cuts isolate the high corners instead.
        for [a, b] in &contour_segments(&g, 0.6) {
            let mid = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
            let near_high = (mid.0 < 0.5 && mid.1 < 0.5) || (mid.0 > 0.5 && mid.1 > 0.5);
            assert!(near_high, "{a:?} {b:?}");
        }
    }
}
