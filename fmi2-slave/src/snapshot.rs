//! FMU-state snapshots (`fmi2FMUstate`) and their serialised form.
//!
//! The bytes are `magic | version u32 | table hash u64 | payload length u32
//! | payload | FNV-1a-64 checksum of everything before` (little endian): the
//! envelope is checked here, the payload (whose layout is the model's, see
//! [`Model::write_state`]) by the model. A state from another FMU, another
//! interface version or with a flipped bit is refused.

use std::fmt;

use crate::instance::{MachineState, Model};
use crate::variables::Fnv64;

const HEADER_LEN: usize = 8 + 4 + 8 + 4;

/// A complete copy of an instance's simulation state (an `fmi2FMUstate`).
pub struct Snapshot<M: Model> {
    /// The machine state (never Error).
    pub state: MachineState,
    /// The stop time from fmi2SetupExperiment, if any.
    pub stop_time: Option<f64>,
    /// The model's part.
    pub model: M::State,
}

impl<M: Model> Clone for Snapshot<M> {
    fn clone(&self) -> Self {
        Snapshot {
            state: self.state,
            stop_time: self.stop_time,
            model: self.model.clone(),
        }
    }
}

impl<M: Model> PartialEq for Snapshot<M> {
    fn eq(&self, other: &Self) -> bool {
        self.state == other.state && self.stop_time == other.stop_time && self.model == other.model
    }
}

impl<M: Model> fmt::Debug for Snapshot<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Snapshot")
            .field("state", &self.state)
            .field("stop_time", &self.stop_time)
            .field("model", &self.model)
            .finish()
    }
}

/// The stop-time-defined flag of a payload.
pub fn stop_flag(b: u8) -> Result<bool, String> {
    match b {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err("invalid stop-time flag".into()),
    }
}

impl<M: Model> Snapshot<M> {
    /// Writes the fields every plant's payload starts with: the machine
    /// state (u8), whether a stop time is defined (u8) and the stop time
    /// (f64 little-endian; 0 when none). [`PayloadReader::header`] reads them.
    pub fn write_header(&self, payload: &mut Vec<u8>) {
        payload.push(self.state as u8);
        payload.push(u8::from(self.stop_time.is_some()));
        payload.extend_from_slice(&self.stop_time.unwrap_or(0.0).to_le_bytes());
    }

    /// The serialised bytes under the binary's interface hash
    /// ([`Model::table_hash`]).
    pub fn to_bytes(&self) -> Vec<u8> {
        self.to_bytes_with_hash(M::table_hash())
    }

    /// The serialised bytes with interface hash `hash` (an instance's,
    /// [`Model::instance_table_hash`]).
    pub fn to_bytes_with_hash(&self, hash: u64) -> Vec<u8> {
        let mut payload = Vec::with_capacity(512);
        M::write_state(self, &mut payload);
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + 8);
        out.extend_from_slice(&M::STATE_MAGIC);
        out.extend_from_slice(&M::STATE_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&hash.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        out.extend_from_slice(&payload);
        let mut h = Fnv64::new();
        h.write(&out);
        out.extend_from_slice(&h.finish().to_le_bytes());
        out
    }

    /// Parses bytes written by [`Snapshot::to_bytes`]; rejects anything
    /// else (wrong magic, version, FMU interface, length, checksum, or a
    /// payload the model rejects).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        Self::from_bytes_with(bytes, M::table_hash(), M::read_state)
    }

    /// [`Snapshot::from_bytes`] for the interface hash `hash`, the payload
    /// parsed by `read` (an instance's, [`Model::instance_read_state`]).
    pub fn from_bytes_with(
        bytes: &[u8],
        hash: u64,
        read: impl FnOnce(&[u8]) -> Result<Self, String>,
    ) -> Result<Self, String> {
        if bytes.len() < HEADER_LEN + 8 {
            return Err(format!(
                "{} bytes is too short for an FMU state",
                bytes.len()
            ));
        }
        if bytes[..8] != M::STATE_MAGIC {
            let article = if M::MODEL_IDENTIFIER.starts_with(['A', 'E', 'I', 'O', 'U']) {
                "an"
            } else {
                "a"
            };
            return Err(format!(
                "not {article} {} FMU state (bad magic)",
                M::MODEL_IDENTIFIER
            ));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != M::STATE_FORMAT_VERSION {
            return Err(format!("unsupported FMU state format version {version}"));
        }
        let got = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        if got != hash {
            return Err(
                "FMU state from another version of this FMU (interface hash differs)".into(),
            );
        }
        let len = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes")) as usize;
        if bytes.len() != HEADER_LEN + len + 8 {
            return Err(format!(
                "length mismatch: header says {len} payload bytes, got {}",
                bytes.len()
            ));
        }
        let (body, sum) = bytes.split_at(HEADER_LEN + len);
        let mut h = Fnv64::new();
        h.write(body);
        if h.finish().to_le_bytes() != sum {
            return Err("checksum mismatch: the FMU state bytes are corrupted".into());
        }
        read(&body[HEADER_LEN..])
    }
}

/// Reads a model's FMU-state payload field by field: fixed-size fields,
/// finite f64s and the common header ([`Snapshot::write_header`]); every
/// short read or bad value is an error naming it, never a panic.
#[derive(Debug)]
pub struct PayloadReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> PayloadReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        PayloadReader { bytes, pos: 0 }
    }

    /// The next `N` bytes.
    pub fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let end = self.pos + N;
        let s = self.bytes.get(self.pos..end).ok_or("truncated payload")?;
        self.pos = end;
        Ok(s.try_into().expect("length N"))
    }

    /// The next f64 (little-endian), which must be finite.
    pub fn f64(&mut self) -> Result<f64, String> {
        let x = f64::from_le_bytes(self.take()?);
        if x.is_finite() {
            Ok(x)
        } else {
            Err("non-finite value in payload".into())
        }
    }

    /// The next i32 (little-endian).
    pub fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.take()?))
    }

    /// The next `N` finite f64s.
    pub fn arr<const N: usize>(&mut self) -> Result<[f64; N], String> {
        let mut a = [0.0; N];
        for x in &mut a {
            *x = self.f64()?;
        }
        Ok(a)
    }

    /// The common header: the machine state and the stop time.
    pub fn header(&mut self) -> Result<(MachineState, Option<f64>), String> {
        let state = MachineState::from_byte(self.take::<1>()?[0])?;
        let defined = stop_flag(self.take::<1>()?[0])?;
        let stop = self.f64()?;
        Ok((state, defined.then_some(stop)))
    }

    /// Ok when every byte was read.
    pub fn finish(&self) -> Result<(), String> {
        if self.pos == self.bytes.len() {
            Ok(())
        } else {
            Err("trailing bytes in payload".into())
        }
    }
}
