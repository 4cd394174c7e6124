//! FMU state snapshots (`fmi2FMUstate`) and their versioned byte format.
//!
//! Serialized layout, little-endian (format version 1):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `FMI2RSST` |
//! | 4 | format version (u32) |
//! | 2 + n | GUID length (u16) and the GUID (UTF-8) |
//! | 1 | calling-sequence state |
//! | 8 | start time (f64) |
//! | 8 | time (f64) |
//! | 1 + 8 | stop time defined (u8), stop time (f64) |
//! | 1 + 8 | tolerance defined (u8), tolerance (f64) |
//! | 8 | last successful time (f64) |
//! | 1 | terminated flag (u8) |
//! | 8 + m | model payload length (u64) and the model's own `save_state` bytes |
//! | 8 | FNV-1a 64 checksum of every byte before it |

use crate::hash::fnv1a_64;
use crate::instance::MachineState;

const MAGIC: [u8; 8] = *b"FMI2RSST";
/// The serialized format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Marks a live snapshot allocated by this crate (checked before a master's pointer is used).
const SNAPSHOT_TAG: u64 = 0x464d_4932_5253_534e;

/// The layer's part of an FMU state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LayerState {
    pub state: MachineState,
    pub start_time: f64,
    pub time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub last_successful_time: f64,
    pub terminated: bool,
}

/// What an `fmi2FMUstate` points to.
#[repr(C)]
pub(crate) struct Snapshot {
    tag: u64,
    pub guid: String,
    pub layer: LayerState,
    pub model: Vec<u8>,
}

impl Snapshot {
    pub fn new(guid: &str, layer: LayerState, model: Vec<u8>) -> Self {
        Snapshot {
            tag: SNAPSHOT_TAG,
            guid: guid.to_string(),
            layer,
            model,
        }
    }

    pub fn is_live(&self) -> bool {
        self.tag == SNAPSHOT_TAG
    }

    /// Clears the tag so a second free of the same pointer is detected while the memory is
    /// still mapped (best effort: the master must not use a freed state).
    pub fn kill(&mut self) {
        self.tag = 0;
    }

    pub fn serialized_size(&self) -> usize {
        8 + 4 + 2 + self.guid.len() + 1 + 8 + 8 + 9 + 9 + 8 + 1 + 8 + self.model.len() + 8
    }

