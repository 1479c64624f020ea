//! [`PortableProbe`]: a probe file ([`file`](mod@crate::file)) read and run in plain Rust, without libtorch.
//!
//! The same inference as `TrainedProbe` (pooling → `x·Cᵀ − mean·Cᵀ` → `× input_scale` → the MLP's
//! Linear → LayerNorm (ε = 1e-5) → ReLU layers → head → positions `p·std + mean`, confidences
//! `sigmoid(logit)`), in f32 on the CPU, one frame at a time. Dropout is off at inference, so it does not
//! appear. What it is for: a robot-side loop or a Python wheel that runs a trained probe and must not ship
//! libtorch. Its outputs agree with `TrainedProbe`'s to float32 rounding (sums run in another order), not
//! bit for bit: `tests/portable_parity.rs` compares the two on the shipped probe (needs `torch`).
//!
//! Loading checks what `TrainedProbe::load` checks (format and version, config ranges, every tensor's dtype
//! and shape, finite weights, the tensor count) and names the file in every error.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Point3;
use safetensors::tensor::{Dtype, SafeTensors};

use crate::config::ProbeConfig;
use crate::error::{check_finite, ProbeError};
use crate::file::{checked_header, in_file, ProbeFileHeader};
use crate::hidden::HiddenState;
use crate::model::{Detection, Probe, TargetScaling};

/// LayerNorm epsilon (PyTorch's default, as the torch MLP uses).
const LN_EPS: f32 = 1e-5;

/// One fully connected layer: `out = W·x + b`, `W` row-major `out × in`.
#[derive(Debug, Clone)]
struct Linear {
    weight: Vec<f32>,
    bias: Vec<f32>,
    inputs: usize,
}

impl Linear {
    fn outputs(&self) -> usize {
        self.bias.len()
    }

    fn apply(&self, x: &[f32], out: &mut Vec<f32>) {
        out.clear();
        out.extend(
            self.weight
                .chunks_exact(self.inputs)
                .zip(&self.bias)
                .map(|(row, b)| dot(row, x) + b),
        );
    }
}

/// A trained probe for the CPU without libtorch. `Send + Sync`: one can serve many threads.
#[derive(Debug, Clone)]
pub struct PortableProbe {
    config: ProbeConfig,
    header: ProbeFileHeader,
    /// PCA components, row-major `k × d`.
    components: Vec<f32>,
    /// `mean·Cᵀ`, `k`.
    mean_proj: Vec<f32>,
    feature_dim: usize,
    input_scale: f32,
    target: TargetScaling,
    /// Hidden layers: (fc, LayerNorm weight, LayerNorm bias).
    layers: Vec<(Linear, Vec<f32>, Vec<f32>)>,
    head: Linear,
}

