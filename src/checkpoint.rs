//! Exact checkpoints. Because the pair noise is a pure function of
//! (seed, step, tags), the random-number state *is* (seed, step): a checkpoint
//! holds the particle arrays in storage order (bit patterns), the forces of the
//! last step (velocity-Verlet needs them to continue), the neighbour list's
//! reference positions (so the list, and hence every summation order, is
//! rebuilt exactly as it was), and the samples of the summary's observables.
//!
//! File layout (little-endian): the 8 bytes `FLUCTCK2`, a u64 length and that
//! many bytes of JSON metadata (fluctus version, the case's physics
//! fingerprint, species names, …), then the arrays, each as a u64 element
//! count followed by the raw elements; then the force field's state (SPH: ρ
//! and ρ̇) and the observables' state as a u64 byte count and that many bytes
//! ([`crate::observe::Observers::save`]); last, the SHA-256 of every byte
//! before it. A file whose checksum does not match is refused by name
//! (exit 2). Files of the first layout (`FLUCTCK1`, no checksum, written by
//! fluctus before checksums) are read with a warning.
//!
//! Written as a stream (no second copy of the state in memory) to a temporary
//! file unique to the process, synced, then renamed over the old one, so a
//! crash while writing never leaves a torn checkpoint.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"FLUCTCK2";
/// The first layout, without a checksum.
const MAGIC_V1: &[u8; 8] = b"FLUCTCK1";
const SUM_LEN: usize = 32;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Checkpoint {
    pub dimension: usize,
    pub step: u64,
    pub seed: u64,
    pub dt: f64,
    pub skin: f64,
    pub virial: [f64; 3],
    pub energy: f64,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub f: Vec<f64>,
    pub x_ref: Vec<f64>,
    pub img: Vec<i32>,
    pub tag: Vec<u32>,
    pub species: Vec<u16>,
    pub mass: Vec<f64>,
    pub samples: Vec<(u64, f64, f64)>,
    /// Box edges and interaction range the storage order and the neighbour
    /// list were built for.
    pub box_edges: Vec<f64>,
    pub cutoff: f64,
    /// Neighbour-list builds so far (reported in the summary).
    pub builds: u64,
    /// The resolved case the run used (for the restart's consistency check).
    pub case_text: String,
    /// The species names in case order (empty in files of the first layout).
    pub species_names: Vec<String>,
    /// The force field's per-particle state (SPH: ρ then ρ̇), storage order.
    pub field_state: Vec<f64>,
    /// The observables' state (segments, correlators, histograms) at this
    /// step, so that a restart continues them; empty if none.
    pub observers: Vec<u8>,
    /// The summary's kinetic temperatures read right after the thermostat
    /// sweep (`baoab`), one per sample; empty otherwise (and absent from
    /// the file then, as in checkpoints written before it existed).
    pub samples_after_thermostat: Vec<f64>,
    /// The rigid bodies (in the JSON metadata; absent without bodies).
    pub bodies: Vec<crate::body::BodyRecord>,
    /// Mobile particles found inside a body so far in the run (absent when
    /// zero, as in checkpoints written before it was kept).
    pub body_intrusions: u64,
}

#[derive(Serialize, Deserialize)]
struct Meta {
    fluctus_version: String,
    dimension: usize,
    particles: usize,
    step: u64,
    seed: u64,
    dt_bits: u64,
    skin_bits: u64,
    virial_bits: [u64; 3],
    energy_bits: u64,
    samples: usize,
    box_bits: Vec<u64>,
    cutoff_bits: u64,
    builds: u64,
    case_text: String,
    #[serde(default)]
    species_names: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    bodies: Vec<crate::body::BodyRecord>,
    #[serde(default, skip_serializing_if = "is_zero")]
    body_intrusions: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// A writer that hashes what passes through it.
struct Hashing<W: Write> {
    inner: W,
    sum: Sha256,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.sum.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn put_len(w: &mut impl Write, n: usize) -> std::io::Result<()> {
    w.write_all(&(n as u64).to_le_bytes())
}

fn put_f64(w: &mut impl Write, v: &[f64]) -> std::io::Result<()> {
    put_len(w, v.len())?;
    v.iter().try_for_each(|x| w.write_all(&x.to_bits().to_le_bytes()))
}

impl Checkpoint {
    fn meta(&self) -> Meta {
        Meta {
            fluctus_version: env!("CARGO_PKG_VERSION").into(),
            dimension: self.dimension,
            particles: self.tag.len(),
            step: self.step,
            seed: self.seed,
            dt_bits: self.dt.to_bits(),
            skin_bits: self.skin.to_bits(),
            virial_bits: self.virial.map(f64::to_bits),
            energy_bits: self.energy.to_bits(),
            samples: self.samples.len(),
            box_bits: self.box_edges.iter().map(|x| x.to_bits()).collect(),
            cutoff_bits: self.cutoff.to_bits(),
            builds: self.builds,
            case_text: self.case_text.clone(),
            species_names: self.species_names.clone(),
            bodies: self.bodies.clone(),
            body_intrusions: self.body_intrusions,
        }
    }

