//! Rolling, sliding and free flight of one sphere on the plane z = 0 (docs/VERIFICATION.md "Rolling,
//! sliding, free flight"), through the engine with gravity.
//!
//! Rigid-body results with rolling resistance M = μr Fn R (seed Eq. 16, type A) and Coulomb
//! friction μs, for a solid sphere (I = 2/5 mR²):
//! - rolling on a level plane decelerates at (5/7)μr g, stops after 7v0²/(10μr g) in
//!   7v0/(5μr g);
//! - on an incline θ it stays at rest iff tanθ ≤ μr, else rolls at (5/7)g(sinθ − μr cosθ);
//! - with μr = 0 it rolls without slip iff tanθ ≤ 3.5μs, at a = (5/7)g sinθ, else it slides at
//!   a = g(sinθ − μs cosθ) with angular acceleration 5μs g cosθ/(2R);
//! - free fall z = z0 − ½gt² is exact for velocity Verlet up to rounding.
//!
//! An incline is made by tilting gravity, g = 9.81 (sinθ, 0, −cosθ), over the level plane.
//!
//! The rolling resistance is that of `hertz_mindlin+rolling`, the elastic–plastic
//! spring-dashpot (EPSD, `feedtwin_rolling::ElasticPlastic`): a rotational spring
//! k_r = 2.25 Sn μr² R*² with dashpot c_r = 2η_r√(I k_r), capped at μr Fn R. In gross rolling it
//! is the torque above; at rest the spring holds the static torque, after a damped rocking
//! about the contact point: I_c φ̈ = −k_r φ − c_r φ̇ with I_c = I + mR² = 7/5 mR² (the Mindlin
//! spring, St = 8G*a, is ~40 times stiffer than k_r/R² here, so the contact point stays put), whose
//! amplitude decays as exp(−λt), λ = c_r/(2I_c) = η_r√(I k_r)/I_c ≈ 27 1/s for this ball
//! ([`rocking_decay_rate`]). The rest checks measure after ln(10⁴)/λ ≈ 0.35 s, when the
//! rocking is 10⁴ times smaller than at the start.
//!
//! The constant directional torque (`hertz_mindlin+cdt`, `feedtwin_rolling::ConstantTorque`)
//! has no static state: below the limit its no-reversal cap is a damper I/dt on ω, so on an
//! incline with tanθ < μr the friction torque f(R − δ), f = mg sinθ, is held only by a spin
//! ω = dt f (R − δ)/I and the ball creeps at v = ω(R − δ) = 2.5 g sinθ dt (1 − δ/R)² ([`incline_rest_cdt`]).

use super::CheckRow;
use super::util::{self, G};
use feedtwin_core::{Aabb, ParticleId, Simulation, SphereSpec};
use feedtwin_rolling::elastic_plastic::DEFAULT_ETA_R;

/// Ball radius (m).
const R: f64 = 0.005;
/// Time step (s): t_R = 4.3e-4 s for this material, and the normal contact oscillation at the
/// static load lasts about 5e-3 s, so 2e-5 s resolves it in 240 steps.
const DT: f64 = 2e-5;

/// A soft DEM material (E 1e7 Pa) so that second-long runs take ~10⁴ steps.
fn ball() -> feedtwin_contact_sdk::Species {
    util::species("ball", 1.0e7, 0.3, 2500.0)
}

/// A ball resting on the floor under gravity tilted by θ, at its static overlap, with velocity
/// `v` along x and spin `w` about y, time step `dt` ([`DT`] but for the time-step study);
/// returns the simulation and the ball's id.
fn ball_on_floor(
    law: &str,
    mu_s: f64,
    mu_r: f64,
    theta: f64,
    v: f64,
    w: f64,
    dt: f64,
) -> (Simulation, ParticleId) {
    let sp = ball();
    let m = util::sphere_mass(R, sp.density);
    let table = util::table(vec![sp.clone()], util::interaction(0.5, mu_s, mu_r));
    let gravity = [G * theta.sin(), 0.0, -G * theta.cos()];
    let mut sim = util::build(
        table,
        law,
        Aabb::new([-0.05, -0.02, -0.01], [0.25, 0.02, 0.03]),
        dt,
        gravity,
        0.4 * R,
    );
    util::add_floor(&mut sim, 0);
    let delta = util::static_overlap(util::e_star(&sp, &sp), R, m * G * theta.cos());
    let mut s = SphereSpec::at_rest([0.0, 0.0, R - delta], R, sp.density, 0);
    s.velocity = [v, 0.0, 0.0];
    s.omega = [0.0, w, 0.0];
    let id = sim.add_sphere(&s).expect("ball");
    (sim, id)
}

