//! The four-lane evaluation of the composed laws against the contact-by-contact one, bit for
//! bit, on contacts drawn to take every branch of every part.

use super::*;
use feedtwin_contact_sdk::lanes::LANES;
use feedtwin_contact_sdk::parts::NormalPart;
use feedtwin_contact_sdk::vec3::Vec3;
use feedtwin_contact_sdk::{
    ContactBatch, ContactLaw, ContactOutput, Interaction, LimitBasis, Species,
};
use feedtwin_hertz_mindlin::normal::Hertz;

/// xorshift64*: a fixed stream, so a failure reproduces.
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
    fn unit(&mut self) -> Vec3 {
        let v = [self.next() - 0.5, self.next() - 0.5, self.next() - 0.5];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    }
    fn vec(&mut self, scale: f64) -> Vec3 {
        [
            scale * (self.next() - 0.5),
            scale * (self.next() - 0.5),
            scale * (self.next() - 0.5),
        ]
    }
}

/// Two soft species, one cohesive and one not, so that pairs with γ = 0 (the closed form's
/// Hertz branch), with γ > 0 and with μs = 0 or μr = 0 all occur.
fn materials() -> MaterialTable {
    let a = Species {
        name: "a".into(),
        youngs_modulus: 2e6,
        ..Species::glass()
    };
    let b = Species {
        name: "b".into(),
        youngs_modulus: 5e7,
        ..Species::glass()
    };
    let i = |gamma: f64, mu_s: f64, mu_r: f64, e: f64| Interaction {
        restitution: e,
        sliding_friction: mu_s,
        rolling_friction: mu_r,
        surface_energy: gamma,
        ..Interaction::default()
    };
    MaterialTable::new(
        vec![a, b],
        vec![
            i(0.3, 0.5, 0.1, 0.5),
            i(0.05, 0.0, 0.2, 0.9),
            i(0.05, 0.0, 0.2, 0.9),
            i(0.0, 0.4, 0.0, 1.0),
        ],
    )
    .unwrap()
}

/// A batch of `n` contacts with histories: overlaps, gaps inside and beyond the JKR cut-off,
/// formed and unformed contacts, √a near its root, far from it or unset, springs zero,
/// tangent, along the normal or large enough to slide, spins zero or not.
#[allow(clippy::type_complexity)]
fn contacts(
    law: &dyn ContactLaw,
    d: &mut Draw,
    n: usize,
) -> (
    Vec<f64>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<Vec3>,
    Vec<f64>,
    Vec<f64>,
    Vec<u32>,
    Vec<f64>,
) {
    let stride = law.history_len();
    let (mut delta, mut normal, mut v, mut w) = (vec![], vec![], vec![], vec![]);
    let (mut r_eff, mut m_eff, mut pair) = (vec![], vec![], vec![]);
    let mut h = vec![0.0; n * stride];
    let pc = materials().pair_constants();
    for k in 0..n {
        let r = 1e-3 * (0.5 + d.next());
        let nrm = d.unit();
        let dc = 5e-7 * r / 1e-3;
        delta.push(match d.pick(6) {
            0 => 1e-4 * r * d.next(),
            1 => 1e-2 * r * d.next(),
            2 => -dc * d.next(),
            3 => -20.0 * dc * (1.0 + d.next()),
            4 => 0.0,
            _ => 1e-6 * r * (d.next() - 0.5),
        });
        normal.push(nrm);
        let speed = [0.0, 1e-3, 1.0, 50.0][d.pick(4)];
        v.push(d.vec(speed));
        w.push(if d.pick(4) == 0 {
            [0.0; 3]
        } else {
            d.vec(100.0)
        });
        r_eff.push(r);
        m_eff.push(1e-6 * (0.5 + d.next()));
        pair.push(d.pick(4) as u32);
        let rec = &mut h[k * stride..(k + 1) * stride];
        for x in rec.iter_mut() {
            *x = 1e-6 * (d.next() - 0.5);
        }
        rec[0] = [0.0, 1.0][d.pick(2)];
        rec[1] = match d.pick(4) {
            0 => 0.0,
            1 => -1e-3,
            2 => {
                let q = &pc[pair[k] as usize];
                let s = normal::contact_radius(q.e_star, q.gamma, r, delta[k]).sqrt();
                if s.is_finite() {
                    s * (1.0 + 1e-4 * (d.next() - 0.5))
                } else {
                    0.0
                }
            }
            _ => 0.3 * d.next(),
        };
        if stride >= 5 {
            match d.pick(4) {
                0 => rec[2..5].fill(0.0),
                1 => rec[2..5].copy_from_slice(&nrm.map(|c| 1e-6 * c)),
                2 => rec[2..5].copy_from_slice(&d.vec(1e-3)),
                _ => {}
            }
        }
    }
    (delta, normal, v, w, r_eff, m_eff, pair, h)
}

