//! The fit: χ² of the surrogates against the targets over the normalised box, its global
//! minimum, the valley of sets that fit as well, and the uncertainty from that valley.
//!
//! χ²(u) = Σ_i w_i (μ_i(u) − t_i)² / (σ_i² + s_i²(u) + e_i²), with μ_i and s_i² the surrogate's
//! mean and variance of observable i, t_i its target, σ_i the target's standard error and e_i²
//! the surrogate's error beyond its own variance, from its leave-one-out errors
//! ([`super::surrogate::Gp::unexplained_variance`]): a surrogate that mispredicts held-out runs
//! does not narrow the region more than it deserves. The minimum
//! is found on a dense grid (global: every local minimum of the grid is a candidate), then
//! refined by Nelder–Mead. The acceptable region is {u : χ²(u) ≤ χ²_min + Δ} with Δ the
//! `confidence` quantile of the χ² distribution with p degrees of freedom, the joint
//! confidence region of p parameters (Press et al. 2007, *Numerical Recipes*, 3rd ed., §15.6.5);
//! each parameter's interval is the region's projection on its axis, found by bisection of the
//! profile min over the other parameters of χ².
//!
//! Uniqueness: the calibration is called unique when the region is one connected piece of the
//! grid and spans at most half of every parameter's range; a valley
//! that runs across the box (one observable for two parameters, say) or several separate
//! pieces is reported as not unique, with the ends of each piece as the other sets that fit.

use super::optimize::nelder_mead;
use rayon::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Something that predicts an observable's mean and variance over the normalised box.
pub trait Model: Sync {
    /// Mean and variance at `u`.
    fn predict(&self, u: &[f64]) -> (f64, f64);
}

impl Model for super::surrogate::Gp {
    fn predict(&self, u: &[f64]) -> (f64, f64) {
        super::surrogate::Gp::predict(self, u)
    }
}

/// One observable's term of χ².
pub struct Term<'a> {
    /// Its surrogate.
    pub model: &'a dyn Model,
    /// The target value.
    pub target: f64,
    /// The target's variance (standard error squared).
    pub target_var: f64,
    /// The surrogate's error variance beyond its predicted one (0 for an exact model).
    pub surrogate_var: f64,
    /// Weight.
    pub weight: f64,
}

