//! Checkpoints: everything a run needs to continue as if it had never stopped.
//!
//! A checkpoint holds the engine-neutral [`SacState`] (the flat parameters of the networks and
//! the target critics, `log α`, the three Adam states), the replay buffer, the generators, the
//! counters and the training log so far. It is taken at an episode boundary, so no environment
//! state is needed. Nothing in it belongs to an engine: a checkpoint of either resumes in the
//! other.
//!
//! File: `checkpoints/ckpt-<step>.bin` = `"ACCK"`, a u32 version ([`VERSION`]), postcard of the
//! [`Checkpoint`], then postcard of its [`Validation`], CRC-32. Written to a temporary file,
//! fsynced and renamed; the two newest are kept. On resume a damaged newest checkpoint is
//! reported and the previous one is used. Version 2 (before validation) is the same without the
//! validation and resumes with an empty one; version 1 (burn's optimiser records in place of the
//! flat Adam states) is refused with a message naming it.

use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use acc_host::{run_dir::RunDir, training_log::LogRow};

use crate::{Error, Result, replay::ReplayBuffer, state::SacState, validation::Validation};

const MAGIC: &[u8; 4] = b"ACCK";
/// The format version this build writes and reads.
pub const VERSION: u32 = 3;
/// The version before validation, which this build also reads.
const VERSION_NO_VALIDATION: u32 = 2;
const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);
/// How many checkpoints are kept.
pub const KEEP: usize = 2;

/// A generator of normal samples, by parts.
pub type NormalState = (ChaCha8Rng, Option<f64>);

/// The whole state of a run at an episode boundary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Environment steps taken.
    pub step: u64,
    /// Episodes finished.
    pub episode: u64,
    /// The run's resolved configuration (TOML).
    pub config_toml: String,
    /// Parameters and optimiser states.
    pub sac: SacState,
    /// Episode-level draws (chunks, mixed levels).
    pub env_rng: ChaCha8Rng,
    /// Exploration noise.
    pub act_rng: NormalState,
    /// Minibatch indices and update noise.
    pub update_rng: NormalState,
    /// The replay buffer.
    pub buffer: ReplayBuffer,
    /// The training log so far.
    pub log: Vec<LogRow>,
    /// The validations so far and the best snapshot (written after the rest: see the module docs).
    #[serde(skip)]
    pub validation: Validation,
}

fn file_name(step: u64) -> String {
    format!("ckpt-{step:09}.bin")
}

/// The checkpoint directory of a run.
pub fn dir(run: &Path) -> PathBuf {
    RunDir::new(run).checkpoints()
}

/// Writes a checkpoint atomically and prunes all but the newest [`KEEP`].
pub fn save(run: &Path, ck: &Checkpoint) -> Result<PathBuf> {
    let d = dir(run);
    acc_host::files::create_dir(&d)?;
    let encode = |e: postcard::Error| Error::CheckpointEncoding(e.to_string());
    let body = postcard::to_stdvec(ck).map_err(encode)?;
    let validation = postcard::to_stdvec(&ck.validation).map_err(encode)?;
    let mut bytes = Vec::with_capacity(body.len() + validation.len() + 12);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&body);
    bytes.extend_from_slice(&validation);
    let crc = CRC.checksum(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    let path = d.join(file_name(ck.step));
    acc_host::files::write_atomic(&path, &bytes)?;
    for old in list(run).into_iter().skip(KEEP) {
        let _ = std::fs::remove_file(old);
    }
    Ok(path)
}

/// The files of a run's checkpoint directory whose names satisfy `keep`, sorted by name.
fn files_named(run: &Path, keep: impl Fn(&str) -> bool) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir(run))
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(&keep))
        .collect();
    files.sort();
    files
}

/// Removes the temporary files of checkpoint writes that a crash interrupted (a write goes to
/// `.ckpt-<step>.bin.tmp-<pid>` and is renamed only when complete). Returns how many it removed.
pub fn remove_interrupted_writes(run: &Path) -> usize {
    let stale = files_named(run, |n| n.starts_with(".ckpt-") && n.contains(".tmp-"));
    stale.iter().filter(|p| std::fs::remove_file(p).is_ok()).count()
}

/// Checkpoint files of a run, newest first.
pub fn list(run: &Path) -> Vec<PathBuf> {
    let mut files = files_named(run, |n| n.starts_with("ckpt-") && n.ends_with(".bin"));
    files.reverse();
    files
}

/// Reads and verifies one checkpoint file.
pub fn load(path: &Path) -> Result<Checkpoint> {
    let bytes = acc_host::files::read(path)?;
    let bad = |message: &str| Error::BadCheckpoint { path: path.into(), message: message.into() };
    if bytes.len() < 12 || &bytes[..4] != MAGIC {
        return Err(bad("not a checkpoint (too short or wrong magic)"));
    }
    let version = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    if version != VERSION && version != VERSION_NO_VALIDATION {
        return Err(Error::CheckpointVersion { path: path.into(), version, expected: VERSION });
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    if CRC.checksum(body).to_le_bytes() != crc {
        return Err(bad("CRC mismatch (a partial or corrupted write)"));
    }
    let undecodable = |e: postcard::Error| bad(&format!("does not decode: {e}"));
    let (mut ck, rest): (Checkpoint, _) = postcard::take_from_bytes(&body[8..]).map_err(undecodable)?;
    let rest = if version == VERSION {
        let (validation, rest) = postcard::take_from_bytes(rest).map_err(undecodable)?;
        ck.validation = validation;
        rest
    } else {
        rest
    };
    if !rest.is_empty() {
        return Err(bad("trailing bytes after the checkpoint"));
    }
    Ok(ck)
}

/// The newest checkpoint that verifies; damaged newer ones are reported through `warn`. A
/// checkpoint of another format version is an error, not a damaged file: the run is not
/// silently started over.
pub fn load_latest(run: &Path, mut warn: impl FnMut(&str)) -> Result<Option<(PathBuf, Checkpoint)>> {
    for path in list(run) {
        match load(&path) {
            Ok(ck) => return Ok(Some((path, ck))),
            Err(e @ Error::CheckpointVersion { .. }) => return Err(e),
            Err(e) => warn(&format!("{e}; falling back to the previous checkpoint")),
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file with the magic, `version` and a valid CRC over an arbitrary body.
    fn file_of_version(version: u32) -> Vec<u8> {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&version.to_le_bytes());
        bytes.extend_from_slice(b"burnpack records of the old format");
        let crc = CRC.checksum(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes
    }

    #[test]
    fn a_checkpoint_of_another_version_is_refused_by_name_not_skipped() {
        let run = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir(run.path())).unwrap();
        let path = dir(run.path()).join(file_name(1000));
        std::fs::write(&path, file_of_version(1)).unwrap();
        let e = load_latest(run.path(), |w| panic!("warned instead of refusing: {w}")).unwrap_err().to_string();
        assert!(
            e.contains("format version 1") && e.contains("reads version 3 (and 2)") && e.contains("--force"),
            "{e}"
        );
        std::fs::write(&path, file_of_version(7)).unwrap();
        let e = load(&path).unwrap_err().to_string();
        assert!(e.contains("format version 7; this build reads version 3 (and 2)") && !e.contains("--force"), "{e}");
    }
}
