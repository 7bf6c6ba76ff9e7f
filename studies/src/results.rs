//! Results on disk, in one place: the names of the files a scenario and a study write, what
//! they hold (a scenario's time series, exits and [`SummaryFile`]), how they are written and
//! read back, and the key a stored result or checkpoint is reused under ([`engine_key`],
//! [`engine_fingerprint`]).

use crate::feeder::observe::{CatchScale, Sample};
use crate::feeder::scenario::Scenario;
use crate::measurements::MassSeries;
use feedtwin_geometry::Assembly;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File names inside a scenario directory and a study directory.
pub mod files {
    /// Time series (CSV), one row per sample.
    pub const TIMESERIES: &str = "timeseries.csv";
    /// Every exit from the outlet (CSV): time, mass, band.
    pub const EXITS: &str = "exits.csv";
    /// The summary (JSON); written last, so its presence marks a finished scenario.
    pub const SUMMARY: &str = "summary.json";
    /// The resumable checkpoint (removed when the scenario finishes).
    pub const CHECKPOINT: &str = "checkpoint.bin";
    /// The directory of a scenario's VTK snapshots.
    pub const VTK_DIR: &str = "vtk";
    /// The mass flow against time with the blade passages (PNG).
    pub const MASS_FLOW_PNG: &str = "mass_flow.png";
    /// The feed factor against the fill level (PNG).
    pub const FEED_FACTOR_PNG: &str = "feed_factor.png";
    /// The snapshot stem of the settled bed, when the screws and agitator start.
    pub const SETTLED: &str = "settled";
    /// The snapshot stem at the start of the measured feeding: after priming (the first
    /// exit), or the settled bed when the scenario does not prime.
    pub const FEED_START: &str = "feed_start";
    /// The snapshot stem at the end of the run.
    pub const END: &str = "end";
    /// The study's summary table (CSV), one row per finished scenario.
    pub const SUMMARY_CSV: &str = "summary.csv";
    /// The study's design points (CSV), one row per point with a finished replicate: the
    /// mean, sd and confidence interval of each observable over its replicates.
    pub const POINTS_CSV: &str = "points.csv";
    /// The study's report (Markdown).
    pub const REPORT: &str = "report.md";

    /// The snapshot stem `t` s after the screws started (`t000.100`).
    pub fn snapshot_stem(t: f64) -> String {
        format!("t{t:07.3}")
    }

    /// The bed view of snapshot `stem` (PNG).
    pub fn bed_png(stem: &str) -> String {
        format!("bed_{stem}.png")
    }

    /// The particles of snapshot `stem`, inside [`VTK_DIR`].
    pub fn particles_vtk(stem: &str) -> String {
        format!("particles_{stem}.vtk")
    }

    /// The walls of snapshot `stem`, inside [`VTK_DIR`].
    pub fn walls_vtk(stem: &str) -> String {
        format!("walls_{stem}.vtk")
    }

    /// The response surfaces of group `label` (PNG).
    pub fn contour_png(label: &str) -> String {
        format!("contour_{label}.png")
    }

    /// The analysis of group `label` (JSON).
    pub fn analysis_json(label: &str) -> String {
        format!("analysis_{label}.json")
    }
}

/// What stored results and checkpoints are keyed by, besides the machine: the trajectory
/// version (for the human reader) and the build-time hash of the engine's and the laws'
/// sources ([`feedtwin_core::SOURCE_HASH`]), so that a change to that code which forgot to
/// raise the version still does not reuse a stale run. A result made under another key is
/// computed again rather than reused.
pub fn engine_key() -> String {
    format!(
        "trajectory v{} sources {}",
        feedtwin_core::TRAJECTORY_VERSION,
        feedtwin_core::SOURCE_HASH
    )
}

/// [`engine_key`] and a hash of the machine's parts (surfaces and axes), which a finished
/// scenario and a checkpoint record: a change to either (a new engine, or a mesh that now
/// follows the particle size) means the scenario must be computed again.
pub fn engine_fingerprint(asm: &Assembly) -> String {
    let words = asm.parts.iter().flat_map(|p| {
        let b = feedtwin_core::Body::new(&p.name, p.shape.clone(), 0);
        std::iter::once(b.fingerprint()).chain(p.origin.iter().chain(&p.axis).map(|c| c.to_bits()))
    });
    format!(
        "{} machine {:016x}",
        engine_key(),
        feedtwin_core::fnv1a(words.flat_map(u64::to_le_bytes))
    )
}

