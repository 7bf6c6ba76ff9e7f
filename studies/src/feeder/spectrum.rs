//! The dominant frequency of an evenly sampled signal, for comparing the mass-flow signal with
//! the agitator's blade-passing frequency.

/// The frequency (Hz) and amplitude of the largest peak of the periodogram of `x` (mean
/// removed) sampled every `dt` seconds, scanning 0.05 Hz steps up to the Nyquist frequency;
/// (NaN, NaN) for fewer than 8 samples. The amplitude is that of the sine that would give the
/// peak (2|X(f)|/n), so a pure sine returns its own amplitude.
pub fn dominant(x: &[f64], dt: f64) -> (f64, f64) {
    let n = x.len();
    if n < 8 {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let duration = n as f64 * dt;
    // The frequency resolution of the record is 1/duration; scan finer to place peaks.
    let df = (0.25 / duration).min(0.05);
    let nyquist = 0.5 / dt;
    let (mut best_f, mut best_a) = (f64::NAN, 0.0);
    let mut f = 1.0 / duration;
    while f <= nyquist {
        let w = std::f64::consts::TAU * f * dt;
        let (mut re, mut im) = (0.0, 0.0);
        for (k, v) in x.iter().enumerate() {
            let ph = w * k as f64;
            re += (v - mean) * ph.cos();
            im -= (v - mean) * ph.sin();
        }
        let a = 2.0 * (re * re + im * im).sqrt() / n as f64;
        if a > best_a {
            best_a = a;
            best_f = f;
        }
        f += df;
    }
    (best_f, best_a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_sine_in_noise() {
        // 1.7 Hz, amplitude 3, sampled at 100 Hz for 10 s, plus a deterministic pseudo-noise of
        // amplitude 0.5: the peak lies within one scan step and the amplitude within 5 %.
        let dt = 0.01;
        let mut seed = 12345u64;
        let x: Vec<f64> = (0..1000)
            .map(|k| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let noise = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1.0;
                10.0 + 3.0 * (std::f64::consts::TAU * 1.7 * k as f64 * dt).sin() + noise
            })
            .collect();
        let (f, a) = dominant(&x, dt);
        assert!((f - 1.7).abs() <= 0.03, "{f}");
        assert!((a - 3.0).abs() < 0.15, "{a}");
    }
}
