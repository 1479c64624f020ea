//! The network: a small VLA in the image of OpenVLA-OFT.
//!
//! Sequence (padded length [`BcConfig::seq_len`]): `grid²` patch tokens of the agentview image, `grid²` of the
//! hand camera, `max_words` instruction slots, one proprio token, `chunk` learned action queries. Patch tokens
//! come from a shared convolutional stem (`k` stride-2 3×3 convolutions, GroupNorm and GELU between them, the
//! last one projecting to `dim`) plus a learned position embedding per patch and one per camera; words from
//! an embedding table ([`super::Tokenizer`]) plus a position embedding; the proprio token from a linear layer.
//! A stack of pre-LN transformer encoder layers (bidirectional attention; padded instruction slots are masked
//! as keys) follows, and an L1-regression head reads the action queries: `chunk` actions at once, as
//! OpenVLA-OFT's parallel decoding does. Every layer's output (and the embedded input, as layer 0, the way
//! `output_hidden_states` counts) can be returned for the probe.
//!
//! [`BcNet::forward`] runs batches on the padded sequence (training, autograd). [`super::BcPolicy::act`] runs the
//! same network on one frame through [`super::query`], which skips what a single query does not need.

use super::config::{BcConfig, ACTION_DIM, CAMERAS, PROPRIO_DIM};
use super::layers::{Init, Linear, Norm, Start, EPS, INIT_STD};
use super::TorchContext;
use crate::error::{EvalError, Found};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::nn;
use tch::{Device, Kind, Tensor};

/// GroupNorm groups in the stem.
pub(super) const STEM_GROUPS: i64 = 8;

pub(super) struct Conv {
    pub(super) w: Tensor,
    pub(super) b: Tensor,
    pub(super) norm: Option<Norm>,
}

pub(super) struct Block {
    pub(super) ln1: Norm,
    pub(super) qkv: Linear,
    pub(super) proj: Linear,
    pub(super) ln2: Norm,
    pub(super) fc1: Linear,
    pub(super) fc2: Linear,
}

/// The network's inputs for a batch of `B` frames.
#[derive(Debug)]
pub struct NetInput {
    /// `[B, 2, S, S, 3]` uint8 images (agentview, hand camera), row-major RGB.
    pub images: Tensor,
    /// `[B, max_words]` int64 word ids, [`super::tokenizer::PAD`] after the instruction's end.
    pub words: Tensor,
    /// `[B, 8]` float proprio, already normalised.
    pub proprio: Tensor,
}

/// What a forward pass returns.
#[derive(Debug)]
pub struct NetOutput {
    /// `[B, chunk, 7]` normalised actions.
    pub actions: Tensor,
    /// `[B, seq_len, dim]` per layer, `layers + 1` of them (0: the embedded input), when asked for.
    pub hidden: Vec<Tensor>,
}

/// The network and the variable store owning its weights.
pub struct BcNet {
    vs: nn::VarStore,
    pub(super) config: BcConfig,
    pub(super) stem: Vec<Conv>,
    pub(super) img_pos: Tensor,
    pub(super) cam_emb: Tensor,
    pub(super) word_emb: Tensor,
    pub(super) word_pos: Tensor,
    pub(super) proprio: Linear,
    pub(super) queries: Tensor,
    pub(super) blocks: Vec<Block>,
    pub(super) ln_f: Norm,
    pub(super) head: Linear,
}

impl std::fmt::Debug for BcNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BcNet")
            .field("config", &self.config)
            .field("device", &self.vs.device())
            .finish()
    }
}