/// Static overlap (m) of the ball resting on the floor under gravity tilted by θ (Hertz).
fn rest_overlap(theta: f64) -> f64 {
    let sp = ball();
    let m = util::sphere_mass(R, sp.density);
    util::static_overlap(util::e_star(&sp, &sp), R, m * G * theta.cos())
}

/// Decay rate λ (1/s) of the rocking of the ball at rest on the floor (tilt θ) with EPSD
/// rolling resistance μr (module doc): λ = η_r √(I k_r)/(I + mR²), k_r = 2.25 Sn μr² R²,
/// Sn = 2E*√(Rδ) at the static overlap δ, I = 2/5 mR², η_r the default 0.3 of the law.
fn rocking_decay_rate(mu_r: f64, theta: f64) -> f64 {
    let sp = ball();
    let m = util::sphere_mass(R, sp.density);
    let sn = 2.0 * util::e_star(&sp, &sp) * (R * rest_overlap(theta)).sqrt();
    let k_r = 2.25 * sn * mu_r * mu_r * R * R;
    let i = 0.4 * m * R * R;
    DEFAULT_ETA_R * (i * k_r).sqrt() / (i + m * R * R)
}

/// Time (s) after which the EPSD rocking of [`rocking_decay_rate`] is 10⁴ times smaller.
fn settle_time(mu_r: f64, theta: f64) -> f64 {
    1e4f64.ln() / rocking_decay_rate(mu_r, theta)
}

/// One sample of the ball: time, x, v_x, ω_y and the height z of its centre.
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    x: f64,
    v: f64,
    w: f64,
    z: f64,
}

/// The ball after each of `n` steps; stops early on a step error.
fn trace(sim: &mut Simulation, id: ParticleId, n: usize) -> Vec<Sample> {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        if sim.step().is_err() {
            break;
        }
        let k = util::row(sim, id);
        let st = sim.particles();
        out.push(Sample {
            t: sim.time(),
            x: st.x[k][0],
            v: st.v[k][0],
            w: st.omega[k][1],
            z: st.x[k][2],
        });
    }
    out
}

/// Least-squares slope of v against t.
fn slope(pts: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (mut n, mut st, mut sv, mut stt, mut stv) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (t, v) in pts {
        n += 1.0;
        st += t;
        sv += v;
        stt += t * t;
        stv += t * v;
    }
    (n * stv - st * sv) / (n * stt - st * st)
}

/// Rolling with resistance μr = 0.1 from v0 = 0.1 m/s, ω0 = v0/R (2 %, docs/VERIFICATION.md;
/// 0.701 m/s², 7.14 mm, 0.143 s there), law `hertz_mindlin+rolling` (EPSD, at its Eq. 16 limit
/// while rolling). The arm in the law is R − δ, δ/R ≈ 2e-3 here; the EPSD spring winds up over
/// the first φ = μr Fn R/k_r ≈ 5e-3 rad (25 µm of travel) and rocks back by as much after the
/// stop, 0.4 % of the stopping distance.
pub fn rolling_resistance() -> Vec<CheckRow> {
    const C: &str = "rolling-resistance";
    let (mu_r, v0) = (0.1, 0.1);
    let a = 5.0 / 7.0 * mu_r * G;
    let (s_stop, t_stop) = (
        7.0 * v0 * v0 / (10.0 * mu_r * G),
        7.0 * v0 / (5.0 * mu_r * G),
    );
    let (mut sim, id) = ball_on_floor("hertz_mindlin+rolling", 0.5, mu_r, 0.0, v0, v0 / R, DT);
    let n = (1.3 * t_stop / DT) as usize;
    let tr = trace(&mut sim, id, n);
    if tr.len() < n {
        return util::failed_rows(C, "run stopped early");
    }
    let got_a = -slope(
        tr.iter()
            .filter(|p| p.v > 0.2 * v0 && p.v < 0.9 * v0)
            .map(|p| (p.t, p.v)),
    );
    // Stop: the first time the speed falls below 0.1 % of v0 (the linear decrease puts that
    // 0.1 % before the stop, inside the 2 %).
    let t_got = tr
        .iter()
        .find(|p| p.v < 1e-3 * v0)
        .map_or(f64::NAN, |p| p.t);
    let s_got = tr.last().unwrap().x;
    vec![
        CheckRow::rel(C, "deceleration (5/7)μr g (m/s²)", a, got_a, 0.02),
        CheckRow::rel(
            C,
            "stopping distance 7v0²/(10μr g) (m)",
            s_stop,
            s_got,
            0.02,
        ),
        CheckRow::rel(C, "stop time 7v0/(5μr g) (s)", t_stop, t_got, 0.02),
    ]
}

