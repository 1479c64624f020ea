//! Training checkpoints: the weight file's layout in f32 ([`super::super::file`]) plus AdamW's moments
//! (`opt.m.<name>`, `opt.v.<name>`) and a header with the training config, the step, the dataset fingerprint
//! and the log so far. Written to a temporary file and renamed, so a crash mid-write keeps the previous one.

use super::super::adamw::AdamW;
use super::super::config::{BcConfig, BcTrainConfig};
use super::super::file::{
    blob, model_blobs, policy_from, read_file, tensor_values, to_f32, write_file, WeightDtype,
};
use super::super::BcPolicy;
use super::TrainLog;
use crate::error::{EvalError, Found};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;
use tch::Device;

/// Format name in the checkpoint header.
pub const CHECKPOINT_FORMAT: &str = "probeact-bc-checkpoint";
const CHECKPOINT_VERSION: u32 = 1;
const META_KEY: &str = "probeact_bc_checkpoint";

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Header {
    format: String,
    version: u32,
    config: BcConfig,
    vocab: Vec<String>,
    train: BcTrainConfig,
    step: usize,
    optimizer_steps: u64,
    data_fingerprint: String,
    history: Vec<TrainLog>,
}

/// One parameter's saved first and second moments, with its shape.
type Moments = (Vec<f32>, Vec<f32>, Vec<i64>);

/// AdamW's saved moments.
#[derive(Debug)]
pub(crate) struct OptState {
    steps: u64,
    moments: HashMap<String, Moments>,
}

impl OptState {
    /// Loads the moments into `opt`.
    pub(crate) fn apply(mut self, opt: &mut AdamW) -> Result<(), EvalError> {
        opt.restore(self.steps, |name| {
            self.moments.remove(name).ok_or_else(|| EvalError::Shape {
                what: format!("optimiser state of {name}"),
                expected: "present in the checkpoint".into(),
                got: Found::Missing,
            })
        })
    }
}

/// A loaded checkpoint.
#[derive(Debug)]
pub struct Checkpoint {
    /// The policy at the checkpoint (on the CPU).
    pub policy: BcPolicy,
    /// The run's training config.
    pub train: BcTrainConfig,
    /// Steps done.
    pub step: usize,
    /// sha256 of the dataset's episode list.
    pub data_fingerprint: String,
    /// The log so far.
    pub history: Vec<TrainLog>,
    pub(crate) optimizer: Option<OptState>,
}

impl Checkpoint {
    /// Writes a checkpoint of `policy` and `opt` after `step` steps.
    pub(crate) fn save(
        path: &Path,
        policy: &BcPolicy,
        opt: &AdamW,
        train: &BcTrainConfig,
        step: usize,
        fingerprint: &str,
        history: &[TrainLog],
    ) -> Result<(), EvalError> {
        let mut blobs = model_blobs(policy, WeightDtype::F32)?;
        let (moments, optimizer_steps) = opt.state();
        for (name, m, v) in moments {
            let shape: Vec<usize> = m.size().iter().map(|&s| s as usize).collect();
            blobs.push(blob(
                format!("opt.m.{name}"),
                shape.clone(),
                &to_f32(m, name)?,
                WeightDtype::F32,
            ));
            blobs.push(blob(
                format!("opt.v.{name}"),
                shape,
                &to_f32(v, name)?,
                WeightDtype::F32,
            ));
        }
        let header = Header {
            format: CHECKPOINT_FORMAT.into(),
            version: CHECKPOINT_VERSION,
            config: policy.config().clone(),
            vocab: policy.tokenizer().words().to_vec(),
            train: train.clone(),
            step,
            optimizer_steps,
            data_fingerprint: fingerprint.into(),
            history: history.to_vec(),
        };
        let tmp = path.with_extension("tmp");
        write_file(&tmp, META_KEY, &header, &blobs)?;
        std::fs::rename(&tmp, path).map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a checkpoint.
    pub fn load(path: &Path) -> Result<Self, EvalError> {
        let bytes = std::fs::read(path).map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let (h, tensors): (Header, _) = read_file(path, &bytes, META_KEY)?;
        if h.format != CHECKPOINT_FORMAT || h.version != CHECKPOINT_VERSION {
            return Err(EvalError::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "format {} version {}, expected {CHECKPOINT_FORMAT} {CHECKPOINT_VERSION}",
                    h.format, h.version
                ),
            });
        }
        let policy = policy_from(
            path,
            &tensors,
            &h.config,
            h.vocab.clone(),
            WeightDtype::F32,
            Device::Cpu,
        )?;
        let mut moments = HashMap::new();
        for (name, _) in policy.net().named_weights() {
            let (m, shape) =
                tensor_values(path, &tensors, &format!("opt.m.{name}"), WeightDtype::F32)?;
            let (v, _) = tensor_values(path, &tensors, &format!("opt.v.{name}"), WeightDtype::F32)?;
            moments.insert(name, (m, v, shape));
        }
        Ok(Self {
            policy,
            train: h.train,
            step: h.step,
            data_fingerprint: h.data_fingerprint,
            history: h.history,
            optimizer: Some(OptState {
                steps: h.optimizer_steps,
                moments,
            }),
        })
    }
}
