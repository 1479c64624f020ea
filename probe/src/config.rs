//! Configuration: the probe's architecture ([`ProbeConfig`]) and its training ([`TrainConfig`]).

use serde::{Deserialize, Serialize};

use crate::error::ProbeError;
use crate::hidden::Pooling;
use crate::pca::PcaConfig;

/// The multi-head MLP of §3.2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MlpConfig {
    /// Hidden widths, each followed by LayerNorm → ReLU → Dropout. Default `[2048, 1024, 512, 256]`.
    pub hidden: Vec<usize>,
    /// Number of output slots `K` (positions and confidences). Default 4.
    pub slots: usize,
    /// Dropout probability after each hidden layer during training. Default 0.1.
    pub dropout: f64,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self {
            hidden: vec![2048, 1024, 512, 256],
            slots: 4,
            dropout: 0.1,
        }
    }
}

/// Everything that defines a probe at inference time; stored in the probe file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProbeConfig {
    /// Which policy layer the probe reads (metadata, checked by callers). Default `Some(8)` (the paper).
    pub layer: Option<u32>,
    /// How the layer's token grid is pooled. Default `ImgSpatial { grid: 4 }`.
    pub pooling: Pooling,
    /// The PCA stage. Default 1024 components.
    pub pca: PcaConfig,
    /// The MLP stage.
    pub mlp: MlpConfig,
    /// Predictions with confidence below this are discarded, in `[0, 1]`. Default 0.5 (the paper).
    pub confidence_threshold: f64,
}

impl Default for ProbeConfig {
    fn default() -> Self {
        Self {
            layer: Some(8),
            pooling: Pooling::default(),
            pca: PcaConfig::default(),
            mlp: MlpConfig::default(),
            confidence_threshold: 0.5,
        }
    }
}

impl ProbeConfig {
    /// Checks ranges: at least one slot, dropout in `[0, 1)`, threshold in `[0, 1]`, no zero width, no
    /// zero pooling grid.
    pub fn validate(&self) -> Result<(), ProbeError> {
        if self.mlp.slots == 0 {
            return Err(ProbeError::config("mlp.slots", "must be at least 1"));
        }
        if !(0.0..1.0).contains(&self.mlp.dropout) {
            return Err(ProbeError::config(
                "mlp.dropout",
                format!("{} is not in [0, 1)", self.mlp.dropout),
            ));
        }
        if self.mlp.hidden.contains(&0) {
            return Err(ProbeError::config("mlp.hidden", "widths must be positive"));
        }
        if !(0.0..=1.0).contains(&self.confidence_threshold) {
            return Err(ProbeError::config(
                "confidence_threshold",
                format!("{} is not in [0, 1]", self.confidence_threshold),
            ));
        }
        if self.pca.n_components == 0 {
            return Err(ProbeError::config("pca.n_components", "must be at least 1"));
        }
        if let crate::hidden::Pooling::ImgSpatial { grid: 0 } = self.pooling {
            return Err(ProbeError::config("pooling.grid", "must be at least 1"));
        }
        Ok(())
    }
}

/// Where tensors live and compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DeviceChoice {
    /// The CPU.
    #[default]
    Cpu,
    /// CUDA device by index.
    Cuda(usize),
    /// CUDA device 0 when libtorch sees one, else the CPU.
    Auto,
}

#[cfg(feature = "torch")]
impl DeviceChoice {
    /// The `tch` device; `Cuda(i)` without CUDA is an error rather than a silent CPU run. Needs the
    /// `torch` feature.
    pub fn device(self) -> Result<tch::Device, ProbeError> {
        match self {
            DeviceChoice::Cpu => Ok(tch::Device::Cpu),
            DeviceChoice::Auto => Ok(tch::Device::cuda_if_available()),
            DeviceChoice::Cuda(i) => {
                if tch::Cuda::is_available() && i < tch::Cuda::device_count() as usize {
                    Ok(tch::Device::Cuda(i))
                } else {
                    Err(ProbeError::config(
                        "device",
                        format!(
                            "cuda:{i} requested but libtorch sees {} CUDA devices",
                            tch::Cuda::device_count()
                        ),
                    ))
                }
            }
        }
    }
}

impl std::str::FromStr for DeviceChoice {
    type Err = ProbeError;

    /// Parses `cpu`, `auto`, `cuda` (device 0) or `cuda:N`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "cpu" => Ok(Self::Cpu),
            "auto" => Ok(Self::Auto),
            "cuda" => Ok(Self::Cuda(0)),
            _ => s
                .strip_prefix("cuda:")
                .and_then(|n| n.parse().ok())
                .map(Self::Cuda)
                .ok_or_else(|| {
                    ProbeError::config("device", format!("`{s}` is not cpu, auto, cuda or cuda:N"))
                }),
        }
    }
}

