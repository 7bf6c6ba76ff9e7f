//! PLS and OLS against scikit-learn / numpy / scipy on a fixed 3x3 design.
//!
//! The constants below are the output of `python3 studies/tests/pls_reference.py` (run from
//! the repository root; scikit-learn's PLSRegression with scale=True and its default tol and
//! max_iter, numpy lstsq and scipy's t and F for OLS). Regenerate by rerunning that command
//! and pasting its output. Tolerance: relative 1e-8 (|a - b| <= 1e-8 |b|), the target;
//! the agreement reached is about 1e-13.

use feedtwin_studies::analysis::{
    Components, PlsOptions, ResponseSurface, factor_p_values, loo_q2, quadratic_terms,
};
use nalgebra::DMatrix;

/// speed [rpm], ratio [-], mean flow [kg/h], sd of flow [kg/h]: the script's DATA.
const DATA: [[f64; 4]; 9] = [
    [96.0, 3.0, 11.82, 0.61],
    [96.0, 15.0, 11.45, 0.74],
    [96.0, 35.0, 10.93, 1.12],
    [170.0, 3.0, 20.71, 0.83],
    [170.0, 15.0, 20.12, 1.05],
    [170.0, 35.0, 19.04, 1.68],
    [243.0, 3.0, 29.38, 1.02],
    [243.0, 15.0, 28.61, 1.41],
    [243.0, 35.0, 26.95, 2.37],
];
/// The script's OFF_DESIGN points (speed, ratio).
const OFF_DESIGN: [[f64; 2]; 3] = [[130.0, 8.0], [200.0, 25.0], [243.0, 3.0]];
const REL_TOL: f64 = 1e-8;

// Generated with scikit-learn 1.9.1, numpy 2.4.6, scipy 1.17.1
const PLS2_K2_COEF: [f64; 10] = [
    0.05516383596909972,
    -0.05197728385294371,
    0.00027689826231678605,
    0.0001600153270397047,
    -0.0012710736696121443,
    0.0021041037855113543,
    0.009298166049515813,
    6.537583146279085e-05,
    6.143694312998827e-06,
    0.00023168245432711465,
];
const PLS2_K2_INTERCEPT: [f64; 2] = [6.054349764637388, 0.174450115102452];
const PLS2_K2_PRED_OFF: [f64; 6] = [
    15.72071467472209,
    0.7090159113029726,
    22.778368211798266,
    1.545153487230972,
    28.942394270139737,
    1.1261649618438447,
];
const PLS2_K2_Q2: [f64; 1] = [0.930721719401776];
const PLS1_MEAN_K2_COEF: [f64; 5] = [
    0.05544732102111518,
    -0.050780200697421854,
    0.00026002459851477336,
    0.00016011510235266834,
    -0.001234246453632373,
];
const PLS1_MEAN_K2_INTERCEPT: [f64; 1] = [6.014539342752444];
const PLS1_MEAN_K2_PRED_OFF: [f64; 3] = [15.713828509101031, 22.767821582700304, 28.96898414184846];
const PLS1_MEAN_K2_Q2: [f64; 1] = [0.9746737182480462];
const PLS1_SD_K2_COEF: [f64; 5] = [
    0.0021090941683398544,
    0.008684910794232576,
    6.971250962870684e-05,
    6.153915825536619e-06,
    0.00022099724086740744,
];
const PLS1_SD_K2_INTERCEPT: [f64; 1] = [0.17630415550744472];
const PLS1_SD_K2_PRED_OFF: [f64; 3] = [0.7106116946264244, 1.5480882157383586, 1.1310607410659728];
const PLS1_SD_K2_Q2: [f64; 1] = [0.9143403612874049];
const PLS2_K3_COEF: [f64; 10] = [
    0.061176293485946526,
    0.006512165314562607,
    -0.0002936817741935678,
    0.0001729398275493107,
    -0.0002253454244031999,
    0.001022363024821703,
    -0.001225055288430272,
    0.000168032637103346,
    3.818362454333623e-06,
    4.353861060308858e-05,
];
const PLS2_K3_INTERCEPT: [f64; 2] = [4.784028963943397, 0.4030018820650013];
const PLS2_K3_PRED_OFF: [f64; 6] = [
    15.391876372893183,
    0.7681793721286962,
    22.490435134749355,
    1.5969574201355905,
    29.6652065317246,
    0.9961190557410975,
];
const PLS2_K3_Q2: [f64; 1] = [0.9749831097663735];
const PLS1_MEAN_K3_COEF: [f64; 5] = [
    0.06761784020039491,
    -0.013734906646202843,
    -0.0003167836435227531,
    0.00015534102233557155,
    0.0003831835706640762,
];
const PLS1_MEAN_K3_INTERCEPT: [f64; 1] = [4.392106080839163];
const PLS1_MEAN_K3_PRED_OFF: [f64; 3] =
    [15.392878090450875, 22.441513862237215, 29.727281933497572];
