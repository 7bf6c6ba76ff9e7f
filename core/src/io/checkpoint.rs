//! Checkpoint and restart: the complete dynamic state of a [`Simulation`] (particles, clumps,
//! body angles and speeds, neighbour and wall lists with their contact history, sink log,
//! counters) in a little-endian binary file, so a resumed run is bit-identical to an
//! uninterrupted one.
//!
//! The configuration (materials, law, walls, sinks, time step) is not stored: a run is resumed
//! by building the same simulation from its study file and calling [`Simulation::restore`],
//! which checks that the configuration matches the file's header: time step, species, bodies
//! with their fingerprints ([`crate::Body::fingerprint`], so a mesh made finer or coarser
//! since is refused), history length, [`crate::TRAJECTORY_VERSION`] and
//! [`crate::SOURCE_HASH`] (so a checkpoint of an engine built from other sources is refused).

use crate::clumps::Clump;
use crate::error::Error;
use crate::io::atomic::write_atomic;
use crate::particles::IdRanges;
use crate::sim::Simulation;
use crate::sink::SinkRecord;
use crate::walls::Motion;
use nalgebra::{Quaternion, UnitQuaternion};
use std::path::Path;

const MAGIC: &[u8; 8] = b"FTWNCKP7";

#[derive(Default)]
struct W(Vec<u8>);

impl W {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn v3(&mut self, v: [f64; 3]) {
        v.iter().for_each(|&x| self.f64(x));
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn vec<T: Copy>(&mut self, v: &[T], f: impl Fn(&mut Self, T)) {
        self.len(v.len());
        v.iter().for_each(|&x| f(self, x));
    }
}

struct R<'a> {
    b: &'a [u8],
    at: usize,
}

impl R<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], Error> {
        if self.at + n > self.b.len() {
            return Err(Error::Checkpoint(format!("truncated at byte {}", self.at)));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, Error> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, Error> {
        Ok(u16::from_le_bytes(
            self.take(2)?.try_into().unwrap_or_default(),
        ))
    }
    fn u32(&mut self) -> Result<u32, Error> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or_default(),
        ))
    }
    fn u64(&mut self) -> Result<u64, Error> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn f64(&mut self) -> Result<f64, Error> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn v3(&mut self) -> Result<[f64; 3], Error> {
        Ok([self.f64()?, self.f64()?, self.f64()?])
    }
    fn len(&mut self) -> Result<usize, Error> {
        let n = self.u64()? as usize;
        if n > self.b.len() {
            return Err(Error::Checkpoint(format!(
                "implausible length {n} at byte {}",
                self.at
            )));
        }
        Ok(n)
    }
    fn vec<T>(&mut self, f: impl Fn(&mut Self) -> Result<T, Error>) -> Result<Vec<T>, Error> {
        let n = self.len()?;
        (0..n).map(|_| f(self)).collect()
    }
}