/// At rest on an incline iff tanθ ≤ μr (μr = 0.1, μs = 0.5, law `hertz_mindlin+rolling`, EPSD):
/// tanθ = 0.05 must come to rest and stay there, tanθ = 0.2 must roll at
/// (5/7)g(sinθ − μr cosθ).
pub fn incline_rest() -> Vec<CheckRow> {
    const C: &str = "incline-rest";
    let mu_r = 0.1;
    let mut rows = Vec::new();
    // Below μr: after the EPSD rocking has decayed 10⁴ times (t_s = ln 10⁴/λ ≈ 0.35 s, module
    // doc; its initial amplitude is the static wind-up R·mg sinθ R/k_r ≈ 1.3e-5 m) the ball must
    // not move over the next 0.1 s. Tolerance 1e-4 R on the displacement: the settling itself is
    // that 1.3e-5 m plus the elastic tangential deflection f/St ≈ 5e-8 m, and a ball rolling
    // freely would cover ~7 mm in 0.1 s; on the final speed 1e-4 R/0.2 s.
    let th = 0.05f64.atan();
    let t_s = settle_time(mu_r, th);
    let n_s = (t_s / DT).ceil() as usize;
    let n = n_s + (0.1 / DT).round() as usize;
    let (mut sim, id) = ball_on_floor("hertz_mindlin+rolling", 0.5, mu_r, th, 0.0, 0.0, DT);
    let tr = trace(&mut sim, id, n);
    if tr.len() < n {
        return util::failed_rows(C, "run stopped early");
    }
    let moved = tr[n - 1].x - tr[n_s].x;
    rows.push(CheckRow::abs(
        C,
        &format!(
            "tanθ=0.05: displacement over t {t_s:.2}-{:.2} s (m)",
            t_s + 0.1
        ),
        0.0,
        moved,
        1e-4 * R,
    ));
    rows.push(CheckRow::abs(
        C,
        "tanθ=0.05: final speed (m/s)",
        0.0,
        tr[n - 1].v,
        1e-4 * R / 0.2,
    ));
    // Above μr: rolls; the acceleration from the slope of v(t) after the EPSD spring has wound
    // up to its limit (φ = μr Fn R/k_r ≈ 5e-3 rad, reached within ~10 ms), over t 0.05-0.2 s
    // (2 %, as the rolling check). NOTE: the displacement ½at² from rest is not the measure:
    // during the wind-up the resistance is below its limit, which leaves a velocity offset of
    // ~2e-3 m/s, i.e. ~3 % of ½at² at 0.2 s; a property of the elastic model, not of the limit.
    let t_end = 0.2;
    let n = (t_end / DT).round() as usize;
    let th = 0.2f64.atan();
    let (mut sim, id) = ball_on_floor("hertz_mindlin+rolling", 0.5, mu_r, th, 0.0, 0.0, DT);
    let tr = trace(&mut sim, id, n);
    if tr.len() < n {
        return util::failed_rows(C, "run stopped early");
    }
    let a = 5.0 / 7.0 * G * (th.sin() - mu_r * th.cos());
    rows.push(CheckRow::rel(
        C,
        "tanθ=0.2: a = (5/7)g(sinθ−μr cosθ) (m/s²)",
        a,
        slope(tr.iter().filter(|p| p.t > 0.05).map(|p| (p.t, p.v))),
        0.02,
    ));
    rows
}

