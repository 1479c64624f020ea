//! The probe file: one safetensors file holding everything [`TrainedProbe`] needs.
//!
//! * `__metadata__["probeact_probe"]`: a JSON [`ProbeFileHeader`] (format name, version, config with
//!   pooling, widths and `K`, PCA dimensions).
//! * Tensors: `pca.mean` `[d]` f32, `pca.components` `[k, d]` f32, `pca.explained_variance` `[k]` f64,
//!   `scale.input` `[1]` f64, `scale.target_mean` / `scale.target_std` `[3]` f64, and the MLP weights as
//!   `mlp.<name>` f32 (`mlp.fc0.weight`, `mlp.ln0.bias`, …, `mlp.head.bias`).
//!
//! Numbers that affect outputs live in tensors, not JSON, so a save → load round trip is bit-exact.
//! Loading checks the format name, the version, and every tensor's dtype and shape against the header;
//! any mismatch or corruption is an `Err` naming the file and the part.
//!
//! [`ProbeFileHeader`] and [`read_probe_header`] (what a file holds, without its tensors) need no libtorch;
//! [`TrainedProbe::save`] and [`TrainedProbe::load`] need the `torch` feature.

#[cfg(feature = "torch")]
use std::collections::HashMap;
use std::path::Path;

#[cfg(feature = "torch")]
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
#[cfg(feature = "torch")]
use tch::{Device, Tensor};

use crate::config::ProbeConfig;
use crate::error::ProbeError;
#[cfg(feature = "torch")]
use crate::error::{check_finite, TorchContext};
#[cfg(feature = "torch")]
use crate::mlp::ProbeMlp;
#[cfg(feature = "torch")]
use crate::model::{TargetScaling, TrainedProbe};
#[cfg(feature = "torch")]
use crate::pca::Pca;

/// Value of [`ProbeFileHeader::format`].
pub const PROBE_FORMAT: &str = "probeact-probe";
/// The probe file version this build writes and reads.
pub const PROBE_VERSION: u32 = 1;
const META_KEY: &str = "probeact_probe";

/// The JSON header stored in the safetensors metadata.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeFileHeader {
    /// Always [`PROBE_FORMAT`].
    pub format: String,
    /// [`PROBE_VERSION`] when written by this build.
    pub version: u32,
    /// The architecture, pooling and threshold.
    pub config: ProbeConfig,
    /// PCA input width (pooled feature length).
    pub feature_dim: usize,
    /// PCA output width (must equal `config.pca.n_components`).
    pub pca_dim: usize,
    /// Free-form provenance (command, seed, data, date).
    #[serde(default)]
    pub meta: serde_json::Value,
}

#[cfg(feature = "torch")]
fn f32_bytes(t: &Tensor, what: &str) -> Result<Vec<u8>, ProbeError> {
    let v = Vec::<f32>::try_from(
        t.f_to_device(Device::Cpu)
            .and_then(|t| t.f_flatten(0, -1))
            .ctx(what)?,
    )
    .ctx(what)?;
    Ok(v.iter().flat_map(|x| x.to_le_bytes()).collect())
}

#[cfg(feature = "torch")]
fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

#[cfg(feature = "torch")]
impl TrainedProbe {
    /// Writes the probe to `path` (overwriting), with `meta` recorded in the header.
    pub fn save(&self, path: impl AsRef<Path>, meta: serde_json::Value) -> Result<(), ProbeError> {
        let path = path.as_ref();
        let header = ProbeFileHeader {
            format: PROBE_FORMAT.into(),
            version: PROBE_VERSION,
            config: self.config.clone(),
            feature_dim: self.pca.input_dim(),
            pca_dim: self.pca.n_components(),
            meta,
        };
        let mut blobs: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = vec![
            (
                "pca.mean".into(),
                Dtype::F32,
                vec![header.feature_dim],
                f32_bytes(self.pca.mean(), "pca.mean")?,
            ),
            (
                "pca.components".into(),
                Dtype::F32,
                vec![header.pca_dim, header.feature_dim],
                f32_bytes(self.pca.components(), "pca.components")?,
            ),
            (
                "pca.explained_variance".into(),
                Dtype::F64,
                vec![header.pca_dim],
                f64_bytes(self.pca.explained_variance()),
            ),
            (
                "scale.input".into(),
                Dtype::F64,
                vec![1],
                f64_bytes(&[self.input_scale]),
            ),
            (
                "scale.target_mean".into(),
                Dtype::F64,
                vec![3],
                f64_bytes(&self.target.mean),
            ),
            (
                "scale.target_std".into(),
                Dtype::F64,
                vec![3],
                f64_bytes(&self.target.std),
            ),
        ];
        for (name, t) in self.mlp.named_weights() {
            let shape = t.size().iter().map(|&s| s as usize).collect();
            blobs.push((
                format!("mlp.{name}"),
                Dtype::F32,
                shape,
                f32_bytes(&t, &name)?,
            ));
        }
        let views = blobs
            .iter()
            .map(|(n, d, s, b)| {
                Ok((
                    n.as_str(),
                    TensorView::new(*d, s.clone(), b)
                        .map_err(|e| ProbeError::format(path, e.to_string()))?,
                ))
            })
            .collect::<Result<Vec<_>, ProbeError>>()?;
        let json =
            serde_json::to_string(&header).map_err(|e| ProbeError::format(path, e.to_string()))?;
        let info = HashMap::from([(META_KEY.to_string(), json)]);
        safetensors::tensor::serialize_to_file(views, Some(info), path)
            .map_err(|e| ProbeError::format(path, format!("writing safetensors: {e}")))
    }

