//! The flow regime of a rotating drum at one speed, from the particles' motion in each frame
//! and the flowing angle's time series, as pure functions; and whether the flowing angle and
//! the cohesive index mean anything in it.
//!
//! The regimes are those of Mellmann (2001), "The transverse motion of solids in rotating
//! cylinders — forms of motion and transition behavior", Powder Technol. 118, 251–270:
//! slipping (the bed slides on the wall), slumping (intermittent avalanches), rolling (a
//! continuous flowing layer on a bed turning with the drum), cataracting (particles thrown
//! off the surface in flight); and block rotation, the bed turning with the drum as a solid
//! without a flowing layer, which a cohesive powder shows before it breaks (Lumay et al.
//! 2012, Powder Technol. 224, 19–27, report its large cohesive index).
//!
//! **Per frame**, with the drum turning at ω about +y (its rigid velocity at (x, z) is
//! ω (z, −x) in the x–z plane) and the bed's particles of mass m_i at (x_i, z_i) moving at
//! (vx_i, vz_i):
//! - the *flowing share* a: the mass share of the particles moving relative to the drum
//!   faster than u* = ½ √(g d), the speed scale of gravity-driven flow at the particle size d
//!   (a flowing layer's particles move at several √(g d), a bed turning with the drum at
//!   none); the frame has a flowing layer when a ≥ 5 %;
//! - the *bed rotation* Ω/ω: the bed's least-squares rigid rotation rate about the axis,
//!   Ω = Σ m (vx z − vz x) / Σ m (x² + z²), over the drum's (1 for a bed turning with the
//!   drum, 0 for one at rest);
//! - the *airborne share*: the mass share of the particles where the local solid fraction is
//!   below a quarter of the bed's (in flight above the bed).
//!
//! **Per speed**, over the N frames: F, the share of frames with a flowing layer; the means
//! of a, Ω/ω and the airborne share; and the *surface turn*, the least-squares slope of the
//! flowing angle (unwrapped) against time over ω (1 for a surface turning with the drum,
//! 0 for a steady one). The regime is the first that applies of:
//! 1. cataracting: mean airborne share ≥ 5 %;
//! 2. slipping: mean Ω/ω < ½ (the bed does not turn with the drum but slides on its wall; a
//!    rolling bed turns at most of the drum's rate, its flowing layer being a minor share
//!    of the mass and moving along lines through the axis, which carry little angular
//!    momentum about it);
//! 3. rolling: F ≥ 80 %;
//! 4. block rotation: F ≤ 10 %;
//! 5. slumping otherwise (a flowing layer in some frames, not in others).
//!
//! The flowing angle and the cohesive index are those of a surface that flows: valid in
//! rolling and slumping (where the GranuDrum reports them; intermittent flow is what raises
//! the cohesive index), not in block rotation (the fitted angle turns with the drum and its
//! fluctuation is the rotation), cataracting (the surface is not a line) or slipping (no
//! flow).

/// A frame has a flowing layer when at least this mass share of the bed flows.
pub const FLOWING_SHARE_MIN: f64 = 0.05;
/// The flow speed threshold u* in units of √(g d).
pub const FLOW_SPEED: f64 = 0.5;
/// Rolling when at least this share of frames has a flowing layer.
pub const ROLLING_FRAMES: f64 = 0.8;
/// No flowing layer to speak of at or below this share of frames.
pub const STILL_FRAMES: f64 = 0.1;
/// Cataracting from this mean airborne share.
pub const AIRBORNE_MIN: f64 = 0.05;
/// The bed turns with the drum from this mean Ω/ω; below it, slipping.
pub const TURNING: f64 = 0.5;

/// One particle in the x–z plane with its velocity there and its mass (m, m/s, kg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving {
    /// Position x.
    pub x: f64,
    /// Position z.
    pub z: f64,
    /// Velocity along x.
    pub vx: f64,
    /// Velocity along z.
    pub vz: f64,
    /// Mass.
    pub mass: f64,
}

/// The motion of the bed in one frame (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMotion {
    /// Mass share moving relative to the drum faster than u*.
    pub flowing_share: f64,
    /// The bed's rigid rotation rate over the drum's, Ω/ω.
    pub rotation: f64,
    /// Mass share in dilute space.
    pub airborne_share: f64,
}

