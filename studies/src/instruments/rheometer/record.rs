//! The test traverse's running record: the flow energy, the means of torque and axial force
//! and the rows of `rheometer.csv`, accumulated sample by sample, so that a run can be
//! checkpointed with a state of a few numbers and resumed. The sums run in sample order, as
//! [`super::flow_energy`] takes them, so the energy is the trapezoidal integral over every
//! sampled step of the traverse. The state is written and read as little-endian bits
//! ([`crate::instruments::bytes`]), so a resumed record continues from exactly the numbers it had.

use crate::instruments::bytes::{Bytes, Reader};
use std::fmt::Write as _;

/// The record of a traverse so far.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Record {
    /// 1 / (R tan|α|): converts torque to its share of the drive's work per unit height (1/m).
    per_height: f64,
    /// Travel per CSV row (m).
    bin_m: f64,
    /// The last sample (h, T, F).
    last: Option<(f64, f64, f64)>,
    /// Flow energy so far (J).
    energy: f64,
    /// Sums of T and F over every sample, and the sample count.
    sum_t: f64,
    sum_f: f64,
    samples: u64,
    /// The open row: its first height, the sums of T and F over its samples (its first, shared
    /// with the row before, included), their count and its energy.
    row_h0: f64,
    row_t: f64,
    row_f: f64,
    row_samples: u64,
    row_energy: f64,
    /// Energy of the closed rows (J).
    closed_energy: f64,
    /// The closed rows of `rheometer.csv`, without the header.
    rows: String,
}

impl Record {
    /// An empty record for a blade of tip radius `tip_radius_m` on a helix of `alpha_deg`,
    /// one CSV row per `record_mm` of travel.
    pub(super) fn new(tip_radius_m: f64, alpha_deg: f64, record_mm: f64) -> Self {
        Self {
            per_height: 1.0 / (tip_radius_m * alpha_deg.to_radians().tan().abs()),
            bin_m: 1e-3 * record_mm,
            last: None,
            energy: 0.0,
            sum_t: 0.0,
            sum_f: 0.0,
            samples: 0,
            row_h0: 0.0,
            row_t: 0.0,
            row_f: 0.0,
            row_samples: 0,
            row_energy: 0.0,
            closed_energy: 0.0,
            rows: String::new(),
        }
    }

    /// Adds the sample at blade height `h` (m) with torque `t` (N·m) and axial force `f` (N).
    pub(super) fn push(&mut self, h: f64, t: f64, f: f64) {
        if let Some((h0, t0, f0)) = self.last {
            let g = |t: f64, f: f64| t * self.per_height + f;
            let trapezoid = 0.5 * (g(t0, f0) + g(t, f)) * (h - h0).abs();
            self.energy += trapezoid;
            self.row_energy += trapezoid;
            self.row_t += t;
            self.row_f += f;
            self.row_samples += 1;
            if self.row_h0 - h >= self.bin_m - 1e-12 {
                self.close_row(h, t, f);
            }
        } else {
            self.open_row(h, t, f);
        }
        self.sum_t += t;
        self.sum_f += f;
        self.samples += 1;
        self.last = Some((h, t, f));
    }

    fn open_row(&mut self, h: f64, t: f64, f: f64) {
        self.row_h0 = h;
        self.row_t = t;
        self.row_f = f;
        self.row_samples = 1;
        self.row_energy = 0.0;
    }

    fn close_row(&mut self, h: f64, t: f64, f: f64) {
        self.closed_energy += self.row_energy;
        let m = self.row_samples as f64;
        let _ = writeln!(
            self.rows,
            "{:.6},{:.9e},{:.9e},{:.9e}",
            0.5e3 * (self.row_h0 + h),
            self.row_t / m,
            self.row_f / m,
            self.closed_energy * 1e3
        );
        self.open_row(h, t, f);
    }

    /// Closes the open row if it has samples past its first, and returns `rheometer.csv`.
    pub(super) fn finish(&mut self) -> String {
        if self.row_samples > 1
            && let Some((h, t, f)) = self.last
        {
            self.close_row(h, t, f);
        }
        format!("height_mm,torque_nm,axial_force_n,energy_mj\n{}", self.rows)
    }

    /// The flow energy so far (J).
    pub(super) fn energy(&self) -> f64 {
        self.energy
    }

    /// The means of torque and axial force over every sample so far (0 without a sample).
    pub(super) fn means(&self) -> (f64, f64) {
        let n = self.samples.max(1) as f64;
        (self.sum_t / n, self.sum_f / n)
    }