    /// Reads a probe saved by [`TrainedProbe::save`] onto `device`. Every error names the file: a bad header
    /// value (config out of range, widths that disagree) is [`ProbeError::Format`], a tensor of the wrong
    /// dtype or shape is [`ProbeError::Shape`] and a NaN or infinite weight [`ProbeError::NonFinite`], each
    /// with the path in front of the tensor's name.
    pub fn load(path: impl AsRef<Path>, device: Device) -> Result<Self, ProbeError> {
        let path = path.as_ref();
        Self::load_unnamed(path, device).map_err(|e| in_file(path, e))
    }

    fn load_unnamed(path: &Path, device: Device) -> Result<Self, ProbeError> {
        let bytes = std::fs::read(path).map_err(|e| ProbeError::io(path, e))?;
        let bad = |reason: String| ProbeError::format(path, reason);
        let header = checked_header(&bytes, path)?;
        let st = SafeTensors::deserialize(&bytes)
            .map_err(|e| bad(format!("corrupt safetensors: {e}")))?;
        let get = |name: &str, dtype: Dtype, shape: &[usize]| -> Result<&[u8], ProbeError> {
            let t = st
                .tensor(name)
                .map_err(|_| bad(format!("missing tensor `{name}`")))?;
            if t.dtype() != dtype || t.shape() != shape {
                return Err(ProbeError::shape(
                    name,
                    format!("{dtype:?} {shape:?}"),
                    format!("{:?} {:?}", t.dtype(), t.shape()),
                ));
            }
            Ok(t.data())
        };
        let (d, k) = (header.feature_dim, header.pca_dim);
        let f32s = |b: &[u8]| {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect::<Vec<_>>()
        };
        let f64s = |b: &[u8]| {
            b.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()))
                .collect::<Vec<_>>()
        };
        let to_dev = |v: Vec<f32>, shape: &[i64], what: &str| {
            Tensor::from_slice(&v)
                .f_view(shape)
                .and_then(|t| t.f_to_device(device))
                .ctx(what)
        };
        // A flipped bit in a weight is invisible to the shape checks; a NaN or infinity at least is not.
        let finite32 = |name: &str, v: Vec<f32>| check_finite(name, &v).map(|()| v);
        let finite64 = |name: &str, v: Vec<f64>| match v.iter().position(|x| !x.is_finite()) {
            Some(index) => Err(ProbeError::NonFinite {
                what: name.to_string(),
                index,
            }),
            None => Ok(v),
        };
        let mean = to_dev(
            finite32("pca.mean", f32s(get("pca.mean", Dtype::F32, &[d])?))?,
            &[d as i64],
            "pca.mean",
        )?;
        let comps = to_dev(
            finite32(
                "pca.components",
                f32s(get("pca.components", Dtype::F32, &[k, d])?),
            )?,
            &[k as i64, d as i64],
            "pca.components",
        )?;
        let var = finite64(
            "pca.explained_variance",
            f64s(get("pca.explained_variance", Dtype::F64, &[k])?),
        )?;
        let pca = Pca::from_tensors(mean, comps, var)?;
        let input_scale = f64s(get("scale.input", Dtype::F64, &[1])?)[0];
        let tm = finite64(
            "scale.target_mean",
            f64s(get("scale.target_mean", Dtype::F64, &[3])?),
        )?;
        let ts = f64s(get("scale.target_std", Dtype::F64, &[3])?);
        let target = TargetScaling {
            mean: [tm[0], tm[1], tm[2]],
            std: [ts[0], ts[1], ts[2]],
        };
        let mut mlp = ProbeMlp::new(k, &header.config.mlp, device)?;
        let mut first_err = None;
        mlp.load_weights(|name| {
            let full = format!("mlp.{name}");
            match st.tensor(&full) {
                Ok(t) if t.dtype() == Dtype::F32 => match finite32(&full, f32s(t.data())) {
                    Ok(v) => Some((v, t.shape().iter().map(|&s| s as i64).collect())),
                    Err(e) => {
                        first_err.get_or_insert(e);
                        None
                    }
                },
                Ok(t) => {
                    first_err.get_or_insert_with(|| {
                        bad(format!("`{full}` is {:?}, not F32", t.dtype()))
                    });
                    None
                }
                Err(_) => None,
            }
        })
        .map_err(|e| first_err.take().unwrap_or(e))?;
        let expected = mlp.named_weights().len() + 6;
        if st.len() != expected {
            return Err(bad(format!(
                "{} tensors, expected {expected} for this architecture",
                st.len()
            )));
        }
        TrainedProbe::from_parts(header.config, pca, input_scale, target, mlp)
    }
}

