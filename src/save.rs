//! Saving and resuming a run: a [`Snapshot`] holds the full state —
//! positions, displacements, simulated time, the step count, the scene
//! with the run's settings and the backend's name — in a compact binary
//! file with a version and a checksum. Written back through
//! [`Backend::write_state`], a snapshot continues bit-identically: 200
//! steps straight equal 100 steps, save, resume and 100 steps, bit for bit
//! (the positions and displacements are stored as the f64 values
//! `read_positions` returns, which convert back to f32 or f64 exactly).
//!
//! The file, all integers and floats little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 16 | magic `PARTICULA-STATE` and a NUL |
//! | 4 | format version (u32, [`VERSION`]) |
//! | 8 | steps taken (u64) |
//! | 8 | simulated time (f64) |
//! | 4 + k | backend name (u32 length, UTF-8) |
//! | 8 + m | the scene as JSON (u64 length, UTF-8; its solver and collision settings are the run's) |
//! | 8 | particle count n (u64) |
//! | 24 n | positions (3 × f64 each, user order) |
//! | 24 n | displacements (3 × f64 each) |
//! | 4 | CRC-32 (IEEE) of every byte before it |

use glam::DVec3;
use particula::{Backend, BackendError, LoadError, Scene};
use std::path::Path;

/// The file's first 16 bytes.
pub const MAGIC: &[u8; 16] = b"PARTICULA-STATE\0";
/// The format version this build writes and reads.
pub const VERSION: u32 = 1;

/// A run's full state (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The scene, with the run's settings (solver, collisions).
    pub scene: Scene,
    /// The backend that ran it.
    pub backend: String,
    /// Steps taken since the scene's start.
    pub steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Positions, user order.
    pub positions: Vec<DVec3>,
    /// Displacements d = x_t − x_{t−h}, user order.
    pub displacements: Vec<DVec3>,
}

/// Why a snapshot could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The bytes are not a snapshot this build reads.
    #[error("{origin} is not a particula state file this build reads: {problem}")]
    Format {
        /// The path, or `<bytes>`.
        origin: String,
        /// What is wrong (bad magic, version, checksum, truncation).
        problem: String,
    },
    /// The embedded scene does not parse.
    #[error("the scene stored in {origin}: {source}")]
    Scene {
        /// The path, or `<bytes>`.
        origin: String,
        /// The parse error.
        source: LoadError,
    },
    /// Reading the state from the backend failed.
    #[error(transparent)]
    Backend(#[from] BackendError),
}