impl Simulation {
    /// The checkpoint of the current state, as bytes.
    pub fn checkpoint_bytes(&self) -> Vec<u8> {
        let mut w = W::default();
        w.0.extend_from_slice(MAGIC);
        // Header: configuration that must match on restore.
        w.f64(self.dt());
        w.u32(self.materials().len() as u32);
        w.u32(self.bodies.len() as u32);
        w.u32(self.history_len() as u32);
        w.u32(crate::TRAJECTORY_VERSION);
        w.0.extend_from_slice(crate::SOURCE_HASH.as_bytes());
        for b in &self.bodies {
            w.u64(b.fingerprint());
        }
        // Counters.
        w.f64(self.time);
        w.u64(self.step);
        w.u64(self.rebuilds);
        w.f64(self.t_build);
        w.u8(self.need_rebuild as u8);
        w.u8(self.walls_stale as u8);
        w.u8(self.forces_valid as u8);
        // The skins the lists below were built with.
        w.f64(self.skin_used);
        w.f64(self.walls.skin);
        // Bodies.
        for b in &self.bodies {
            w.f64(b.angle);
            match b.motion {
                Motion::Rotating { omega, .. } => w.f64(omega),
                Motion::Helical {
                    omega, axial_speed, ..
                } => {
                    w.f64(omega);
                    // A helical body's pose is its base pose plus ω t and v t since its base step.
                    for x in [axial_speed, b.shift, b.helix_base.0, b.helix_base.1] {
                        w.f64(x);
                    }
                    w.u64(b.helix_base.2);
                }
                _ => w.f64(0.0),
            }
        }
        // Particles.
        let s = &self.store;
        w.vec(&s.id, W::u32);
        for col in [
            &s.x,
            &s.v,
            &s.omega,
            &s.force,
            &s.torque,
            &s.x_build,
            &s.x_initial,
        ] {
            w.vec(col, W::v3);
        }
        for col in [&s.radius, &s.mass, &s.inv_mass, &s.inv_inertia, &s.own_mass] {
            w.vec(col, W::f64);
        }
        w.vec(&s.species, W::u16);
        w.vec(&s.tag, W::u32);
        w.vec(&s.clump, W::u32);
        w.vec(&s.alive, W::u8);
        w.vec(&s.index_of, W::u32);
        // Clumps.
        w.len(self.clumps.clumps.len());
        for c in &self.clumps.clumps {
            w.vec(&c.members, W::u32);
            w.vec(&c.offsets, W::v3);
            w.f64(c.mass);
            w.v3(c.inv_principal);
            w.v3(c.x);
            w.v3(c.v);
            let q = c.q.quaternion();
            for x in [q.w, q.i, q.j, q.k] {
                w.f64(x);
            }
            w.v3(c.l);
            w.v3(c.force);
            w.v3(c.torque);
            w.u8(c.removed as u8);
        }
        // Lists (the pair buffer is recomputed every step; the lists carry history).
        let l = &self.list;
        w.vec(&l.start, W::u32);
        w.vec(&l.j, W::u32);
        w.vec(&l.history, W::f64);
        w.vec(&l.j_id, W::u32);
        let (a, b) = (&l.ids.start, &l.ids.end);
        w.vec(a, W::u32);
        w.vec(b, W::u32);
        let wl = &self.walls;
        w.vec(&wl.start, W::u32);
        w.vec(&wl.row, W::u32);
        w.vec(&wl.body, W::u16);
        w.vec(&wl.feature, W::u32);
        w.vec(&wl.id, W::u32);
        w.vec(&wl.history, W::f64);
        let (a, b) = (&wl.ids.start, &wl.ids.end);
        w.vec(a, W::u32);
        w.vec(b, W::u32);
        w.vec(&wl.x_ref, W::v3);
        w.vec(&wl.ref_step, W::u64);
        w.vec(&wl.rate, W::f64);
        // Sink log.
        w.len(self.sink_log.len());
        for r in &self.sink_log {
            w.u32(r.id);
            w.f64(r.mass);
            w.f64(r.time);
            w.u32(r.tag);
            w.u16(r.sink);
        }
        w.0
    }

    /// Writes a checkpoint to `path` atomically.
    pub fn write_checkpoint(&self, path: &Path) -> Result<(), Error> {
        write_atomic(path, &self.checkpoint_bytes())
    }