/// The creep of the constant directional torque (law `hertz_mindlin+cdt`) on the incline
/// tanθ = 0.05 < μr = 0.1 (module doc): the steady downhill speed is
/// v = 2.5 g sinθ dt (1 − δ/R)² (2 %), and ∝ dt: halving dt halves it. This documents a property
/// of that model (why the `+rolling` laws use EPSD), not a requirement.
pub fn incline_rest_cdt() -> Vec<CheckRow> {
    const C: &str = "incline-rest-cdt";
    let mu_r = 0.1;
    let th = 0.05f64.atan();
    let arm = 1.0 - rest_overlap(th) / R;
    let mut rows = Vec::new();
    for (dt, label) in [(DT, "dt"), (0.5 * DT, "dt/2")] {
        let n = (0.2 / dt).round() as usize;
        let (mut sim, id) = ball_on_floor("hertz_mindlin+cdt", 0.5, mu_r, th, 0.0, 0.0, dt);
        let tr = trace(&mut sim, id, n);
        if tr.len() < n {
            return util::failed_rows(C, "run stopped early");
        }
        // The speed averaged over the second half (steady after the first few ms).
        let v = (tr[n - 1].x - tr[n / 2].x) / (tr[n - 1].t - tr[n / 2].t);
        rows.push(CheckRow::rel(
            C,
            &format!("{label}: creep 2.5 g sinθ dt (1−δ/R)² (m/s)"),
            2.5 * G * th.sin() * dt * arm * arm,
            v,
            0.02,
        ));
    }
    rows
}

/// μr = 0, μs = 0.2 (law `hertz_mindlin+rolling`, whose EPSD part is inert at μr = 0: k_r = 0,
/// zero torque, history cleared; run through it on purpose): rolls without slip for tanθ ≤ 3.5μs = 0.7 (20°, 30°),
/// slides above (45°, 60°). Accelerations 2 % (as the rolling check); the normalised slip of
/// the contact point of a rolling ball, (v − ωz)/v with z = R − δ its distance from the centre,
/// 1e-3 (the Mindlin spring only stores an elastic stretch).
pub fn incline_roll() -> Vec<CheckRow> {
    const C: &str = "incline-roll";
    let mu_s = 0.2;
    let t_end = 0.1;
    let n = (t_end / DT).round() as usize;
    let mut rows = Vec::new();
    for deg in [20.0f64, 30.0, 45.0, 60.0] {
        let th = deg.to_radians();
        let (mut sim, id) = ball_on_floor("hertz_mindlin+rolling", mu_s, 0.0, th, 0.0, 0.0, DT);
        let tr = trace(&mut sim, id, n);
        if tr.len() < n {
            rows.extend(util::failed_rows(C, &format!("{deg}° run stopped early")));
            continue;
        }
        let late = || tr.iter().filter(|p| p.t > 0.2 * t_end);
        let a = slope(late().map(|p| (p.t, p.v)));
        let alpha = slope(late().map(|p| (p.t, p.w)));
        let last = tr[n - 1];
        if th.tan() <= 3.5 * mu_s {
            rows.push(CheckRow::rel(
                C,
                &format!("{deg}° rolls: a = (5/7)g sinθ (m/s²)"),
                5.0 / 7.0 * G * th.sin(),
                a,
                0.02,
            ));
            rows.push(CheckRow::abs(
                C,
                &format!("{deg}° rolls: contact slip (v−ωz)/v"),
                0.0,
                (last.v - last.w * last.z) / last.v,
                1e-3,
            ));
        } else {
            rows.push(CheckRow::rel(
                C,
                &format!("{deg}° slides: a = g(sinθ−μs cosθ) (m/s²)"),
                G * (th.sin() - mu_s * th.cos()),
                a,
                0.02,
            ));
            rows.push(CheckRow::rel(
                C,
                &format!("{deg}° slides: dω/dt = 5μs g cosθ/(2R)"),
                2.5 * mu_s * G * th.cos() / R,
                alpha,
                0.02,
            ));
        }
    }
    rows
}