/// Per-scenario results, as written to `summary.json` and one row of `summary.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ScenarioSummary {
    /// Mean mass flow after start-up (kg/h).
    #[serde(deserialize_with = "f64_or_nan")]
    pub mean_flow_kg_h: f64,
    /// Standard deviation of the mass flow after start-up (kg/h).
    #[serde(deserialize_with = "f64_or_nan")]
    pub sd_flow_kg_h: f64,
    /// Feed factor at medium fill (g/rev); NaN when that fill level was not reached.
    #[serde(deserialize_with = "f64_or_nan")]
    pub feed_factor_medium_g_rev: f64,
    /// Feed factor at low fill (g/rev); NaN when that fill level was not reached.
    #[serde(deserialize_with = "f64_or_nan")]
    pub feed_factor_low_g_rev: f64,
    /// Dominant frequency of the mass-flow signal (Hz).
    #[serde(deserialize_with = "f64_or_nan")]
    pub dominant_freq_hz: f64,
    /// Amplitude of the mass flow at the dominant frequency (kg/h).
    #[serde(deserialize_with = "f64_or_nan")]
    pub dominant_amplitude_kg_h: f64,
    /// Agitator blade-passing frequency: the machine's blade count × agitator rev/s (Hz).
    #[serde(deserialize_with = "f64_or_nan")]
    pub blade_freq_hz: f64,
    /// Share of the top band among the first 10 % of mass out (bypass).
    #[serde(deserialize_with = "f64_or_nan")]
    pub bypass_top_share: f64,
    /// Share of the left bottom corner's particles that moved less than one diameter.
    #[serde(deserialize_with = "f64_or_nan")]
    pub stagnant_left: f64,
    /// Share of the right bottom corner's particles that moved less than one diameter.
    #[serde(deserialize_with = "f64_or_nan")]
    pub stagnant_right: f64,
    /// Back/front drawdown ratio (preferential extraction; > 1 means the back empties faster):
    /// [`Self::back_drawdown`] over [`Self::front_drawdown`], NaN unless the front half lost
    /// particles.
    #[serde(deserialize_with = "f64_or_nan")]
    pub back_front_drawdown: f64,
    /// Share of the particles in the hopper's back half at feed start that are no longer there
    /// at the end (1 − now / start; negative when the half gained particles).
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub back_drawdown: f64,
    /// The same for the hopper's front half, the outlet's side.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub front_drawdown: f64,
    /// Mass flow over the second half of the record after the start-up (kg/h): the steadier
    /// end of a record that is still rising.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub late_flow_kg_h: f64,
    /// (Second half's flow − first half's) / their mean: well above 0 when the record is
    /// still in its start-up.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub flow_rise: f64,
    /// Time-averaged compressive normal force per particle in the left corner region (N, Eq. 15).
    #[serde(deserialize_with = "f64_or_nan")]
    pub force_left_n: f64,
    /// The same in the right corner region (N).
    #[serde(deserialize_with = "f64_or_nan")]
    pub force_right_n: f64,
    /// Mass inserted (kg).
    #[serde(deserialize_with = "f64_or_nan")]
    pub mass_in_kg: f64,
    /// Mass removed by the outlet (kg).
    #[serde(deserialize_with = "f64_or_nan")]
    pub mass_out_kg: f64,
    /// Particles inserted.
    pub particles: usize,
    /// Wall-clock seconds the scenario took.
    #[serde(deserialize_with = "f64_or_nan")]
    pub wall_seconds: f64,
    /// Throughput (particle-steps per wall-clock second) over the whole run: fill, settle,
    /// prime and feed, with the sampling and the files written.
    #[serde(deserialize_with = "f64_or_nan")]
    pub particle_steps_per_s: f64,
    /// The same over the feeding phase alone, the part of a run `studies bench --case feeder`
    /// times.
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub feed_particle_steps_per_s: f64,
    /// Worker threads the scenario ran on.
    #[serde(default)]
    pub threads: usize,
}