/// χ² at `u`.
pub fn chi2(terms: &[Term<'_>], u: &[f64]) -> f64 {
    terms
        .iter()
        .map(|t| {
            let (m, s2) = t.model.predict(u);
            t.weight * (m - t.target).powi(2) / (t.target_var + s2 + t.surrogate_var).max(1e-300)
        })
        .sum()
}

/// Δχ² of the joint `confidence` region of `p` parameters.
pub fn delta_chi2(p: usize, confidence: f64) -> f64 {
    ChiSquared::new(p as f64)
        .map(|d| d.inverse_cdf(confidence))
        .unwrap_or(f64::NAN)
}

/// A set of the valley: where, and its χ².
#[derive(Debug, Clone, PartialEq)]
pub struct Set {
    /// Normalised coordinates.
    pub u: Vec<f64>,
    /// χ² there.
    pub chi2: f64,
}

/// What the search found.
#[derive(Debug, Clone)]
pub struct Valley {
    /// The best set.
    pub best: Set,
    /// Δχ² of the region.
    pub delta: f64,
    /// Per parameter, the region's projection (normalised low, high).
    pub extent: Vec<(f64, f64)>,
    /// The best set of each connected piece of the region, best first.
    pub minima: Vec<Set>,
    /// The ends of each connected piece of the region: per piece, its lowest and highest set
    /// along every parameter.
    pub ends: Vec<Set>,
    /// Connected pieces of the region.
    pub pieces: usize,
    /// Whether the calibration is unique (see the module doc).
    pub unique: bool,
    /// Why it is or is not.
    pub reason: String,
}

/// Grid nodes per parameter: about 40 000 nodes in all, at least 5 per parameter.
fn nodes_per_axis(p: usize) -> usize {
    match p {
        1 => 2001,
        2 => 201,
        _ => ((40_000f64).powf(1.0 / p as f64).floor() as usize).max(5),
    }
}

/// χ² with `u` clamped into the box plus the distance outside it (for the simplex).
fn clamped(terms: &[Term<'_>], u: &[f64]) -> f64 {
    let c: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
    let out: f64 = u.iter().zip(&c).map(|(a, b)| (a - b).abs()).sum();
    chi2(terms, &c) + 1e3 * out
}

/// Searches χ² over the `p`-dimensional box.
pub fn search(terms: &[Term<'_>], p: usize, confidence: f64) -> Valley {
    let m = nodes_per_axis(p);
    let h = 1.0 / (m - 1) as f64;
    let total = m.pow(p as u32);
    let coords = |idx: usize| -> Vec<usize> {
        let mut r = idx;
        (0..p)
            .map(|_| {
                let i = r % m;
                r /= m;
                i
            })
            .collect()
    };
    let at = |c: &[usize]| -> Vec<f64> { c.iter().map(|&i| i as f64 * h).collect() };
    let index = |c: &[usize]| -> usize { c.iter().rev().fold(0, |a, &i| a * m + i) };
    let values: Vec<f64> = (0..total)
        .into_par_iter()
        .map(|k| chi2(terms, &at(&coords(k))))
        .collect();
    let neighbours = |k: usize| -> Vec<usize> {
        let c = coords(k);
        let mut out = Vec::new();
        for code in 0..3usize.pow(p as u32) {
            let mut r = code;
            let mut n = c.clone();
            let mut moved = false;
            let mut ok = true;
            for x in n.iter_mut() {
                let d = (r % 3) as i64 - 1;
                r /= 3;
                moved |= d != 0;
                let v = *x as i64 + d;
                if v < 0 || v >= m as i64 {
                    ok = false;
                }
                *x = v.max(0) as usize;
            }
            if moved && ok {
                out.push(index(&n));
            }
        }
        out
    };
    // Local minima of the grid, lowest first, each refined.
    let mut local: Vec<usize> = (0..total)
        .filter(|&k| neighbours(k).iter().all(|&n| values[k] <= values[n]))
        .collect();
    local.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut minima: Vec<Set> = Vec::new();
    for &k in local.iter().take(12) {
        let (u, _) = nelder_mead(
            &mut |u| clamped(terms, u),
            &at(&coords(k)),
            &vec![2.0 * h; p],
            400 * (p + 1),
            1e-12,
        );
        let u: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        let c = chi2(terms, &u).min(values[k]);
        let u = if c < values[k] { u } else { at(&coords(k)) };
        if minima.iter().all(|s| dist(&s.u, &u) > 0.05) {
            minima.push(Set { u, chi2: c });
        }
    }
    minima.sort_by(|a, b| a.chi2.total_cmp(&b.chi2));
    let best = minima[0].clone();
    let delta = delta_chi2(p, confidence);
    let thr = best.chi2 + delta;
    minima.retain(|s| s.chi2 <= thr);
    // Connected pieces of the acceptable nodes.
    let ok: Vec<bool> = values.iter().map(|&v| v <= thr).collect();
    let mut piece = vec![usize::MAX; total];
    let mut pieces = 0;
    let mut ends = Vec::new();
    for start in 0..total {
        if !ok[start] || piece[start] != usize::MAX {
            continue;
        }
        let mut stack = vec![start];
        piece[start] = pieces;
        let mut members = Vec::new();
        while let Some(k) = stack.pop() {
            members.push(k);
            for n in neighbours(k) {
                if ok[n] && piece[n] == usize::MAX {
                    piece[n] = pieces;
                    stack.push(n);
                }
            }
        }
        for j in 0..p {
            let key = |k: &usize| coords(*k)[j];
            for pick in [
                members
                    .iter()
                    .min_by_key(|k| (key(k), values[**k].to_bits())),
                members
                    .iter()
                    .max_by_key(|k| (key(k), u64::MAX - values[**k].to_bits())),
            ]
            .into_iter()
            .flatten()
            {
                let s = Set {
                    u: at(&coords(*pick)),
                    chi2: values[*pick],
                };
                if !ends.contains(&s) {
                    ends.push(s);
                }
            }
        }
        pieces += 1;
    }
    // The projection on each axis: the outermost acceptable node, then bisection of the
    // profile between it and the next node out.
    let mut extent = Vec::new();
    for j in 0..p {
        let mut lo = best.u[j];
        let mut hi = best.u[j];
        for k in (0..total).filter(|&k| ok[k]) {
            let x = coords(k)[j] as f64 * h;
            lo = lo.min(x);
            hi = hi.max(x);
        }
        let profile = |t: f64, from: &[f64]| -> f64 {
            if p == 1 {
                return chi2(terms, &[t]);
            }
            let others: Vec<f64> = (0..p).filter(|&i| i != j).map(|i| from[i]).collect();
            let full = |o: &[f64]| {
                let mut u = Vec::with_capacity(p);
                let mut it = o.iter();
                for i in 0..p {
                    u.push(if i == j {
                        t
                    } else {
                        *it.next().unwrap_or(&0.0)
                    });
                }
                u
            };
            let (_, v) = nelder_mead(
                &mut |o| clamped(terms, &full(o)),
                &others,
                &vec![2.0 * h; p - 1],
                200 * p,
                1e-10,
            );
            v
        };
        let start_near = |t: f64| -> Vec<f64> {
            // The acceptable node at this coordinate with the lowest χ², as the inner start.
            let i = (t / h).round() as usize;
            (0..total)
                .filter(|&k| ok[k] && coords(k)[j] == i)
                .min_by(|&a, &b| values[a].total_cmp(&values[b]))
                .map_or(best.u.clone(), |k| at(&coords(k)))
        };
        let edge = |inside: f64, dir: f64| -> f64 {
            let from = start_near(inside);
            let mut a = inside;
            let mut b = (inside + dir * h).clamp(0.0, 1.0);
            while b != a && profile(b, &from) <= thr {
                a = b;
                b = (b + dir * h).clamp(0.0, 1.0);
            }
            if b == a {
                return a;
            }
            for _ in 0..40 {
                let c = 0.5 * (a + b);
                if profile(c, &from) <= thr {
                    a = c;
                } else {
                    b = c;
                }
            }
            0.5 * (a + b)
        };
        extent.push((edge(lo, -1.0), edge(hi, 1.0)));
    }
    // One minimum per piece: the lowest of those refined from the piece's nodes (a long
    // valley's floor has many shallow grid minima that are one and the same set of fits).
    let node_of = |u: &[f64]| {
        index(
            &u.iter()
                .map(|x| (x / h).round() as usize)
                .collect::<Vec<_>>(),
        )
    };
    let mut per_piece: Vec<Option<Set>> = vec![None; pieces];
    for s in minima {
        let k = piece[node_of(&s.u)];
        if k < pieces && per_piece[k].as_ref().is_none_or(|b| s.chi2 < b.chi2) {
            per_piece[k] = Some(s);
        }
    }
    let mut minima: Vec<Set> = per_piece.into_iter().flatten().collect();
    minima.sort_by(|a, b| a.chi2.total_cmp(&b.chi2));
    if minima.first().is_none_or(|m| m.chi2 > best.chi2) {
        minima.insert(0, best.clone());
    }
    let widest = extent.iter().map(|(a, b)| b - a).fold(0.0, f64::max);
    let mut why = Vec::new();
    if pieces > 1 {
        why.push(format!(
            "the acceptable region has {pieces} separate pieces, each with its own best set"
        ));
    }
    if widest > 0.5 {
        why.push(format!(
            "the acceptable region spans {:.0} % of a parameter's range: the targets do not pin the parameters down jointly",
            100.0 * widest
        ));
    }
    let unique = why.is_empty();
    let reason = if unique {
        format!(
            "one connected region, at most {:.0} % of any parameter's range",
            100.0 * widest
        )
    } else {
        why.join("; ")
    };
    Valley {
        best,
        delta,
        extent,
        minima,
        ends,
        pieces,
        unique,
        reason,
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An exact linear model y = a + b u, variance-free.
    struct Linear(f64, f64);
    impl Model for Linear {
        fn predict(&self, u: &[f64]) -> (f64, f64) {
            (self.0 + self.1 * u[0], 0.0)
        }
    }

    /// One parameter, one linear observable y = 2 + 6 u, target 5 ± 0.3: χ² = ((6u − 3)/0.3)²,
    /// minimum at u = 0.5, and the 68.27 % interval is u* ± σ/b · √Δ with Δ = 1 (the χ²
    /// quantile for one degree of freedom): ± 0.05 exactly. A surrogate error of sd 0.4 adds
    /// to the target's in quadrature: σ = 0.5, ± 0.5/6.
    #[test]
    fn the_interval_of_a_linear_problem_is_the_analytic_one() {
        let m = Linear(2.0, 6.0);
        for (surrogate_var, sigma) in [(0.0, 0.3), (0.16, 0.5)] {
            let terms = [Term {
                model: &m,
                target: 5.0,
                target_var: 0.09,
                surrogate_var,
                weight: 1.0,
            }];
            let v = search(&terms, 1, 0.682_689_492);
            assert!((v.delta - 1.0).abs() < 1e-6, "{}", v.delta);
            assert!((v.best.u[0] - 0.5).abs() < 1e-6, "{:?}", v.best);
            let half = sigma / 6.0 * v.delta.sqrt();
            assert!(
                (v.extent[0].0 - (0.5 - half)).abs() < 1e-6,
                "{:?}",
                v.extent
            );
            assert!(
                (v.extent[0].1 - (0.5 + half)).abs() < 1e-6,
                "{:?}",
                v.extent
            );
        }
    }

    #[test]
    fn two_separate_minima_are_both_reported() {
        struct Parabola;
        impl Model for Parabola {
            fn predict(&self, u: &[f64]) -> (f64, f64) {
                ((u[0] - 0.5).powi(2), 0.0)
            }
        }
        let terms = [Term {
            model: &Parabola,
            target: 1.0 / 16.0,
            target_var: 1e-6,
            surrogate_var: 0.0,
            weight: 1.0,
        }];
        let v = search(&terms, 1, 0.6827);
        assert_eq!(v.pieces, 2);
        assert_eq!(v.minima.len(), 2, "{:?}", v.minima);
        assert!(!v.unique);
        let mut at: Vec<f64> = v.minima.iter().map(|s| s.u[0]).collect();
        at.sort_by(f64::total_cmp);
        assert!(
            (at[0] - 0.25).abs() < 1e-4 && (at[1] - 0.75).abs() < 1e-4,
            "{at:?}"
        );
    }
}
