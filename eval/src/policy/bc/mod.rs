//! [`BcPolicy`]: the built-in behaviour-cloned VLA stand-in (issue 7), with real hidden states.
//!
//! A small VLA in the image of OpenVLA-OFT ([`net`]): 16×16 patch tokens from each of the two 128² camera
//! images, instruction word tokens ([`tokenizer`]), a proprio token and 8 learned action queries go through a
//! stack of pre-LN transformer encoder layers; an L1-regression head reads the queries as a chunk of 8 actions
//! (parallel decoding). [`Policy::act`] returns the chunk and, from the same forward pass, one
//! [`HiddenState`] per layer whose [`TokenLayout`] names the two image grids (agentview first, the camera the
//! probe pools), the instruction span and the last token (the last action query), so the probe's four
//! poolings apply unchanged.
//!
//! Actions are in LIBERO's convention (delta position and axis-angle in [-1, 1], gripper −1 open / +1 close);
//! the network regresses them standardised with statistics fitted on the demonstrations ([`norm`]), which
//! travel in the weight file ([`file`]) with the architecture and the vocabulary.
//!
//! | module | what |
//! |---|---|
//! | [`config`] | [`BcConfig`] (architecture), [`BcTrainConfig`] (training run) |
//! | [`tokenizer`] | words → ids, vocabulary + hash buckets |
//! | [`net`] | the network ([`BcNet`]); its batched `forward` trains |
//! | [`query`] | the one-frame query [`Policy::act`] runs, f32 or bf16 ([`Precision`]) |
//! | [`norm`] | action / proprio standardisation |
//! | [`file`] | the weight file (safetensors + JSON header), f32 or f16 |
//! | [`dataset`] | the demonstration dataset: streaming writer, reader |
//! | [`demo_init`] | the demonstration split's init states |
//! | [`adamw`] | AdamW with saveable state |
//! | [`train`] | behaviour cloning: [`train_bc`], checkpoints |
//!
//! ## Pipeline
//!
//! ```text
//! probeact collect-demos --suite libero_spatial --demos 50 --jobs 15 --out demos/     # scripted expert
//! probeact train-policy --data demos/ --out bc_spatial.safetensors --device cuda --f16  # + .manifest.json
//! probeact bc-eval --weights bc_spatial.safetensors --suite libero_spatial             # init states 0..25
//! ```
//!
//! Choices, and why:
//! - **Inputs at 128²**, rendered by the simulator at that size (`CameraConfig::size`, no resizing), so the
//!   stem is three stride-2 convolutions to the 16×16 grid; 256² would quadruple rendering and stem cost on
//!   software GL for the same token grid.
//! - **Vocabulary**: every word of the training instructions, plus 64 hashed buckets (FNV-1a) for words never
//!   seen (paraphrases); see [`tokenizer`].
//! - **Split** ([`demo_init`]): demonstrations start from layouts drawn around init states 25..50; init states
//!   0..25 are never a demonstration's template and are what [`crate::cli::bc_eval`] evaluates by default.
//!   Probe data and the benchmark must use other seeds/inits than the demonstrations (`shared/EXPERIMENT.md`).
//! - **Bidirectional attention** over the whole sequence (padded instruction slots masked as keys): OFT's
//!   action tokens attend to each other and to the prompt in one pass; a causal mask buys nothing here.
//! - **Seeded** from the Rust side ([`BcNet::new`]): no dependence on libtorch's global generator.
//!
//! ## Measured figures (Intel Xeon, 2 shared cores, heavily loaded by other jobs; 2026-12-13)
//!
//! - `act` at the default architecture (2.95 M parameters), one libtorch thread: its FLOP count
//!   ([`BcConfig::flops_per_query`]), this CPU's floor and the times before and after [`query`] are in
//!   BENCHMARKS.md, "BcPolicy query cost (issue 17)" (`benches/bc_act.rs`, `benches/bc_floor.rs`).
//! - Collecting a demonstration here (Mesa llvmpipe EGL, two 128² cameras): 0.42 s per expert step wall
//!   (0.26 s CPU) with robosuite's 4× MSAA, 0.29 s (0.17 s CPU) with `--fast-render`; an episode is ~110
//!   steps, so ~45 s per demonstration: 500 demonstrations take ~6 h of one core. Rendering dominates.
//!   One demonstration per libero_spatial task (`--demos 1`, robosuite render, 1 worker): 10 of 10 succeeded
//!   at the first attempt from jittered layouts, 1,263 frames (95–162 per task) in 9.5 min.
//! - Training on this CPU, one thread, batch 8: 6 frames/s at the default architecture, 23–47 frames/s at
//!   `dim 64, layers 2` (load-dependent); so the shipped weights need the GPU machine. On those 10
//!   demonstrations, `dim 64, layers 2`, 600 steps, lr 1e-3: training L1 0.61 → 0.51, held-out-episode L1
//!   0.67 → 0.44 (standardised units).
//! - Weight file: 11.8 MB in f32, 5.9 MB in f16.
//!
//! ## Status of the shipped weights
//!
//! `eval/weights/bc_spatial.safetensors` (f16, sha256 `d6576f91…a3ee`; manifest beside it), trained on an
//! NVIDIA H100 on 2026-12-14 by `tools/bc_gpu/run.sh STAGE=train`: 442 scripted-expert demonstrations in
//! nominal libero_spatial scenes around init states 25–49 (collection cut at 190 s, so tasks 4, 6, 8 and 9 got
//! 21, 41, 48 and 32 of their 50), 4,906 steps of batch 256 in 341 s at ~3,600 frames/s, final L1 0.073 train,
//! 0.072 validation. `bc-eval` on the held-out init states 0–5 of every task: **41/60 (68 %)**, per task
//! 5, 6, 6, 6, 0, 6, 4, 5, 2, 1 of 6; the weakest tasks are the ones with the fewest demonstrations. The first
//! shipped weights (39 demonstrations, 2026-12-13) reached 10/20. The same data trained for 250 s (2,236 steps)
//! gave 32/60.