    /// Writes the whole file (magic, body, checksum) to `w`.
    fn encode(&self, w: impl Write) -> std::io::Result<()> {
        let mut w = Hashing { inner: w, sum: Sha256::new() };
        let meta = serde_json::to_vec(&self.meta()).map_err(std::io::Error::other)?;
        w.write_all(MAGIC)?;
        put_len(&mut w, meta.len())?;
        w.write_all(&meta)?;
        put_f64(&mut w, &self.x)?;
        put_f64(&mut w, &self.v)?;
        put_f64(&mut w, &self.f)?;
        put_f64(&mut w, &self.x_ref)?;
        put_len(&mut w, self.img.len())?;
        self.img.iter().try_for_each(|i| w.write_all(&i.to_le_bytes()))?;
        put_len(&mut w, self.tag.len())?;
        self.tag.iter().try_for_each(|t| w.write_all(&t.to_le_bytes()))?;
        put_len(&mut w, self.species.len())?;
        self.species.iter().try_for_each(|s| w.write_all(&s.to_le_bytes()))?;
        put_f64(&mut w, &self.mass)?;
        put_len(&mut w, self.samples.len())?;
        for (s, t, p) in &self.samples {
            w.write_all(&s.to_le_bytes())?;
            w.write_all(&t.to_bits().to_le_bytes())?;
            w.write_all(&p.to_bits().to_le_bytes())?;
        }
        put_f64(&mut w, &self.field_state)?;
        put_len(&mut w, self.observers.len())?;
        w.write_all(&self.observers)?;
        if !self.samples_after_thermostat.is_empty() {
            put_f64(&mut w, &self.samples_after_thermostat)?;
        }
        let sum = w.sum.finalize();
        w.inner.write_all(&sum)?;
        w.inner.flush()
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + self.x.len() * 40);
        // Writing into a Vec cannot fail.
        let _ = self.encode(&mut out);
        out
    }

    pub fn from_bytes(b: &[u8], name: &str) -> Result<Self> {
        let bad = |m: &str| Error::input(name, "(checkpoint)", format!("not a fluctus checkpoint: {m}"));
        let b = verified_body(b, name)?;
        let mut r = Reader { b, pos: 8 };
        let ml = r.u64().ok_or_else(|| bad("truncated header"))? as usize;
        let meta: Meta = serde_json::from_slice(r.take(ml).ok_or_else(|| bad("truncated header"))?)
            .map_err(|e| bad(&e.to_string()))?;
        let t = || bad("truncated arrays");
        let x = r.f64s().ok_or_else(t)?;
        let v = r.f64s().ok_or_else(t)?;
        let f = r.f64s().ok_or_else(t)?;
        let x_ref = r.f64s().ok_or_else(t)?;
        let img =
            r.words(4).ok_or_else(t)?.iter().map(|w| i32::from_le_bytes(w[..4].try_into().unwrap_or([0; 4]))).collect();
        let tag =
            r.words(4).ok_or_else(t)?.iter().map(|w| u32::from_le_bytes(w[..4].try_into().unwrap_or([0; 4]))).collect();
        let species =
            r.words(2).ok_or_else(t)?.iter().map(|w| u16::from_le_bytes(w[..2].try_into().unwrap_or([0; 2]))).collect();
        let mass = r.f64s().ok_or_else(t)?;
        let ns = r.u64().ok_or_else(t)? as usize;
        // A count is trusted only as far as the bytes left can hold it.
        let mut samples = Vec::with_capacity(ns.min(r.b.len().saturating_sub(r.pos) / 24));
        for _ in 0..ns {
            let s = r.u64().ok_or_else(t)?;
            let a = f64::from_bits(r.u64().ok_or_else(t)?);
            let p = f64::from_bits(r.u64().ok_or_else(t)?);
            samples.push((s, a, p));
        }
        // Absent in checkpoints of fields without state.
        let field_state = if r.pos < r.b.len() { r.f64s().ok_or_else(t)? } else { Vec::new() };
        let observers = if r.pos < r.b.len() {
            let n = r.u64().ok_or_else(t)? as usize;
            r.take(n).ok_or_else(t)?.to_vec()
        } else {
            Vec::new()
        };
        let samples_after_thermostat = if r.pos < r.b.len() { r.f64s().ok_or_else(t)? } else { Vec::new() };
        let ck = Checkpoint {
            dimension: meta.dimension,
            step: meta.step,
            seed: meta.seed,
            dt: f64::from_bits(meta.dt_bits),
            skin: f64::from_bits(meta.skin_bits),
            virial: meta.virial_bits.map(f64::from_bits),
            energy: f64::from_bits(meta.energy_bits),
            x,
            v,
            f,
            x_ref,
            img,
            tag,
            species,
            mass,
            samples,
            box_edges: meta.box_bits.iter().map(|&b| f64::from_bits(b)).collect(),
            cutoff: f64::from_bits(meta.cutoff_bits),
            builds: meta.builds,
            case_text: meta.case_text,
            species_names: meta.species_names,
            field_state,
            observers,
            samples_after_thermostat,
            bodies: meta.bodies,
            body_intrusions: meta.body_intrusions,
        };
        ck.check_layout(meta.particles, &bad)?;
        Ok(ck)
    }

