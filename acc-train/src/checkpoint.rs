//! Checkpoints: everything a run needs to continue as if it had never stopped.
//!
//! A checkpoint holds the networks, the target critics, `log α`, the three Adam states (burn's
//! burnpack bytes), the replay buffer, the generators, the counters and the training log so far.
//! It is taken at an episode boundary, so no environment state is needed.
//!
//! File: `checkpoints/ckpt-<step>.bin` = `"ACCK"`, a u32 version, postcard, CRC-32. Written to a
//! temporary file, fsynced and renamed; the two newest are kept. On resume a damaged newest
//! checkpoint is reported and the previous one is used.

use std::path::{Path, PathBuf};

use burn::{
    module::{Module, ModuleMapper, ModuleVisitor, Param},
    tensor::{Bytes, Tensor, TensorData},
};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use acc_host::{run_dir::RunDir, training_log::LogRow};

use crate::{Error, Result, replay::ReplayBuffer};

const MAGIC: &[u8; 4] = b"ACCK";
const VERSION: u32 = 1;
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
    /// Actor parameters in visit order.
    pub actor: Vec<Vec<f32>>,
    /// Online critic parameters.
    pub critic: Vec<Vec<f32>>,
    /// Target critic parameters.
    pub critic_target: Vec<Vec<f32>>,
    /// `log α`.
    pub ent: Vec<Vec<f32>>,
    /// Adam state of the actor (burnpack).
    pub actor_opt: Vec<u8>,
    /// Adam state of the critics.
    pub critic_opt: Vec<u8>,
    /// Adam state of `log α`.
    pub ent_opt: Vec<u8>,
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
}

/// Every float parameter of a module, in visit order.
pub fn params_of<M: Module>(m: &M) -> Vec<Vec<f32>> {
    struct Collect(Vec<Vec<f32>>);
    impl ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            self.0.push(p.val().inner().into_data().convert::<f32>().try_to_vec::<f32>().expect("f32 data"));
        }
    }
    let mut c = Collect(Vec::new());
    m.visit(&mut c);
    c.0
}

/// Replaces every float parameter of `m` (in visit order) with `values`, keeping ids, shapes
/// and devices. Fails when the count or a size differs.
pub fn load_params<M: Module>(m: M, values: &[Vec<f32>]) -> std::result::Result<M, String> {
    struct Load<'a> {
        values: std::slice::Iter<'a, Vec<f32>>,
        error: Option<String>,
    }
    impl ModuleMapper for Load<'_> {
        fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
            let Some(v) = self.values.next() else {
                self.error.get_or_insert_with(|| "fewer parameters than the network".into());
                return p;
            };
            p.map(|t| {
                let shape = t.shape();
                if shape.num_elements() != v.len() {
                    self.error.get_or_insert_with(|| {
                        format!("parameter of {} values where {} expected", v.len(), shape.num_elements())
                    });
                    return t;
                }
                let device = t.device();
                let fresh = Tensor::from_data(TensorData::new(v.clone(), shape), &device);
                if t.is_require_grad() { fresh.require_grad() } else { fresh }
            })
        }
    }
    let mut l = Load { values: values.iter(), error: None };
    let m = m.map(&mut l);
    if l.values.next().is_some() {
        l.error.get_or_insert_with(|| "more parameters than the network".into());
    }
    match l.error {
        Some(e) => Err(e),
        None => Ok(m),
    }
}

/// burnpack bytes as a `Vec`.
pub fn bytes_vec(b: Bytes) -> Vec<u8> {
    b.to_vec()
}

/// A `Vec` as burnpack bytes.
pub fn vec_bytes(v: Vec<u8>) -> Bytes {
    Bytes::from_bytes_vec(v)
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
    let body = postcard::to_stdvec(ck).map_err(|e| Error::CheckpointEncoding(e.to_string()))?;
    let mut bytes = Vec::with_capacity(body.len() + 12);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&body);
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
    if bytes[4..8] != VERSION.to_le_bytes() {
        return Err(bad("unknown checkpoint version"));
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    if CRC.checksum(body).to_le_bytes() != crc {
        return Err(bad("CRC mismatch (a partial or corrupted write)"));
    }
    postcard::from_bytes(&body[8..]).map_err(|e| bad(&format!("does not decode: {e}")))
}

/// The newest checkpoint that verifies; damaged newer ones are reported through `warn`.
pub fn load_latest(run: &Path, mut warn: impl FnMut(&str)) -> Result<Option<(PathBuf, Checkpoint)>> {
    for path in list(run) {
        match load(&path) {
            Ok(ck) => return Ok(Some((path, ck))),
            Err(e) => warn(&format!("{e}; falling back to the previous checkpoint")),
        }
    }
    Ok(None)
}