pub mod adamw;
pub mod config;
pub mod dataset;
pub mod demo_init;
pub mod file;
mod layers;
pub mod net;
pub mod norm;
pub mod query;
pub mod tokenizer;
pub mod train;

#[cfg(test)]
mod parity;
#[cfg(test)]
mod tests;

pub use config::{BcConfig, BcTrainConfig, QueryFlops, TrainDevice};
pub use net::BcNet;
pub use norm::Normalizer;
pub use query::Precision;
pub use tokenizer::Tokenizer;
pub use train::train_bc;

use crate::error::{check_finite, EvalError, Found};
use crate::policy::PolicyError;
use crate::policy::{cameras, Action, Observation, Policy, PolicyOutput};
use config::{CAMERAS, PROPRIO_DIM};
use net::NetInput;
use probeact_probe::{HiddenState, ImageTokens, TokenLayout};
use query::{QueryInput, QueryWeights};
use tch::{Device, Tensor};

/// `tch` results into [`EvalError::Torch`] with what was being done.
pub(crate) trait TorchContext<T> {
    /// Wraps the error with `context`.
    fn ctx(self, context: &str) -> Result<T, EvalError>;
}

impl<T> TorchContext<T> for Result<T, tch::TchError> {
    fn ctx(self, context: &str) -> Result<T, EvalError> {
        self.map_err(|source| EvalError::Torch {
            context: context.to_string(),
            source,
        })
    }
}

/// The behaviour-cloned policy: network, vocabulary and normalisation.
#[derive(Debug)]
pub struct BcPolicy {
    net: BcNet,
    tokenizer: Tokenizer,
    norm: Normalizer,
    hidden_layers: Vec<u32>,
    precision: Precision,
    /// The weights [`Policy::act`] computes with, in `precision`; remade after a move between devices.
    weights: Option<QueryWeights>,
}