    /// The arrays agree with `n` particles in the header's dimension, and
    /// the tags are 0..N, each once.
    fn check_layout(&self, n: usize, bad: &dyn Fn(&str) -> Error) -> Result<()> {
        let ck = self;
        let d = ck.dimension;
        if ck.x.len() != n * d
            || ck.v.len() != n * d
            || ck.f.len() != n * d
            || ck.x_ref.len() != n * d
            || ck.img.len() != n * d
            || ck.tag.len() != n
            || ck.species.len() != n
            || ck.mass.len() != n
            || !ck.field_state.len().is_multiple_of(n.max(1))
            || !(ck.samples_after_thermostat.is_empty() || ck.samples_after_thermostat.len() == ck.samples.len())
        {
            return Err(bad("array lengths disagree with the header"));
        }
        if ck.box_edges.len() != d {
            return Err(bad("box does not match the dimension"));
        }
        // Tags must be a permutation of 0..N.
        let mut seen = vec![false; n];
        for &t in &ck.tag {
            match seen.get_mut(t as usize) {
                Some(s) if !*s => *s = true,
                _ => return Err(bad("particle tags are not 0..N, each once")),
            }
        }
        Ok(())
    }

    /// Writes atomically: streamed to a temporary file unique to this
    /// process, synced, then renamed over `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        let tmp = crate::io::unique_tmp(path);
        let res = std::fs::File::create(&tmp).and_then(|f| {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
            self.encode(&mut w)?;
            w.into_inner().map_err(|e| e.into_error())?.sync_all()
        });
        if let Err(e) = res {
            let _ = std::fs::remove_file(&tmp);
            return Err(Error::io(&tmp, e));
        }
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    }

    pub fn read(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let mut b = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut b))
            .map_err(|e| Error::input(&name, "(checkpoint)", format!("cannot read: {e}")))?;
        Self::from_bytes(&b, &name)
    }
}

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let s = self.b.get(self.pos..self.pos.checked_add(n)?)?;
        self.pos += n;
        Some(s)
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.u64()? as usize;
        let raw = self.take(n.checked_mul(8)?)?;
        Some(raw.chunks_exact(8).map(|c| f64::from_bits(u64::from_le_bytes(c.try_into().unwrap_or([0; 8])))).collect())
    }
    fn words(&mut self, w: usize) -> Option<Vec<&'a [u8]>> {
        let n = self.u64()? as usize;
        let raw = self.take(n.checked_mul(w)?)?;
        Some(raw.chunks_exact(w).collect())
    }
}