    pub fn serialize(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(self.serialized_size());
        b.extend_from_slice(&MAGIC);
        b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        let guid_len = u16::try_from(self.guid.len()).expect("a GUID is 38 bytes");
        b.extend_from_slice(&guid_len.to_le_bytes());
        b.extend_from_slice(self.guid.as_bytes());
        let l = &self.layer;
        b.push(l.state.to_byte());
        b.extend_from_slice(&l.start_time.to_le_bytes());
        b.extend_from_slice(&l.time.to_le_bytes());
        for opt in [l.stop_time, l.tolerance] {
            b.push(u8::from(opt.is_some()));
            b.extend_from_slice(&opt.unwrap_or(0.0).to_le_bytes());
        }
        b.extend_from_slice(&l.last_successful_time.to_le_bytes());
        b.push(u8::from(l.terminated));
        b.extend_from_slice(&(self.model.len() as u64).to_le_bytes());
        b.extend_from_slice(&self.model);
        let sum = fnv1a_64(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        debug_assert_eq!(b.len(), self.serialized_size());
        b
    }

    /// Parses a blob written by [`Self::serialize`] for the FMU with `guid`; every refusal says
    /// what is wrong (size, magic, version, GUID, checksum).
    pub fn deserialize(bytes: &[u8], guid: &str) -> Result<Snapshot, String> {
        const MIN: usize = 8 + 4 + 2;
        if bytes.len() < MIN {
            return Err(format!(
                "serialized FMU state of {} bytes is shorter than its {MIN}-byte header",
                bytes.len()
            ));
        }
        let mut r = Reader { b: bytes, pos: 0 };
        if r.take(8)? != MAGIC {
            return Err(
                "serialized FMU state has the wrong magic: not an FMU state written by fmi2-export"
                    .into(),
            );
        }
        let version = r.u32()?;
        if version != FORMAT_VERSION {
            return Err(format!(
                "serialized FMU state has format version {version}; this FMU reads version {FORMAT_VERSION}"
            ));
        }
        let guid_len = usize::from(r.u16()?);
        let their_guid = String::from_utf8_lossy(r.take(guid_len)?).into_owned();
        if their_guid != guid {
            return Err(format!(
                "serialized FMU state belongs to the FMU with GUID {their_guid}, not to this one ({guid})"
            ));
        }
        // The checksum needs the size; check it before trusting any field past the GUID.
        if bytes.len() < r.pos + 8 {
            return Err(format!(
                "serialized FMU state of {} bytes is truncated",
                bytes.len()
            ));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored = u64::from_le_bytes(tail.try_into().expect("8 bytes"));
        let state_byte = r.u8()?;
        let start_time = r.f64()?;
        let time = r.f64()?;
        let stop_time = r.opt_f64()?;
        let tolerance = r.opt_f64()?;
        let last_successful_time = r.f64()?;
        let terminated = r.u8()? != 0;
        let len = r.u64()?;
        let expected = (r.pos as u64)
            .checked_add(len)
            .and_then(|x| x.checked_add(8));
        if expected != Some(bytes.len() as u64) {
            return Err(format!(
                "serialized FMU state has the wrong size: {} bytes, but its header announces a \
                 {len}-byte model payload ({} bytes in all)",
                bytes.len(),
                expected.map_or("too many".to_string(), |e| e.to_string())
            ));
        }
        if fnv1a_64(body) != stored {
            return Err("serialized FMU state fails its checksum: the blob is corrupt".into());
        }
        let state = MachineState::from_byte(state_byte).ok_or_else(|| {
            format!("serialized FMU state has an invalid calling-sequence state {state_byte}")
        })?;
        let model = r.take(len as usize)?.to_vec();
        Ok(Snapshot::new(
            guid,
            LayerState {
                state,
                start_time,
                time,
                stop_time,
                tolerance,
                last_successful_time,
                terminated,
            },
            model,
        ))
    }
}

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or_else(|| {
            format!(
                "serialized FMU state of {} bytes is truncated (needs {} more at offset {})",
                self.b.len(),
                n,
                self.pos
            )
        })?;
        let s = &self.b[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().expect("2")))
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    fn opt_f64(&mut self) -> Result<Option<f64>, String> {
        let defined = self.u8()? != 0;
        let v = self.f64()?;
        Ok(defined.then_some(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GUID: &str = "{01234567-89ab-cdef-fedc-ba9876543210}";

    fn sample() -> Snapshot {
        Snapshot::new(
            GUID,
            LayerState {
                state: MachineState::StepComplete,
                start_time: 0.5,
                time: 1.25,
                stop_time: Some(10.0),
                tolerance: None,
                last_successful_time: 1.25,
                terminated: false,
            },
            vec![1, 2, 3, 250],
        )
    }

    #[test]
    fn round_trip_is_exact() {
        let s = sample();
        let b = s.serialize();
        assert_eq!(b.len(), s.serialized_size());
        let r = Snapshot::deserialize(&b, GUID).unwrap();
        assert_eq!(r.layer, s.layer);
        assert_eq!(r.model, s.model);
        assert_eq!(r.serialize(), b);
    }

    #[test]
    fn refusals() {
        let b = sample().serialize();
        let e = |bytes: &[u8], guid: &str| Snapshot::deserialize(bytes, guid).err().unwrap();
        assert!(e(&b[..5], GUID).contains("shorter than"));
        assert!(e(&b[..b.len() - 1], GUID).contains("wrong size"));
        let mut longer = b.clone();
        longer.push(0);
        assert!(e(&longer, GUID).contains("wrong size"));
        let mut bad = b.clone();
        bad[0] = b'X';
        assert!(e(&bad, GUID).contains("magic"));
        let mut bad = b.clone();
        bad[8] = 2;
        assert!(e(&bad, GUID).contains("format version 2"));
        assert!(e(&b, "{00000000-0000-0000-0000-000000000000}").contains("GUID"));
        let mut bad = b.clone();
        let n = bad.len();
        bad[n - 10] ^= 0x40; // a payload byte
        assert!(e(&bad, GUID).contains("checksum"));
        // A length field pointing past the end must not be trusted.
        let mut bad = b.clone();
        let len_at = n - 8 - 4 - 8;
        bad[len_at..len_at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(e(&bad, GUID).contains("wrong size"));
    }
}
