//! FMU states: in-memory snapshots (`fmi2GetFMUstate`) and their
//! serialized form (`fmi2SerializeFMUstate`).
//!
//! Serialized layout (all integers little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `FMI2RSST` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 4 + n | GUID length n and the GUID (UTF-8) of the FMU that wrote it |
//! | 8 + p | payload length p and the payload: postcard encoding of [`Snapshot`] |
//! | 32 | SHA-256 of everything before |
//!
//! It holds values only, never pointers, so a state written by one instance
//! restores into any other instance of the same FMU, in this process or
//! another, after the writer is long gone.

use crate::model::Model;
use crate::state::State;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

pub const MAGIC: &[u8; 8] = b"FMI2RSST";
/// Version of the serialized layout: 10 since the estimator's consistency monitor holds the
/// running mean of mu_t's corrections. Earlier: 9, the controller's options and memory hold the
/// acceleration deficit observer; 8, the controller's options hold `slip_preview`; 7, the plant's and the estimator's sensor group holds the accelerometers' sample
/// period `acc_sample_period`; 6, the estimator holds its design step `h_design` and whether a
/// step beyond it was taken; 5, the controller holds its design step `h_max` and whether a step
/// beyond it was taken; 4, the estimator's filter holds the ground's mu_t and the controller's
/// memory its pace and friction observer; 3, the plant's outputs embed its planar state and
/// forces, and the plant and estimator count GPS fixes.
pub const FORMAT_VERSION: u32 = 10;

/// Everything needed to continue a run exactly.
#[derive(Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Snapshot<M: Model> {
    pub state: State,
    pub time: f64,
    pub start_time: f64,
    pub last_successful_time: f64,
    pub stop_time: Option<f64>,
    /// Whether the model asked to end the simulation (`fmi2GetBooleanStatus(fmi2Terminated)`).
    pub terminated: bool,
    pub outputs_stale: bool,
    pub model: M,
    /// The engine of the run (`None` before `fmi2ExitInitializationMode`).
    pub running: Option<M::Running>,
}

/// What `fmi2FMUstate` points to. The first three fields are plain C and
/// checked before the rest is trusted (see [`crate::identity`]).
#[repr(C)]
pub struct Boxed<M: Model> {
    /// [`crate::identity::STATE_MAGIC`] while the state is alive.
    pub tag: u64,
    /// [`crate::identity::library`] of the library that made it.
    pub library: usize,
    /// [`crate::identity::model_tag`] of its model.
    pub model: u64,
    pub guid: String,
    pub snapshot: Snapshot<M>,
}

/// The serialized bytes of `snapshot`, written by the FMU with `guid`.
pub fn serialize<M: Model>(guid: &str, snapshot: &Snapshot<M>) -> Result<Vec<u8>, String> {
    let payload = postcard::to_stdvec(snapshot).map_err(|e| format!("cannot encode the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(8 + 4 + 4 + guid.len() + 8 + payload.len() + 32);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let digest = Sha256::digest(&out);
    out.extend_from_slice(&digest);
    Ok(out)
}

/// Reads bytes written by [`serialize`], refusing corrupt, truncated or
/// foreign data (another FMU, another format version) with a message.
pub fn deserialize<M: Model>(guid: &str, bytes: &[u8]) -> Result<Snapshot<M>, String> {
    let mut rest = bytes;
    let mut take = |n: usize, what: &str| -> Result<&[u8], String> {
        if rest.len() < n {
            return Err(format!("serialized FMU state is truncated ({} bytes) in its {what}", bytes.len()));
        }
        let (head, tail) = rest.split_at(n);
        rest = tail;
        Ok(head)
    };
    if take(8, "magic")? != MAGIC {
        return Err("these bytes are not a serialized FMU state of this FMI layer (bad magic)".into());
    }
    let version = u32::from_le_bytes(take(4, "version")?.try_into().unwrap());
    if version != FORMAT_VERSION {
        return Err(format!(
            "serialized FMU state has format version {version}; this FMU reads version {FORMAT_VERSION}"
        ));
    }
    let guid_len = u32::from_le_bytes(take(4, "GUID length")?.try_into().unwrap()) as usize;
    let their_guid = take(guid_len, "GUID")?;
    if their_guid != guid.as_bytes() {
        return Err(format!(
            "serialized FMU state belongs to the FMU with GUID {}, not to this one ({guid})",
            String::from_utf8_lossy(their_guid)
        ));
    }
    let payload_len = u64::from_le_bytes(take(8, "payload length")?.try_into().unwrap());
    let payload_len =
        usize::try_from(payload_len).map_err(|_| "serialized FMU state: payload length overflows".to_string())?;
    let payload = take(payload_len, "payload")?;
    let checksum = take(32, "checksum")?;
    if !rest.is_empty() {
        return Err(format!("serialized FMU state has {} unexpected trailing bytes", rest.len()));
    }
    let covered = &bytes[..bytes.len() - 32];
    if Sha256::digest(covered).as_slice() != checksum {
        return Err("serialized FMU state is corrupt (checksum mismatch)".into());
    }
    postcard::from_bytes(payload).map_err(|e| format!("serialized FMU state cannot be decoded: {e}"))
}