/// The body of a checkpoint file: checked against its SHA-256 trailer
/// (`FLUCTCK2`), or read unverified with a warning (`FLUCTCK1`).
fn verified_body<'b>(b: &'b [u8], name: &str) -> Result<&'b [u8]> {
    let bad = |m: &str| Error::input(name, "(checkpoint)", format!("not a fluctus checkpoint: {m}"));
    Ok(match b.get(..8) {
        Some(m) if m == MAGIC => {
            let Some(body_len) = b.len().checked_sub(SUM_LEN).filter(|&l| l >= 8) else {
                return Err(bad("too short"));
            };
            let (body, sum) = b.split_at(body_len);
            if Sha256::digest(body).as_slice() != sum {
                return Err(Error::input(
                    name,
                    "(checkpoint)",
                    "checksum mismatch: the file is corrupted or truncated (its SHA-256 does not match \
                     the one written with it); restart from an earlier checkpoint",
                ));
            }
            body
        }
        Some(m) if m == MAGIC_V1 => {
            log::warn!("{name}: a checkpoint of the first layout, without a checksum: it is read unverified");
            b
        }
        Some(_) => return Err(bad("wrong magic bytes")),
        None => return Err(bad("too short")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let ck = Checkpoint {
            dimension: 2,
            step: 17,
            seed: 5,
            dt: 0.04,
            skin: 0.3,
            virial: [1.0, -2.5, f64::MIN_POSITIVE],
            energy: 3.25,
            x: vec![0.1, 0.2, 0.3, 0.4],
            v: vec![-0.0, 1e-300, 2.0, 3.0],
            f: vec![5.0, 6.0, 7.0, 8.0],
            x_ref: vec![0.1, 0.2, 0.3, 0.4],
            img: vec![-1, 2, 0, 0],
            tag: vec![1, 0],
            species: vec![0, 3],
            mass: vec![1.0, 2.0],
            samples: vec![(3, 1.0, 2.0)],
            box_edges: vec![3.0, 4.5],
            cutoff: 1.0,
            builds: 12,
            case_text: "x".into(),
            species_names: vec!["a".into(), "b".into(), "c".into(), "d".into()],
            field_state: vec![1.0, 0.98, -0.5, 0.25],
            observers: vec![7, 0, 255, 3],
            samples_after_thermostat: vec![0.99],
            bodies: vec![crate::body::BodyRecord {
                motion: crate::body::Motion::Moving {
                    velocity: [0.5, -0.0, 0.0],
                    angular_velocity: [0.0, 0.0, 1e-300],
                },
                first_tag: 1,
                mass: 2.0f64.to_bits(),
                inertia: [0, 0, 1.5f64.to_bits()],
                offsets: vec![0.0f64.to_bits(), (-0.0f64).to_bits(), 0],
                state: (0..25).map(|k| (k as f64 * 0.1).to_bits()).collect(),
                bounce_radius: Some(2.5f64.to_bits()),
                bounce_slab: None,
            }],
            body_intrusions: 3,
        };
        let back = Checkpoint::from_bytes(&ck.to_bytes(), "t").unwrap();
        assert_eq!(back, ck);
        assert_eq!(back.v[0].to_bits(), (-0.0f64).to_bits());
        assert!(Checkpoint::from_bytes(&ck.to_bytes()[..50], "t").is_err());
        assert!(Checkpoint::from_bytes(b"garbage!", "t").is_err());
    }

    #[test]
    fn every_flipped_byte_is_refused_by_the_checksum() {
        let ck = Checkpoint {
            dimension: 2,
            step: 3,
            x: vec![0.5; 4],
            v: vec![0.25; 4],
            f: vec![0.0; 4],
            x_ref: vec![0.5; 4],
            img: vec![0; 4],
            tag: vec![0, 1],
            species: vec![0, 0],
            mass: vec![1.0, 1.0],
            box_edges: vec![3.0, 3.0],
            species_names: vec!["fluid".into()],
            ..Default::default()
        };
        let good = ck.to_bytes();
        assert_eq!(Checkpoint::from_bytes(&good, "t").unwrap(), ck);
        for i in 0..good.len() {
            for bit in [0x01u8, 0x80] {
                let mut b = good.clone();
                b[i] ^= bit;
                match Checkpoint::from_bytes(&b, "ck.bin") {
                    Err(Error::Input { file, .. }) => assert_eq!(file, "ck.bin"),
                    other => panic!("byte {i} ^ {bit:#x} was not refused: {other:?}"),
                }
            }
        }
        let e = Checkpoint::from_bytes(
            &{
                let mut b = good.clone();
                b[good.len() / 2] ^= 4;
                b
            },
            "ck.bin",
        )
        .unwrap_err();
        assert!(e.to_string().contains("checksum mismatch"), "{e}");
    }
}
