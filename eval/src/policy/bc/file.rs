//! The weight file: one safetensors file holding everything [`BcPolicy`] needs.
//!
//! * `__metadata__["probeact_bc"]`: a JSON [`BcFileHeader`] (format name, version, [`BcConfig`], the
//!   vocabulary, the bucket count, the weight dtype, free-form provenance).
//! * Tensors: the network's weights as `net.<name>` (`net.block0.qkv.weight`, …) in f32 or f16, and the
//!   normalisation as `norm.action_mean` `[7]`, `norm.action_std`, `norm.proprio_mean` `[8]`,
//!   `norm.proprio_std`, always f32.
//!
//! Loading checks the format, the version, the config, the vocabulary against the embedding table, every
//! tensor's dtype and shape, and that the file holds no tensor the network lacks; a mismatch is an `Err`
//! naming the file and the part. An f32 file round-trips bit for bit; an f16 file (half the size, for the
//! shipped weights) loads into f32 weights rounded to half precision.
//!
//! The same layout, plus AdamW's moments, is the training checkpoint ([`super::train`]).

use super::config::BcConfig;
use super::net::BcNet;
use super::norm::Normalizer;
use super::tokenizer::Tokenizer;
use super::{BcPolicy, TorchContext};
use crate::error::EvalError;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;
use tch::{Device, Tensor};

/// Value of [`BcFileHeader::format`].
pub const BC_FORMAT: &str = "probeact-bc";
/// The file version this build writes and reads.
pub const BC_VERSION: u32 = 1;
const META_KEY: &str = "probeact_bc";

/// Precision of the stored network weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum WeightDtype {
    /// 32-bit floats: exact round trip (default).
    #[default]
    F32,
    /// 16-bit floats: half the size; weights are rounded to nearest.
    F16,
}

/// The JSON header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BcFileHeader {
    /// Always [`BC_FORMAT`].
    pub format: String,
    /// [`BC_VERSION`] when written by this build.
    pub version: u32,
    /// The architecture.
    pub config: BcConfig,
    /// The training vocabulary, sorted.
    pub vocab: Vec<String>,
    /// Dtype of the `net.*` tensors.
    pub weights: WeightDtype,
    /// Free-form provenance (command, seed, data, training steps).
    #[serde(default)]
    pub meta: serde_json::Value,
}

/// One tensor to write: name, dtype, shape, little-endian bytes.
pub(crate) type Blob = (String, Dtype, Vec<usize>, Vec<u8>);

/// The f32 values of a tensor (any device, any float kind).
pub(crate) fn to_f32(t: &Tensor, what: &str) -> Result<Vec<f32>, EvalError> {
    Vec::<f32>::try_from(
        t.f_to_device(Device::Cpu)
            .and_then(|t| t.f_to_kind(tch::Kind::Float))
            .and_then(|t| t.f_flatten(0, -1))
            .ctx(what)?,
    )
    .ctx(what)
}

/// A blob of `values` in `dtype`.
pub(crate) fn blob(name: String, shape: Vec<usize>, values: &[f32], dtype: WeightDtype) -> Blob {
    match dtype {
        WeightDtype::F32 => (
            name,
            Dtype::F32,
            shape,
            values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ),
        WeightDtype::F16 => (
            name,
            Dtype::F16,
            shape,
            values
                .iter()
                .flat_map(|v| half::f16::from_f32(*v).to_le_bytes())
                .collect(),
        ),
    }
}

/// Blobs of the network weights (`net.*`) and the normalisation (`norm.*`).
pub(crate) fn model_blobs(policy: &BcPolicy, dtype: WeightDtype) -> Result<Vec<Blob>, EvalError> {
    let mut blobs = Vec::new();
    for (name, t) in policy.net().named_weights() {
        let shape = t.size().iter().map(|&s| s as usize).collect();
        blobs.push(blob(
            format!("net.{name}"),
            shape,
            &to_f32(&t, &name)?,
            dtype,
        ));
    }
    for (name, v) in policy.normalizer().parts() {
        blobs.push(blob(
            format!("norm.{name}"),
            vec![v.len()],
            &v,
            WeightDtype::F32,
        ));
    }
    Ok(blobs)
}

/// Writes `blobs` with `header` (any serialisable JSON) under `key` to `path`.
pub(crate) fn write_file(
    path: &Path,
    key: &str,
    header: &impl Serialize,
    blobs: &[Blob],
) -> Result<(), EvalError> {
    let bad = |reason: String| EvalError::Format {
        path: path.to_path_buf(),
        reason,
    };
    let views = blobs
        .iter()
        .map(|(n, d, s, b)| {
            Ok((
                n.as_str(),
                TensorView::new(*d, s.clone(), b).map_err(|e| bad(e.to_string()))?,
            ))
        })
        .collect::<Result<Vec<_>, EvalError>>()?;
    let json = serde_json::to_string(header).map_err(|e| bad(e.to_string()))?;
    let info = HashMap::from([(key.to_string(), json)]);
    safetensors::tensor::serialize_to_file(views, Some(info), path)
        .map_err(|e| bad(format!("writing: {e}")))
}