impl ScenarioSummary {
    /// The left corner's normal force relative to the right's, (F_left − F_right) / F_right,
    /// as the seed states its corner differences ("20 % higher in the left bottom corner than
    /// in the right", Naranjo Gómez et al. 2024); NaN when a corner is empty (no compressed
    /// particle in it: there is no accumulation to compare). Computed from the stored forces,
    /// so a result of any version reads the same.
    pub fn force_diff_rel(&self) -> f64 {
        let (l, r) = (self.force_left_n, self.force_right_n);
        if l > 0.0 && r > 0.0 {
            (l - r) / r
        } else {
            f64::NAN
        }
    }
}

fn nan() -> f64 {
    f64::NAN
}

/// JSON has no NaN: serde_json writes it as `null`, read back here as NaN (an observable that
/// was not measured, e.g. the feed factor at a fill level never reached).
fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|o| o.unwrap_or(f64::NAN))
}

/// The mass balance at the end of a scenario: inserted = inside + removed, sphere by sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Balance {
    /// Spheres inserted by the factory.
    pub spheres_inserted: usize,
    /// Spheres still in the machine.
    pub spheres_inside: usize,
    /// Spheres the outlet took (priming included).
    pub spheres_out: usize,
    /// Mass inserted (kg).
    pub mass_in_kg: f64,
    /// Mass still in the machine (kg).
    pub mass_inside_kg: f64,
    /// Mass the outlet took (kg).
    pub mass_out_kg: f64,
}

/// How a scenario's settling ended (`feeder::setup::SETTLED_KE_PER_MGD` is the criterion).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Settling {
    /// Settling time from the last insertion to the start of the screws (s).
    pub settle_s: f64,
    /// The bed's kinetic energy then, over M g d (M the bed's mass, d the particle diameter).
    pub ke_per_mgd: f64,
    /// Whether the criterion was met within the fidelity's longest settle (`settle_s`).
    pub settled: bool,
    /// Priming time from the screws' start to the first exit, or to the longest priming when
    /// none left (s); 0 when the scenario does not prime.
    #[serde(default)]
    pub prime_s: f64,
}

/// The result file of a finished scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryFile {
    /// The scenario that produced it.
    pub scenario: Scenario,
    /// Its summary.
    pub summary: ScenarioSummary,
    /// Where every sphere went.
    #[serde(default)]
    pub balance: Balance,
    /// How settling ended.
    #[serde(default)]
    pub settling: Settling,
    /// The engine and machine that produced it ([`engine_fingerprint`]): a stored result is
    /// reused only by the same engine on the same meshes.
    #[serde(default)]
    pub engine: String,
}

/// Reads a finished scenario's summary, if `dir` holds one that parses.
pub fn finished(dir: &Path) -> Option<SummaryFile> {
    let text = std::fs::read_to_string(dir.join(files::SUMMARY)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The header of a scenario's time series, one column per field of [`Sample`].
const TIMESERIES_HEADER: &str = "time_s,catch_mass_kg,mass_flow_kg_h,fill_pct,feed_factor_g_rev,\
     screw_angle_rad,agitator_angle_rad,tracer_fraction,force_left_n,force_right_n\n";

/// Writes a finished scenario's results into `dir`: its time series, its exits, and last its
/// summary (so a summary marks a scenario whose other files are complete). Returns the path
/// at fault on failure.
pub fn write_scenario(
    dir: &Path,
    samples: &[Sample],
    scale: &CatchScale,
    file: &SummaryFile,
) -> Result<(), (PathBuf, String)> {
    let atomic = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        feedtwin_core::io::atomic::write_atomic(&path, bytes)
            .map_err(|e: feedtwin_core::Error| (path.clone(), e.to_string()))
    };
    let mut ts = String::from(TIMESERIES_HEADER);
    for x in samples {
        ts.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            x.time_s,
            x.catch_mass_kg,
            x.mass_flow_kg_h,
            x.fill_pct,
            x.feed_factor_g_rev,
            x.screw_angle_rad,
            x.agitator_angle_rad,
            x.tracer_fraction,
            x.force_left_n,
            x.force_right_n
        ));
    }
    atomic(files::TIMESERIES, ts.as_bytes())?;
    let mut ex = String::from("time_s,mass_kg,band\n");
    for k in 0..scale.time_s.len() {
        ex.push_str(&format!(
            "{},{},{}\n",
            scale.time_s[k], scale.mass_kg[k], scale.tag[k]
        ));
    }
    atomic(files::EXITS, ex.as_bytes())?;
    let json =
        serde_json::to_string_pretty(file).map_err(|e| (dir.to_path_buf(), e.to_string()))?;
    atomic(files::SUMMARY, json.as_bytes())
}

