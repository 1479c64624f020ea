//! Training data in memory: frames, their action chunks and instruction ids as tensors on the training device,
//! the episode-level validation split, the seeded batch order and the shift augmentation.

use super::super::config::{BcConfig, BcTrainConfig, ACTION_DIM, CAMERAS, PROPRIO_DIM};
use super::super::dataset::DemoDataset;
use super::super::norm::Normalizer;
use super::super::tokenizer::Tokenizer;
use super::super::TorchContext;
use crate::error::{EvalError, Found};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};
use tch::{Device, Kind, Tensor};

/// Everything a training step reads.
pub(crate) struct TrainData {
    /// `[N, 2, S, S, 3]` u8.
    pub images: Tensor,
    /// `[N, 8]` standardised proprio.
    pub proprio: Tensor,
    /// `[N, chunk, 7]` standardised target actions.
    pub targets: Tensor,
    /// `[N, max_words]` word ids.
    pub words: Tensor,
    /// Training frames.
    pub train: Vec<i64>,
    /// Validation frames.
    pub val: Vec<i64>,
    /// Vocabulary (from the training episodes' instructions).
    pub tokenizer: Tokenizer,
    /// Fitted on the training frames.
    pub norm: Normalizer,
    /// Identifies the dataset: sha256 of its episode list.
    pub fingerprint: String,
    /// Episodes in each split.
    pub episodes: (usize, usize),
}

/// Which episodes are held out: a seeded shuffle, the first `ceil(fraction · n)` (never all of them).
pub(crate) fn split(n: usize, fraction: f64, seed: u64) -> Vec<bool> {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x5b11_7000));
    let k = ((fraction * n as f64).ceil() as usize).min(n.saturating_sub(1));
    let mut val = vec![false; n];
    for &i in &order[..k] {
        val[i] = true;
    }
    val
}

