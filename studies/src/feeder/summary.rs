//! What a scenario measures: one sample of the observables per sampling interval while
//! feeding, and at the end its summary (flow statistics after start-up, feed factors per fill
//! band, the dominant and blade-passing frequencies, flow patterns, corner forces) and its
//! mass balance.

use super::observe::{self, Sample};
use super::scenario::Scenario;
use super::setup::{ScenarioSim, alive_mass, in_region, rows_in};
use super::state::State;
use crate::results::{Balance, ScenarioSummary};
use feedtwin_core::particles::NO_INDEX;
use feedtwin_core::sdk::vec3;
use feedtwin_core::{Aabb, BodyHandle, Simulation};
use feedtwin_geometry::{Assembly, region};

/// Mean per-particle value of `sums` over the alive particles in `b`; NaN without a box or
/// when none is in it.
fn region_force(sim: &Simulation, sums: &[f64], b: Option<Aabb>) -> f64 {
    let Some(b) = b else { return f64::NAN };
    let p = sim.particles();
    let (mut total, mut n) = (0.0, 0usize);
    for i in 0..p.len() {
        if p.alive[i] != 0 && b.contains(p.x[i]) {
            total += sums[i];
            n += 1;
        }
    }
    if n == 0 { f64::NAN } else { total / n as f64 }
}

/// Takes the outlet's new exits onto the catch scale and appends one sample.
pub(crate) fn record(s: &Scenario, asm: &Assembly, m: &mut ScenarioSim, st: &mut State) {
    let f = &s.fidelity;
    let t0 = st.feed_start_s;
    for r in &m.sim.sink_log()[st.sink_seen..] {
        st.scale.push(r.time - t0, r.mass, r.tag);
    }
    st.sink_seen = m.sim.sink_log().len();
    let t = m.sim.time() - t0;
    let flow_kg_h = st.scale.flow_at(t, f.flow_window_s) * 3600.0;
    let net = st.mass_in_kg - st.prime_out_kg - st.scale.total();
    let sums = m.sim.normal_force_sums();
    let angle = |x: Option<&(BodyHandle, usize)>| {
        x.map_or(f64::NAN, |&(h, _)| m.sim.bodies()[h.0 as usize].angle)
    };
    st.samples.push(Sample {
        time_s: t,
        catch_mass_kg: st.scale.total(),
        mass_flow_kg_h: flow_kg_h,
        fill_pct: observe::fill_level_pct(net, m.full_mass_kg),
        feed_factor_g_rev: observe::feed_factor_g_rev(flow_kg_h, s.screw_rpm),
        screw_angle_rad: angle(m.screws.first()),
        agitator_angle_rad: angle(m.agitator.as_ref()),
        tracer_fraction: st
            .scale
            .band_share(t, f.flow_window_s, f.bands.saturating_sub(1)),
        force_left_n: region_force(&m.sim, &sums, in_region(asm, region::LEFT_CORNER)),
        force_right_n: region_force(&m.sim, &sums, in_region(asm, region::RIGHT_CORNER)),
    });
}

/// Share of the particles `ids` still within `d` of where they were at feed start.
fn stagnant_share(sim: &Simulation, ids: &[u32], d: f64) -> f64 {
    if ids.is_empty() {
        return f64::NAN;
    }
    let p = sim.particles();
    let still = ids
        .iter()
        .filter(|&&id| {
            let row = p.index_of[id as usize];
            row != NO_INDEX
                && p.alive[row as usize] != 0
                && vec3::norm(vec3::sub(p.x[row as usize], p.x_initial[row as usize])) < d
        })
        .count();
    still as f64 / ids.len() as f64
}

/// The blade-passing frequency (Hz) of the machine `asm` at the scenario's speeds: the
/// assembly's blade count times the agitator's revolutions per second; 0 without an agitator.
pub fn blade_freq_hz(s: &Scenario, asm: &Assembly) -> f64 {
    let blades = crate::machines::agitator_blades(asm).map_or(0.0, f64::from);
    blades * (s.screw_rpm / s.ratio / 60.0)
}

