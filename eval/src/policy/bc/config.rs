//! The policy's architecture ([`BcConfig`], stored with the weights) and its training run ([`BcTrainConfig`]).

use crate::error::EvalError;
use serde::{Deserialize, Serialize};

/// Width of one action: `[dx, dy, dz, dax, day, daz, gripper]`.
pub const ACTION_DIM: usize = 7;
/// Width of the proprio state: grip-site position, hand axis-angle, two finger joints (OpenVLA-OFT's 8-D state).
pub const PROPRIO_DIM: usize = 8;
/// Cameras, in token order: agentview (the front camera the probe pools), then the hand camera.
pub const CAMERAS: usize = 2;

/// The architecture: everything needed to rebuild the network before its weights are loaded.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct BcConfig {
    /// Side of the square camera images the policy reads, pixels (default 128). Must be `grid · 2^k`, `k ≥ 1`:
    /// the stem is `k` stride-2 3×3 convolutions.
    pub image_size: usize,
    /// Patch tokens per image side (default 16: OpenVLA-OFT's 16×16 grid, so the probe's 4×4 pooling applies).
    pub grid: usize,
    /// Token width `d` (default 192).
    pub dim: usize,
    /// Transformer encoder layers (default 6).
    pub layers: usize,
    /// Attention heads (default 6; must divide `dim`).
    pub heads: usize,
    /// Width of each layer's MLP as a multiple of `dim` (default 4).
    pub mlp_ratio: usize,
    /// Instruction words kept (default 24; LIBERO's longest has 17).
    pub max_words: usize,
    /// Hash buckets for words outside the training vocabulary (default 64).
    pub hash_buckets: usize,
    /// Actions per chunk, one learned query token each (default 8, OpenVLA-OFT's LIBERO chunk).
    pub chunk: usize,
}

impl Default for BcConfig {
    fn default() -> Self {
        Self {
            image_size: 128,
            grid: 16,
            dim: 192,
            layers: 6,
            heads: 6,
            mlp_ratio: 4,
            max_words: 24,
            hash_buckets: 64,
            chunk: 8,
        }
    }
}

fn bad(field: &str, reason: impl Into<String>) -> EvalError {
    EvalError::Config {
        field: field.into(),
        reason: reason.into(),
    }
}

impl BcConfig {
    /// Stride-2 convolutions of the stem (`log2(image_size / grid)`), after checking the sizes.
    pub fn stem_stages(&self) -> Result<usize, EvalError> {
        if self.grid == 0
            || self.image_size <= self.grid
            || !self.image_size.is_multiple_of(self.grid)
        {
            return Err(bad(
                "image_size",
                format!(
                    "{} is not a multiple of grid {} larger than it",
                    self.image_size, self.grid
                ),
            ));
        }
        let ratio = self.image_size / self.grid;
        if !ratio.is_power_of_two() {
            return Err(bad(
                "image_size",
                format!("image_size / grid = {ratio} is not a power of two"),
            ));
        }
        Ok(ratio.trailing_zeros() as usize)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), EvalError> {
        let stages = self.stem_stages()?;
        if self.dim == 0 || self.heads == 0 || !self.dim.is_multiple_of(self.heads) {
            return Err(bad(
                "heads",
                format!("{} heads do not divide dim {}", self.heads, self.dim),
            ));
        }
        if !self.dim.is_multiple_of(1 << (stages - 1)) {
            return Err(bad(
                "dim",
                format!(
                    "{} is not divisible by 2^{} (stem widths)",
                    self.dim,
                    stages - 1
                ),
            ));
        }
        for (field, v) in [
            ("layers", self.layers),
            ("mlp_ratio", self.mlp_ratio),
            ("chunk", self.chunk),
        ] {
            if v == 0 {
                return Err(bad(field, "must be at least 1"));
            }
        }
        Ok(())
    }

    /// Patch tokens per image.
    pub fn image_tokens(&self) -> usize {
        self.grid * self.grid
    }

    /// Length of the padded sequence: images, instruction slots, proprio, action queries.
    pub fn seq_len(&self) -> usize {
        CAMERAS * self.image_tokens() + self.max_words + 1 + self.chunk
    }

    /// The FLOPs of one query by part ([`QueryFlops`]); [`QueryFlops::total`] is the floor's numerator.
    pub fn flops_per_query(&self) -> QueryFlops {
        let (t, d) = (self.seq_len() as u64, self.dim as u64);
        let stages = self.stem_stages().unwrap_or(0);
        let (mut side, mut c_in, mut stem) = (self.image_size as u64, 3u64, 0u64);
        for i in 0..stages {
            let c_out = d >> (stages - 1 - i);
            side /= 2;
            stem += 2 * CAMERAS as u64 * side * side * c_out * c_in * 9;
            c_in = c_out;
        }
        let h = self.mlp_ratio as u64 * d;
        QueryFlops {
            stem,
            embed: 2 * PROPRIO_DIM as u64 * d,
            qkv: 2 * t * d * 3 * d,
            proj: 2 * t * d * d,
            scores: 2 * t * t * d,
            weighted_sum: 2 * t * t * d,
            mlp: 2 * 2 * t * d * h,
            layers: self.layers as u64,
            head: 2 * self.chunk as u64 * d * ACTION_DIM as u64,
        }
    }
}