/// FNV-1a (64 bit) of the bit patterns of `positions` then
/// `displacements`: equal exactly when every bit of the two states is
/// equal (up to the 2⁻⁶⁴ chance of a collision), so two runs can be
/// compared by one number.
pub fn state_hash(positions: &[DVec3], displacements: &[DVec3]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in positions.iter().chain(displacements) {
        for c in v.to_array() {
            for b in c.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

/// Reads the positions and displacements of a backend (user order).
pub fn read_state(sim: &mut dyn Backend) -> Result<(Vec<DVec3>, Vec<DVec3>), BackendError> {
    let n = sim.settings().len();
    let (mut x, mut d) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
    sim.read_positions(&mut x)?;
    sim.read_displacements(&mut d)?;
    Ok((x, d))
}

impl Snapshot {
    /// The state of `sim` after `steps` steps of `scene` (the scene as
    /// given, with the run's settings).
    pub fn capture(sim: &mut dyn Backend, scene: &Scene, steps: u64) -> Result<Self, SaveError> {
        let (positions, displacements) = read_state(sim)?;
        Ok(Snapshot {
            scene: scene.clone(),
            backend: sim.name().to_string(),
            steps,
            time: sim.time(),
            positions,
            displacements,
        })
    }

    /// Writes the state and the time into `sim` (a fresh backend of the
    /// same scene): the run continues where it was saved.
    pub fn restore(&self, sim: &mut dyn Backend) -> Result<(), BackendError> {
        sim.write_state(&self.positions, &self.displacements)?;
        sim.set_time(self.time)
    }

    /// [`state_hash`] of the stored state (the tests compare snapshots by it).
    #[cfg(test)]
    pub fn state_hash(&self) -> u64 {
        state_hash(&self.positions, &self.displacements)
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let scene = serde_json::to_string(&self.scene).expect("a scene always serialises");
        let n = self.positions.len();
        let mut b = Vec::with_capacity(64 + scene.len() + 48 * n);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&self.steps.to_le_bytes());
        b.extend_from_slice(&self.time.to_le_bytes());
        b.extend_from_slice(&(self.backend.len() as u32).to_le_bytes());
        b.extend_from_slice(self.backend.as_bytes());
        b.extend_from_slice(&(scene.len() as u64).to_le_bytes());
        b.extend_from_slice(scene.as_bytes());
        b.extend_from_slice(&(n as u64).to_le_bytes());
        for v in self.positions.iter().chain(&self.displacements) {
            for c in v.to_array() {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    /// Parses the bytes of a file (`origin` names it in errors): checks
    /// the magic, the version, the checksum and every length.
    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Self, SaveError> {
        let bad = |problem: String| SaveError::Format {
            origin: origin.to_string(),
            problem,
        };
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad("it does not start with `PARTICULA-STATE` (not a state file written by `particula run --save`)".into()));
        }
        if bytes.len() < MAGIC.len() + 4 + 4 {
            return Err(bad(format!("truncated: {} bytes", bytes.len())));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 4);
        let mut r = Reader {
            b: body,
            at: MAGIC.len(),
        };
        let version = u32::from_le_bytes(r.take(4).map_err(&bad)?.try_into().expect("4 bytes"));
        if version != VERSION {
            return Err(bad(format!(
                "format version {version}; this build reads version {VERSION}"
            )));
        }
        let stored = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
        let crc = crc32fast::hash(body);
        if stored != crc {
            return Err(bad(format!(
                "checksum mismatch (stored {stored:08x}, computed {crc:08x}): the file is damaged or truncated"
            )));
        }
        let steps = r.u64().map_err(&bad)?;
        let time = f64::from_bits(r.u64().map_err(&bad)?);
        let len = u32::from_le_bytes(r.take(4).map_err(&bad)?.try_into().expect("4 bytes"));
        let backend = std::str::from_utf8(r.take(len as usize).map_err(&bad)?)
            .map_err(|e| bad(format!("backend name is not UTF-8: {e}")))?
            .to_string();
        let len = r.u64().map_err(&bad)?;
        let text = r
            .take(usize::try_from(len).unwrap_or(usize::MAX))
            .map_err(&bad)?;
        let scene = Scene::from_json_bytes(text).map_err(|source| SaveError::Scene {
            origin: origin.to_string(),
            source,
        })?;
        let n = r.u64().map_err(&bad)?;
        if n != scene.len() as u64 {
            return Err(bad(format!(
                "the state has {n} particles but its scene has {}",
                scene.len()
            )));
        }
        let mut vecs = |what: &str| -> Result<Vec<DVec3>, SaveError> {
            let raw = r
                .take((n as usize).saturating_mul(24))
                .map_err(|e| bad(format!("{what}: {e}")))?;
            Ok(raw
                .chunks_exact(24)
                .map(|c| {
                    let f = |k: usize| {
                        f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"))
                    };
                    DVec3::new(f(0), f(1), f(2))
                })
                .collect())
        };
        let positions = vecs("positions")?;
        let displacements = vecs("displacements")?;
        if r.at != body.len() {
            return Err(bad(format!("{} bytes after the state", body.len() - r.at)));
        }
        Ok(Snapshot {
            scene,
            backend,
            steps,
            time,
            positions,
            displacements,
        })
    }

    /// Writes the file.
    pub fn write(&self, path: &Path) -> Result<(), SaveError> {
        std::fs::write(path, self.to_bytes()).map_err(|source| SaveError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads a file written by [`Snapshot::write`].
    pub fn read(path: &Path) -> Result<Self, SaveError> {
        let bytes = std::fs::read(path).map_err(|source| SaveError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_bytes(&bytes, &path.display().to_string())
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, k: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(k).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let s = &self.b[self.at..e];
                self.at = e;
                Ok(s)
            }
            None => Err(format!(
                "truncated: {k} bytes needed at offset {}, {} left",
                self.at,
                self.b.len() - self.at
            )),
        }
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot() -> Snapshot {
        let scene = particula::scenes::rope(4, 8);
        let n = scene.len();
        Snapshot {
            backend: "cpu".into(),
            steps: 7,
            time: 7.0 / 60.0,
            positions: (0..n).map(|i| DVec3::new(i as f64, 0.1, -0.0)).collect(),
            displacements: (0..n).map(|i| DVec3::splat(1e-300 * i as f64)).collect(),
            scene,
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let s = snapshot();
        let b = s.to_bytes();
        let back = Snapshot::from_bytes(&b, "t").unwrap();
        assert_eq!(back, s);
        assert_eq!(back.state_hash(), s.state_hash());
        assert_eq!(back.positions[0].z.to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn damage_is_detected() {
        let b = snapshot().to_bytes();
        // Every single flipped byte is caught (by the checksum, or earlier
        // by the magic), never parsed into a different state.
        for k in (0..b.len()).step_by(7) {
            let mut c = b.clone();
            c[k] ^= 0x40;
            let e = Snapshot::from_bytes(&c, "t").unwrap_err().to_string();
            assert!(
                e.contains("checksum") || e.contains("PARTICULA-STATE") || e.contains("version"),
                "byte {k}: {e}"
            );
        }
        let e = Snapshot::from_bytes(&b[..b.len() - 9], "t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("checksum"), "{e}");
        let e = Snapshot::from_bytes(b"{\"particles\": 1}", "t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("PARTICULA-STATE"), "{e}");
    }

    #[test]
    fn hash_sees_one_bit() {
        let s = snapshot();
        let mut t = s.clone();
        t.displacements[1].y = f64::from_bits(t.displacements[1].y.to_bits() ^ 1);
        assert_ne!(s.state_hash(), t.state_hash());
    }
}
