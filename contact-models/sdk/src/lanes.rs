//! Four contacts side by side: the column types a part's lane-wise evaluation works on.
//!
//! [`crate::Composed`] evaluates a batch four contacts at a time. A part that implements the
//! lane-wise methods of [`crate::parts`] computes each quantity of the four contacts as one
//! SIMD vector ([`wide::f64x4`]: one AVX register where the build targets it, two SSE2 ones
//! otherwise), with its branches turned into selections. Every lane performs exactly the
//! operations of the part's scalar code in the same order, and each of them (add, subtract,
//! multiply, divide, square root, ordered comparison, negation) rounds as its scalar form does,
//! so a lane's result is bit for bit the scalar result; a part's tests check that on contacts
//! that take every branch.

use crate::material::PairConstants;
use crate::vec3::Vec3;

/// Contacts evaluated side by side.
pub const LANES: usize = 4;

/// One quantity of four contacts.
pub type Lanes = wide::f64x4;

/// One vector quantity of four contacts, component by component: `v[c]` holds component c of
/// the four.
pub type Vec3Lanes = [Lanes; 3];

/// A lane mask: every bit set in a lane that is true, none in one that is false (what the
/// comparisons of [`Lanes`] return).
pub type Mask = wide::f64x4;

/// `[f(0), f(1), f(2), f(3)]`.
#[inline(always)]
pub fn lanes(mut f: impl FnMut(usize) -> f64) -> Lanes {
    // NOTE: spelled out rather than `std::array::from_fn`, which the optimiser left as a loop
    // (a tenth of the law's instructions).
    Lanes::new([f(0), f(1), f(2), f(3)])
}

/// `[f(0), ..., f(3)]` as a mask.
#[inline(always)]
pub fn mask(mut f: impl FnMut(usize) -> bool) -> Mask {
    let all = f64::from_bits(u64::MAX);
    lanes(|l| if f(l) { all } else { 0.0 })
}

/// Whether lane `l` of `m` is set.
#[inline(always)]
pub fn on(m: Mask, l: usize) -> bool {
    (m.to_bitmask() >> l) & 1 != 0
}

/// The same value in every lane.
#[inline(always)]
pub fn splat(x: f64) -> Lanes {
    Lanes::splat(x)
}

/// Zero in every lane.
pub const ZERO: Lanes = Lanes::ZERO;

/// The zero vector in every lane.
pub const ZERO3: Vec3Lanes = [Lanes::ZERO; 3];

/// `a` where `m`, else `b`, lane by lane.
#[inline(always)]
pub fn select(m: Mask, a: Lanes, b: Lanes) -> Lanes {
    m.select(a, b)
}

/// [`select`] on each component.
#[inline(always)]
pub fn select3(m: Mask, a: Vec3Lanes, b: Vec3Lanes) -> Vec3Lanes {
    [
        select(m, a[0], b[0]),
        select(m, a[1], b[1]),
        select(m, a[2], b[2]),
    ]
}

/// Four vectors of `v`, from `k0`, as components.
#[inline(always)]
pub fn gather3(v: &[Vec3], k0: usize) -> Vec3Lanes {
    let v = &v[k0..k0 + LANES];
    [lanes(|l| v[l][0]), lanes(|l| v[l][1]), lanes(|l| v[l][2])]
}

/// Four values of `x` from `k0`.
#[inline(always)]
pub fn gather(x: &[f64], k0: usize) -> Lanes {
    let x = &x[k0..k0 + LANES];
    lanes(|l| x[l])
}

/// The four vectors of `v`, one per lane.
#[inline(always)]
pub fn split3(v: &Vec3Lanes) -> [Vec3; LANES] {
    let [x, y, z] = [v[0].to_array(), v[1].to_array(), v[2].to_array()];
    [
        [x[0], y[0], z[0]],
        [x[1], y[1], z[1]],
        [x[2], y[2], z[2]],
        [x[3], y[3], z[3]],
    ]
}

/// A pair constant of each lane; one load when the four contacts share their pair, as they
/// mostly do.
#[inline(always)]
pub fn field(p: &[&PairConstants; LANES], f: impl Fn(&PairConstants) -> f64) -> Lanes {
    if std::ptr::eq(p[0], p[3]) && std::ptr::eq(p[0], p[1]) && std::ptr::eq(p[0], p[2]) {
        splat(f(p[0]))
    } else {
        lanes(|l| f(p[l]))
    }
}

/// a · b, summed in the order of [`crate::vec3::dot`].
#[inline(always)]
pub fn dot(a: &Vec3Lanes, b: &Vec3Lanes) -> Lanes {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// |a|², as [`crate::vec3::norm2`].
#[inline(always)]
pub fn norm2(a: &Vec3Lanes) -> Lanes {
    dot(a, a)
}

/// a + s b, as [`crate::vec3::axpy`].
#[inline(always)]
pub fn axpy(a: &Vec3Lanes, s: Lanes, b: &Vec3Lanes) -> Vec3Lanes {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// s a, as [`crate::vec3::scale`].
#[inline(always)]
pub fn scale(a: &Vec3Lanes, s: Lanes) -> Vec3Lanes {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a + b, as [`crate::vec3::add`].
#[inline(always)]
pub fn add(a: &Vec3Lanes, b: &Vec3Lanes) -> Vec3Lanes {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Slot `s` of the four history records of a part, `stride` apart from `base` on.
#[inline(always)]
pub fn slot(h: &[f64], stride: usize, base: usize, s: usize) -> Lanes {
    lanes(|l| h[l * stride + base + s])
}

/// Writes slot `s` of the four records.
#[inline(always)]
pub fn set_slot(h: &mut [f64], stride: usize, base: usize, s: usize, x: Lanes) {
    for (l, x) in x.to_array().into_iter().enumerate() {
        h[l * stride + base + s] = x;
    }
}

/// The record of lane `l` of a part with `len` slots.
#[inline(always)]
pub fn record(h: &mut [f64], stride: usize, base: usize, l: usize, len: usize) -> &mut [f64] {
    &mut h[l * stride + base..l * stride + base + len]
}