impl BcNet {
    /// A freshly initialised network with an embedding table of `table_size` rows: weights drawn from a
    /// ChaCha8 generator seeded with `seed` (linear layers and embeddings normal with std 0.02 as ViT,
    /// convolutions Kaiming-uniform as PyTorch's default, norms 1 and 0, biases 0), then moved to `device`.
    pub fn new(
        config: &BcConfig,
        table_size: usize,
        device: Device,
        seed: u64,
    ) -> Result<Self, EvalError> {
        config.validate()?;
        let stages = config.stem_stages()?;
        let mut vs = nn::VarStore::new(Device::Cpu);
        let mut init = Init {
            rng: ChaCha8Rng::seed_from_u64(seed),
            root: vs.root(),
        };
        let d = config.dim;
        let mut stem = Vec::with_capacity(stages);
        let mut c_in = 3usize;
        for i in 0..stages {
            let c_out = d >> (stages - 1 - i);
            let dir = format!("stem{i}");
            // Kaiming-uniform with ReLU gain over a fan-in of c_in · 3 · 3.
            let bound = 6f64.sqrt() / ((c_in * 9) as f64).sqrt();
            let w = init.var(
                &[&dir, "weight"],
                &[c_out, c_in, 3, 3],
                Start::Uniform(bound),
            )?;
            let b = init.var(&[&dir, "bias"], &[c_out], Start::Const(0.0))?;
            let norm = if i + 1 == stages {
                None
            } else {
                Some(init.norm(&dir, "norm", c_out)?)
            };
            stem.push(Conv { w, b, norm });
            c_in = c_out;
        }
        let std = Start::Normal(INIT_STD);
        let img_pos = init.var(&["img_pos"], &[config.image_tokens(), d], std)?;
        let cam_emb = init.var(&["cam_emb"], &[CAMERAS, d], std)?;
        let word_emb = init.var(&["word_emb"], &[table_size.max(1), d], std)?;
        let word_pos = init.var(&["word_pos"], &[config.max_words, d], std)?;
        let queries = init.var(&["queries"], &[config.chunk, d], std)?;
        let proprio = init.linear("input", "proprio", PROPRIO_DIM, d)?;
        let mut blocks = Vec::with_capacity(config.layers);
        for l in 0..config.layers {
            let dir = format!("block{l}");
            let h = config.mlp_ratio * d;
            blocks.push(Block {
                ln1: init.norm(&dir, "ln1", d)?,
                qkv: init.linear(&dir, "qkv", d, 3 * d)?,
                proj: init.linear(&dir, "proj", d, d)?,
                ln2: init.norm(&dir, "ln2", d)?,
                fc1: init.linear(&dir, "fc1", d, h)?,
                fc2: init.linear(&dir, "fc2", h, d)?,
            });
        }
        let ln_f = init.norm("output", "ln_f", d)?;
        let head = init.linear("output", "head", d, ACTION_DIM)?;
        drop(init);
        vs.set_device(device);
        Ok(Self {
            vs,
            config: config.clone(),
            stem,
            img_pos,
            cam_emb,
            word_emb,
            word_pos,
            proprio,
            queries,
            blocks,
            ln_f,
            head,
        })
    }

    /// The architecture.
    pub fn config(&self) -> &BcConfig {
        &self.config
    }

    /// Rows of the word-embedding table.
    pub fn table_size(&self) -> usize {
        self.word_emb.size()[0] as usize
    }

    /// The variable store (weights by name, for the optimiser and the weight file).
    pub fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    /// The variable store, mutable (to move it between devices).
    pub fn var_store_mut(&mut self) -> &mut nn::VarStore {
        &mut self.vs
    }

    /// The device holding the weights.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Number of parameters.
    pub fn parameter_count(&self) -> usize {
        self.vs
            .trainable_variables()
            .iter()
            .map(Tensor::numel)
            .sum()
    }

