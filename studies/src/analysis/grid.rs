//! Response predictions on a regular grid of operating conditions, for contour maps and the
//! operating window.

use super::ResponseSurface;

/// Values on a regular grid: `z[j * x.len() + i]` is the value at `(x[i], y[j])`.
///
/// In the studies `x` is the screw speed (rpm) and `y` the screw:agitator ratio (-).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// First axis (ascending), e.g. screw speed in rpm.
    pub x: Vec<f64>,
    /// Second axis (ascending), e.g. screw:agitator ratio.
    pub y: Vec<f64>,
    /// Values, row-major over `y` (one row per `y`).
    pub z: Vec<f64>,
}

impl Grid {
    /// A grid holding `f(x, y)` at every node.
    pub fn from_fn(x: Vec<f64>, y: Vec<f64>, mut f: impl FnMut(f64, f64) -> f64) -> Self {
        let mut z = Vec::with_capacity(x.len() * y.len());
        for &yj in &y {
            for &xi in &x {
                z.push(f(xi, yj));
            }
        }
        Self { x, y, z }
    }

    /// Value at node (i along x, j along y).
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.z[j * self.x.len() + i]
    }

    /// Smallest and largest finite value (`None` if there is none).
    pub fn range(&self) -> Option<(f64, f64)> {
        self.z
            .iter()
            .filter(|v| v.is_finite())
            .fold(None, |acc, &v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            })
    }
}

/// `n` evenly spaced values from `lo` to `hi` inclusive (`[lo]` for n = 1).
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![lo],
        _ => (0..n)
            .map(|i| {
                // Exact end points: lo + (hi - lo) * 1 can round away from hi.
                if i == n - 1 {
                    hi
                } else {
                    lo + (hi - lo) * i as f64 / (n - 1) as f64
                }
            })
            .collect(),
    }
}

/// One grid per response of `surface` over `speed` x `ratio` ranges with `n_speed` x `n_ratio`
/// nodes (e.g. 96-243 rpm, 3-35, 61 x 65).
pub fn predict_grids(
    surface: &ResponseSurface,
    speed: (f64, f64),
    ratio: (f64, f64),
    n_speed: usize,
    n_ratio: usize,
) -> Vec<Grid> {
    let xs = linspace(speed.0, speed.1, n_speed);
    let ys = linspace(ratio.0, ratio.1, n_ratio);
    let mut grids: Vec<Grid> = (0..surface.n_responses())
        .map(|_| Grid {
            x: xs.clone(),
            y: ys.clone(),
            z: Vec::with_capacity(xs.len() * ys.len()),
        })
        .collect();
    for &r in &ys {
        for &s in &xs {
            for (g, v) in grids.iter_mut().zip(surface.predict(s, r)) {
                g.z.push(v);
            }
        }
    }
    grids
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linspace_hits_both_ends() {
        let v = linspace(96.0, 243.0, 7);
        assert_eq!(v.len(), 7);
        assert_eq!(v[0], 96.0);
        assert_eq!(v[6], 243.0);
        // Step (243 - 96) / 6 = 24.5 exactly representable.
        assert_eq!(v[1], 120.5);
        assert_eq!(linspace(1.0, 2.0, 1), vec![1.0]);
    }

    #[test]
    fn grid_layout_is_row_major_over_y() {
        let g = Grid::from_fn(vec![0.0, 1.0, 2.0], vec![10.0, 20.0], |x, y| x + y);
        assert_eq!(g.at(2, 1), 22.0);
        assert_eq!(g.z[3 + 2], 22.0); // row j = 1 starts at 1 * nx = 3
        assert_eq!(g.range(), Some((10.0, 22.0)));
    }
}