const PLS1_MEAN_K3_Q2: [f64; 1] = [0.9826727386579193];
const PLS1_SD_K3_COEF: [f64; 5] = [
    0.0011842575295160625,
    -0.002277037572610485,
    0.0001698181908976916,
    3.2487463708272227e-06,
    6.207033209096059e-05,
];
const PLS1_SD_K3_INTERCEPT: [f64; 1] = [0.3982030248556222];
const PLS1_SD_K3_PRED_OFF: [f64; 3] = [0.7694274365662273, 1.59596335832197, 0.9953378104144064];
const PLS1_SD_K3_Q2: [f64; 1] = [0.9696338119662439];
const PLS2_K5_COEF: [f64; 10] = [
    0.12361458048941477,
    0.012066911328557155,
    -0.0003335435179810166,
    -7.862209427767261e-06,
    -0.00019618055555556537,
    0.00036170088345605745,
    -0.01695890354532425,
    0.00018040201827630525,
    5.116942494633303e-06,
    0.0003836805555555558,
];
const PLS2_K5_INTERCEPT: [f64; 2] = [0.05337524497896595, 0.5485011359432743];
const PLS2_K5_PRED_OFF: [f64; 6] = [
    15.727493845646261,
    0.7585010051521837,
    22.973145311837847,
    1.5433568623904603,
    29.418744583784033,
    1.022634273676152,
];
const PLS2_K5_Q2: [f64; 1] = [0.9912590642859637];
const PLS1_MEAN_K5_COEF: [f64; 5] = [
    0.12361458048941475,
    0.012066911328557132,
    -0.0003335435179810185,
    -7.862209427767456e-06,
    -0.000196180555555557,
];
const PLS1_MEAN_K5_INTERCEPT: [f64; 1] = [0.05337524497897661];
const PLS1_MEAN_K5_PRED_OFF: [f64; 3] = [15.727493845646269, 22.97314531183784, 29.41874458378403];
const PLS1_MEAN_K5_Q2: [f64; 1] = [0.9997230999443877];
const PLS1_SD_K5_COEF: [f64; 5] = [
    0.00036170088345605696,
    -0.016958903545324252,
    0.0001804020182763054,
    5.116942494633294e-06,
    0.00038368055555555584,
];
const PLS1_SD_K5_INTERCEPT: [f64; 1] = [0.5485011359432743];
const PLS1_SD_K5_PRED_OFF: [f64; 3] = [0.7585010051521835, 1.5433568623904605, 1.0226342736761513];
const PLS1_SD_K5_Q2: [f64; 1] = [0.9827950286275396];
const OLS_MEAN_BETA: [f64; 6] = [
    0.05337524497912153,
    0.12361458048941598,
    0.012066911328560248,
    -0.00033354351798101957,
    -7.862209427778044e-06,
    -0.00019618055555563406,
];
const OLS_MEAN_P_TERM: [f64; 6] = [
    0.8239862417836114,
    2.2147784220208283e-05,
    0.23733566425395725,
    0.0008867882462195696,
    0.3828441050940458,
    0.3446298650296821,
];
const OLS_MEAN_P_FACTOR: [f64; 2] = [2.0222205183883247e-07, 0.00016504398427628813];
const OLS_SD_BETA: [f64; 6] = [
    0.5485011359432899,
    0.00036170088345600937,
    -0.01695890354532439,
    0.00018040201827630812,
    5.116942494632845e-06,
    0.0003836805555555588,
];
const OLS_SD_P_TERM: [f64; 6] = [
    0.021232714904784546,
    0.8247447844949449,
    0.03460216803706864,
    0.0009896613592298804,
    0.32215530290100985,
    0.029935904817281447,
];
const OLS_SD_P_FACTOR: [f64; 2] = [0.0002785106836565885, 0.00017415538353669757];