impl BcPolicy {
    /// Wraps a network with its tokenizer and normaliser (the tokenizer's table must match the network's).
    pub fn new(net: BcNet, tokenizer: Tokenizer, norm: Normalizer) -> Result<Self, EvalError> {
        if tokenizer.table_size() != net.table_size()
            || tokenizer.max_words() != net.config().max_words
        {
            return Err(EvalError::Shape {
                what: "BcPolicy tokenizer".into(),
                expected: format!(
                    "{} embedding rows and {} words",
                    net.table_size(),
                    net.config().max_words
                ),
                got: Found::Tokenizer {
                    rows: tokenizer.table_size(),
                    words: tokenizer.max_words(),
                },
            });
        }
        if !norm.is_valid() {
            return Err(EvalError::Config {
                field: "normalisation".into(),
                reason: "non-finite statistics or a standard deviation below the floor".into(),
            });
        }
        let hidden_layers = (0..=net.config().layers as u32).collect();
        let weights = Some(QueryWeights::new(&net, Precision::F32)?);
        Ok(Self {
            net,
            tokenizer,
            norm,
            hidden_layers,
            precision: Precision::F32,
            weights,
        })
    }

    /// The network.
    pub fn net(&self) -> &BcNet {
        &self.net
    }

    /// The tokenizer.
    pub fn tokenizer(&self) -> &Tokenizer {
        &self.tokenizer
    }

    /// The normalisation statistics.
    pub fn normalizer(&self) -> &Normalizer {
        &self.norm
    }

    /// The architecture.
    pub fn config(&self) -> &BcConfig {
        self.net.config()
    }

    /// Chooses which layers [`Policy::act`] returns hidden states for (0: the embedded input, `1..=layers`:
    /// each encoder layer's output); the default is all of them, an empty list none. Leaving out the last layer
    /// lets `act` run that layer on the action queries only (~1/8 of its work, [`query`]).
    pub fn set_hidden_layers(&mut self, layers: Vec<u32>) -> Result<(), EvalError> {
        let n = self.config().layers as u32;
        if let Some(l) = layers.iter().find(|l| **l > n) {
            return Err(EvalError::Config {
                field: "hidden_layers".into(),
                reason: format!("layer {l} does not exist (0..={n})"),
            });
        }
        self.hidden_layers = layers;
        Ok(())
    }

    /// Moves the weights to `device` (inference runs where the weights are; the next `act` remakes its
    /// [`Precision`]'s weights there).
    pub fn to_device(&mut self, device: Device) {
        self.net.var_store_mut().set_device(device);
        self.weights = None;
    }

    /// The arithmetic [`Policy::act`] uses (default [`Precision::F32`]).
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Chooses the arithmetic of [`Policy::act`]. [`Precision::Bf16`] converts the weights once, here: call it
    /// again after changing the network's weights. Bf16 changes the actions (not the default).
    pub fn set_precision(&mut self, precision: Precision) -> Result<(), EvalError> {
        self.weights = Some(QueryWeights::new(&self.net, precision)?);
        self.precision = precision;
        Ok(())
    }

    /// The network inputs for one observation.
    fn input(&self, obs: &Observation<'_>, instruction: &str) -> Result<NetInput, EvalError> {
        let s = self.config().image_size;
        let mut pixels = Vec::with_capacity(CAMERAS * s * s * 3);
        for name in [cameras::AGENTVIEW, cameras::EYE_IN_HAND] {
            let img = obs.require_image("BcPolicy", name)?;
            for (side, got) in [("width", img.width), ("height", img.height)] {
                if got != s {
                    return Err(PolicyError::Shape {
                        what: format!("{name} image {side}"),
                        expected: format!("{s} pixels (render at the policy's image_size)"),
                        got,
                    }
                    .into());
                }
            }
            pixels.extend_from_slice(img.rgb);
        }
        check_finite("proprio", obs.proprio)?;
        let p: [f32; PROPRIO_DIM] = <[f64; PROPRIO_DIM]>::try_from(obs.proprio)
            .map_err(|_| EvalError::Shape {
                what: "proprio".into(),
                expected: format!("{PROPRIO_DIM} values"),
                got: Found::Count(obs.proprio.len()),
            })?
            .map(|v| v as f32);
        let device = self.net.device();
        let ctx = "policy input";
        Ok(NetInput {
            images: Tensor::from_slice(&pixels)
                .f_view([1, CAMERAS as i64, s as i64, s as i64, 3])
                .and_then(|t| t.f_to_device(device))
                .ctx(ctx)?,
            words: Tensor::from_slice(&self.tokenizer.encode_padded(instruction))
                .f_view([1, -1])
                .and_then(|t| t.f_to_device(device))
                .ctx(ctx)?,
            proprio: Tensor::from_slice(&self.norm.proprio_to_net(&p))
                .f_view([1, PROPRIO_DIM as i64])
                .and_then(|t| t.f_to_device(device))
                .ctx(ctx)?,
        })
    }