/// Floating-point operations of one query (batch 1) by part: every matrix product and convolution at 2 FLOP
/// per multiply-add, over the padded sequence [`BcConfig::seq_len`]. Element-wise work (norms, GELU, softmax,
/// residual and embedding additions, biases) and lookups are not counted: they are O(T · d), not O(T · d²).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QueryFlops {
    /// The convolutional stem, both cameras.
    pub stem: u64,
    /// Token embedding: the proprio projection (word and position embeddings are lookups and additions).
    pub embed: u64,
    /// One layer's QKV projection, `T × d · d × 3d`.
    pub qkv: u64,
    /// One layer's output projection, `T × d · d × d`.
    pub proj: u64,
    /// One layer's attention scores, `Q · Kᵀ` over all heads: `T × T × d`.
    pub scores: u64,
    /// One layer's weighted sum of values, `softmax · V`: `T × T × d`.
    pub weighted_sum: u64,
    /// One layer's MLP, `T × d · d × 4d` and back.
    pub mlp: u64,
    /// Encoder layers.
    pub layers: u64,
    /// The action head on the `chunk` query tokens.
    pub head: u64,
}

impl QueryFlops {
    /// One encoder layer.
    pub fn per_layer(&self) -> u64 {
        self.qkv + self.proj + self.scores + self.weighted_sum + self.mlp
    }

    /// The whole query.
    pub fn total(&self) -> u64 {
        self.stem + self.embed + self.layers * self.per_layer() + self.head
    }
}

/// Where training runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TrainDevice {
    /// The CPU (default).
    #[default]
    Cpu,
    /// The first CUDA device; an error when libtorch sees none.
    Cuda,
}

impl TrainDevice {
    /// The tch device, checking that CUDA is there when asked for.
    pub fn device(self) -> Result<tch::Device, EvalError> {
        match self {
            TrainDevice::Cpu => Ok(tch::Device::Cpu),
            TrainDevice::Cuda if tch::Cuda::is_available() => Ok(tch::Device::Cuda(0)),
            TrainDevice::Cuda => Err(bad(
                "device",
                "cuda requested but libtorch sees no CUDA device (is libtorch_cuda.so loaded?)",
            )),
        }
    }
}

/// One training run. Defaults suit the GPU run; tests shrink `steps` and `batch_size`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BcTrainConfig {
    /// Seed of the initialisation, the batch order, the augmentation and the validation split (default 0).
    pub seed: u64,
    /// Optimiser steps in total (default 20,000).
    pub steps: usize,
    /// Frames per batch (default 64).
    pub batch_size: usize,
    /// Peak learning rate of AdamW (default 3e-4).
    pub lr: f64,
    /// Linear warm-up steps, then cosine decay to `lr · min_lr_ratio` (default 500).
    pub warmup_steps: usize,
    /// Final learning rate as a fraction of the peak (default 0.05).
    pub min_lr_ratio: f64,
    /// Decoupled weight decay, applied to matrices and convolution kernels only (default 0.01).
    pub weight_decay: f64,
    /// Largest global gradient norm (default 1.0; 0 disables clipping).
    pub grad_clip: f64,
    /// Random image shift augmentation, pixels each way (default 6 at 128²; 0 disables). Both cameras of a
    /// frame shift independently, replicating the border.
    pub shift_pixels: usize,
    /// Fraction of demonstration episodes held out for the validation loss (default 0.05).
    pub val_fraction: f64,
    /// Steps between log lines (default 100).
    pub log_every: usize,
    /// Steps between checkpoints (default 2,000; 0: only at the end).
    pub checkpoint_every: usize,
    /// Training device (default CPU).
    pub device: TrainDevice,
    /// bf16 autocast on CUDA (default true; ignored on the CPU).
    pub mixed_precision: bool,
}

impl Default for BcTrainConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            steps: 20_000,
            batch_size: 64,
            lr: 3e-4,
            warmup_steps: 500,
            min_lr_ratio: 0.05,
            weight_decay: 0.01,
            grad_clip: 1.0,
            shift_pixels: 6,
            val_fraction: 0.05,
            log_every: 100,
            checkpoint_every: 2_000,
            device: TrainDevice::Cpu,
            mixed_precision: true,
        }
    }
}