impl PortableProbe {
    /// Reads a probe file written by `TrainedProbe::save` (`probeact train-probe`).
    ///
    /// # Errors
    /// [`ProbeError::Io`] when the file cannot be read; [`ProbeError::Format`] for anything that is not a
    /// probe file of this version (with the reason); [`ProbeError::Shape`] and [`ProbeError::NonFinite`] for
    /// a tensor of the wrong dtype or shape or a NaN weight, the file's path in front of the tensor's name.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ProbeError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| ProbeError::io(path, e))?;
        Self::from_bytes(&bytes, path)
    }

    /// As [`load`](Self::load), from the file's bytes; `origin` names it in errors.
    ///
    /// # Errors
    /// As [`load`](Self::load), without the I/O error.
    pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<Self, ProbeError> {
        Self::parse(bytes, origin).map_err(|e| in_file(origin, e))
    }

    fn parse(bytes: &[u8], path: &Path) -> Result<Self, ProbeError> {
        let bad = |reason: String| ProbeError::format(path, reason);
        let header = checked_header(bytes, path)?;
        let (d, k) = (header.feature_dim, header.pca_dim);
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| bad(format!("corrupt safetensors: {e}")))?;
        let tensors: HashMap<String, _> = st.tensors().into_iter().collect();
        let get = |name: &str, dtype: Dtype, shape: &[usize]| -> Result<&[u8], ProbeError> {
            let t = tensors
                .get(name)
                .ok_or_else(|| bad(format!("missing tensor `{name}`")))?;
            if t.dtype() != dtype || t.shape() != shape {
                return Err(ProbeError::shape(
                    name,
                    format!("{dtype:?} {shape:?}"),
                    format!("{:?} {:?}", t.dtype(), t.shape()),
                ));
            }
            Ok(t.data())
        };
        let f32s = |name: &str, shape: &[usize]| -> Result<Vec<f32>, ProbeError> {
            let v: Vec<f32> = get(name, Dtype::F32, shape)?
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            check_finite(name, &v).map(|()| v)
        };
        let f64s = |name: &str, shape: &[usize]| -> Result<Vec<f64>, ProbeError> {
            let v: Vec<f64> = get(name, Dtype::F64, shape)?
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                .collect();
            match v.iter().position(|x| !x.is_finite()) {
                Some(index) => Err(ProbeError::NonFinite {
                    what: name.to_string(),
                    index,
                }),
                None => Ok(v),
            }
        };
        let mean = f32s("pca.mean", &[d])?;
        let components = f32s("pca.components", &[k, d])?;
        f64s("pca.explained_variance", &[k])?;
        let input_scale = f64s("scale.input", &[1])?[0];
        let tm = f64s("scale.target_mean", &[3])?;
        let ts = f64s("scale.target_std", &[3])?;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(input_scale) && ts.iter().all(|s| positive(*s))) {
            return Err(ProbeError::config(
                "scaling",
                "input_scale and target std must be positive and finite",
            ));
        }
        let linear = |name: &str, inputs: usize, outputs: usize| -> Result<Linear, ProbeError> {
            Ok(Linear {
                weight: f32s(&format!("mlp.{name}.weight"), &[outputs, inputs])?,
                bias: f32s(&format!("mlp.{name}.bias"), &[outputs])?,
                inputs,
            })
        };
        let mut layers = Vec::with_capacity(header.config.mlp.hidden.len());
        let mut width = k;
        for (i, &h) in header.config.mlp.hidden.iter().enumerate() {
            let fc = linear(&format!("fc{i}"), width, h)?;
            let ln_w = f32s(&format!("mlp.ln{i}.weight"), &[h])?;
            let ln_b = f32s(&format!("mlp.ln{i}.bias"), &[h])?;
            layers.push((fc, ln_w, ln_b));
            width = h;
        }
        let slots = header.config.mlp.slots;
        let head = linear("head", width, 4 * slots)?;
        let expected = 6 + 4 * layers.len() + 2;
        if tensors.len() != expected {
            return Err(bad(format!(
                "{} tensors, expected {expected} for this architecture",
                tensors.len()
            )));
        }
        let mean_proj = components.chunks_exact(d).map(|c| dot(c, &mean)).collect();
        Ok(Self {
            config: header.config.clone(),
            components,
            mean_proj,
            feature_dim: d,
            input_scale: input_scale as f32,
            target: TargetScaling {
                mean: [tm[0], tm[1], tm[2]],
                std: [ts[0], ts[1], ts[2]],
            },
            layers,
            head,
            header,
        })
    }

    /// The configuration (layer, pooling, widths, K, threshold).
    pub fn config(&self) -> &ProbeConfig {
        &self.config
    }

    /// The file's header (with its provenance `meta`).
    pub fn header(&self) -> &ProbeFileHeader {
        &self.header
    }

    /// Length of the pooled feature vector the probe reads.
    pub fn feature_dim(&self) -> usize {
        self.feature_dim
    }

    /// All `K` slots for one pooled feature vector, unfiltered.
    ///
    /// # Errors
    /// [`ProbeError::Shape`] for a vector of another length, [`ProbeError::NonFinite`] for a NaN in it.
    pub fn predict_slots(&self, features: &[f32]) -> Result<Vec<Detection>, ProbeError> {
        if features.len() != self.feature_dim {
            return Err(ProbeError::shape(
                "probe features",
                self.feature_dim,
                features.len(),
            ));
        }
        check_finite("probe features", features)?;
        let mut x: Vec<f32> = self
            .components
            .chunks_exact(self.feature_dim)
            .zip(&self.mean_proj)
            .map(|(c, m)| (dot(c, features) - m) * self.input_scale)
            .collect();
        let mut h = Vec::new();
        for (fc, ln_w, ln_b) in &self.layers {
            fc.apply(&x, &mut h);
            layer_norm_relu(&mut h, ln_w, ln_b);
            std::mem::swap(&mut x, &mut h);
        }
        self.head.apply(&x, &mut h);
        let k = self.head.outputs() / 4;
        let (std, mean) = (self.target.std, self.target.mean);
        Ok((0..k)
            .map(|s| {
                let p = |a: usize| f64::from(h[3 * s + a] * std[a] as f32 + mean[a] as f32);
                Detection {
                    position: Point3::new(p(0), p(1), p(2)),
                    confidence: f64::from(sigmoid(h[3 * k + s])),
                }
            })
            .collect())
    }

    /// Detections at or above the confidence threshold for one pooled feature vector.
    ///
    /// # Errors
    /// As [`predict_slots`](Self::predict_slots).
    pub fn predict_features(&self, features: &[f32]) -> Result<Vec<Detection>, ProbeError> {
        let t = self.config.confidence_threshold;
        Ok(self
            .predict_slots(features)?
            .into_iter()
            .filter(|d| d.confidence >= t)
            .collect())
    }
}

