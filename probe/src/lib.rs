//! # probeact-probe: the multi-target hidden-state probe (ProbeAct §3.2, §4.4)
//!
//! A policy's layer-ℓ token grid ([`HiddenState`]) is pooled ([`Pooling`], default 4×4 image-spatial),
//! reduced by PCA ([`Pca`], seeded randomized SVD over streamed data, default 1024 components), and read
//! by a multi-head MLP ([`ProbeMlp`], hidden `[2048, 1024, 512, 256]`, LayerNorm → ReLU → Dropout 0.1)
//! into `K` positions with confidences. Training minimises the Hungarian matching loss
//! ([`hungarian_loss`], Eq. 1) with AdamW and a cosine schedule ([`train_probe`]); validation reports
//! [`r_squared`] (Eq. 3), errors in cm and confidence precision/recall ([`ProbeMetrics`]). A trained
//! probe ([`TrainedProbe`]) implements [`Probe`], saves to and loads from one safetensors file
//! ([`file`](mod@file)), and reads training frames from the streamable dataset format of [`dataset`].
//!
//! | module | what | `torch` feature |
//! |---|---|---|
//! | [`hidden`] | `HiddenState`, `TokenLayout`, `ImageTokens`, the four poolings | not needed |
//! | [`pca`] | `PcaConfig`, [`RowSource`], `SliceRows`; `Pca` (randomized-SVD PCA) | `Pca` only |
//! | [`mlp`] | `ProbeMlp`, the MLP | needed |
//! | [`loss`] | `optimal_assignment` (exact per-frame assignment); `hungarian_loss` | `hungarian_loss` only |
//! | [`metrics`] | `r_squared`, `evaluate`, `ProbeMetrics` | not needed |
//! | [`train`] | `train_probe`, reports | needed |
//! | [`validate`] | `evaluate_probe` on held-out frames | needed |
//! | [`model`] | the `Probe` trait, `Detection`, `FixedProbe`, `SlotPredictions`, `TargetScaling`; `TrainedProbe` | `TrainedProbe` only |
//! | [`file`](mod@file) | the probe file: `ProbeFileHeader`, `read_probe_header`; `TrainedProbe::{save, load}` | `save`/`load` only |
//! | [`portable`] | `PortableProbe`: a probe file read and run in plain Rust (f32, CPU), no libtorch | not needed |
//! | [`dataset`] | the frame dataset: writer, reader, [`FrameSource`], `MemoryFrames` | not needed |
//! | [`config`] | `ProbeConfig`, `MlpConfig`, `TrainConfig`, `DeviceChoice`; `DeviceChoice::device` | `device()` only |
//! | [`synthetic`] | synthetic frames with a known answer; `random_probe` | `random_probe` only |
//! | — | [`ProbeError`] (its `Torch` variant always exists; only torch code raises it) | not needed |
//!
//! ## The `torch` feature
//!
//! On by default. Without it (`default-features = false`; the workspace dependency is declared that way and
//! members that train or load the MLP add `features = ["torch"]`) the crate links no native library and
//! pulls in neither `tch` nor `safetensors`: a robot-side loop can take `HiddenState`, the `Probe` trait and
//! a `FixedProbe`, read and write frame datasets, and score predictions, without libtorch.
//!
//! ## Linking libtorch
//!
//! With `torch`, `build.rs` embeds an rpath to `$LIBTORCH/lib` (from `.cargo/config.toml`), so this crate's
//! tests, examples and benches run without `LD_LIBRARY_PATH`. Crates depending on this one need the same line
//! in their own `build.rs` for their binaries (cargo applies `rustc-link-arg` only to the package that
//! prints it). Tests set `tch::set_num_threads(1)`.
//!
//! Measured figures: BENCHMARKS.md

// Without `torch`, the docs above still name (and link) the torch-only items.
#![cfg_attr(not(feature = "torch"), allow(rustdoc::broken_intra_doc_links))]

pub mod config;
pub mod dataset;
mod error;
pub mod file;
pub mod hidden;
pub mod loss;
pub mod metrics;
#[cfg(feature = "torch")]
pub mod mlp;
pub mod model;
pub mod pca;
pub mod portable;
pub mod synthetic;
#[cfg(feature = "torch")]
pub mod train;
#[cfg(feature = "torch")]
pub mod validate;

pub use config::{DeviceChoice, MlpConfig, ProbeConfig, TrainConfig};
pub use dataset::{
    Channel, Dataset, DatasetHeader, DatasetWriter, FeatureDtype, FrameRef, FrameSource,
    MemoryFrame, MemoryFrames,
};
pub use error::ProbeError;
pub use hidden::{HiddenState, ImageTokens, Pooling, TokenLayout};
pub use loss::optimal_assignment;
#[cfg(feature = "torch")]
pub use loss::{hungarian_loss, HungarianLoss};
pub use metrics::{evaluate, r_squared, ProbeMetrics};
#[cfg(feature = "torch")]
pub use mlp::ProbeMlp;
#[cfg(feature = "torch")]
pub use model::TrainedProbe;
pub use model::{Detection, FixedProbe, Probe, SlotPredictions, TargetScaling};
#[cfg(feature = "torch")]
pub use pca::Pca;
pub use pca::{PcaConfig, RowSource, SliceRows};
pub use portable::PortableProbe;
#[cfg(feature = "torch")]
pub use train::{train_probe, EpochLog, TrainReport};
#[cfg(feature = "torch")]
pub use validate::evaluate_probe;

/// The README's example, compiled and run as a doctest (`cargo test --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