fn close(got: &[f64], want: &[f64], what: &str) -> f64 {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let mut worst: f64 = 0.0;
    for (g, w) in got.iter().zip(want) {
        let rel = (g - w).abs() / w.abs();
        worst = worst.max(rel);
        assert!(
            rel <= REL_TOL,
            "{what}: got {g:e}, scikit-learn {w:e} (relative {rel:e})"
        );
    }
    worst
}

fn column(i: usize) -> Vec<f64> {
    DATA.iter().map(|d| d[i]).collect()
}

/// Fits `responses` (columns of DATA) with k components and checks them against the stored
/// coefficients (row-major, one row a response), intercepts, off-design predictions and Q².
fn check(responses: &[usize], k: usize, coef: &[f64], intercept: &[f64], pred: &[f64], q2: f64) {
    let (speed, ratio) = (column(0), column(1));
    let cols: Vec<Vec<f64>> = responses.iter().map(|&i| column(i)).collect();
    let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
    let options = PlsOptions::default();
    let s = ResponseSurface::fit(&speed, &ratio, &refs, Components::Fixed(k), &options).unwrap();
    let what = format!("responses {responses:?}, {k} components");
    let got_coef: Vec<f64> = (0..refs.len()).flat_map(|j| s.coefficients(j)).collect();
    let mut worst = close(&got_coef, coef, &format!("{what}: coefficients"));
    let got_int: Vec<f64> = (0..refs.len()).map(|j| s.intercept(j)).collect();
    worst = worst.max(close(&got_int, intercept, &format!("{what}: intercepts")));
    let got_pred: Vec<f64> = OFF_DESIGN
        .iter()
        .flat_map(|p| s.predict(p[0], p[1]))
        .collect();
    worst = worst.max(close(&got_pred, pred, &format!("{what}: predictions")));
    let x = DMatrix::from_fn(9, 5, |i, j| quadratic_terms(speed[i], ratio[i])[j]);
    let y = DMatrix::from_fn(9, refs.len(), |i, j| refs[j][i]);
    let got_q2 = loo_q2(&x, &y, k, &options).unwrap();
    worst = worst.max(close(&[got_q2], &[q2], &format!("{what}: Q2")));
    eprintln!("{what}: worst relative difference {worst:e}");
}

#[test]
fn pls2_matches_sklearn() {
    check(
        &[2, 3],
        2,
        &PLS2_K2_COEF,
        &PLS2_K2_INTERCEPT,
        &PLS2_K2_PRED_OFF,
        PLS2_K2_Q2[0],
    );
    check(
        &[2, 3],
        3,
        &PLS2_K3_COEF,
        &PLS2_K3_INTERCEPT,
        &PLS2_K3_PRED_OFF,
        PLS2_K3_Q2[0],
    );
    check(
        &[2, 3],
        5,
        &PLS2_K5_COEF,
        &PLS2_K5_INTERCEPT,
        &PLS2_K5_PRED_OFF,
        PLS2_K5_Q2[0],
    );
}