/// The JSON header under `key` and the tensors of a safetensors file's bytes.
pub(crate) fn read_file<'a, H: serde::de::DeserializeOwned>(
    path: &Path,
    bytes: &'a [u8],
    key: &str,
) -> Result<(H, SafeTensors<'a>), EvalError> {
    let bad = |reason: String| EvalError::Format {
        path: path.to_path_buf(),
        reason,
    };
    let (_, metadata) = SafeTensors::read_metadata(bytes)
        .map_err(|e| bad(format!("not a safetensors file: {e}")))?;
    let json = metadata
        .metadata()
        .as_ref()
        .and_then(|m| m.get(key))
        .ok_or_else(|| bad(format!("no `{key}` entry in the safetensors metadata")))?;
    let header: H = serde_json::from_str(json).map_err(|e| bad(format!("header: {e}")))?;
    let tensors = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("tensors: {e}")))?;
    Ok((header, tensors))
}

/// The f32 values and shape of tensor `name`, which must have `dtype`.
pub(crate) fn tensor_values(
    path: &Path,
    tensors: &SafeTensors<'_>,
    name: &str,
    dtype: WeightDtype,
) -> Result<(Vec<f32>, Vec<i64>), EvalError> {
    let bad = |reason: String| EvalError::Format {
        path: path.to_path_buf(),
        reason,
    };
    let t = tensors
        .tensor(name)
        .map_err(|_| bad(format!("tensor `{name}` is missing")))?;
    let shape: Vec<i64> = t.shape().iter().map(|&s| s as i64).collect();
    let values: Vec<f32> = match (dtype, t.dtype()) {
        (WeightDtype::F32, Dtype::F32) => t
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        (WeightDtype::F16, Dtype::F16) => t
            .data()
            .chunks_exact(2)
            .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
            .collect(),
        (want, got) => {
            return Err(bad(format!(
                "tensor `{name}` is {got:?}, the header says {want:?}"
            )))
        }
    };
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!(
            "tensor `{name}` holds a non-finite value at index {i}"
        )));
    }
    Ok((values, shape))
}

/// Rebuilds a policy from a file's header parts and tensors (the `net.*` and `norm.*` entries).
pub(crate) fn policy_from(
    path: &Path,
    tensors: &SafeTensors<'_>,
    config: &BcConfig,
    vocab: Vec<String>,
    dtype: WeightDtype,
    device: Device,
) -> Result<BcPolicy, EvalError> {
    let bad = |reason: String| EvalError::Format {
        path: path.to_path_buf(),
        reason,
    };
    config.validate().map_err(|e| bad(format!("config: {e}")))?;
    let tokenizer = Tokenizer::from_parts(vocab, config.hash_buckets, config.max_words)
        .ok_or_else(|| bad("vocab is not a sorted list of unique lower-case words".into()))?;
    // The seed does not matter: every weight is overwritten from the file.
    let mut net = BcNet::new(config, tokenizer.table_size(), Device::Cpu, 0)
        .map_err(|e| bad(format!("building the network the header describes: {e}")))?;
    let known: std::collections::HashSet<String> = net
        .named_weights()
        .into_iter()
        .map(|(n, _)| format!("net.{n}"))
        .collect();
    if let Some(extra) = tensors
        .names()
        .into_iter()
        .find(|n| n.starts_with("net.") && !known.contains(*n))
    {
        return Err(bad(format!(
            "tensor `{extra}` is not a weight of this architecture"
        )));
    }
    let mut first_err = None;
    net.load_weights(
        |name| match tensor_values(path, tensors, &format!("net.{name}"), dtype) {
            Ok(v) => Some(v),
            Err(e) => {
                first_err.get_or_insert(e);
                None
            }
        },
    )
    // A weight of the wrong shape is reported by the network, which does not know the file.
    .map_err(|e| first_err.take().unwrap_or_else(|| bad(e.to_string())))?;
    let mut norm_err = None;
    let norm = Normalizer::from_parts(|name| {
        match tensor_values(path, tensors, &format!("norm.{name}"), WeightDtype::F32) {
            Ok((v, _)) => Some(v),
            Err(e) => {
                norm_err.get_or_insert(e);
                None
            }
        }
    })
    .ok_or_else(|| {
        norm_err
            .take()
            .unwrap_or_else(|| bad("normalisation vectors have the wrong length".into()))
    })?;
    let mut policy = BcPolicy::new(net, tokenizer, norm).map_err(|e| bad(e.to_string()))?;
    policy.to_device(device);
    Ok(policy)
}

impl BcPolicy {
    /// Writes the policy to `path` (overwriting) with weights in `dtype` and `meta` in the header.
    pub fn save(
        &self,
        path: impl AsRef<Path>,
        dtype: WeightDtype,
        meta: serde_json::Value,
    ) -> Result<(), EvalError> {
        let header = BcFileHeader {
            format: BC_FORMAT.into(),
            version: BC_VERSION,
            config: self.config().clone(),
            vocab: self.tokenizer().words().to_vec(),
            weights: dtype,
            meta,
        };
        write_file(path.as_ref(), META_KEY, &header, &model_blobs(self, dtype)?)
    }

    /// Reads a policy written by [`BcPolicy::save`] onto `device`; returns it with its header.
    pub fn load(path: impl AsRef<Path>, device: Device) -> Result<(Self, BcFileHeader), EvalError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let (header, tensors): (BcFileHeader, _) = read_file(path, &bytes, META_KEY)?;
        if header.format != BC_FORMAT || header.version != BC_VERSION {
            return Err(EvalError::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "format {} version {}, this build reads {BC_FORMAT} version {BC_VERSION}",
                    header.format, header.version
                ),
            });
        }
        let policy = policy_from(
            path,
            &tensors,
            &header.config,
            header.vocab.clone(),
            header.weights,
            device,
        )?;
        Ok((policy, header))
    }
}
