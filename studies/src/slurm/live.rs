//! A running array task's samples, for a front end on another machine: the task writes each
//! [`Event::Sample`] of its scenario as one line of [`SAMPLES_FILE`] in the scenario's
//! directory, and [`LiveSamples`] reads the lines added since its last look, so the terminal
//! UI draws a Slurm scenario's mass flow as it draws a local one's.
//!
//! The file begins with one header line naming the attempt (the task's host, pid and the time
//! it started at) and the simulated time it started from; the header is written atomically
//! (a new file renamed over the old one) when the scenario starts, so a resubmitted task's
//! samples replace its predecessor's in one step, and a reader that opened the old file keeps
//! reading that one. Each sample then is appended as one whole line (`time,flow,fill,feed
//! factor`, each number in Rust's shortest round-trip form), and a reader takes only lines
//! that end in a newline, so a line being written is never read as data. The file is advisory:
//! the scenario's results are its `timeseries.csv` and `summary.json`, as on the local pool.

use crate::events::Event;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// A running scenario's samples, in its directory.
pub const SAMPLES_FILE: &str = "samples.live";

/// One sample as the file holds it: time (s), mass flow (kg/h), fill (%), feed factor (g/rev).
pub type LiveSample = [f64; 4];

/// The writing side, held by an array task: the file, open for appending.
pub struct SampleWriter {
    file: Option<std::fs::File>,
}

impl SampleWriter {
    /// Starts `dir`'s samples file for the attempt of `host`/`pid` resuming at `from_time`,
    /// replacing an earlier attempt's. A failure costs the live view, not a result, so it is
    /// a writer that writes nothing.
    pub fn start(dir: &Path, host: &str, pid: u32, from_time: f64) -> Self {
        let path = dir.join(SAMPLES_FILE);
        let started = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or_default();
        let header = format!("# {host} {pid} {started} from {from_time}\n");
        let file = feedtwin_core::io::atomic::write_atomic(&path, header.as_bytes())
            .ok()
            .and_then(|_| std::fs::OpenOptions::new().append(true).open(&path).ok());
        Self { file }
    }

    /// Appends one sample as one line (a failed write is ignored: the live view is advisory).
    pub fn push(&mut self, s: LiveSample) {
        if let Some(f) = &mut self.file {
            let line = format!("{},{},{},{}\n", s[0], s[1], s[2], s[3]);
            // One write of the whole line: with O_APPEND it lands after the last one.
            let _ = f.write_all(line.as_bytes());
        }
    }
}

/// What [`LiveSamples::poll`] found.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Fresh {
    /// A new attempt began since the last look: the simulated time it started from; the
    /// samples below are all its own, from its first.
    pub restarted: Option<f64>,
    /// The samples added since the last look, in order.
    pub samples: Vec<LiveSample>,
}

/// The reading side: which attempt was read, and how far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiveSamples {
    header: String,
    offset: u64,
}

impl LiveSamples {
    /// The complete lines of `dir`'s samples file added since the last call; `None` without a
    /// file or a complete header.
    pub fn poll(&mut self, dir: &Path) -> Option<Fresh> {
        let mut f = std::fs::File::open(dir.join(SAMPLES_FILE)).ok()?;
        // The header is at most a line of a hundred bytes or so; read a little more.
        let mut head = vec![0u8; 512];
        let n = read_up_to(&mut f, &mut head)?;
        let end = head[..n].iter().position(|&b| b == b'\n')?;
        let header = std::str::from_utf8(&head[..end]).ok()?;
        let mut fresh = Fresh::default();
        if header != self.header {
            let from = header
                .rsplit_once(" from ")
                .and_then(|(_, t)| t.parse().ok())
                .unwrap_or(0.0);
            fresh.restarted = Some(from);
            self.header = header.to_string();
            self.offset = end as u64 + 1;
        }
        f.seek(SeekFrom::Start(self.offset)).ok()?;
        let mut rest = Vec::new();
        f.read_to_end(&mut rest).ok()?;
        let whole = rest.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
        self.offset += whole as u64;
        for line in String::from_utf8_lossy(&rest[..whole]).lines() {
            let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
            if let [t, flow, fill, ff] = v[..] {
                fresh.samples.push([t, flow, fill, ff]);
            }
        }
        Some(fresh)
    }