/// The header of a probe file's bytes, checked: a safetensors file with the `probeact_probe` header, this
/// format and version, a valid config, PCA widths that agree. `TrainedProbe::load` and `PortableProbe` both
/// start here.
pub(crate) fn checked_header(bytes: &[u8], path: &Path) -> Result<ProbeFileHeader, ProbeError> {
    let bad = |reason: String| ProbeError::format(path, reason);
    let (_, metadata) = safetensors::tensor::SafeTensors::read_metadata(bytes)
        .map_err(|e| bad(format!("not a safetensors file: {e}")))?;
    let json = metadata
        .metadata()
        .as_ref()
        .and_then(|m| m.get(META_KEY))
        .ok_or_else(|| bad(format!("no `{META_KEY}` header: not a probe file")))?;
    let header: ProbeFileHeader =
        serde_json::from_str(json).map_err(|e| bad(format!("probe header: {e}")))?;
    if header.format != PROBE_FORMAT || header.version != PROBE_VERSION {
        return Err(bad(format!(
            "format {} version {} (this build reads {PROBE_FORMAT} version {PROBE_VERSION})",
            header.format, header.version
        )));
    }
    header.config.validate()?;
    if header.pca_dim != header.config.pca.n_components || header.feature_dim == 0 {
        return Err(bad(format!(
            "pca_dim {} vs config {}",
            header.pca_dim, header.config.pca.n_components
        )));
    }
    Ok(header)
}

/// Puts `path` into an error from loading it: errors that already name it pass through; a Shape or NonFinite
/// gets the path before the tensor's name; anything else becomes a Format error of the file. `TrainedProbe`
/// and `PortableProbe` both load through it.
pub(crate) fn in_file(path: &Path, e: ProbeError) -> ProbeError {
    let named = |what: String| format!("{}: {what}", path.display());
    match e {
        ProbeError::Format { .. } | ProbeError::Io { .. } => e,
        ProbeError::Shape {
            what,
            expected,
            got,
        } => ProbeError::Shape {
            what: named(what),
            expected,
            got,
        },
        ProbeError::NonFinite { what, index } => ProbeError::NonFinite {
            what: named(what),
            index,
        },
        ProbeError::Config { field, reason } => {
            ProbeError::format(path, format!("header config `{field}`: {reason}"))
        }
        other => ProbeError::format(path, other.to_string()),
    }
}

/// Reads only the JSON header of a probe file: the safetensors header is read, the tensors are not.
pub fn read_probe_header(path: impl AsRef<Path>) -> Result<ProbeFileHeader, ProbeError> {
    use std::io::Read;
    let path = path.as_ref();
    let bad = |reason: String| ProbeError::format(path, reason);
    let mut file = std::fs::File::open(path).map_err(|e| ProbeError::io(path, e))?;
    let mut len = [0u8; 8];
    file.read_exact(&mut len)
        .map_err(|e| bad(format!("no safetensors length prefix: {e}")))?;
    let n = u64::from_le_bytes(len);
    // safetensors caps its header at 100 MB; ours is a few kB.
    if n > 100_000_000 {
        return Err(bad(format!("safetensors header of {n} bytes")));
    }
    let mut json = vec![0u8; n as usize];
    file.read_exact(&mut json)
        .map_err(|e| bad(format!("truncated safetensors header: {e}")))?;
    let value: serde_json::Value =
        serde_json::from_slice(&json).map_err(|e| bad(format!("safetensors header: {e}")))?;
    let text = value
        .get("__metadata__")
        .and_then(|m| m.get(META_KEY))
        .and_then(|v| v.as_str())
        .ok_or_else(|| bad(format!("no `{META_KEY}` header: not a probe file")))?;
    serde_json::from_str(text).map_err(|e| bad(format!("probe header: {e}")))
}