    /// The token layout of one real (unpadded) sequence with `words` instruction tokens, and the indices of
    /// those tokens in the padded sequence.
    pub fn layout(&self, words: usize) -> (TokenLayout, Vec<i64>) {
        let c = self.config();
        let g = c.image_tokens();
        let images = (0..CAMERAS)
            .map(|i| ImageTokens {
                start: i * g,
                rows: c.grid,
                cols: c.grid,
            })
            .collect();
        let n_img = CAMERAS * g;
        let lang_start = n_img;
        let rest = n_img + c.max_words;
        let index: Vec<i64> = (0..n_img + words)
            .chain(rest..rest + 1 + c.chunk)
            .map(|i| i as i64)
            .collect();
        let layout = TokenLayout {
            images,
            language: (words > 0).then_some((lang_start, words)),
        };
        (layout, index)
    }
}

impl Policy for BcPolicy {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        self.forward(obs)
            .map_err(|e| e.into_policy_error("BcPolicy"))
    }
}

impl BcPolicy {
    /// The query's inputs for one observation: the two images, the instruction's word ids (no padding) and the
    /// normalised proprio.
    fn query_input(&self, obs: &Observation<'_>) -> Result<QueryInput, EvalError> {
        let NetInput {
            images,
            words,
            proprio,
        } = self.input(obs, obs.instruction)?;
        let ctx = "policy input";
        let n = self.tokenizer.encode(obs.instruction).len() as i64;
        Ok(QueryInput {
            images: images.f_get(0).ctx(ctx)?,
            words: words.f_get(0).and_then(|w| w.f_narrow(0, 0, n)).ctx(ctx)?,
            proprio: proprio.f_get(0).ctx(ctx)?,
        })
    }

    /// One query ([`query`]): the chunk and the chosen layers' hidden states.
    fn forward(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, EvalError> {
        let input = self.query_input(obs)?;
        if self.weights.is_none() {
            self.weights = Some(QueryWeights::new(&self.net, self.precision)?);
        }
        let weights = self.weights.as_ref().ok_or_else(|| EvalError::Config {
            field: "precision".into(),
            reason: "query weights missing".into(),
        })?;
        let mut keep = vec![false; self.config().layers + 1];
        for &l in &self.hidden_layers {
            if let Some(k) = keep.get_mut(l as usize) {
                *k = true;
            }
        }
        let out = {
            let _guard = tch::no_grad_guard();
            query::query(&self.net, weights, &input, &keep)?
        };
        check_finite(
            "policy actions",
            &out.actions
                .iter()
                .map(|v| f64::from(*v))
                .collect::<Vec<_>>(),
        )?;
        let actions: Vec<Action> = out
            .actions
            .chunks_exact(config::ACTION_DIM)
            .map(|z| self.norm.action_from_net(z))
            .collect();
        let mut hidden = Vec::with_capacity(self.hidden_layers.len());
        if !self.hidden_layers.is_empty() {
            let (layout, index) = self.layout(input.words.size()[0] as usize);
            let mut states = out.hidden;
            for (i, &l) in self.hidden_layers.iter().enumerate() {
                let pos =
                    states
                        .iter()
                        .position(|(k, _)| *k == l)
                        .ok_or_else(|| EvalError::Config {
                            field: "hidden_layers".into(),
                            reason: format!("layer {l} not computed"),
                        })?;
                // The last request for a layer takes its values; earlier duplicates copy them.
                let again = self.hidden_layers[i + 1..].contains(&l);
                let data = if again {
                    states[pos].1.clone()
                } else {
                    states.swap_remove(pos).1
                };
                hidden.push(
                    HiddenState::new(index.len(), self.config().dim, data, layout.clone())?
                        .with_layer(l),
                );
            }
        }
        Ok(PolicyOutput { actions, hidden })
    }
}