impl BcTrainConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), EvalError> {
        if self.steps == 0 || self.batch_size == 0 {
            return Err(bad("steps", "steps and batch_size must be at least 1"));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(bad("lr", format!("{} is not a positive number", self.lr)));
        }
        if !(0.0..=1.0).contains(&self.min_lr_ratio) {
            return Err(bad(
                "min_lr_ratio",
                format!("{} is not in [0, 1]", self.min_lr_ratio),
            ));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return Err(bad(
                "weight_decay",
                format!("{} is not a non-negative number", self.weight_decay),
            ));
        }
        if !(self.grad_clip.is_finite() && self.grad_clip >= 0.0) {
            return Err(bad(
                "grad_clip",
                format!("{} is not a non-negative number", self.grad_clip),
            ));
        }
        if !(0.0..1.0).contains(&self.val_fraction) {
            return Err(bad(
                "val_fraction",
                format!("{} is not in [0, 1)", self.val_fraction),
            ));
        }
        Ok(())
    }

    /// Learning rate at 0-based `step`: linear warm-up, then cosine from `lr` to `lr · min_lr_ratio`.
    pub fn lr_at(&self, step: usize) -> f64 {
        if step < self.warmup_steps {
            return self.lr * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let span = self.steps.saturating_sub(self.warmup_steps).max(1) as f64;
        let t = ((step - self.warmup_steps) as f64 / span).min(1.0);
        let floor = self.lr * self.min_lr_ratio;
        floor + (self.lr - floor) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_sizes_follow() {
        let c = BcConfig::default();
        c.validate().expect("default config");
        assert_eq!(c.stem_stages().ok(), Some(3));
        assert_eq!(c.seq_len(), 512 + 24 + 1 + 8);
        BcTrainConfig::default()
            .validate()
            .expect("default train config");
    }

    #[test]
    fn flops_of_the_default_query_by_hand() {
        // T = 2 · 256 + 24 + 1 + 8 = 545 tokens, d = 192, 6 layers, MLP 768.
        let f = BcConfig::default().flops_per_query();
        // Stem, two cameras: 3→48 at 64², 48→96 at 32², 96→192 at 16², 2 FLOP · c_in · 9 · c_out per pixel.
        let stem = 2 * (2 * 3 * 9 * 48 * 4096 + 2 * 48 * 9 * 96 * 1024 + 2 * 96 * 9 * 192 * 256);
        assert_eq!(stem, 360_972_288);
        assert_eq!(f.stem, stem);
        assert_eq!(f.embed, 2 * 8 * 192);
        assert_eq!(f.qkv, 120_545_280); // 2 · 545 · 192 · 576
        assert_eq!(f.proj, 40_181_760); // 2 · 545 · 192 · 192
        assert_eq!(f.scores, 114_057_600); // 2 · 545 · 545 · 192
        assert_eq!(f.weighted_sum, 114_057_600);
        assert_eq!(f.mlp, 321_454_080); // 2 · 2 · 545 · 192 · 768
        assert_eq!(f.per_layer(), 710_296_320);
        assert_eq!(f.head, 2 * 8 * 192 * 7);
        assert_eq!(f.total(), 360_972_288 + 3_072 + 6 * 710_296_320 + 21_504);
        assert_eq!(f.total(), 4_622_774_784);
    }

    #[test]
    fn bad_sizes_are_config_errors() {
        let bad = |c: BcConfig| matches!(c.validate(), Err(EvalError::Config { .. }));
        assert!(bad(BcConfig {
            image_size: 100,
            ..Default::default()
        }));
        assert!(bad(BcConfig {
            image_size: 16,
            ..Default::default()
        }));
        assert!(bad(BcConfig {
            image_size: 48,
            ..Default::default()
        }));
        assert!(bad(BcConfig {
            heads: 5,
            ..Default::default()
        }));
        assert!(bad(BcConfig {
            layers: 0,
            ..Default::default()
        }));
        assert!(BcConfig {
            image_size: 64,
            dim: 64,
            heads: 4,
            ..Default::default()
        }
        .validate()
        .is_ok());
    }

    #[test]
    fn schedule_warms_up_then_decays_to_the_floor() {
        let t = BcTrainConfig {
            steps: 1000,
            warmup_steps: 100,
            lr: 1.0,
            min_lr_ratio: 0.1,
            ..Default::default()
        };
        assert!((t.lr_at(0) - 0.01).abs() < 1e-12);
        assert!((t.lr_at(99) - 1.0).abs() < 1e-12);
        assert!((t.lr_at(100) - 1.0).abs() < 1e-12);
        assert!((t.lr_at(999) - 0.1).abs() < 1e-4);
        assert!((0..1000).all(|s| t.lr_at(s) > 0.0));
    }
}
