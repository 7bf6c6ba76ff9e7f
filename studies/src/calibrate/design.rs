//! The space-filling design over the normalised parameter box [0, 1]^p: a maximin Latin
//! hypercube (McKay, Beckman & Conover 1979, Technometrics 21; maximin criterion of Johnson,
//! Moore & Ylvisaker 1990, J. Statist. Plann. Inference 26).
//!
//! Each of `CANDIDATES` random Latin hypercubes is drawn from the seed (a random permutation
//! of the N strata per parameter, the point at its stratum's centre); the one whose smallest
//! pairwise distance is the largest is kept and improved by exchanges within a parameter
//! (Morris & Mitchell 1995). Every point is in the box, every parameter takes
//! each of its N strata exactly once (so each parameter alone is sampled as evenly as N points
//! can), and the same seed gives the same points on any machine.

use feedtwin_core::rng::SplitMix64;

/// Random Latin hypercubes compared by the maximin criterion.
pub const CANDIDATES: usize = 400;

/// `n` points in [0, 1]^`p` (each a Vec of `p` coordinates), from `seed`.
pub fn maximin_lhs(n: usize, p: usize, seed: u64) -> Vec<Vec<f64>> {
    if n == 0 || p == 0 {
        return Vec::new();
    }
    // The salt keeps the design's stream apart from the seeds of the specimens' beds.
    let mut rng = SplitMix64::new(seed ^ 0x6361_6c69_6272_6174);
    let mut best = Vec::new();
    let mut best_d = f64::NEG_INFINITY;
    for _ in 0..CANDIDATES {
        let cand = latin_hypercube(n, p, &mut rng);
        let d = min_distance(&cand);
        if d > best_d {
            best_d = d;
            best = cand;
        }
    }
    improve(&mut best, &mut rng);
    best
}

/// Exchanges of two points' coordinates in one parameter (which keep the Latin property),
/// kept when they lower the Morris–Mitchell criterion φ_q = (Σ d_ij^−q)^(1/q), q = 15, a
/// smooth stand-in for the smallest distance (Morris & Mitchell 1995, J. Statist. Plann.
/// Inference 43).
fn improve(pts: &mut [Vec<f64>], rng: &mut SplitMix64) {
    let n = pts.len();
    if n < 3 {
        return;
    }
    let p = pts[0].len();
    let mut phi = phi_q(pts);
    for _ in 0..(200 * n).min(20_000) {
        let j = (rng.next_u64() % p as u64) as usize;
        let a = (rng.next_u64() % n as u64) as usize;
        let b = (rng.next_u64() % n as u64) as usize;
        if a == b {
            continue;
        }
        let (x, y) = (pts[a][j], pts[b][j]);
        pts[a][j] = y;
        pts[b][j] = x;
        let trial = phi_q(pts);
        if trial < phi {
            phi = trial;
        } else {
            pts[a][j] = x;
            pts[b][j] = y;
        }
    }
}

fn phi_q(pts: &[Vec<f64>]) -> f64 {
    const Q: i32 = 15;
    let mut s = 0.0;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            let d: f64 = a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt();
            s += d.max(1e-12).powi(-Q);
        }
    }
    s.powf(1.0 / f64::from(Q))
}

/// One random Latin hypercube: stratum centres, a Fisher–Yates permutation per parameter.
fn latin_hypercube(n: usize, p: usize, rng: &mut SplitMix64) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; p]; n];
    for j in 0..p {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let k = (rng.next_u64() % (i as u64 + 1)) as usize;
            perm.swap(i, k);
        }
        for (i, pt) in pts.iter_mut().enumerate() {
            pt[j] = (perm[i] as f64 + 0.5) / n as f64;
        }
    }
    pts
}

/// The smallest Euclidean distance between two of `pts` (infinite for fewer than two).
pub fn min_distance(pts: &[Vec<f64>]) -> f64 {
    let mut d = f64::INFINITY;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
            d = d.min(s.sqrt());
        }
    }
    d
}

/// `n` points of a maximin Latin hypercube inside the sub-box `lo..hi` of the unit box
/// (an adaptive round's points around a best set).
pub fn maximin_lhs_in(n: usize, lo: &[f64], hi: &[f64], seed: u64) -> Vec<Vec<f64>> {
    maximin_lhs(n, lo.len(), seed)
        .into_iter()
        .map(|u| {
            u.iter()
                .zip(lo.iter().zip(hi))
                .map(|(u, (a, b))| a + u * (b - a))
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Same seed, same points; each in the box; the Latin property exactly; and a smallest
    /// pairwise distance of at least 0.6 / sqrt(N) in 2-D (a square grid of N points has
    /// 1 / sqrt(N); N uniform random points have an expected smallest distance near
    /// 0.5 / N, Bollobás-style nearest-pair scaling, here 0.025), and at least twice that of
    /// a plain random Latin hypercube from the same stream.
    #[test]
    fn the_design_is_deterministic_in_the_box_latin_and_maximin() {
        let (n, p) = (20, 2);
        let a = maximin_lhs(n, p, 7);
        assert_eq!(a, maximin_lhs(n, p, 7));
        assert_ne!(a, maximin_lhs(n, p, 8));
        assert_eq!(a.len(), n);
        for j in 0..p {
            let mut strata: Vec<usize> = a
                .iter()
                .map(|x| {
                    assert!(x[j] > 0.0 && x[j] < 1.0);
                    (x[j] * n as f64).floor() as usize
                })
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "parameter {j}");
        }
        let d = min_distance(&a);
        assert!(d >= 0.6 / (n as f64).sqrt(), "min distance {d}");
        let mut rng = SplitMix64::new(7);
        let plain = min_distance(&latin_hypercube(n, p, &mut rng));
        assert!(d >= 2.0 * plain, "maximin {d} vs plain {plain}");
        // A sub-box design stays inside its sub-box.
        let s = maximin_lhs_in(10, &[0.2, 0.5], &[0.4, 0.9], 3);
        assert!(
            s.iter()
                .all(|x| (0.2..=0.4).contains(&x[0]) && (0.5..=0.9).contains(&x[1]))
        );
    }
}