/// Reads every frame of `ds` into tensors on `device`, fitting the vocabulary and the normalisation on the
/// training split.
pub(crate) fn load(
    ds: &mut DemoDataset,
    model: &BcConfig,
    train: &BcTrainConfig,
    device: Device,
    fixed: Option<(Tokenizer, Normalizer)>,
) -> Result<TrainData, EvalError> {
    let size = ds.header().image_size;
    if size != model.image_size {
        return Err(EvalError::Shape {
            what: "demonstration images".into(),
            expected: format!("{0}×{0} (the policy's image_size)", model.image_size),
            got: Found::Image {
                width: size,
                height: size,
                bytes: None,
            },
        });
    }
    // Episodes in (suite, task, demo) order, whatever order the collection's workers finished them in, so
    // the split, the fingerprint and the batches do not depend on thread timing.
    let mut order: Vec<usize> = (0..ds.episodes().len()).collect();
    order.sort_by_key(|&i| {
        let e = &ds.episodes()[i];
        (e.suite.clone(), e.task, e.demo, e.first_frame)
    });
    let episodes: Vec<_> = order.iter().map(|&i| ds.episodes()[i].clone()).collect();
    if episodes.is_empty() {
        return Err(EvalError::Config {
            field: "data".into(),
            reason: "the dataset has no episodes".into(),
        });
    }
    let fingerprint = {
        let mut h = Sha256::new();
        for e in &episodes {
            h.update(serde_json::to_string(e).unwrap_or_default().as_bytes());
            h.update(b"\n");
        }
        h.finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    };
    let is_val = split(episodes.len(), train.val_fraction, train.seed);
    let n = ds.frame_count() as usize;
    let frame_bytes = CAMERAS * size * size * 3;
    let images = Tensor::f_empty(
        [n as i64, CAMERAS as i64, size as i64, size as i64, 3],
        (Kind::Uint8, Device::Cpu),
    )
    .ctx("dataset images")?;
    let (mut proprio, mut actions, mut targets_idx) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut train_idx, mut val_idx, mut frame_episode) =
        (Vec::new(), Vec::new(), Vec::with_capacity(n));
    let mut at = 0usize;
    for (ei, &src) in order.iter().enumerate() {
        let frames = ds.episode_frames(src)?;
        let mut pixels = Vec::with_capacity(frames.len() * frame_bytes);
        for (t, f) in frames.iter().enumerate() {
            pixels.extend_from_slice(&f.images);
            proprio.push(f.proprio);
            actions.push(f.action);
            // The chunk of frame t: actions t..t+chunk, the episode's last action repeated past its end.
            targets_idx.push(
                (0..model.chunk)
                    .map(|k| at + (t + k).min(frames.len() - 1))
                    .collect::<Vec<_>>(),
            );
            frame_episode.push(ei);
            if is_val[ei] {
                val_idx.push((at + t) as i64)
            } else {
                train_idx.push((at + t) as i64)
            }
        }
        let _guard = tch::no_grad_guard();
        images
            .f_narrow(0, at as i64, frames.len() as i64)
            .and_then(|mut dst| {
                let shape = [
                    frames.len() as i64,
                    CAMERAS as i64,
                    size as i64,
                    size as i64,
                    3,
                ];
                dst.f_copy_(&Tensor::from_slice(&pixels).f_view(shape)?)
            })
            .ctx("dataset images")?;
        at += frames.len();
    }
    let (tokenizer, norm) = match fixed {
        Some(f) => f,
        None => {
            let instr = episodes
                .iter()
                .zip(&is_val)
                .filter(|(_, v)| !**v)
                .map(|(e, _)| e.instruction.as_str());
            let tok = Tokenizer::build(instr, model.hash_buckets, model.max_words);
            let tr: Vec<usize> = train_idx.iter().map(|&i| i as usize).collect();
            let a: Vec<[f32; ACTION_DIM]> = tr.iter().map(|&i| actions[i]).collect();
            let p: Vec<[f32; PROPRIO_DIM]> = tr.iter().map(|&i| proprio[i]).collect();
            (tok, Normalizer::fit(&a, &p))
        }
    };
    let pz: Vec<f32> = proprio
        .iter()
        .flat_map(|p| norm.proprio_to_net(p))
        .collect();
    let az: Vec<[f32; ACTION_DIM]> = actions.iter().map(|a| norm.action_to_net(a)).collect();
    let tz: Vec<f32> = targets_idx
        .iter()
        .flat_map(|ix| ix.iter().flat_map(|&i| az[i]))
        .collect();
    let ep_words: Vec<Vec<i64>> = episodes
        .iter()
        .map(|e| tokenizer.encode_padded(&e.instruction))
        .collect();
    let wz: Vec<i64> = frame_episode
        .iter()
        .flat_map(|&e| ep_words[e].iter().copied())
        .collect();
    let ctx = "dataset tensors";
    let to = |t: Tensor| t.f_to_device(device).ctx(ctx);
    let nv = val_idx.len();
    let n_val_eps = is_val.iter().filter(|v| **v).count();
    Ok(TrainData {
        images: to(images)?,
        proprio: to(Tensor::from_slice(&pz)
            .f_view([n as i64, PROPRIO_DIM as i64])
            .ctx(ctx)?)?,
        targets: to(Tensor::from_slice(&tz)
            .f_view([n as i64, model.chunk as i64, ACTION_DIM as i64])
            .ctx(ctx)?)?,
        words: to(Tensor::from_slice(&wz)
            .f_view([n as i64, model.max_words as i64])
            .ctx(ctx)?)?,
        train: train_idx,
        val: val_idx,
        tokenizer,
        norm,
        fingerprint,
        episodes: (
            episodes.len() - n_val_eps,
            if nv == 0 { 0 } else { n_val_eps },
        ),
    })
}

/// The training frames of 0-based `step`: a seeded permutation per epoch, consecutive slices of it per step,
/// so a resumed run draws the same batches.
pub(crate) fn batch_indices(train: &[i64], batch: usize, seed: u64, step: usize) -> Vec<i64> {
    let per_epoch = train.len().div_ceil(batch).max(1);
    let (epoch, k) = (step / per_epoch, step % per_epoch);
    let mut order = train.to_vec();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(
        seed ^ 0xba7c_0000 ^ (epoch as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
    ));
    order[k * batch..((k + 1) * batch).min(order.len())].to_vec()
}

