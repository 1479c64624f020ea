//! The query [`super::BcPolicy::act`] runs (issue 17): [`BcNet::forward`]'s network on one frame, without the
//! work a single query does not need.
//!
//! - **No padded instruction slots.** The sequence holds only the instruction's real words, so attention needs
//!   no key mask and the sequence is the returned [`probeact_probe::TokenLayout`]'s order (no gather). A
//!   masked key has weight exactly zero, so this changes round-off, not arithmetic.
//! - **The last layer on the action queries only** when its hidden state is not asked for: keys and values
//!   still come from every token, but queries, attention output, projection and MLP are computed for the
//!   `chunk` rows the head reads (~1/8 of a layer's work instead of a whole one).
//! - **Hidden states copied only for the layers asked for**, when the layer is reached; the residual stream is
//!   then updated in place, and GELU runs in place.
//! - **Weights prepared once** ([`QueryWeights`]): in f32 they are the network's own tensors (views, no copy);
//!   in bf16, converted copies made by [`QueryWeights::new`], never per call.
//!
//! [`Precision::Bf16`] runs the matrix products, the convolutions and attention in bfloat16 (oneDNN; AMX tiles
//! on Sapphire Rapids) on an f32 residual stream, with the norms, GELU of the stem and the head in f32. It
//! changes the actions; f32 is the default.
//!
//! The stem's convolutions run channels-last: the uint8 HWC images, permuted and converted, already have that
//! layout, and oneDNN keeps it (measured faster than NCHW here in f32 and bf16).

use super::config::{ACTION_DIM, CAMERAS, PROPRIO_DIM};
use super::layers::EPS;
use super::net::{BcNet, STEM_GROUPS};
use super::TorchContext;
use crate::error::EvalError;
use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

/// Arithmetic of [`super::BcPolicy::act`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// f32 throughout (default): [`BcNet::forward`]'s numbers up to round-off.
    #[default]
    F32,
    /// bf16 matrix products and attention on an f32 residual stream: faster on CPUs with AMX or AVX-512 BF16,
    /// and different actions (BENCHMARKS.md, "BcPolicy query cost", gives the deviation on the fixture).
    Bf16,
}

impl Precision {
    fn kind(self) -> Kind {
        match self {
            Precision::F32 => Kind::Float,
            Precision::Bf16 => Kind::BFloat16,
        }
    }
}

struct Lin {
    w: Tensor,
    b: Tensor,
}