/// The scenario's summary from its samples and its final state.
pub(crate) fn summarize(
    s: &Scenario,
    asm: &Assembly,
    m: &ScenarioSim,
    st: &State,
) -> ScenarioSummary {
    let f = &s.fidelity;
    let after: Vec<&Sample> = st
        .samples
        .iter()
        .filter(|x| x.time_s >= f.startup_s)
        .collect();
    let flows: Vec<f64> = after.iter().map(|x| x.mass_flow_kg_h).collect();
    let (mean, sd) = observe::mean_sd(&flows);
    let initial_fill = observe::fill_level_pct(st.mass_in_kg - st.prime_out_kg, m.full_mass_kg);
    let [medium, low] = observe::fill_bands(initial_fill);
    // Periods shorter than the flow window are smoothed away by Eq. 1, so scan up to 1/window.
    let (freq, amp) = crate::analysis::dominant_frequency(
        &flows,
        f.sample_s,
        0.0,
        (1.0 / f.flow_window_s).min(0.5 / f.sample_s),
    )
    .map_or((f64::NAN, f64::NAN), |p| (p.frequency, p.amplitude));
    let mean_of = |g: &dyn Fn(&Sample) -> f64| {
        let v: Vec<f64> = after
            .iter()
            .map(|x| g(x))
            .filter(|v| v.is_finite())
            .collect();
        observe::mean_sd(&v).0
    };
    let fl = mean_of(&|x| x.force_left_n);
    let fr = mean_of(&|x| x.force_right_n);
    let count_in = |name: &str| rows_in(&m.sim, in_region(asm, name)).len();
    let drawdown = |now: usize, start: usize| {
        if start == 0 {
            f64::NAN
        } else {
            1.0 - now as f64 / start as f64
        }
    };
    let (first_half, late) = observe::half_flows(&st.samples, f.startup_s);
    let back = drawdown(count_in(region::BACK), st.back0);
    let front = drawdown(count_in(region::FRONT), st.front0);
    ScenarioSummary {
        mean_flow_kg_h: mean,
        sd_flow_kg_h: sd,
        feed_factor_medium_g_rev: observe::feed_factor_in_band(&st.samples, f.startup_s, medium),
        feed_factor_low_g_rev: observe::feed_factor_in_band(&st.samples, f.startup_s, low),
        dominant_freq_hz: freq,
        dominant_amplitude_kg_h: amp,
        blade_freq_hz: blade_freq_hz(s, asm),
        bypass_top_share: st.scale.early_band_share(0.1, f.bands.saturating_sub(1)),
        stagnant_left: stagnant_share(&m.sim, &st.left_ids, f.particle_diameter_m),
        stagnant_right: stagnant_share(&m.sim, &st.right_ids, f.particle_diameter_m),
        back_front_drawdown: if front > 0.0 { back / front } else { f64::NAN },
        back_drawdown: back,
        front_drawdown: front,
        late_flow_kg_h: late,
        flow_rise: observe::flow_rise(first_half, late),
        force_left_n: fl,
        force_right_n: fr,
        mass_in_kg: st.mass_in_kg,
        mass_out_kg: st.prime_out_kg + st.scale.total(),
        particles: st.inserted,
        wall_seconds: st.wall_seconds,
        particle_steps_per_s: st.particle_steps / st.wall_seconds.max(1e-9),
        feed_particle_steps_per_s: st.feed_particle_steps / st.feed_wall_seconds.max(1e-9),
        threads: s.threads,
    }
}

/// Where every sphere went: inserted = inside + removed.
pub(crate) fn balance(m: &ScenarioSim, st: &State) -> Balance {
    let p = m.sim.particles();
    Balance {
        spheres_inserted: p.index_of.len(),
        spheres_inside: (0..p.len()).filter(|&i| p.alive[i] != 0).count(),
        spheres_out: m.sim.sink_log().len(),
        mass_in_kg: st.mass_in_kg,
        mass_inside_kg: alive_mass(&m.sim),
        mass_out_kg: m.sim.sink_log().iter().map(|r| r.mass).sum(),
    }
}
