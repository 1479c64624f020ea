//! The trained probe: pooling → PCA → scale → MLP → K slots (§3.2), and the [`Probe`] trait.
//!
//! Two fixed affine maps wrap the MLP, both fitted on the training split and stored in the probe file:
//! the PCA output is multiplied by one scalar `input_scale` (so features have unit mean variance), and
//! positions are predicted in per-axis standardised coordinates `(p − mean) / std`, mapped back to metres
//! on output. Eq. 1 is therefore evaluated in standardised coordinates: the same loss as the paper's with
//! the axes rescaled, which keeps the position and confidence terms comparable for any workspace size.
//!
//! [`Probe`], [`Detection`], [`FixedProbe`], [`TargetScaling`] and [`SlotPredictions`] need no libtorch;
//! [`TrainedProbe`] needs the `torch` feature.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};
#[cfg(feature = "torch")]
use tch::{Device, Kind, Tensor};

#[cfg(feature = "torch")]
use crate::config::ProbeConfig;
use crate::error::ProbeError;
#[cfg(feature = "torch")]
use crate::error::{check_finite, TorchContext};
use crate::hidden::HiddenState;
#[cfg(feature = "torch")]
use crate::mlp::{confidences, ProbeMlp};
#[cfg(feature = "torch")]
use crate::pca::Pca;

/// One detected object: where, and how sure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Position in the world frame, metres.
    pub position: Point3<f64>,
    /// Confidence `c_k ∈ [0, 1]`.
    pub confidence: f64,
}

/// Something that turns a hidden state into object detections (slot order carries no identity; the
/// tracker assigns identities).
pub trait Probe {
    /// Detections with confidence at or above the probe's threshold.
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError>;
}

impl<P: Probe + ?Sized> Probe for &P {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        (**self).predict(h)
    }
}

impl<P: Probe + ?Sized> Probe for Box<P> {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        (**self).predict(h)
    }
}

impl<P: Probe + ?Sized> Probe for std::sync::Arc<P> {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        (**self).predict(h)
    }
}

/// A probe that always reports the same detections: for tests and examples of downstream crates.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FixedProbe {
    /// What every call returns.
    pub detections: Vec<Detection>,
}

impl Probe for FixedProbe {
    fn predict(&self, _h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        Ok(self.detections.clone())
    }
}

/// Per-axis standardisation of target positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetScaling {
    /// Per-axis mean of training positions, metres.
    pub mean: [f64; 3],
    /// Per-axis standard deviation of training positions, metres (floored at 1 µm).
    pub std: [f64; 3],
}

/// All `K` slots of a batch, unfiltered.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotPredictions {
    /// `B·K·3` positions in metres.
    pub positions: Vec<f32>,
    /// `B·K` confidences.
    pub confidences: Vec<f32>,
    /// `K`.
    pub slots: usize,
}

/// A trained probe, ready for inference on its device. `Send` but not `Sync` (libtorch tensors): give
/// each worker thread its own, or share one behind a `Mutex`. Needs the `torch` feature.
#[cfg(feature = "torch")]
#[derive(Debug)]
pub struct TrainedProbe {
    pub(crate) config: ProbeConfig,
    pub(crate) pca: Pca,
    pub(crate) input_scale: f64,
    pub(crate) target: TargetScaling,
    pub(crate) mlp: ProbeMlp,
    /// `target.std` and `target.mean` as f32 tensors on the probe's device, made once: uploading them on
    /// every call cost two synchronous host-to-device copies per prediction on a GPU.
    unscale: (Tensor, Tensor),
}

#[cfg(feature = "torch")]
impl TrainedProbe {
    /// Assembles a probe from trained parts, checking that their widths agree.
    pub fn from_parts(
        config: ProbeConfig,
        pca: Pca,
        input_scale: f64,
        target: TargetScaling,
        mlp: ProbeMlp,
    ) -> Result<Self, ProbeError> {
        config.validate()?;
        if pca.n_components() != mlp.input_dim() || mlp.config() != &config.mlp {
            return Err(ProbeError::shape(
                "probe parts",
                format!("PCA {} → MLP {:?}", mlp.input_dim(), config.mlp),
                format!("PCA {} → MLP {:?}", pca.n_components(), mlp.config()),
            ));
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(input_scale)
            && target.std.iter().all(|s| positive(*s))
            && target.mean.iter().all(|m| m.is_finite()))
        {
            return Err(ProbeError::config(
                "scaling",
                "input_scale and target std must be positive and finite, target mean finite",
            ));
        }
        let dev = mlp.device();
        let std = Tensor::from_slice(&target.std.map(|v| v as f32))
            .f_to_device(dev)
            .ctx("unscale")?;
        let mean = Tensor::from_slice(&target.mean.map(|v| v as f32))
            .f_to_device(dev)
            .ctx("unscale")?;
        Ok(Self {
            config,
            pca,
            input_scale,
            target,
            mlp,
            unscale: (std, mean),
        })
    }