#[test]
fn pls1_matches_sklearn() {
    check(
        &[2],
        2,
        &PLS1_MEAN_K2_COEF,
        &PLS1_MEAN_K2_INTERCEPT,
        &PLS1_MEAN_K2_PRED_OFF,
        PLS1_MEAN_K2_Q2[0],
    );
    check(
        &[3],
        2,
        &PLS1_SD_K2_COEF,
        &PLS1_SD_K2_INTERCEPT,
        &PLS1_SD_K2_PRED_OFF,
        PLS1_SD_K2_Q2[0],
    );
    check(
        &[2],
        3,
        &PLS1_MEAN_K3_COEF,
        &PLS1_MEAN_K3_INTERCEPT,
        &PLS1_MEAN_K3_PRED_OFF,
        PLS1_MEAN_K3_Q2[0],
    );
    check(
        &[3],
        3,
        &PLS1_SD_K3_COEF,
        &PLS1_SD_K3_INTERCEPT,
        &PLS1_SD_K3_PRED_OFF,
        PLS1_SD_K3_Q2[0],
    );
    check(
        &[2],
        5,
        &PLS1_MEAN_K5_COEF,
        &PLS1_MEAN_K5_INTERCEPT,
        &PLS1_MEAN_K5_PRED_OFF,
        PLS1_MEAN_K5_Q2[0],
    );
    check(
        &[3],
        5,
        &PLS1_SD_K5_COEF,
        &PLS1_SD_K5_INTERCEPT,
        &PLS1_SD_K5_PRED_OFF,
        PLS1_SD_K5_Q2[0],
    );
}

#[test]
fn five_components_equal_ols() {
    // With all 5 components PLS spans the full term space: its coefficients are the OLS ones
    // (numpy lstsq in the script), to the same tolerance.
    let (speed, ratio) = (column(0), column(1));
    let (mean, sd) = (column(2), column(3));
    let s = ResponseSurface::fit(
        &speed,
        &ratio,
        &[&mean, &sd],
        Components::Fixed(5),
        &PlsOptions::default(),
    )
    .unwrap();
    for (j, beta) in [OLS_MEAN_BETA, OLS_SD_BETA].iter().enumerate() {
        close(&[s.intercept(j)], &beta[..1], "intercept vs OLS");
        close(&s.coefficients(j), &beta[1..], "coefficients vs OLS");
    }
}

#[test]
fn ols_p_values_match_scipy() {
    // OLS fit and p-values against numpy/scipy; 3 residual degrees of freedom (9 points,
    // 6 parameters). statrs' and scipy's t and F tails agree to far better than 1e-8 here.
    let (speed, ratio) = (column(0), column(1));
    for (i, beta, p_term, p_factor) in [
        (2, OLS_MEAN_BETA, OLS_MEAN_P_TERM, OLS_MEAN_P_FACTOR),
        (3, OLS_SD_BETA, OLS_SD_P_TERM, OLS_SD_P_FACTOR),
    ] {
        let e = factor_p_values(&speed, &ratio, &column(i)).unwrap();
        assert_eq!(e.full.dof, 3);
        close(&e.full.beta, &beta, "OLS beta");
        close(&e.full.p_values, &p_term, "OLS term p-values");
        close(&[e.speed_p, e.ratio_p], &p_factor, "factor p-values");
    }
}

#[test]
fn loo_choice_picks_the_best_q2() {
    // Q² by component count, from the stored scikit-learn values: the choice is the largest.
    let (speed, ratio) = (column(0), column(1));
    let (mean, sd) = (column(2), column(3));
    let s = ResponseSurface::fit(
        &speed,
        &ratio,
        &[&mean, &sd],
        Components::default(),
        &PlsOptions::default(),
    )
    .unwrap();
    let q2 = s.q2();
    assert_eq!(q2.len(), 5);
    close(
        &[q2[1], q2[2], q2[4]],
        &[PLS2_K2_Q2[0], PLS2_K3_Q2[0], PLS2_K5_Q2[0]],
        "Q2 by count",
    );
    let best = q2.iter().cloned().fold(f64::MIN, f64::max);
    assert_eq!(q2[s.pls().n_components() - 1], best);
}