    /// Restores the state saved by [`Simulation::write_checkpoint`] into a simulation built
    /// with the same configuration.
    pub fn restore(&mut self, path: &Path) -> Result<(), Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        self.restore_bytes(&bytes).map_err(|e| match e {
            Error::Checkpoint(m) => Error::Checkpoint(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// Restores from checkpoint bytes.
    pub fn restore_bytes(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let mut r = R { b: bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err(Error::Checkpoint(
                "not a feedtwin checkpoint (bad magic)".into(),
            ));
        }
        let dt = r.f64()?;
        let ns = r.u32()? as usize;
        let nb = r.u32()? as usize;
        let stride = r.u32()? as usize;
        let mismatch = |what: &str, file: String, here: String| {
            Err(Error::Checkpoint(format!(
                "{what} differs: checkpoint has {file}, this simulation has {here}"
            )))
        };
        if dt.to_bits() != self.dt().to_bits() {
            return mismatch(
                "time step",
                format!("{dt:e} s"),
                format!("{:e} s", self.dt()),
            );
        }
        if ns != self.materials().len() {
            return mismatch(
                "species count",
                ns.to_string(),
                self.materials().len().to_string(),
            );
        }
        if nb != self.bodies.len() {
            return mismatch("body count", nb.to_string(), self.bodies.len().to_string());
        }
        if stride != self.history_len() {
            return mismatch(
                "contact history length",
                stride.to_string(),
                self.history_len().to_string(),
            );
        }
        let version = r.u32()?;
        if version != crate::TRAJECTORY_VERSION {
            return mismatch(
                "engine trajectory version",
                version.to_string(),
                crate::TRAJECTORY_VERSION.to_string(),
            );
        }
        let hash = r.take(crate::SOURCE_HASH.len())?;
        if hash != crate::SOURCE_HASH.as_bytes() {
            return mismatch(
                "engine and law sources",
                format!("hash {}", String::from_utf8_lossy(hash)),
                format!(
                    "hash {} (built from other sources; start the run over)",
                    crate::SOURCE_HASH
                ),
            );
        }
        for b in &self.bodies {
            if r.u64()? != b.fingerprint() {
                return Err(Error::Checkpoint(format!(
                    "the surface or motion of body `{}` differs from the checkpoint's",
                    b.name
                )));
            }
        }
        self.time = r.f64()?;
        self.step = r.u64()?;
        self.rebuilds = r.u64()?;
        self.t_build = r.f64()?;
        self.need_rebuild = r.u8()? != 0;
        self.walls_stale = r.u8()? != 0;
        self.forces_valid = r.u8()? != 0;
        let skins = (r.f64()?, r.f64()?);
        for b in &mut self.bodies {
            let angle = r.f64()?;
            let om = r.f64()?;
            b.set_angle(angle);
            match &mut b.motion {
                Motion::Rotating { omega, .. } => *omega = om,
                Motion::Helical {
                    omega, axial_speed, ..
                } => {
                    *omega = om;
                    *axial_speed = r.f64()?;
                    b.shift = r.f64()?;
                    let base = (r.f64()?, r.f64()?);
                    b.helix_base = (base.0, base.1, r.u64()?);
                }
                _ => {}
            }
        }
        let s = &mut self.store;
        s.id = r.vec(R::u32)?;
        s.x = r.vec(R::v3)?;
        s.v = r.vec(R::v3)?;
        s.omega = r.vec(R::v3)?;
        s.force = r.vec(R::v3)?;
        s.torque = r.vec(R::v3)?;
        s.x_build = r.vec(R::v3)?;
        s.x_initial = r.vec(R::v3)?;
        s.radius = r.vec(R::f64)?;
        s.mass = r.vec(R::f64)?;
        s.inv_mass = r.vec(R::f64)?;
        s.inv_inertia = r.vec(R::f64)?;
        s.own_mass = r.vec(R::f64)?;
        s.species = r.vec(R::u16)?;
        s.tag = r.vec(R::u32)?;
        s.clump = r.vec(R::u32)?;
        s.alive = r.vec(R::u8)?;
        s.index_of = r.vec(R::u32)?;
        let nc = r.len()?;
        let mut clumps = Vec::with_capacity(nc);
        for _ in 0..nc {
            let members = r.vec(R::u32)?;
            let offsets = r.vec(R::v3)?;
            let mass = r.f64()?;
            let inv_principal = r.v3()?;
            let x = r.v3()?;
            let v = r.v3()?;
            let (qw, qi, qj, qk) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
            let l = r.v3()?;
            let force = r.v3()?;
            let torque = r.v3()?;
            let removed = r.u8()? != 0;
            clumps.push(Clump {
                members,
                offsets,
                mass,
                inv_principal,
                x,
                v,
                q: UnitQuaternion::new_unchecked(Quaternion::new(qw, qi, qj, qk)),
                l,
                force,
                torque,
                removed,
            });
        }
        self.clumps.clumps = clumps;
        let l = &mut self.list;
        l.start = r.vec(R::u32)?;
        l.j = r.vec(R::u32)?;
        l.history = r.vec(R::f64)?;
        l.stride = stride;
        l.j_id = r.vec(R::u32)?;
        let a = r.vec(R::u32)?;
        let b = r.vec(R::u32)?;
        l.ids = IdRanges { start: a, end: b };
        let wl = &mut self.walls;
        wl.start = r.vec(R::u32)?;
        wl.row = r.vec(R::u32)?;
        wl.body = r.vec(R::u16)?;
        wl.feature = r.vec(R::u32)?;
        wl.id = r.vec(R::u32)?;
        wl.history = r.vec(R::f64)?;
        wl.stride = stride;
        let a = r.vec(R::u32)?;
        let b = r.vec(R::u32)?;
        wl.ids = IdRanges { start: a, end: b };
        wl.x_ref = r.vec(R::v3)?;
        wl.ref_step = r.vec(R::u64)?;
        wl.rate = r.vec(R::f64)?;
        let m = wl.row.len();
        wl.gap = vec![f64::NEG_INFINITY; m];
        wl.delta = vec![f64::NEG_INFINITY; m];
        wl.normal = vec![[0.0; 3]; m];
        wl.point = vec![[0.0; 3]; m];
        wl.out.resize(m);
        wl.live = vec![1; m];
        let nl = r.len()?;
        let mut log = Vec::with_capacity(nl);
        for _ in 0..nl {
            log.push(SinkRecord {
                id: r.u32()?,
                mass: r.f64()?,
                time: r.f64()?,
                tag: r.u32()?,
                sink: r.u16()?,
            });
        }
        self.sink_log = log;
        if r.at != bytes.len() {
            return Err(Error::Checkpoint(format!(
                "{} trailing bytes",
                bytes.len() - r.at
            )));
        }
        self.after_restore(skins);
        Ok(())
    }
}