/// Runs `law` over the contacts once as one batch (four lanes at a time) and once contact by
/// contact (the scalar path), and compares every output and history slot bit for bit.
fn same_bits(law: &dyn ContactLaw, seed: u64) {
    let mut d = Draw(seed);
    let (mut on, mut off) = (0, 0);
    for n in [1, 3, 4, 5, 8, 13, 64] {
        let stride = law.history_len();
        let (delta, normal, v, w, r_eff, m_eff, pair, h0) = contacts(law, &mut d, n);
        let arm = r_eff.iter().map(|r| 2.0 * r).collect::<Vec<_>>();
        let inv = vec![1e9; n];
        let batch = |a: usize, b: usize| ContactBatch {
            delta: &delta[a..b],
            normal: &normal[a..b],
            v_rel: &v[a..b],
            w_rel: &w[a..b],
            r_eff: &r_eff[a..b],
            m_eff: &m_eff[a..b],
            arm_i: &arm[a..b],
            arm_j: &arm[a..b],
            inv_inertia_i: &inv[a..b],
            inv_inertia_j: &inv[a..b],
            pair: &pair[a..b],
            dt: 1e-6,
        };
        let run = |ranges: &[(usize, usize)]| {
            let mut h = h0.clone();
            let (mut f, mut ti, mut tj) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
            let (mut fnrm, mut keep) = (vec![0.0; n], vec![7u8; n]);
            for &(a, b) in ranges {
                law.compute(
                    &batch(a, b),
                    &mut h[a * stride..b * stride],
                    &mut ContactOutput::new(
                        &mut f[a..b],
                        &mut ti[a..b],
                        &mut tj[a..b],
                        &mut fnrm[a..b],
                        &mut keep[a..b],
                    ),
                );
            }
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            let flat = |x: &[Vec3]| bits(&x.concat());
            (flat(&f), flat(&ti), flat(&tj), bits(&fnrm), keep, bits(&h))
        };
        let lanes = run(&[(0, n)]);
        let one_by_one = run(&(0..n).map(|k| (k, k + 1)).collect::<Vec<_>>());
        assert_eq!(lanes, one_by_one, "{} on {n} contacts", law.name());
        on += lanes.4.iter().filter(|&&k| k == 1).count();
        off += lanes.4.iter().filter(|&&k| k == 0).count();
    }
    assert!(on > LANES && off > LANES, "{on} active, {off} inactive");
}

#[test]
fn four_lanes_give_the_scalar_bits_for_every_built_in_part() {
    let t = materials();
    let jkr_cdt = hm_jkr_cdt(&t);
    // The draws must reach the branches the lanes select between.
    let p = jkr_cdt.pairs();
    let mut d = Draw(7);
    let (delta, _, _, _, r_eff, _, pair, mut h) = contacts(&jkr_cdt, &mut d, 4000);
    let stride = jkr_cdt.history_len();
    let (mut closed, mut newton, mut broken) = (0, 0, 0);
    for k in 0..delta.len() {
        let rec = &mut h[k * stride..k * stride + 2];
        let s0 = rec[1];
        let st = normal::Jkr.evaluate(&p[pair[k] as usize], delta[k], r_eff[k], rec);
        if !st.active {
            broken += 1;
        } else if s0 > 0.0 && (rec[1] - s0).abs() < 0.01 * s0 {
            newton += 1;
        } else {
            closed += 1;
        }
    }
    assert!(
        closed > 100 && newton > 100 && broken > 100,
        "{closed} {newton} {broken}"
    );
    for (k, law) in [
        &hm_jkr(&t) as &dyn ContactLaw,
        &hm_jkr_rolling(&t),
        &jkr_cdt,
        &hm_jkr_cdt(&t).with_limit(LimitBasis::Net),
        &hm_jkr_cdt(&t).with_limit(LimitBasis::NetPlusTwicePullOff),
        &Composed::new("hm_cdt", &t, Hertz, Restitution, Mindlin, ConstantTorque),
    ]
    .into_iter()
    .enumerate()
    {
        for seed in 1..40 {
            same_bits(law, 1000 * k as u64 + seed);
        }
    }
}
