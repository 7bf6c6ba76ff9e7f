//! Dominant frequency of an evenly sampled signal (e.g. mass flow pulsing at the agitator's
//! blade-passage frequency), by a direct discrete Fourier transform scanned over a band.
//!
//! `X(f) = Σ_k (s_k - s̄) e^{-2πi f k Δt}`; the periodogram `|X(f)|` is scanned on a step of
//! `1 / (4 N Δt)` (a quarter of the DFT bin, so the main lobe, 2 bins wide, is never missed),
//! and the maximum is refined by golden-section search within one step. The amplitude of a
//! sine `A sin(2π f t)` is `2 |X(f)| / N` at its peak. Cost O(N · M) with M the scanned
//! frequencies; direct evaluation allows any band and resolution without an FFT dependency.

use std::f64::consts::PI;

/// A spectral peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Frequency, in 1 / (unit of `dt`), e.g. Hz for `dt` in s.
    pub frequency: f64,
    /// Amplitude of the equivalent sine, in units of the signal.
    pub amplitude: f64,
}

/// `|X(f)|` of the centred signal.
fn dft_magnitude(centred: &[f64], dt: f64, f: f64) -> f64 {
    // Rotation by a fixed phase step: one complex multiply per sample instead of sin/cos;
    // the drift, about N·ε, stays far below the noise for series of any practical length.
    let (s, c) = (-2.0 * PI * f * dt).sin_cos();
    let (mut re, mut im) = (0.0, 0.0);
    let (mut pr, mut pi) = (1.0, 0.0);
    for &v in centred {
        re += v * pr;
        im += v * pi;
        let npr = pr * c - pi * s;
        pi = pr * s + pi * c;
        pr = npr;
    }
    (re * re + im * im).sqrt()
}

/// The strongest frequency of `signal` (sample spacing `dt`) within `[f_min, f_max]`;
/// `None` for fewer than 4 samples, a non-positive `dt`, an empty band or a constant signal.
pub fn dominant_frequency(signal: &[f64], dt: f64, f_min: f64, f_max: f64) -> Option<Peak> {
    let n = signal.len();
    if n < 4 || dt <= 0.0 || f_max <= f_min || f_min < 0.0 || !dt.is_finite() {
        return None;
    }
    let m = signal.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = signal.iter().map(|v| v - m).collect();
    let step = 1.0 / (4.0 * n as f64 * dt);
    let count = ((f_max - f_min) / step).ceil() as usize + 1;
    let (mut best_f, mut best) = (f_min, -1.0);
    for k in 0..count {
        let f = (f_min + k as f64 * step).min(f_max);
        let a = dft_magnitude(&centred, dt, f);
        if a > best {
            best = a;
            best_f = f;
        }
    }
    if best <= 0.0 {
        return None;
    }
    // Golden-section refinement of the maximum in [f - step, f + step] ∩ band.
    let (mut lo, mut hi) = ((best_f - step).max(f_min), (best_f + step).min(f_max));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let mut a1 = dft_magnitude(&centred, dt, x1);
    let mut a2 = dft_magnitude(&centred, dt, x2);
    for _ in 0..60 {
        if a1 > a2 {
            hi = x2;
            x2 = x1;
            a2 = a1;
            x1 = hi - g * (hi - lo);
            a1 = dft_magnitude(&centred, dt, x1);
        } else {
            lo = x1;
            x1 = x2;
            a1 = a2;
            x2 = lo + g * (hi - lo);
            a2 = dft_magnitude(&centred, dt, x2);
        }
    }
    let (f, a) = if a1 > a2 { (x1, a1) } else { (x2, a2) };
    let (f, a) = if a >= best { (f, a) } else { (best_f, best) };
    Some(Peak {
        frequency: f,
        amplitude: 2.0 * a / n as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic uniform noise in [-1, 1) (xorshift64*), so the test needs no rand crate.
    fn noise(n: usize, mut state: u64) -> Vec<f64> {
        (0..n)
            .map(|_| {
                state ^= state >> 12;
                state ^= state << 25;
                state ^= state >> 27;
                let r = state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
                r as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn sine_with_noise() {
        // 1.3 kg/h at 3.7 Hz on a 25 kg/h mean, sampled at 100 Hz for 10 s, uniform noise of
        // amplitude 0.5 (sd 0.29). Expected: frequency 3.7 within 0.005 Hz (a twentieth of the
        // 0.1 Hz bin) and amplitude 1.3 within 3 %: noise adds about sd·sqrt(2/N) ≈ 0.013.
        let dt = 0.01;
        let e = noise(1000, 0x9E37_79B9_7F4A_7C15);
        let s: Vec<f64> = (0..1000)
            .map(|k| 25.0 + 1.3 * (2.0 * PI * 3.7 * k as f64 * dt + 0.4).sin() + 0.5 * e[k])
            .collect();
        let p = dominant_frequency(&s, dt, 0.5, 20.0).unwrap();
        assert!((p.frequency - 3.7).abs() < 5e-3, "{p:?}");
        assert!((p.amplitude - 1.3).abs() < 0.03 * 1.3, "{p:?}");
    }

    #[test]
    fn exact_sine_between_bins() {
        // 2.05 Hz lies between the 0.2 Hz bins of a 5 s record; an integer number of
        // half-periods is not required. Noise-free: frequency within 1e-3 Hz, amplitude 1 %.
        let dt = 0.02;
        let s: Vec<f64> = (0..250)
            .map(|k| 2.0 * (2.0 * PI * 2.05 * k as f64 * dt).cos())
            .collect();
        let p = dominant_frequency(&s, dt, 0.5, 10.0).unwrap();
        assert!((p.frequency - 2.05).abs() < 1e-3, "{p:?}");
        assert!((p.amplitude - 2.0).abs() < 0.02, "{p:?}");
    }

    #[test]
    fn band_excludes_the_stronger_tone() {
        // A strong 1 Hz tone outside [3, 8] Hz and a weak 5 Hz one inside: the 5 Hz wins.
        let dt = 0.01;
        let s: Vec<f64> = (0..2000)
            .map(|k| {
                let t = k as f64 * dt;
                3.0 * (2.0 * PI * t).sin() + 0.5 * (2.0 * PI * 5.0 * t).sin()
            })
            .collect();
        let p = dominant_frequency(&s, dt, 3.0, 8.0).unwrap();
        assert!((p.frequency - 5.0).abs() < 1e-3, "{p:?}");
        assert!((p.amplitude - 0.5).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(dominant_frequency(&[1.0; 100], 0.01, 0.1, 10.0), None);
        assert_eq!(dominant_frequency(&[1.0, 2.0], 0.01, 0.1, 10.0), None);
        assert_eq!(
            dominant_frequency(&[1.0, 2.0, 1.0, 2.0], 0.0, 0.1, 10.0),
            None
        );
    }
}