/// Reads a scenario's `timeseries.csv` as a mass series (catch mass, tracer).
pub fn read_model_series(scenario_dir: &Path) -> crate::Result<MassSeries> {
    let path = scenario_dir.join(files::TIMESERIES);
    let fail = |line: usize, message: String| crate::Error::Malformed {
        path: path.clone(),
        line,
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| fail(0, format!("cannot read: {e}")))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|c| c.trim() == name)
            .ok_or_else(|| fail(1, format!("no column `{name}`")))
    };
    let (ti, mi, xi) = (
        col("time_s")?,
        col("catch_mass_kg")?,
        col("tracer_fraction")?,
    );
    let mut s = MassSeries {
        tracer: Some(Vec::new()),
        ..Default::default()
    };
    for (n, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').collect();
        let get = |i: usize| -> crate::Result<f64> {
            f.get(i)
                .and_then(|v| v.trim().parse::<f64>().ok())
                .ok_or_else(|| fail(n + 2, format!("column {}: not a number", i + 1)))
        };
        let t = get(ti)?;
        if s.time_s.last().is_some_and(|&p| t <= p) {
            continue;
        }
        s.time_s.push(t);
        s.delivered_kg.push(get(mi)?);
        if let Some(tr) = s.tracer.as_mut() {
            tr.push(get(xi)?);
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_with_nan_round_trip_through_json() {
        let s = ScenarioSummary {
            feed_factor_low_g_rev: f64::NAN,
            mean_flow_kg_h: 12.5,
            ..Default::default()
        };
        let back: ScenarioSummary =
            serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert!(back.feed_factor_low_g_rev.is_nan());
        assert_eq!(back.mean_flow_kg_h, 12.5);
    }

    #[test]
    fn a_summary_without_the_drawdown_fields_reads_them_as_not_measured() {
        let mut v = serde_json::to_value(ScenarioSummary {
            back_drawdown: 0.4,
            front_drawdown: -0.1,
            ..Default::default()
        })
        .unwrap();
        let o = v.as_object_mut().unwrap();
        assert!(o.remove("back_drawdown").is_some() && o.remove("front_drawdown").is_some());
        let back: ScenarioSummary = serde_json::from_value(v).unwrap();
        assert!(back.back_drawdown.is_nan() && back.front_drawdown.is_nan());
    }

    #[test]
    fn the_engine_key_leads_every_fingerprint() {
        let spec = crate::machines::GeometrySpec {
            name: "brabender".into(),
            simplified: false,
            analytic_screws: true,
            set: vec![("barrel_length_mm".into(), 30.0)],
        };
        let asm = crate::machines::build(&spec, 3e-3).unwrap();
        let key = engine_key();
        assert!(key.contains(&feedtwin_core::TRAJECTORY_VERSION.to_string()));
        assert!(engine_fingerprint(&asm).starts_with(&format!("{key} machine ")));
    }

    #[test]
    fn a_written_time_series_reads_back_as_a_mass_series() {
        let dir = std::env::temp_dir().join(format!("feedtwin-results-{}", std::process::id()));
        let samples: Vec<Sample> = (0..3)
            .map(|k| Sample {
                time_s: 0.1 * k as f64,
                catch_mass_kg: 1e-3 * k as f64,
                tracer_fraction: 0.5,
                ..Default::default()
            })
            .collect();
        let file = SummaryFile {
            scenario: crate::study::default_study().scenarios(1)[0].clone(),
            summary: ScenarioSummary::default(),
            balance: Balance::default(),
            settling: Settling::default(),
            engine: engine_key(),
        };
        write_scenario(&dir, &samples, &CatchScale::default(), &file).unwrap();
        let s = read_model_series(&dir).unwrap();
        assert_eq!(s.time_s, [0.0, 0.1, 0.2]);
        assert_eq!(s.delivered_kg, [0.0, 1e-3, 2e-3]);
        assert_eq!(finished(&dir).unwrap().engine, engine_key());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
