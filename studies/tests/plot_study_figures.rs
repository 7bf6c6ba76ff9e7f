//! The seed's analysis chain through the public API, as the runner uses it: 9 scenarios per
//! material -> PLS response surface -> grids -> favourable window -> contour figure, for a
//! material with a window and one without (the case study's "nearest points" path).
//!
//! Figures go to a temporary directory that is removed afterwards; set
//! `FEEDTWIN_KEEP_FIGURES=DIR` to keep them in DIR for a look.

use std::path::PathBuf;

use feedtwin_studies::analysis::{
    Components, PlsOptions, Requirements, ResponseSurface, factor_p_values, favourable_window,
    predict_grids,
};
use feedtwin_studies::plot::{ContourMap, contour_maps};

const SPEED: [f64; 9] = [96.0, 96.0, 96.0, 170.0, 170.0, 170.0, 243.0, 243.0, 243.0];
const RATIO: [f64; 9] = [3.0, 15.0, 35.0, 3.0, 15.0, 35.0, 3.0, 15.0, 35.0];
const SEED_CASE: Requirements = Requirements {
    flow_min_kg_h: 25.0,
    flow_max_kg_h: 30.0,
    sd_max_kg_h: 2.0,
};

fn out_dir() -> (PathBuf, bool) {
    match std::env::var_os("FEEDTWIN_KEEP_FIGURES") {
        Some(d) => (PathBuf::from(d), true),
        None => (
            std::env::temp_dir().join(format!("feedtwin-study-figures-{}", std::process::id())),
            false,
        ),
    }
}

/// Runs the chain and writes `<name>.png`; returns the window description.
fn chain(name: &str, mean: &[f64; 9], sd: &[f64; 9]) -> (String, bool) {
    let surface = ResponseSurface::fit(
        &SPEED,
        &RATIO,
        &[mean, sd],
        Components::default(),
        &PlsOptions::default(),
    )
    .unwrap();
    let grids = predict_grids(&surface, (96.0, 243.0), (3.0, 35.0), 75, 65);
    let window = favourable_window(&grids[0], &grids[1], &SEED_CASE).unwrap();
    let design: Vec<(f64, f64)> = SPEED.iter().copied().zip(RATIO).collect();
    let panel = |title, grid, value_label| ContourMap {
        title,
        grid,
        value_label,
        x_label: "screw speed (rpm)",
        y_label: "screw:agitator ratio (-)",
        levels: 8,
        window: Some(&window.mask),
        design: &design,
    };
    let mean_title = format!("{name}: mean mass flow");
    let sd_title = format!("{name}: sd of mass flow");
    let maps = [
        panel(mean_title.as_str(), &grids[0], "mean mass flow (kg/h)"),
        panel(sd_title.as_str(), &grids[1], "sd of mass flow (kg/h)"),
    ];
    let (dir, _) = out_dir();
    let path = dir.join(format!("{name}.png"));
    contour_maps(&path, &maps, (1800, 700)).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // PNG signature, then IHDR width and height (big-endian) at bytes 16..24.
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 1800);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 700);
    // A blank white 1800 x 700 PNG compresses to about 5 kB.
    assert!(bytes.len() > 50_000, "{} bytes", bytes.len());
    (window.describe(), window.is_empty())
}

#[test]
fn free_flowing_has_a_window_and_poor_flowing_none() {
    // Made-up flows in the seed's ranges: free-flowing (sd nearly independent of ratio) and
    // poorly flowing (lower flow, sd rising steeply with ratio).
    let free_mean = [
        11.82, 11.45, 10.93, 20.71, 20.12, 19.04, 29.38, 28.61, 26.95,
    ];
    let free_sd = [0.61, 0.74, 1.12, 0.83, 1.05, 1.68, 1.02, 1.41, 2.37];
    let (text, empty) = chain("free", &free_mean, &free_sd);
    assert!(!empty);
    assert!(text.contains("243 rpm: ratio 3.0-"), "{text}");

    let poor_mean = [7.9, 7.1, 5.6, 14.2, 12.9, 10.1, 21.3, 19.6, 15.8];
    let poor_sd = [1.4, 2.1, 3.9, 2.0, 2.9, 5.2, 2.6, 3.8, 6.6];
    let (text, empty) = chain("poor", &poor_mean, &poor_sd);
    // At most about 21 kg/h anywhere: the 25-30 kg/h requirement cannot be met.
    assert!(empty);
    assert!(
        text.contains("no operating point meets the requirements"),
        "{text}"
    );
    assert!(text.contains("243 rpm"), "{text}");

    // Ratio matters for the poor powder's sd, by the OLS partial F-test (3 residual dof).
    let e = factor_p_values(&SPEED, &RATIO, &poor_sd).unwrap();
    assert!(e.ratio_p < 0.05, "{e:?}");

    let (dir, keep) = out_dir();
    if !keep {
        std::fs::remove_dir_all(dir).unwrap();
    }
}