/// The motion of `bed` in a drum turning at `omega` (rad/s) about +y, with the flow speed
/// threshold `u_star` (m/s) and `dilute(x, z)` true where the solid fraction is below a
/// quarter of the bed's. Sums run in the order of `bed`.
pub fn frame_motion(
    bed: &[Moving],
    omega: f64,
    u_star: f64,
    dilute: impl Fn(f64, f64) -> bool,
) -> FrameMotion {
    let (mut m, mut flowing, mut airborne, mut l, mut inertia) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in bed {
        let (rx, rz) = (p.vx - omega * p.z, p.vz + omega * p.x);
        m += p.mass;
        if rx.hypot(rz) > u_star {
            flowing += p.mass;
        }
        if dilute(p.x, p.z) {
            airborne += p.mass;
        }
        l += p.mass * (p.vx * p.z - p.vz * p.x);
        inertia += p.mass * (p.x * p.x + p.z * p.z);
    }
    if m <= 0.0 || inertia <= 0.0 || omega == 0.0 {
        return FrameMotion {
            flowing_share: f64::NAN,
            rotation: f64::NAN,
            airborne_share: f64::NAN,
        };
    }
    FrameMotion {
        flowing_share: flowing / m,
        rotation: l / inertia / omega,
        airborne_share: airborne / m,
    }
}

/// The regime of a speed (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    /// A continuous flowing layer on a bed turning with the drum.
    Rolling,
    /// Intermittent avalanches.
    Slumping,
    /// The bed turns with the drum without a flowing layer.
    BlockRotation,
    /// Particles in flight above the bed.
    Cataracting,
    /// The bed slides on the drum wall.
    Slipping,
}

impl Regime {
    /// Every regime, in the order of their codes 1, 2, …
    pub const ALL: [Regime; 5] = [
        Regime::Rolling,
        Regime::Slumping,
        Regime::BlockRotation,
        Regime::Cataracting,
        Regime::Slipping,
    ];

    /// Its code in the observables (`regime@<rpm>rpm`): 1 rolling, 2 slumping, 3 block
    /// rotation, 4 cataracting, 5 slipping.
    pub fn code(self) -> f64 {
        (Self::ALL.iter().position(|&r| r == self).expect("listed") + 1) as f64
    }

    /// The regime of code `c`, if it is one.
    pub fn from_code(c: f64) -> Option<Regime> {
        Self::ALL.into_iter().find(|r| r.code() == c)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Regime::Rolling => "rolling",
            Regime::Slumping => "slumping",
            Regime::BlockRotation => "block rotation",
            Regime::Cataracting => "cataracting",
            Regime::Slipping => "slipping",
        }
    }

    /// Whether the flowing angle and the cohesive index are measured in this regime.
    pub fn surface_valid(self) -> bool {
        matches!(self, Regime::Rolling | Regime::Slumping)
    }

    /// Why the flowing angle and the cohesive index are not reported, for a regime where they
    /// are not.
    pub fn why_not(self) -> Option<&'static str> {
        match self {
            Regime::Rolling | Regime::Slumping => None,
            Regime::BlockRotation => Some(
                "the bed turns with the drum without a flowing layer; its surface angle turns with it",
            ),
            Regime::Cataracting => Some("particles fly off the bed; the surface is not a line"),
            Regime::Slipping => Some("the bed slides on the wall without flowing"),
        }
    }
}

/// The per-speed quantities the regime is read from (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegimeStats {
    /// Share of frames with a flowing layer, F.
    pub flowing_frames: f64,
    /// Mean flowing share.
    pub flowing_share: f64,
    /// Mean Ω/ω.
    pub rotation: f64,
    /// Mean airborne share.
    pub airborne_share: f64,
    /// The flowing angle's rate of turn over the drum's (NaN with fewer than two angles).
    pub surface_turn: f64,
}

/// The least-squares slope of the flowing angle against time over ω (dimensionless): the
/// angles (degrees, NaN where none was fitted) unwrapped across ±180°.
pub fn surface_turn(times: &[f64], angles_deg: &[f64], omega: f64) -> f64 {
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for (&t, &a) in times.iter().zip(angles_deg) {
        if !a.is_finite() {
            continue;
        }
        let a = match pts.last() {
            Some(&(_, prev)) => prev + (a - prev + 180.0).rem_euclid(360.0) - 180.0,
            None => a,
        };
        pts.push((t, a));
    }
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let ma = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let stt: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let sta: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ma)).sum();
    if stt <= 0.0 {
        return f64::NAN;
    }
    (sta / stt).to_radians() / omega
}