impl Lin {
    fn new(w: &Tensor, b: &Tensor, kind: Kind) -> Result<Self, EvalError> {
        let ctx = "query weights";
        Ok(Self {
            w: w.f_to_kind(kind).ctx(ctx)?,
            b: b.f_to_kind(kind).ctx(ctx)?,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor, EvalError> {
        x.f_linear(&self.w, Some(&self.b)).ctx("query linear")
    }

    /// `acc += x · wᵀ + b` in place on the f32 residual stream. In f32 the product accumulates straight into
    /// `acc` (one GEMM with β = 1, then the bias), instead of a bias-initialised temporary added afterwards.
    fn add_to(&self, acc: &mut Tensor, x: &Tensor) -> Result<(), EvalError> {
        let ctx = "query residual";
        if x.kind() == acc.kind() {
            let _ = acc.f_addmm_(x, &self.w.tr()).ctx(ctx)?;
            let _ = acc.f_add_(&self.b).ctx(ctx)?;
        } else {
            let _ = acc.f_add_(&self.forward(x)?).ctx(ctx)?;
        }
        Ok(())
    }
}

struct BlockWeights {
    qkv: Lin,
    /// Rows of `qkv` producing the queries, and those producing keys and values (views of `qkv`).
    q: Lin,
    kv: Lin,
    proj: Lin,
    fc1: Lin,
    fc2: Lin,
}

/// The weights of one [`Precision`] as the query uses them. In f32, `to_kind` returns the network's own tensors
/// (same storage), so they follow any in-place change of the weights; bf16 copies must be remade
/// ([`super::BcPolicy::set_precision`]) after the weights change.
pub(crate) struct QueryWeights {
    precision: Precision,
    /// Stem kernels and biases.
    stem: Vec<(Tensor, Tensor)>,
    blocks: Vec<BlockWeights>,
}

impl std::fmt::Debug for QueryWeights {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QueryWeights")
            .field("precision", &self.precision)
            .finish()
    }
}

impl QueryWeights {
    /// The weights of `net` in `precision`.
    pub(crate) fn new(net: &BcNet, precision: Precision) -> Result<Self, EvalError> {
        let (kind, d) = (precision.kind(), net.config.dim as i64);
        let ctx = "query weights";
        let stem = net
            .stem
            .iter()
            .map(|c| Ok((c.w.f_to_kind(kind).ctx(ctx)?, c.b.f_to_kind(kind).ctx(ctx)?)))
            .collect::<Result<_, EvalError>>()?;
        let blocks = net
            .blocks
            .iter()
            .map(|b| {
                let qkv = Lin::new(&b.qkv.w, &b.qkv.b, kind)?;
                let rows = |start: i64, n: i64| -> Result<Lin, EvalError> {
                    Ok(Lin {
                        w: qkv.w.f_narrow(0, start, n).ctx(ctx)?,
                        b: qkv.b.f_narrow(0, start, n).ctx(ctx)?,
                    })
                };
                Ok(BlockWeights {
                    q: rows(0, d)?,
                    kv: rows(d, 2 * d)?,
                    qkv,
                    proj: Lin::new(&b.proj.w, &b.proj.b, kind)?,
                    fc1: Lin::new(&b.fc1.w, &b.fc1.b, kind)?,
                    fc2: Lin::new(&b.fc2.w, &b.fc2.b, kind)?,
                })
            })
            .collect::<Result<_, EvalError>>()?;
        Ok(Self {
            precision,
            stem,
            blocks,
        })
    }
}

/// One frame's inputs, on the network's device.
#[derive(Debug)]
pub(crate) struct QueryInput {
    /// `[2, S, S, 3]` uint8 images (agentview, hand camera).
    pub(crate) images: Tensor,
    /// `[n]` int64 ids of the instruction's words, no padding (`n ≤ max_words`).
    pub(crate) words: Tensor,
    /// `[8]` float proprio, already normalised.
    pub(crate) proprio: Tensor,
}

/// What one query returns.
#[derive(Debug)]
pub(crate) struct QueryOutput {
    /// `chunk · 7` standardised actions.
    pub(crate) actions: Vec<f32>,
    /// `(layer, [tokens · dim] values)` for each layer asked for, in increasing layer order.
    pub(crate) hidden: Vec<(u32, Vec<f32>)>,
}

fn cast(x: Tensor, kind: Kind) -> Result<Tensor, EvalError> {
    if x.kind() == kind {
        Ok(x)
    } else {
        x.f_to_kind(kind).ctx("query cast")
    }
}

fn copy_out(x: &Tensor) -> Result<Vec<f32>, EvalError> {
    let ctx = "query hidden state";
    Vec::<f32>::try_from(x.f_flatten(0, -1).ctx(ctx)?).ctx(ctx)
}

/// The stem: `[2, S, S, 3]` uint8 → `[2 · grid², d]` f32 patch tokens with position and camera embeddings.
fn patch_tokens(net: &BcNet, w: &QueryWeights, images: &Tensor) -> Result<Tensor, EvalError> {
    let ctx = "query stem";
    // The same arithmetic as `BcNet::forward`: uint8 HWC → float CHW in roughly [-2, 2].
    let mut x = images
        .f_permute([0, 3, 1, 2])
        .and_then(|t| t.f_to_kind(Kind::Float))
        .map(|t| (t / 255.0 - 0.5) / 0.25)
        .ctx(ctx)?;
    for (conv, (cw, cb)) in net.stem.iter().zip(&w.stem) {
        x = cast(x, cw.kind())?
            .f_conv2d(cw, Some(cb), [2, 2], [1, 1], [1, 1], 1)
            .ctx(ctx)?;
        if let Some(n) = &conv.norm {
            x = cast(x, Kind::Float)?
                .f_group_norm(
                    STEM_GROUPS.min(conv.w.size()[0]),
                    Some(&n.w),
                    Some(&n.b),
                    EPS,
                    true,
                )
                .ctx(ctx)?;
            let _ = x.f_gelu_("none").ctx(ctx)?;
        }
    }
    let (g, d) = (net.config.grid as i64, net.config.dim as i64);
    let tokens = cast(x, Kind::Float)?
        .f_flatten(2, 3)
        .and_then(|t| t.f_transpose(1, 2))
        .ctx(ctx)?;
    let tokens = tokens + net.img_pos.unsqueeze(0) + net.cam_emb.unsqueeze(1);
    tokens.f_reshape([CAMERAS as i64 * g * g, d]).ctx(ctx)
}

/// Runs one query. `keep[l]`: whether layer `l`'s hidden state (0: the embedded input) is returned.
/// Call under `tch::no_grad_guard`.
pub(crate) fn query(
    net: &BcNet,
    w: &QueryWeights,
    input: &QueryInput,
    keep: &[bool],
) -> Result<QueryOutput, EvalError> {
    let c = &net.config;
    let ctx = "policy query";
    let kind = w.precision.kind();
    let wants = |l: usize| keep.get(l).copied().unwrap_or(false);
    let img = patch_tokens(net, w, &input.images)?;
    let n = input.words.size()[0];
    let words = Tensor::f_embedding(&net.word_emb, &input.words, -1, false, false).ctx(ctx)?
        + net.word_pos.f_narrow(0, 0, n).ctx(ctx)?;
    let proprio = net.proprio.forward(
        &input
            .proprio
            .f_to_kind(Kind::Float)
            .and_then(|p| p.f_view([1, PROPRIO_DIM as i64]))
            .ctx(ctx)?,
    )?;
    let x = Tensor::f_cat(&[img, words, proprio, net.queries.shallow_clone()], 0).ctx(ctx)?;
    let (t, d) = (x.size()[0], c.dim as i64);
    let (heads, hd, q) = (c.heads as i64, d / c.heads as i64, c.chunk as i64);
    let mut hidden = Vec::new();
    if wants(0) {
        hidden.push((0, copy_out(&x)?));
    }
    let sdpa = |q: &Tensor, k: &Tensor, v: &Tensor, rows: i64| {
        Tensor::f_scaled_dot_product_attention(q, k, v, None::<Tensor>, 0.0, false, None, false)
            .and_then(|a| a.f_transpose(1, 2))
            .and_then(|a| a.f_reshape([rows, d]))
            .ctx(ctx)
    };
    for (i, (blk, bw)) in net.blocks.iter().zip(&w.blocks).enumerate() {
        let l = i + 1;
        let y = cast(blk.ln1.layer(&x)?, kind)?;
        // Rows whose output is read: all of them, except in a last layer nobody reads but the head.
        let (mut xr, att) = if l < c.layers || wants(l) {
            let qkv = bw
                .qkv
                .forward(&y)?
                .f_view([1, t, 3, heads, hd])
                .and_then(|v| v.f_permute([2, 0, 3, 1, 4]))
                .ctx(ctx)?;
            let att = sdpa(&qkv.get(0), &qkv.get(1), &qkv.get(2), t)?;
            (x.shallow_clone(), att)
        } else {
            let kv = bw
                .kv
                .forward(&y)?
                .f_view([1, t, 2, heads, hd])
                .and_then(|v| v.f_permute([2, 0, 3, 1, 4]))
                .ctx(ctx)?;
            let qr =
                bw.q.forward(&y.f_narrow(0, t - q, q).ctx(ctx)?)?
                    .f_view([1, q, heads, hd])
                    .and_then(|v| v.f_transpose(1, 2))
                    .ctx(ctx)?;
            let att = sdpa(&qr, &kv.get(0), &kv.get(1), q)?;
            (x.f_narrow(0, t - q, q).ctx(ctx)?, att)
        };
        // In place on the residual stream (a view of `x`): copies of kept layers were taken already.
        bw.proj.add_to(&mut xr, &att)?;
        let mut h = bw.fc1.forward(&cast(blk.ln2.layer(&xr)?, kind)?)?;
        let _ = h.f_gelu_("none").ctx(ctx)?;
        bw.fc2.add_to(&mut xr, &h)?;
        if wants(l) {
            hidden.push((l as u32, copy_out(&x)?));
        }
    }
    let actions = net
        .head
        .forward(&net.ln_f.layer(&x.f_narrow(0, t - q, q).ctx(ctx)?)?)?;
    let actions = Vec::<f32>::try_from(actions.f_flatten(0, -1).ctx(ctx)?).ctx(ctx)?;
    debug_assert_eq!(actions.len(), c.chunk * ACTION_DIM);
    Ok(QueryOutput { actions, hidden })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::super::tests::{images, state, tiny_policy};
    use super::*;
    use crate::libero::observation;
    use crate::policy::{Observation, Policy, PolicyOutput};

    fn act(p: &mut super::super::BcPolicy, layers: Vec<u32>) -> PolicyOutput {
        p.set_hidden_layers(layers).unwrap();
        let (s, imgs) = (state(), images(32, 4));
        let obs = observation(&s, Some(&imgs), "");
        p.act(&Observation {
            instruction: "pick up the bowl",
            ..obs
        })
        .unwrap()
    }

    #[test]
    fn f32_weights_are_the_networks_own_tensors() {
        let p = tiny_policy(5);
        let w = QueryWeights::new(p.net(), Precision::F32).unwrap();
        let (blk, bw) = (&p.net().blocks[0], &w.blocks[0]);
        assert_eq!(bw.qkv.w.data_ptr(), blk.qkv.w.data_ptr());
        assert_eq!(bw.q.w.data_ptr(), blk.qkv.w.data_ptr());
        assert_eq!(bw.fc2.b.data_ptr(), blk.fc2.b.data_ptr());
        let b = QueryWeights::new(p.net(), Precision::Bf16).unwrap();
        assert_eq!(b.blocks[0].qkv.w.kind(), Kind::BFloat16);
    }

    #[test]
    fn last_layer_on_the_queries_gives_the_full_layers_actions() {
        let mut p = tiny_policy(6);
        let last = p.config().layers as u32;
        let full = act(&mut p, vec![last]);
        let pruned = act(&mut p, vec![]);
        let probe = act(&mut p, vec![1, 1, 0]);
        for (a, b) in full
            .actions
            .iter()
            .zip(&pruned.actions)
            .chain(full.actions.iter().zip(&probe.actions))
        {
            for k in 0..7 {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-6 * (1.0 + a[k].abs()),
                    "{a:?} vs {b:?}"
                );
            }
        }
        // Duplicated and unordered requests come back as asked.
        let layers: Vec<_> = probe.hidden.iter().map(|h| h.layer()).collect();
        assert_eq!(layers, vec![Some(1), Some(1), Some(0)]);
        assert_eq!(probe.hidden[0].data(), probe.hidden[1].data());
    }

    #[test]
    fn precision_switches_back_to_the_same_f32_numbers() {
        let mut p = tiny_policy(7);
        let before = act(&mut p, vec![2]);
        p.set_precision(Precision::Bf16).unwrap();
        assert_eq!(p.precision(), Precision::Bf16);
        let half = act(&mut p, vec![2]);
        assert_eq!(half.actions.len(), before.actions.len());
        p.set_precision(Precision::F32).unwrap();
        assert_eq!(act(&mut p, vec![2]), before);
    }
}