/// Free fall for 1 s with dt = 1e-4 s from rest and with a horizontal velocity: velocity Verlet
/// integrates a constant force exactly, so only rounding remains (1e-9 relative,
/// docs/VERIFICATION.md).
pub fn free_fall() -> Vec<CheckRow> {
    const C: &str = "free-fall";
    let sp = ball();
    let dt = 1e-4;
    // NOTE: a narrow column, so the cell grid stays small (cells are ~2.4 R wide).
    let table = util::table(vec![sp.clone()], util::interaction(0.5, 0.5, 0.0));
    let mut sim = util::build(
        table,
        "hertz_mindlin",
        Aabb::new([-0.02, -0.02, -4.6], [0.33, 0.02, 0.52]),
        dt,
        [0.0, 0.0, -G],
        0.4 * R,
    );
    let mut s = SphereSpec::at_rest([0.0, 0.0, 0.5], R, sp.density, 0);
    s.velocity = [0.3, 0.0, 0.0];
    let Ok(id) = sim.add_sphere(&s) else {
        return util::failed_rows(C, "set-up failed");
    };
    let mut rows = Vec::new();
    for (steps, label) in [(1000u64, "0.1"), (4000, "0.5"), (5000, "1")] {
        if sim.run(steps).is_err() {
            return util::failed_rows(C, "run stopped early");
        }
        let t = sim.time();
        let k = util::row(&sim, id);
        let st = sim.particles();
        rows.push(CheckRow::rel(
            C,
            &format!("t={label} s: fall ½gt² (m)"),
            0.5 * G * t * t,
            0.5 - st.x[k][2],
            1e-9,
        ));
        rows.push(CheckRow::rel(
            C,
            &format!("t={label} s: speed gt (m/s)"),
            G * t,
            -st.v[k][2],
            1e-9,
        ));
        rows.push(CheckRow::rel(
            C,
            &format!("t={label} s: x = v0 t (m)"),
            0.3 * t,
            st.x[k][0],
            1e-9,
        ));
    }
    rows
}

/// A ball at rest on a plane with rolling resistance stays at rest (μr = 0.1), with both rolling
/// parts:
/// - `hertz_mindlin+rolling` (EPSD): exactly at rest it never spins (ω stays 0 over 10⁴ steps); a small initial
///   spin of 1e-3 rad/s is absorbed by the spring and its rocking damped, so after the settling
///   time t_s = ln 10⁴/λ ≈ 0.35 s (module doc) |ω| ≤ ε = 1e-6 rad/s (a surface speed of 5 nm/s)
///   and |v| ≤ ε R over [t_s, 2t_s];
/// - `hertz_mindlin+cdt` (CDT): the same over 10⁴ steps, second half for the spin: its
///   no-reversal cap removes the spin within a step instead of chattering with ±μr Fn R.
pub fn rest_no_chatter() -> Vec<CheckRow> {
    const C: &str = "rest-no-chatter";
    let mut rows = Vec::new();
    let n_epsd = 2 * (settle_time(0.1, 0.0) / DT).ceil() as usize;
    for (law, tag, n) in [
        ("hertz_mindlin+rolling", "epsd", n_epsd),
        ("hertz_mindlin+cdt", "cdt", 10_000),
    ] {
        // Exactly at rest nothing ever turns, so 10⁴ steps suffice for both.
        let (mut sim, id) = ball_on_floor(law, 0.5, 0.1, 0.0, 0.0, 0.0, DT);
        let tr = trace(&mut sim, id, 10_000);
        if tr.len() < 10_000 {
            return util::failed_rows(C, &format!("{tag} run stopped early"));
        }
        let w_max = tr.iter().map(|p| p.w.abs()).fold(0.0, f64::max);
        rows.push(CheckRow::abs(
            C,
            &format!("{tag} at rest: max |ω| (rad/s)"),
            0.0,
            w_max,
            1e-6,
        ));
        let (mut sim, id) = ball_on_floor(law, 0.5, 0.1, 0.0, 0.0, 1e-3, DT);
        let tr = trace(&mut sim, id, n);
        if tr.len() < n {
            return util::failed_rows(C, &format!("{tag} run stopped early"));
        }
        let w_late = tr[n / 2..].iter().map(|p| p.w.abs()).fold(0.0, f64::max);
        let x_late = tr[n / 2..].iter().map(|p| p.v.abs()).fold(0.0, f64::max);
        rows.push(CheckRow::abs(
            C,
            &format!("{tag} spin 1e-3 rad/s: max |ω| late (rad/s)"),
            0.0,
            w_late,
            1e-6,
        ));
        rows.push(CheckRow::abs(
            C,
            &format!("{tag} spin 1e-3 rad/s: max |v| late (m/s)"),
            0.0,
            x_late,
            1e-6 * R,
        ));
    }
    rows
}
