//! What training reads from a [`FrameSource`]: labels, the episode split, row blocks for the PCA, and
//! the projection of every frame.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Tensor};

use crate::dataset::FrameSource;
use crate::error::{ProbeError, TorchContext};
use crate::model::TargetScaling;
use crate::pca::{Pca, RowSource};
use crate::validate::Targets;

/// Rows per block when streaming features to the PCA and the projection.
const BLOCK_ROWS: usize = 256;

/// Episode ids and padded object positions of every frame (positions in metres, f64).
pub(crate) struct Labels {
    pub(crate) episodes: Vec<u64>,
    /// `n · K · 3`, zeros on padding.
    pub(crate) positions: Vec<f64>,
    /// `n · K`.
    pub(crate) mask: Vec<f32>,
    pub(crate) slots: usize,
}

impl Labels {
    pub(super) fn len(&self) -> usize {
        self.episodes.len()
    }

    /// Per-axis mean and std of real objects in the frames `idx`.
    pub(super) fn scaling(&self, idx: &[i64]) -> TargetScaling {
        let (mut sum, mut sq, mut n) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
        for &f in idx {
            for s in 0..self.slots {
                let j = f as usize * self.slots + s;
                if self.mask[j] > 0.5 {
                    for a in 0..3 {
                        sum[a] += self.positions[j * 3 + a];
                        sq[a] += self.positions[j * 3 + a].powi(2);
                    }
                    n += 1.0;
                }
            }
        }
        let n = n.max(1.0);
        let mean = sum.map(|s| s / n);
        let std =
            std::array::from_fn(|a| (sq[a] / n - mean[a] * mean[a]).max(0.0).sqrt().max(1e-6));
        TargetScaling { mean, std }
    }

    /// Standardised targets and mask on `device`.
    pub(crate) fn tensors(
        &self,
        target: &TargetScaling,
        device: Device,
    ) -> Result<Targets, ProbeError> {
        let n = self.len() as i64;
        let k = self.slots as i64;
        let std_pos: Vec<f32> = self
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if self.mask[i / 3] > 0.5 {
                    ((p - target.mean[i % 3]) / target.std[i % 3]) as f32
                } else {
                    0.0
                }
            })
            .collect();
        let positions = Tensor::from_slice(&std_pos)
            .f_view([n, k, 3])
            .and_then(|t| t.f_to_device(device))
            .ctx("targets")?;
        let mask = Tensor::from_slice(&self.mask)
            .f_view([n, k])
            .and_then(|t| t.f_to_device(device))
            .ctx("mask")?;
        Ok(Targets { positions, mask })
    }
}

/// Reads every frame's labels, checking object counts (≤ K) and finiteness.
pub(crate) fn read_labels(
    source: &mut dyn FrameSource,
    slots: usize,
) -> Result<Labels, ProbeError> {
    let mut labels = Labels {
        episodes: Vec::new(),
        positions: Vec::new(),
        mask: Vec::new(),
        slots,
    };
    source.for_each_frame(&mut |f| {
        if f.positions.len() > slots {
            return Err(ProbeError::shape(
                format!("objects in episode {} step {}", f.episode, f.step),
                format!("at most K = {slots}"),
                f.positions.len(),
            ));
        }
        for s in 0..slots {
            match f.positions.get(s) {
                Some(p) => {
                    if let Some(index) = p.iter().position(|v| !v.is_finite()) {
                        return Err(ProbeError::NonFinite {
                            what: format!("position in episode {} step {}", f.episode, f.step),
                            index,
                        });
                    }
                    labels.positions.extend(p.iter());
                    labels.mask.push(1.0);
                }
                None => {
                    labels.positions.extend([0.0; 3]);
                    labels.mask.push(0.0);
                }
            }
        }
        labels.episodes.push(f.episode);
        Ok(())
    })?;
    if labels.episodes.is_empty() {
        return Err(ProbeError::Empty {
            what: "training source has no frames".into(),
        });
    }
    Ok(labels)
}

/// Marks frames of a seeded random `fraction` of episodes (at least one, never all when there are two
/// or more) as validation.
pub(super) fn split_by_episode(episodes: &[u64], fraction: f64, seed: u64) -> Vec<bool> {
    let mut unique: Vec<u64> = episodes.to_vec();
    unique.sort_unstable();
    unique.dedup();
    let mut val_count = (fraction * unique.len() as f64).round() as usize;
    if fraction > 0.0 && unique.len() >= 2 {
        val_count = val_count.clamp(1, unique.len() - 1);
    }
    unique.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut val = unique[..val_count.min(unique.len())].to_vec();
    val.sort_unstable();
    episodes
        .iter()
        .map(|e| val.binary_search(e).is_ok())
        .collect()
}

/// Which split a frame is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Split {
    Train,
    Val,
    Test,
}