    /// All weights by name, sorted.
    pub fn named_weights(&self) -> Vec<(String, Tensor)> {
        let mut v: Vec<_> = self.vs.variables().into_iter().collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    fn patch_tokens(&self, images: &Tensor) -> Result<Tensor, EvalError> {
        let s = images.size();
        let (b, side) = (s[0], self.config.image_size as i64);
        if s != [b, CAMERAS as i64, side, side, 3] {
            return Err(EvalError::Shape {
                what: "policy images".into(),
                expected: format!("[B, {CAMERAS}, {side}, {side}, 3]"),
                got: Found::Dims(s),
            });
        }
        let ctx = "image stem";
        // uint8 HWC → float CHW in roughly [-2, 2].
        let mut x = images
            .f_reshape([b * CAMERAS as i64, side, side, 3])
            .and_then(|t| t.f_permute([0, 3, 1, 2]))
            .and_then(|t| t.f_to_kind(Kind::Float))
            .map(|t| (t / 255.0 - 0.5) / 0.25)
            .ctx(ctx)?;
        for conv in &self.stem {
            x = x
                .f_conv2d(&conv.w, Some(&conv.b), [2, 2], [1, 1], [1, 1], 1)
                .ctx(ctx)?;
            if let Some(n) = &conv.norm {
                x = x
                    .f_group_norm(
                        STEM_GROUPS.min(conv.w.size()[0]),
                        Some(&n.w),
                        Some(&n.b),
                        EPS,
                        true,
                    )
                    .and_then(|t| t.f_gelu("none"))
                    .ctx(ctx)?;
            }
        }
        // [2B, d, g, g] → [B, 2, g², d], plus position and camera embeddings.
        let (g, d) = (self.config.grid as i64, self.config.dim as i64);
        let tokens = x
            .f_flatten(2, 3)
            .and_then(|t| t.f_transpose(1, 2))
            .and_then(|t| t.f_reshape([b, CAMERAS as i64, g * g, d]))
            .ctx(ctx)?;
        let tokens = tokens
            + self.img_pos.unsqueeze(0).unsqueeze(0)
            + self.cam_emb.unsqueeze(0).unsqueeze(2);
        tokens.f_reshape([b, CAMERAS as i64 * g * g, d]).ctx(ctx)
    }

    /// Runs the network; `hidden` asks for every layer's token grid.
    pub fn forward(&self, input: &NetInput, hidden: bool) -> Result<NetOutput, EvalError> {
        let img = self.patch_tokens(&input.images)?;
        let b = img.size()[0];
        let (l, d) = (self.config.max_words as i64, self.config.dim as i64);
        if input.words.size() != [b, l] || input.proprio.size() != [b, PROPRIO_DIM as i64] {
            return Err(EvalError::Shape {
                what: "policy words / proprio".into(),
                expected: format!("[{b}, {l}] and [{b}, {PROPRIO_DIM}]"),
                got: Found::DimsEach(vec![input.words.size(), input.proprio.size()]),
            });
        }
        let ctx = "policy forward";
        let words = Tensor::f_embedding(&self.word_emb, &input.words, -1, false, false).ctx(ctx)?
            + self.word_pos.unsqueeze(0);
        let proprio = self
            .proprio
            .forward(&input.proprio.f_to_kind(Kind::Float).ctx(ctx)?)?
            .unsqueeze(1);
        let queries = self
            .queries
            .unsqueeze(0)
            .f_expand([b, self.config.chunk as i64, d], false)
            .ctx(ctx)?;
        let mut x = Tensor::f_cat(&[img, words, proprio, queries], 1).ctx(ctx)?;
        let t = x.size()[1];
        // Keys that take part in attention: everything but padded instruction slots.
        let n_img = (CAMERAS * self.config.image_tokens()) as i64;
        let keep = Tensor::f_cat(
            &[
                Tensor::f_ones([b, n_img], (Kind::Bool, x.device())).ctx(ctx)?,
                input.words.f_ne(super::tokenizer::PAD).ctx(ctx)?,
                Tensor::f_ones([b, t - n_img - l], (Kind::Bool, x.device())).ctx(ctx)?,
            ],
            1,
        )
        .and_then(|m| m.f_view([b, 1, 1, t]))
        .ctx(ctx)?;
        let mut states = Vec::new();
        if hidden {
            states.push(x.shallow_clone());
        }
        let (heads, hd) = (self.config.heads as i64, d / self.config.heads as i64);
        for blk in &self.blocks {
            let qkv = blk
                .qkv
                .forward(&blk.ln1.layer(&x)?)?
                .f_view([b, t, 3, heads, hd])
                .and_then(|v| v.f_permute([2, 0, 3, 1, 4]))
                .ctx(ctx)?;
            let att = Tensor::f_scaled_dot_product_attention(
                &qkv.get(0),
                &qkv.get(1),
                &qkv.get(2),
                Some(&keep),
                0.0,
                false,
                None,
                false,
            )
            .and_then(|a| a.f_transpose(1, 2))
            .and_then(|a| a.f_reshape([b, t, d]))
            .ctx(ctx)?;
            // Not `+=`: that would add in place, breaking autograd and the hidden states kept above.
            x = &x + blk.proj.forward(&att)?;
            let h = blk
                .fc1
                .forward(&blk.ln2.layer(&x)?)?
                .f_gelu("none")
                .ctx(ctx)?;
            x = &x + blk.fc2.forward(&h)?;
            if hidden {
                states.push(x.shallow_clone());
            }
        }
        let q = self.config.chunk as i64;
        let actions = self
            .head
            .forward(&self.ln_f.layer(&x.f_narrow(1, t - q, q).ctx(ctx)?)?)?;
        Ok(NetOutput {
            actions,
            hidden: states,
        })
    }

    /// Overwrites every weight from `source` (name → f32 values and shape), checking names and shapes.
    pub fn load_weights(
        &mut self,
        mut source: impl FnMut(&str) -> Option<(Vec<f32>, Vec<i64>)>,
    ) -> Result<(), EvalError> {
        let _guard = tch::no_grad_guard();
        for (name, mut var) in self.vs.variables() {
            let (values, shape) = source(&name).ok_or_else(|| EvalError::Shape {
                what: format!("weight {name}"),
                expected: "present in the file".into(),
                got: Found::Missing,
            })?;
            if shape != var.size() {
                return Err(EvalError::Shape {
                    what: format!("weight {name}"),
                    expected: format!("{:?}", var.size()),
                    got: Found::Dims(shape),
                });
            }
            let t = Tensor::from_slice(&values)
                .f_view(shape.as_slice())
                .ctx("load weights")?;
            var.f_copy_(&t.f_to_device(var.device()).ctx("load weights")?)
                .ctx("load weights")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    pub(crate) fn tiny() -> BcConfig {
        BcConfig {
            image_size: 32,
            grid: 8,
            dim: 32,
            layers: 2,
            heads: 4,
            max_words: 6,
            chunk: 4,
            ..Default::default()
        }
    }

    fn input(c: &BcConfig, b: i64, words: &[i64]) -> NetInput {
        let s = c.image_size as i64;
        NetInput {
            images: Tensor::arange(b * 2 * s * s * 3, (Kind::Int64, Device::Cpu))
                .remainder(251)
                .to_kind(Kind::Uint8)
                .view([b, 2, s, s, 3]),
            words: Tensor::from_slice(words).view([1, -1]).repeat([b, 1]),
            proprio: Tensor::ones([b, 8], (Kind::Float, Device::Cpu)),
        }
    }

    #[test]
    fn shapes_of_actions_and_hidden_states() {
        tch::set_num_threads(1);
        let c = tiny();
        let net = BcNet::new(&c, 10, Device::Cpu, 0).unwrap();
        let out = net
            .forward(&input(&c, 3, &[1, 2, 3, 0, 0, 0]), true)
            .unwrap();
        assert_eq!(out.actions.size(), vec![3, 4, 7]);
        assert_eq!(out.hidden.len(), 3);
        for h in &out.hidden {
            assert_eq!(h.size(), vec![3, c.seq_len() as i64, 32]);
        }
        let bad = NetInput {
            images: Tensor::zeros([1, 2, 16, 16, 3], (Kind::Uint8, Device::Cpu)),
            ..input(&c, 1, &[0; 6])
        };
        assert!(matches!(
            net.forward(&bad, false),
            Err(EvalError::Shape { .. })
        ));
    }

    #[test]
    fn padded_instruction_slots_do_not_change_the_actions() {
        tch::set_num_threads(1);
        let c = tiny();
        let net = BcNet::new(&c, 10, Device::Cpu, 1).unwrap();
        let a = net
            .forward(&input(&c, 1, &[1, 2, 0, 0, 0, 0]), false)
            .unwrap()
            .actions;
        // Changing what sits in a padded slot's embedding must not matter: only the mask hides it, so
        // perturb the padding row of the table.
        let _g = tch::no_grad_guard();
        let mut pad_row = net.word_emb.get(0);
        let _ = pad_row.f_add_scalar_(5.0).unwrap();
        let b = net
            .forward(&input(&c, 1, &[1, 2, 0, 0, 0, 0]), false)
            .unwrap()
            .actions;
        assert!(a.allclose(&b, 1e-6, 1e-6, false));
        let c2 = net
            .forward(&input(&c, 1, &[1, 3, 0, 0, 0, 0]), false)
            .unwrap()
            .actions;
        assert!(!a.allclose(&c2, 1e-6, 1e-6, false));
    }
}