    /// The configuration (pooling, widths, K, threshold).
    pub fn config(&self) -> &ProbeConfig {
        &self.config
    }

    /// The PCA stage.
    pub fn pca(&self) -> &Pca {
        &self.pca
    }

    /// The MLP stage.
    pub fn mlp(&self) -> &ProbeMlp {
        &self.mlp
    }

    /// The scalar applied to PCA outputs.
    pub fn input_scale(&self) -> f64 {
        self.input_scale
    }

    /// The position standardisation.
    pub fn target_scaling(&self) -> TargetScaling {
        self.target
    }

    /// Length of the pooled feature vector the probe reads.
    pub fn feature_dim(&self) -> usize {
        self.pca.input_dim()
    }

    /// The device holding the weights.
    pub fn device(&self) -> Device {
        self.mlp.device()
    }

    /// A copy of the probe on `device`.
    pub fn to_device(&self, device: Device) -> Result<Self, ProbeError> {
        let mut mlp = ProbeMlp::new(self.mlp.input_dim(), self.mlp.config(), device)?;
        mlp.restore(&self.mlp.snapshot()?)?;
        Self::from_parts(
            self.config.clone(),
            self.pca.to_device(device)?,
            self.input_scale,
            self.target,
            mlp,
        )
    }

    /// Pooled features `[B, d]` → scaled PCA features `[B, d_pca]`, the MLP's input.
    pub fn reduce(&self, features: &Tensor) -> Result<Tensor, ProbeError> {
        self.pca
            .transform(features)?
            .f_mul_scalar(self.input_scale)
            .ctx("input scale")
    }

    /// Positions (standardised → metres) and confidences of MLP outputs for reduced inputs `[B, d_pca]`.
    pub fn forward_reduced(&self, reduced: &Tensor) -> Result<(Tensor, Tensor), ProbeError> {
        let out = self.mlp.forward(reduced, false)?;
        let (std, mean) = &self.unscale;
        let pos = out
            .positions
            .f_mul(std)
            .and_then(|p| p.f_add(mean))
            .ctx("unscale")?;
        Ok((pos, confidences(&out.logits)?))
    }

    /// All slots for a batch of pooled features `[B, d]` (any device; computed on the probe's).
    pub fn predict_slots_batch(&self, features: &Tensor) -> Result<SlotPredictions, ProbeError> {
        let _guard = tch::no_grad_guard();
        let x = features
            .f_to_device(self.device())
            .and_then(|x| x.f_to_kind(Kind::Float))
            .ctx("probe input")?;
        let (pos, conf) = self.forward_reduced(&self.reduce(&x)?)?;
        let b = pos.size()[0];
        let k = self.config.mlp.slots;
        // One device-to-host copy for both outputs: each copy is a synchronisation on a GPU.
        let both = Tensor::f_cat(&[pos.f_reshape([b, 3 * k as i64])?, conf], 1)
            .and_then(|t| t.f_to_device(Device::Cpu)?.f_flatten(0, -1))
            .ctx("probe output")?;
        let both = Vec::<f32>::try_from(both).ctx("probe output")?;
        let (mut positions, mut confidences) = (Vec::with_capacity(both.len()), Vec::new());
        for row in both.chunks(4 * k) {
            positions.extend_from_slice(&row[..3 * k]);
            confidences.extend_from_slice(&row[3 * k..]);
        }
        Ok(SlotPredictions {
            positions,
            confidences,
            slots: k,
        })
    }

    /// All `K` slots for one pooled feature vector, unfiltered.
    pub fn predict_slots(&self, features: &[f32]) -> Result<Vec<Detection>, ProbeError> {
        if features.len() != self.feature_dim() {
            return Err(ProbeError::shape(
                "probe features",
                self.feature_dim(),
                features.len(),
            ));
        }
        check_finite("probe features", features)?;
        let x = Tensor::from_slice(features)
            .f_view([1, features.len() as i64])
            .ctx("probe input")?;
        let s = self.predict_slots_batch(&x)?;
        Ok((0..s.slots)
            .map(|k| Detection {
                position: Point3::from(std::array::from_fn::<f64, 3, _>(|a| {
                    f64::from(s.positions[k * 3 + a])
                })),
                confidence: f64::from(s.confidences[k]),
            })
            .collect())
    }

    /// Detections at or above the confidence threshold for one pooled feature vector.
    pub fn predict_features(&self, features: &[f32]) -> Result<Vec<Detection>, ProbeError> {
        let t = self.config.confidence_threshold;
        Ok(self
            .predict_slots(features)?
            .into_iter()
            .filter(|d| d.confidence >= t)
            .collect())
    }
}

#[cfg(feature = "torch")]
impl Probe for TrainedProbe {
    fn predict(&self, h: &HiddenState) -> Result<Vec<Detection>, ProbeError> {
        self.predict_features(&self.config.pooling.pool(h)?)
    }
}