    /// The events that tell a front end what [`LiveSamples::poll`] found for scenario
    /// `index`: a fresh start when the attempt changed after one was seen (`seen`), then
    /// the samples.
    pub fn events(index: usize, fresh: Fresh, seen: bool) -> Vec<Event> {
        let mut ev = Vec::with_capacity(fresh.samples.len() + 1);
        if let (Some(from_time), true) = (fresh.restarted, seen) {
            ev.push(Event::ScenarioStarted { index, from_time });
        }
        ev.extend(fresh.samples.into_iter().map(|s| Event::Sample {
            index,
            time: s[0],
            mass_flow_kg_h: s[1],
            fill_pct: s[2],
            feed_factor_g_rev: s[3],
        }));
        ev
    }
}

/// Reads into `buf` until it is full or the file ends; the bytes read.
fn read_up_to(f: &mut std::fs::File, buf: &mut [u8]) -> Option<usize> {
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..]).ok()? {
            0 => break,
            k => n += k,
        }
    }
    Some(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("feedtwin-live-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn samples_are_read_once_each_and_a_partial_line_waits() {
        let d = scratch("partial");
        let mut r = LiveSamples::default();
        assert_eq!(r.poll(&d), None, "no file yet");
        let mut w = SampleWriter::start(&d, "node1", 42, 0.0);
        let first = r.poll(&d).unwrap();
        assert_eq!(first.restarted, Some(0.0));
        assert!(first.samples.is_empty());
        // Values that need every digit of their shortest form to come back exact.
        let a = [0.1 + 0.2, 27.123456789012345, 55.5, 1.0 / 3.0];
        let b = [0.4, -0.0, 1e-300, f64::MAX];
        w.push(a);
        // Half a line, as a reader may find one being written.
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(d.join(SAMPLES_FILE))
            .unwrap();
        f.write_all(b"0.5,26.").unwrap();
        let got = r.poll(&d).unwrap();
        assert_eq!(got.restarted, None);
        assert_eq!(got.samples, vec![a], "the partial line is not data");
        f.write_all(b"5,55,1.25\n").unwrap();
        w.push(b);
        let got = r.poll(&d).unwrap();
        assert_eq!(got.samples, vec![[0.5, 26.5, 55.0, 1.25], b]);
        assert_eq!(got.samples[1][1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.poll(&d).unwrap(), Fresh::default(), "nothing new");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_new_attempt_replaces_the_samples_and_restarts_the_series() {
        let d = scratch("attempt");
        let mut r = LiveSamples::default();
        let mut w = SampleWriter::start(&d, "node1", 42, 0.0);
        for k in 0..5 {
            w.push([k as f64, 25.0, 50.0, 1.0]);
        }
        assert_eq!(r.poll(&d).unwrap().samples.len(), 5);
        // The resubmitted task, resuming at 0.35 s, writes fewer bytes than were read: the
        // reader must not seek past them.
        let mut w = SampleWriter::start(&d, "node2", 7, 0.35);
        w.push([0.36, 30.0, 40.0, 2.0]);
        let got = r.poll(&d).unwrap();
        assert_eq!(got.restarted, Some(0.35));
        assert_eq!(got.samples, vec![[0.36, 30.0, 40.0, 2.0]]);
        let ev = LiveSamples::events(3, got, true);
        assert_eq!(
            ev[0],
            Event::ScenarioStarted {
                index: 3,
                from_time: 0.35
            }
        );
        assert!(matches!(ev[1], Event::Sample { index: 3, time, .. } if time == 0.36));
        // The first attempt seen in a session needs no restart: its start was told already.
        let first = Fresh {
            restarted: Some(0.0),
            samples: vec![],
        };
        assert!(LiveSamples::events(0, first, false).is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }
}