/// The regime of a speed from its frames' motions and flowing angles (module docs).
pub fn classify(
    motions: &[FrameMotion],
    times: &[f64],
    angles_deg: &[f64],
    omega: f64,
) -> (Regime, RegimeStats) {
    let ok: Vec<&FrameMotion> = motions
        .iter()
        .filter(|m| m.flowing_share.is_finite())
        .collect();
    let n = ok.len().max(1) as f64;
    let mean = |f: fn(&FrameMotion) -> f64| ok.iter().map(|m| f(m)).sum::<f64>() / n;
    let stats = RegimeStats {
        flowing_frames: ok
            .iter()
            .filter(|m| m.flowing_share >= FLOWING_SHARE_MIN)
            .count() as f64
            / n,
        flowing_share: mean(|m| m.flowing_share),
        rotation: mean(|m| m.rotation),
        airborne_share: mean(|m| m.airborne_share),
        surface_turn: surface_turn(times, angles_deg, omega),
    };
    let regime = if stats.airborne_share >= AIRBORNE_MIN {
        Regime::Cataracting
    } else if stats.rotation < TURNING {
        Regime::Slipping
    } else if stats.flowing_frames >= ROLLING_FRAMES {
        Regime::Rolling
    } else if stats.flowing_frames <= STILL_FRAMES {
        Regime::BlockRotation
    } else {
        Regime::Slumping
    };
    (regime, stats)
}

#[cfg(test)]
mod tests {
    use super::super::drum_surface::{self, SurfaceGrid};
    use super::*;

    const R: f64 = 0.042;
    const D: f64 = 0.002;
    /// 30 rpm.
    const OMEGA: f64 = std::f64::consts::PI;