    /// Appends the record's state to `w`.
    pub(super) fn write(&self, w: &mut Bytes) {
        w.f64(self.per_height);
        w.f64(self.bin_m);
        match self.last {
            Some((h, t, f)) => {
                w.u64(1);
                [h, t, f].iter().for_each(|&x| w.f64(x));
            }
            None => w.u64(0),
        }
        for x in [self.energy, self.sum_t, self.sum_f] {
            w.f64(x);
        }
        w.u64(self.samples);
        for x in [self.row_h0, self.row_t, self.row_f] {
            w.f64(x);
        }
        w.u64(self.row_samples);
        w.f64(self.row_energy);
        w.f64(self.closed_energy);
        w.str(&self.rows);
    }

    /// The state [`Record::write`] wrote, or `None` if the bytes end early.
    pub(super) fn read(r: &mut Reader) -> Option<Self> {
        let per_height = r.f64()?;
        let bin_m = r.f64()?;
        let last = match r.u64()? {
            0 => None,
            _ => Some((r.f64()?, r.f64()?, r.f64()?)),
        };
        Some(Self {
            per_height,
            bin_m,
            last,
            energy: r.f64()?,
            sum_t: r.f64()?,
            sum_f: r.f64()?,
            samples: r.u64()?,
            row_h0: r.f64()?,
            row_t: r.f64()?,
            row_f: r.f64()?,
            row_samples: r.u64()?,
            row_energy: r.f64()?,
            closed_energy: r.f64()?,
            rows: r.str()?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The running record gives the integral of [`super::super::flow_energy`] over the same
    /// samples (to rounding: the same sums in the same order) and rows whose energies add up to
    /// it, on an uneven sampling with a row width that does not divide the travel.
    #[test]
    fn the_running_record_equals_the_integral_over_all_samples() {
        let n = 997;
        let h: Vec<f64> = (0..n)
            .map(|i| 0.03 - 0.02 * (i as f64 / (n - 1) as f64).powf(1.3))
            .collect();
        let t: Vec<f64> = h.iter().map(|&x| 1e-3 * (0.03 - x) + 1e-5).collect();
        let f: Vec<f64> = h.iter().map(|&x| 0.5 * (0.03 - x).sqrt()).collect();
        let (r, alpha) = (0.01175, -5.0);
        let mut rec = Record::new(r, alpha, 0.7);
        for i in 0..n {
            rec.push(h[i], t[i], f[i]);
        }
        let whole = super::super::flow_energy(&h, &t, &f, r, alpha);
        assert_eq!(rec.energy(), whole);
        let csv = rec.finish();
        let last: f64 = csv
            .lines()
            .last()
            .and_then(|l| l.split(',').nth(3))
            .and_then(|x| x.parse().ok())
            .expect("a last row");
        assert!(
            (last * 1e-3 - whole).abs() <= 1e-9 * whole,
            "{last} {whole}"
        );
        let rows = csv.lines().count() - 1;
        // 20 mm of travel in rows of 0.7 mm: 28 full rows and the rest.
        assert_eq!(rows, 29, "{csv}");
        let (mt, mf) = rec.means();
        assert!((mt - t.iter().sum::<f64>() / n as f64).abs() < 1e-18);
        assert!((mf - f.iter().sum::<f64>() / n as f64).abs() < 1e-15);
    }

    /// A record written and read back mid-traverse continues to the same result as one that
    /// was never interrupted.
    #[test]
    fn a_record_read_back_mid_traverse_continues_identically() {
        let samples: Vec<(f64, f64, f64)> = (0..500)
            .map(|i| {
                let h = 0.02 - 2e-5 * i as f64;
                (h, 1e-4 * (i % 7) as f64, 0.01 * (i % 5) as f64)
            })
            .collect();
        let mut whole = Record::new(0.01175, -5.0, 0.5);
        let mut first = Record::new(0.01175, -5.0, 0.5);
        for (k, &(h, t, f)) in samples.iter().enumerate() {
            whole.push(h, t, f);
            if k < 237 {
                first.push(h, t, f);
            }
        }
        let mut w = Bytes::default();
        first.write(&mut w);
        let mut resumed = Record::read(&mut Reader::new(&w.0)).expect("the record reads back");
        for &(h, t, f) in &samples[237..] {
            resumed.push(h, t, f);
        }
        assert_eq!(resumed, whole);
        assert_eq!(resumed.finish(), whole.finish());
    }
}