/// Shifts every image of `images` (`[B, 2, S, S, 3]` u8) by its own random offset in `-p..=p` pixels per
/// axis, replicating the border; seeded per step.
pub(crate) fn shift(
    images: &Tensor,
    p: usize,
    seed: u64,
    step: usize,
) -> Result<Tensor, EvalError> {
    if p == 0 {
        return Ok(images.shallow_clone());
    }
    let s = images.size();
    let (b, side) = (s[0] * s[1], s[2]);
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed ^ 0x5a1f_7000 ^ (step as u64).wrapping_mul(0x2545_f491_4f6c_dd1d),
    );
    let p = p as i64;
    let (mut rows, mut cols) = (
        Vec::with_capacity((b * side) as usize),
        Vec::with_capacity((b * side) as usize),
    );
    for _ in 0..b {
        let (dy, dx) = (rng.random_range(-p..=p), rng.random_range(-p..=p));
        rows.extend((0..side).map(|r| (r + dy).clamp(0, side - 1)));
        cols.extend((0..side).map(|c| (c + dx).clamp(0, side - 1)));
    }
    let ctx = "shift augmentation";
    let dev = images.device();
    let bi = Tensor::f_arange(b, (Kind::Int64, dev))
        .and_then(|t| t.f_view([b, 1, 1]))
        .ctx(ctx)?;
    let ri = Tensor::from_slice(&rows)
        .f_view([b, side, 1])
        .and_then(|t| t.f_to_device(dev))
        .ctx(ctx)?;
    let ci = Tensor::from_slice(&cols)
        .f_view([b, 1, side])
        .and_then(|t| t.f_to_device(dev))
        .ctx(ctx)?;
    images
        .f_reshape([b, side, side, 3])
        .and_then(|x| x.f_index(&[Some(bi), Some(ri), Some(ci)]))
        .and_then(|x| x.f_reshape(s.as_slice()))
        .ctx(ctx)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn shift_moves_content_and_replicates_the_border() {
        tch::set_num_threads(1);
        let side = 8i64;
        let img = Tensor::arange(side * side, (Kind::Int64, Device::Cpu))
            .view([1, 1, side, side, 1])
            .repeat([1, 2, 1, 1, 3])
            .to_kind(Kind::Uint8);
        let out = shift(&img, 2, 3, 0).unwrap();
        assert_eq!(out.size(), img.size());
        // Every output pixel is an input pixel of a row/column within ±2 (clamped).
        for cam in 0..2 {
            let o = out.int64_value(&[0, cam, 4, 4, 0]);
            let (r, c) = (o / side, o % side);
            assert!((r - 4).abs() <= 2 && (c - 4).abs() <= 2);
        }
        assert!(shift(&img, 0, 3, 0).unwrap().equal(&img));
        assert!(shift(&img, 2, 3, 5)
            .unwrap()
            .equal(&shift(&img, 2, 3, 5).unwrap()));
    }

    proptest! {
        /// Every training frame is drawn exactly once per epoch, and the order depends only on (seed, step).
        #[test]
        fn batches_cover_each_epoch(n in 1usize..60, batch in 1usize..17, seed in 0u64..50, epoch in 0usize..3) {
            let train: Vec<i64> = (0..n as i64).map(|i| i * 3).collect();
            let per = n.div_ceil(batch);
            let mut seen: Vec<i64> = (0..per).flat_map(|k| batch_indices(&train, batch, seed, epoch * per + k)).collect();
            seen.sort_unstable();
            prop_assert_eq!(seen, train.clone());
            prop_assert_eq!(batch_indices(&train, batch, seed, 1), batch_indices(&train, batch, seed, 1));
        }

        /// The split holds out about the asked fraction and never every episode.
        #[test]
        fn split_is_seeded_and_leaves_training_data(n in 1usize..200, f in 0.0f64..0.99, seed in 0u64..20) {
            let v = split(n, f, seed);
            let k = v.iter().filter(|x| **x).count();
            prop_assert!(k < n);
            prop_assert!(k as f64 >= (f * n as f64).ceil().min(n as f64 - 1.0));
            prop_assert_eq!(v, split(n, f, seed));
        }
    }
}