/// Splits by episode: validation is [`split_by_episode`]'s (so a run without a test split splits exactly as
/// before there was one), then a seeded `test_fraction` of the remaining episodes (at least one, never all
/// when two or more remain) is the test split.
pub(super) fn split_three(
    episodes: &[u64],
    val_fraction: f64,
    test_fraction: f64,
    seed: u64,
) -> Vec<Split> {
    let is_val = split_by_episode(episodes, val_fraction, seed);
    let rest: Vec<u64> = episodes
        .iter()
        .zip(&is_val)
        .filter(|(_, v)| !**v)
        .map(|(e, _)| *e)
        .collect();
    let mut is_test = split_by_episode(&rest, test_fraction, seed ^ 0x7e57_05e7).into_iter();
    is_val
        .iter()
        .map(|&v| {
            if v {
                Split::Val
            } else if is_test.next().unwrap_or(false) {
                Split::Test
            } else {
                Split::Train
            }
        })
        .collect()
}

/// The features of the frames flagged `keep`, as a [`RowSource`] in blocks.
pub(super) struct SplitRows<'a> {
    pub(super) source: &'a mut dyn FrameSource,
    pub(super) keep: Vec<bool>,
}

impl RowSource for SplitRows<'_> {
    fn dim(&self) -> usize {
        self.source.feature_dim()
    }

    fn for_each_block(
        &mut self,
        f: &mut dyn FnMut(&[f32]) -> Result<(), ProbeError>,
    ) -> Result<(), ProbeError> {
        let d = self.source.feature_dim();
        let mut buf = Vec::with_capacity(BLOCK_ROWS * d);
        let mut i = 0usize;
        let keep = &self.keep;
        self.source.for_each_frame(&mut |fr| {
            if keep.get(i).copied().unwrap_or(false) {
                if fr.features.len() != d {
                    return Err(ProbeError::shape(
                        format!("features of frame {i}"),
                        d,
                        fr.features.len(),
                    ));
                }
                buf.extend_from_slice(fr.features);
                if buf.len() == BLOCK_ROWS * d {
                    f(&buf)?;
                    buf.clear();
                }
            }
            i += 1;
            Ok(())
        })?;
        if i != self.keep.len() {
            // The source changed between passes (frames appended, or a non-deterministic source).
            return Err(ProbeError::shape(
                "frames in a later pass over the source",
                self.keep.len(),
                i,
            ));
        }
        if !buf.is_empty() {
            f(&buf)?;
        }
        Ok(())
    }
}

/// Projects every frame: `[n, d_pca]` scaled PCA features on the PCA's device.
pub(crate) fn project_all(
    source: &mut dyn FrameSource,
    pca: &Pca,
    input_scale: f64,
    frames: usize,
) -> Result<Tensor, ProbeError> {
    let _guard = tch::no_grad_guard();
    let device = pca.mean().device();
    let mut parts = Vec::new();
    let mut rows = SplitRows {
        keep: vec![true; frames],
        source,
    };
    rows.for_each_block(&mut |block| {
        let d = pca.input_dim();
        let x = Tensor::from_slice(block)
            .f_view([(block.len() / d) as i64, d as i64])
            .and_then(|x| x.f_to_device(device))
            .ctx("project")?;
        parts.push(
            pca.transform(&x)?
                .f_mul_scalar(input_scale)
                .ctx("project")?,
        );
        Ok(())
    })?;
    Tensor::f_cat(&parts, 0)
        .and_then(|t| t.f_to_kind(Kind::Float))
        .ctx("project")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn without_a_test_fraction_the_split_is_the_validation_split_of_before() {
        let episodes: Vec<u64> = (0..40).flat_map(|e| [e, e, e]).collect();
        let old = split_by_episode(&episodes, 0.1, 7);
        let new = split_three(&episodes, 0.1, 0.0, 7);
        assert!(old
            .iter()
            .zip(&new)
            .all(|(&v, &s)| (s == Split::Val) == v && s != Split::Test));
    }

    #[test]
    fn the_test_split_takes_its_share_of_the_episodes_validation_left() {
        let episodes: Vec<u64> = (0..20).flat_map(|e| [e; 5]).collect();
        let s = split_three(&episodes, 0.1, 0.25, 3);
        let count = |want| {
            let mut e: Vec<u64> = episodes
                .iter()
                .zip(&s)
                .filter(|(_, &x)| x == want)
                .map(|(e, _)| *e)
                .collect();
            e.dedup();
            e.len()
        };
        // 2 of 20 episodes validate; a quarter of the other 18, rounded, test.
        assert_eq!(
            (count(Split::Val), count(Split::Test), count(Split::Train)),
            (2, 5, 13)
        );
    }

    proptest! {
        /// Frames of one episode never straddle two splits, and no split is empty of episodes it was given
        /// a share of while others remain.
        #[test]
        fn episodes_never_straddle_splits(lens in proptest::collection::vec(1usize..6, 3..30),
                                          val in 0.05f64..0.4, test in 0.05f64..0.4, seed in 0u64..1000) {
            let episodes: Vec<u64> = lens.iter().enumerate().flat_map(|(e, &n)| vec![e as u64; n]).collect();
            let s = split_three(&episodes, val, test, seed);
            let mut of = std::collections::HashMap::new();
            for (e, x) in episodes.iter().zip(&s) {
                prop_assert_eq!(*of.entry(*e).or_insert(*x), *x);
            }
            prop_assert!(s.contains(&Split::Val) && s.contains(&Split::Test) && s.contains(&Split::Train));
        }
    }
}
