//! Binary checkpoints: everything [`State`] holds, behind a versioned header and the scene's
//! fingerprint, with a checksum at the end so a damaged file is refused rather than resumed.
//!
//! Layout (little-endian): magic `CODIMCKP`, `u32` version, `u64` scene fingerprint,
//! `u64` step, `u64` frame, `u64` particle count `n`, then per particle `x (3 f64)`, `u (3)`,
//! `m`, `r`, `area`, `normal (3)`, `thickness`, `codim (u8)`, `fixed (u8)`; `u64` emitter
//! count and one `u64` layer count each; `u64` transfer-state length and its `f64`s; and the
//! FNV-1a 64 hash of everything before it.

use super::State;
use crate::particles::{Codim, Particles};
use nalgebra::Vector3;

/// The format version this build writes and reads.
pub const VERSION: u32 = 1;
const MAGIC: &[u8; 8] = b"CODIMCKP";

/// FNV-1a 64 of `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Encode a state for the scene with fingerprint `scene`.
pub fn encode(state: &State, scene: u64) -> Vec<u8> {
    let p = &state.particles;
    let mut b = Vec::with_capacity(64 + p.len() * 120);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    for v in [scene, state.step, state.frame, p.len() as u64] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    let f = |b: &mut Vec<u8>, v: f64| b.extend_from_slice(&v.to_le_bytes());
    for i in 0..p.len() {
        for c in p.x[i].iter().chain(p.u[i].iter()) {
            f(&mut b, *c);
        }
        f(&mut b, p.m[i]);
        f(&mut b, p.r[i]);
        f(&mut b, p.area[i]);
        for c in p.normal[i].iter() {
            f(&mut b, *c);
        }
        f(&mut b, p.thickness[i]);
        b.push(p.codim[i] as u8);
        b.push(u8::from(p.fixed[i]));
    }
    b.extend_from_slice(&(state.emitted_layers.len() as u64).to_le_bytes());
    for l in &state.emitted_layers {
        b.extend_from_slice(&l.to_le_bytes());
    }
    b.extend_from_slice(&(state.transfer_state.len() as u64).to_le_bytes());
    for v in &state.transfer_state {
        f(&mut b, *v);
    }
    let h = fnv1a(&b);
    b.extend_from_slice(&h.to_le_bytes());
    b
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let s = self
            .b
            .get(self.at..self.at + n)
            .ok_or_else(|| "ends early (truncated)".to_string())?;
        self.at += n;
        Ok(s)
    }
    fn u64(&mut self) -> Result<u64, String> {
        let s = self.take(8)?;
        Ok(u64::from_le_bytes(s.try_into().map_err(|_| "short read")?))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn vec3(&mut self) -> Result<Vector3<f64>, String> {
        Ok(Vector3::new(self.f64()?, self.f64()?, self.f64()?))
    }
}

/// Decode a checkpoint written for the scene with fingerprint `scene`.
///
/// # Errors
/// A message saying what is wrong: not a checkpoint, another version, another scene,
/// truncated or damaged.
pub fn decode(bytes: &[u8], scene: u64) -> Result<State, String> {
    if bytes.len() < 8 + 4 + 8 || &bytes[..8] != MAGIC {
        return Err("is not a codim checkpoint".into());
    }
    let (body, tail) = bytes.split_at(bytes.len() - 8);
    let want = u64::from_le_bytes(tail.try_into().map_err(|_| "short")?);
    if fnv1a(body) != want {
        return Err("is damaged (checksum mismatch); delete it to resume from an older one".into());
    }
    let mut r = Reader { b: body, at: 8 };
    let version = u32::from_le_bytes(r.take(4)?.try_into().map_err(|_| "short")?);
    if version != VERSION {
        return Err(format!(
            "has format version {version}; this build reads version {VERSION}"
        ));
    }
    if r.u64()? != scene {
        return Err(
            "was written for a different scene (or different scene settings); rerun without --resume"
                .into(),
        );
    }
    let step = r.u64()?;
    let frame = r.u64()?;
    let n = r.u64()? as usize;
    if n > body.len() / 100 + 1 {
        return Err(format!("claims {n} particles, more than the file holds"));
    }
    let mut p = Particles::with_capacity(n);
    for _ in 0..n {
        let x = r.vec3()?;
        let u = r.vec3()?;
        let m = r.f64()?;
        let rad = r.f64()?;
        let area = r.f64()?;
        let normal = r.vec3()?;
        let thickness = r.f64()?;
        let codim = Codim::from_value(r.u8()? as usize).ok_or("has an invalid codimension")?;
        let fixed = r.u8()? != 0;
        let i = p.push(crate::particles::ParticleInit {
            x,
            u,
            m,
            r: rad,
            codim,
        });
        p.area[i] = area;
        p.normal[i] = normal;
        p.thickness[i] = thickness;
        p.fixed[i] = fixed;
    }
    let ne = r.u64()? as usize;
    let mut emitted_layers = Vec::with_capacity(ne.min(1 << 16));
    for _ in 0..ne {
        emitted_layers.push(r.u64()?);
    }
    let nt = r.u64()? as usize;
    let mut transfer_state = Vec::with_capacity(nt.min(body.len() / 8));
    for _ in 0..nt {
        transfer_state.push(r.f64()?);
    }
    if r.at != body.len() {
        return Err("has trailing bytes".into());
    }
    Ok(State {
        step,
        frame,
        particles: p,
        emitted_layers,
        transfer_state,
        codim_changes: Vec::new(),
    })
}