/// Training settings (§4: 200 epochs, AdamW, batch 512, cosine schedule). Values the paper does not give
/// are marked as ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// Passes over the training split. Default 200 (the paper).
    pub epochs: usize,
    /// Frames per optimiser step. Default 512 (the paper).
    pub batch_size: usize,
    /// Peak AdamW learning rate. Default 1e-3 (ours: AdamW's customary rate for MLPs of this size).
    pub lr: f64,
    /// Final learning rate of the cosine schedule. Default 1e-5 (ours).
    pub lr_min: f64,
    /// AdamW decoupled weight decay. Default 1e-2 (PyTorch's AdamW default).
    pub weight_decay: f64,
    /// Weight `β` of the confidence BCE in Eq. 1. Default 1.0 (ours; positions are standardised, see
    /// [`crate::model`], so both terms are O(1)).
    pub beta: f64,
    /// Seed of the split, batch order, initial weights and dropout (the PCA has `PcaConfig::seed`).
    /// Default 0.
    pub seed: u64,
    /// Where training runs. Default CPU.
    pub device: DeviceChoice,
    /// Share of *episodes* held out for validation (frames of one episode never straddle the split).
    /// Default 0.1 (ours).
    pub val_fraction: f64,
    /// Share of the episodes left after validation's that is held out as a *test* split: never trained on,
    /// never used to choose an epoch or a channel, scored once with the weights kept (the report's `test`).
    /// Default 0 (no test split: the runs before it had none, and 0 reproduces their splits exactly).
    pub test_fraction: f64,
    /// Stop when validation R² has not improved for this many epochs, keeping the best weights.
    /// Default `None` (train all epochs, keep the last weights).
    pub early_stopping_patience: Option<usize>,
    /// Show an indicatif progress bar (else one log line per `log_every` epochs on stderr). Default false.
    pub progress_bar: bool,
    /// Epochs between log lines when there is no progress bar; 0 disables logging. Default 10.
    pub log_every: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 200,
            batch_size: 512,
            lr: 1e-3,
            lr_min: 1e-5,
            weight_decay: 1e-2,
            beta: 1.0,
            seed: 0,
            device: DeviceChoice::Cpu,
            val_fraction: 0.1,
            test_fraction: 0.0,
            early_stopping_patience: None,
            progress_bar: false,
            log_every: 10,
        }
    }
}

impl TrainConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), ProbeError> {
        if self.epochs == 0 || self.batch_size == 0 {
            return Err(ProbeError::config(
                "epochs/batch_size",
                "must be at least 1",
            ));
        }
        if !(self.lr > 0.0 && self.lr.is_finite() && (0.0..=self.lr).contains(&self.lr_min)) {
            return Err(ProbeError::config(
                "lr",
                format!(
                    "need 0 ≤ lr_min ≤ lr, lr > 0 (lr {}, lr_min {})",
                    self.lr, self.lr_min
                ),
            ));
        }
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !(finite_nonneg(self.beta) && finite_nonneg(self.weight_decay)) {
            return Err(ProbeError::config(
                "beta/weight_decay",
                "must be finite and ≥ 0",
            ));
        }
        if !(0.0..1.0).contains(&self.val_fraction) {
            return Err(ProbeError::config(
                "val_fraction",
                format!("{} is not in [0, 1)", self.val_fraction),
            ));
        }
        if !(0.0..1.0).contains(&self.test_fraction) {
            return Err(ProbeError::config(
                "test_fraction",
                format!("{} is not in [0, 1)", self.test_fraction),
            ));
        }
        Ok(())
    }

    /// Learning rate at optimiser step `step` of `total`: cosine from `lr` down to `lr_min`.
    pub fn lr_at(&self, step: usize, total: usize) -> f64 {
        let t = step as f64 / total.max(1) as f64;
        self.lr_min
            + 0.5 * (self.lr - self.lr_min) * (1.0 + (std::f64::consts::PI * t.min(1.0)).cos())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn configs_round_trip_through_json() {
        let c = ProbeConfig::default();
        let back: ProbeConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(c, back);
        let t = TrainConfig {
            device: DeviceChoice::Cuda(1),
            ..TrainConfig::default()
        };
        let back: TrainConfig = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(t, back);
    }

    #[test]
    fn cosine_schedule_runs_from_lr_to_lr_min() {
        let t = TrainConfig::default();
        assert!((t.lr_at(0, 100) - t.lr).abs() < 1e-15);
        assert!((t.lr_at(100, 100) - t.lr_min).abs() < 1e-15);
        assert!((t.lr_at(50, 100) - 0.5 * (t.lr + t.lr_min)).abs() < 1e-12);
    }

    #[test]
    fn bad_values_are_rejected() {
        let mut c = ProbeConfig::default();
        c.mlp.dropout = 1.0;
        assert!(c.validate().is_err());
        assert!(TrainConfig {
            val_fraction: 1.0,
            ..TrainConfig::default()
        }
        .validate()
        .is_err());
        assert!(TrainConfig {
            test_fraction: -0.1,
            ..TrainConfig::default()
        }
        .validate()
        .is_err());
        assert!("cuda:x".parse::<DeviceChoice>().is_err());
        assert_eq!(
            "cuda:2".parse::<DeviceChoice>().unwrap(),
            DeviceChoice::Cuda(2)
        );
    }
}
