//! Checkpoints: everything a run needs to continue exactly where it was
//! (networks, targets, Adam moments, replay buffer, RNG states, counters,
//! best-so-far policy and the learning curve so far).
//!
//! # Format (`checkpoint.bin`)
//! ```text
//! "RSDDPGCK"            8 bytes magic
//! version               u32 LE (= 1)
//! header length         u64 LE
//! header                JSON (config, counters, RNG states, curve text, …)
//! arrays, in the order the header's "arrays" lists:
//!   length              u64 LE (number of f32 values)
//!   values              f32 LE
//! ```
//! Raw little-endian floats keep a 1e6-transition buffer fast to write and
//! exact to read back. Files are written to a temporary name and renamed,
//! so a crash mid-write leaves the previous checkpoint intact.

use crate::TrainError;
use std::io::{Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"RSDDPGCK";
const VERSION: u32 = 1;

/// A checkpoint in memory: a JSON header and named f32 arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Small state (config, counters, RNG words, curve text).
    pub header: serde_json::Value,
    /// Large state, by name.
    pub arrays: Vec<(String, Vec<f32>)>,
}

impl Checkpoint {
    /// Removes and returns the named array.
    pub fn take(&mut self, name: &str) -> Result<Vec<f32>, TrainError> {
        let i = self
            .arrays
            .iter()
            .position(|(n, _)| n == name)
            .ok_or_else(|| TrainError::Checkpoint(format!("array {name:?} missing")))?;
        Ok(self.arrays.swap_remove(i).1)
    }

    /// Writes atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<(), TrainError> {
        let mut header = self.header.clone();
        if let Some(o) = header.as_object_mut() {
            o.insert(
                "arrays".into(),
                serde_json::Value::Array(
                    self.arrays.iter().map(|(n, _)| n.clone().into()).collect(),
                ),
            );
        }
        let text =
            serde_json::to_vec(&header).map_err(|e| TrainError::Checkpoint(e.to_string()))?;
        atomic_write_with(path, |w| {
            w.write_all(MAGIC)?;
            w.write_all(&VERSION.to_le_bytes())?;
            w.write_all(&(text.len() as u64).to_le_bytes())?;
            w.write_all(&text)?;
            let mut buf = Vec::with_capacity(1 << 16);
            for (_, a) in &self.arrays {
                w.write_all(&(a.len() as u64).to_le_bytes())?;
                for chunk in a.chunks(1 << 14) {
                    buf.clear();
                    for v in chunk {
                        buf.extend_from_slice(&v.to_le_bytes());
                    }
                    w.write_all(&buf)?;
                }
            }
            Ok(())
        })
    }

    /// Reads a checkpoint written by [`Checkpoint::write`].
    pub fn read(path: &Path) -> Result<Checkpoint, TrainError> {
        let bad = |m: String| TrainError::Checkpoint(format!("{}: {m}", path.display()));
        let f = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
        let mut r = std::io::BufReader::new(f);
        let mut magic = [0u8; 8];
        r.read_exact(&mut magic).map_err(|e| bad(e.to_string()))?;
        if &magic != MAGIC {
            return Err(bad("not an rsddpg checkpoint".into()));
        }
        let version = read_u32(&mut r).map_err(|e| bad(e.to_string()))?;
        if version != VERSION {
            return Err(bad(format!(
                "checkpoint version {version}, expected {VERSION}"
            )));
        }
        let hlen = read_u64(&mut r).map_err(|e| bad(e.to_string()))? as usize;
        if hlen > 1 << 30 {
            return Err(bad("header too large".into()));
        }
        let mut text = vec![0u8; hlen];
        r.read_exact(&mut text).map_err(|e| bad(e.to_string()))?;
        let header: serde_json::Value =
            serde_json::from_slice(&text).map_err(|e| bad(e.to_string()))?;
        let names: Vec<String> = header
            .get("arrays")
            .and_then(|a| a.as_array())
            .ok_or_else(|| bad("header lists no arrays".into()))?
            .iter()
            .map(|n| {
                n.as_str()
                    .map(str::to_owned)
                    .ok_or_else(|| bad("bad array name".into()))
            })
            .collect::<Result<_, _>>()?;
        let mut arrays = Vec::with_capacity(names.len());
        let mut bytes = Vec::new();
        for name in names {
            let n = read_u64(&mut r).map_err(|e| bad(e.to_string()))? as usize;
            if n > 1 << 32 {
                return Err(bad(format!("array {name} too large")));
            }
            bytes.resize(n * 4, 0);
            r.read_exact(&mut bytes)
                .map_err(|e| bad(format!("array {name}: {e}")))?;
            let a: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            arrays.push((name, a));
        }
        Ok(Checkpoint { header, arrays })
    }
}

fn read_u32(r: &mut impl Read) -> std::io::Result<u32> {
    let mut b = [0u8; 4];
    r.read_exact(&mut b)?;
    Ok(u32::from_le_bytes(b))
}

fn read_u64(r: &mut impl Read) -> std::io::Result<u64> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    Ok(u64::from_le_bytes(b))
}

/// Writes `path` atomically: the content goes to `path.tmp`, is flushed to
/// disk, then renamed over `path`.
pub fn atomic_write_with(
    path: &Path,
    f: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), TrainError> {
    let io = |e: std::io::Error| TrainError::Io {
        path: path.to_owned(),
        cause: e,
    };
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let file = std::fs::File::create(&tmp).map_err(io)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    f(&mut w).map_err(io)?;
    let file = w.into_inner().map_err(|e| io(e.into_error()))?;
    file.sync_all().map_err(io)?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io)
}

/// Writes bytes atomically.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    atomic_write_with(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.bin");
        let ck = Checkpoint {
            header: serde_json::json!({"a": 1, "arrays": []}),
            arrays: vec![
                ("x".into(), vec![1.5, f32::MIN_POSITIVE, -0.0, 3.0e-39]),
                ("empty".into(), vec![]),
            ],
        };
        ck.write(&p).unwrap();
        let mut back = Checkpoint::read(&p).unwrap();
        assert_eq!(back.header["a"], 1);
        let x = back.take("x").unwrap();
        assert_eq!(
            x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            ck.arrays[0]
                .1
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        );
        assert!(back.take("missing").is_err());
        std::fs::write(&p, b"garbage").unwrap();
        assert!(Checkpoint::read(&p).is_err());
    }
}