    /// The centres of a simple cubic lattice of spacing d/2 inside R − d/2 on the solid side
    /// of the line through the centre at flowing angle θ, at rest in the drum's frame.
    fn bed(theta_deg: f64) -> Vec<Moving> {
        let t = theta_deg.to_radians();
        let a = 0.5 * D;
        let n = (R / a).ceil() as i64;
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (x, z) = (i as f64 * a, j as f64 * a);
                if x.hypot(z) <= R - 0.5 * D && -x * t.sin() - z * t.cos() >= 0.0 {
                    out.push(Moving {
                        x,
                        z,
                        vx: OMEGA * z,
                        vz: -OMEGA * x,
                        mass: 1.0,
                    });
                }
            }
        }
        out
    }

    fn u_star() -> f64 {
        FLOW_SPEED * (9.81 * D).sqrt()
    }

    /// The frames of a record at 20 frames a second.
    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|j| 0.05 * j as f64).collect()
    }

    /// A bed turning rigidly with the drum at 30 rpm, its planar face starting at 30°: in
    /// frame j the face stands at 30° + ω t_j (the drum turns clockwise in the x–z plane,
    /// which steepens a face lifted on −x). The interface detector and fit of
    /// [`drum_surface`] on each frame's particles give angles that turn at the drum's rate
    /// (surface turn 1 within 2 %: the fit's error is under 0.5° per frame over a sweep of
    /// 81°); no particle moves relative to the drum (flowing share 0) and the bed's rotation
    /// is the drum's (Ω/ω = 1 within 1e-12): block rotation, where the angle is not
    /// reported.
    #[test]
    fn a_bed_turning_with_the_drum_is_block_rotation() {
        let g = SurfaceGrid {
            radius_m: R,
            width_m: 0.02,
            particle_diameter_m: D,
            spacing_m: 0.5 * D,
            wall_layer_m: 2.0 * D,
        };
        let ts = times(10);
        let mut motions = Vec::new();
        let mut angles = Vec::new();
        for &t in &ts {
            let b = bed(30.0 + (OMEGA * t).to_degrees());
            let points: Vec<_> = b.iter().map(|p| (p.x, p.z, 1e-9)).collect();
            angles.push(drum_surface::frame_angle_deg(&g.interface_of(&points), 0.5).unwrap());
            motions.push(frame_motion(&b, OMEGA, u_star(), |_, _| false));
        }
        let (regime, s) = classify(&motions, &ts, &angles, OMEGA);
        println!("block rotation: {s:?}, angles {angles:?}");
        assert_eq!(regime, Regime::BlockRotation);
        assert_eq!(s.flowing_frames, 0.0);
        assert!((s.rotation - 1.0).abs() < 1e-12, "{}", s.rotation);
        assert!((s.surface_turn - 1.0).abs() < 0.02, "{}", s.surface_turn);
        assert!(!regime.surface_valid() && regime.why_not().is_some());
    }

    /// The 35° bed with the particles within 3 mm of its surface (a flowing layer of about 9 %
    /// of the mass) sliding down it at 0.3 m/s relative to the drum: in every frame, rolling;
    /// in 4 frames of 20, slumping; in none, block rotation. The same bed at rest in the
    /// laboratory (Ω/ω = 0: the drum slides under it) is slipping, and with 10 % of its mass
    /// flying, cataracting.
    #[test]
    fn a_flowing_layer_in_every_frame_is_rolling_and_in_some_slumping() {
        let t = 35f64.to_radians();
        let plug = bed(35.0);
        let mut layer = plug.clone();
        let (ux, uz) = (t.cos(), -t.sin());
        let mut in_layer = 0;
        for p in &mut layer {
            // Depth below the surface line, along its inward normal (−sin θ, −cos θ).
            let depth = -p.x * t.sin() - p.z * t.cos();
            if depth < 0.003 {
                p.vx += 0.3 * ux;
                p.vz += 0.3 * uz;
                in_layer += 1;
            }
        }
        let share = in_layer as f64 / layer.len() as f64;
        assert!(share > FLOWING_SHARE_MIN && share < 0.2, "{share}");
        let ts = times(20);
        let angles = vec![35.0; 20];
        let run = |flowing: &dyn Fn(usize) -> bool| {
            let m: Vec<FrameMotion> = (0..20)
                .map(|j| {
                    let b = if flowing(j) { &layer } else { &plug };
                    frame_motion(b, OMEGA, u_star(), |_, _| false)
                })
                .collect();
            classify(&m, &ts, &angles, OMEGA)
        };
        let (r, s) = run(&|_| true);
        assert_eq!(r, Regime::Rolling, "{s:?}");
        assert!((s.flowing_share - share).abs() < 1e-12);
        assert_eq!(s.surface_turn, 0.0);
        assert!(r.surface_valid());
        let (r, s) = run(&|j| j % 5 == 2);
        assert_eq!((r, s.flowing_frames), (Regime::Slumping, 0.2));
        assert!(r.surface_valid());
        assert_eq!(run(&|_| false).0, Regime::BlockRotation);
        let still: Vec<Moving> = plug
            .iter()
            .map(|p| Moving {
                vx: 0.0,
                vz: 0.0,
                ..*p
            })
            .collect();
        let m = vec![frame_motion(&still, OMEGA, u_star(), |_, _| false); 20];
        let (r, s) = classify(&m, &ts, &angles, OMEGA);
        assert_eq!(r, Regime::Slipping, "{s:?}");
        assert_eq!(s.rotation, 0.0);
        // A tenth of the particles (every tenth) counted in flight.
        let k = std::cell::Cell::new(0);
        let flying = frame_motion(&layer, OMEGA, u_star(), |_, _| {
            k.set(k.get() + 1);
            k.get() % 10 == 0
        });
        let (r, _) = classify(&vec![flying; 20], &ts, &angles, OMEGA);
        assert_eq!(r, Regime::Cataracting);
        assert!(!r.surface_valid());
        for r in Regime::ALL {
            assert_eq!(Regime::from_code(r.code()), Some(r));
        }
    }

    /// Angles crossing ±180° unwrap: 170°, −170°, −150° at 1 s apart is a turn of 20° a
    /// second.
    #[test]
    fn the_surface_turn_unwraps_the_angle() {
        let turn = surface_turn(&[0.0, 1.0, 2.0], &[170.0, -170.0, -150.0], 1.0);
        assert!((turn - 20f64.to_radians()).abs() < 1e-12, "{turn}");
        assert!(surface_turn(&[0.0], &[1.0], 1.0).is_nan());
    }
}