impl Probe for PortableProbe {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        self.predict_features(&self.config.pooling.pool(h)?)
    }
}

/// `Σ a_i b_i` over eight running sums (the compiler vectorises them; one sum would be a serial chain).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// LayerNorm over the whole vector (biased variance, as PyTorch), then ReLU, in place.
fn layer_norm_relu(h: &mut [f32], weight: &[f32], bias: &[f32]) {
    let n = h.len() as f32;
    let mean = h.iter().sum::<f32>() / n;
    let var = h.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n;
    let inv = 1.0 / (var + LN_EPS).sqrt();
    for ((v, w), b) in h.iter_mut().zip(weight).zip(bias) {
        *v = ((*v - mean) * inv * w + b).max(0.0);
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn shipped() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../eval/weights/probe_spatial.safetensors")
    }

    #[test]
    fn the_shipped_probe_loads_and_predicts_finite_slots() {
        let p = PortableProbe::load(shipped()).unwrap();
        assert_eq!(p.feature_dim(), 192);
        let slots = p.predict_slots(&vec![0.1; 192]).unwrap();
        assert_eq!(slots.len(), 4);
        for s in &slots {
            assert!(s.position.coords.iter().all(|v| v.is_finite()));
            assert!((0.0..=1.0).contains(&s.confidence));
        }
    }

    #[test]
    fn bad_input_and_bad_files_are_errors_naming_what() {
        let p = PortableProbe::load(shipped()).unwrap();
        let e = p.predict_slots(&[0.0; 3]).unwrap_err().to_string();
        assert!(e.contains("expected 192, got 3"), "{e}");
        let mut f = vec![0.0; 192];
        f[7] = f32::NAN;
        let e = p.predict_slots(&f).unwrap_err().to_string();
        assert!(e.contains("index 7"), "{e}");
        let e = PortableProbe::load("/nonexistent/probe.safetensors")
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/probe.safetensors"), "{e}");
        let bytes = std::fs::read(shipped()).unwrap();
        let e = PortableProbe::from_bytes(&bytes[..bytes.len() / 2], Path::new("half.st"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("half.st"), "{e}");
    }

    #[test]
    fn layer_norm_matches_its_definition() {
        let mut h = vec![1.0f32, 2.0, 3.0, 4.0];
        layer_norm_relu(&mut h, &[1.0; 4], &[0.0; 4]);
        // mean 2.5, variance 1.25: (x − 2.5)/√1.25, negatives clipped by the ReLU.
        let want = [0.0, 0.0, 0.5 / 1.25f32.sqrt(), 1.5 / 1.25f32.sqrt()];
        for (a, b) in h.iter().zip(want) {
            assert!((a - b).abs() < 1e-5, "{h:?}");
        }
        assert_eq!(dot(&[1.0; 11], &[2.0; 11]), 22.0);
    }
}
