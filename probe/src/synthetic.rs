//! Synthetic frames with a known answer, for tests, examples and benchmarks (not a model of any policy).
//!
//! Each frame holds `1..=K` objects of distinct types drawn from `K` types, at uniform positions in a
//! LIBERO-sized workspace. Each object adds a fixed random nonlinear signature of its position to the
//! features, as objects superpose in image tokens:
//! `x = Σ_t present_t · A_t tanh(W_t p̃_t + b_t) / √(K·H) + σ ε`, with `p̃` the position rescaled to
//! `[-1, 1]`, `W_t` `H × 3`, `A_t` `d × H`. The ground-truth list of each frame is shuffled, so slot order
//! carries no information and the probe has to learn a set.
//!
//! [`SyntheticScenes`] and [`hidden_state_for`] are plain Rust; [`random_probe`] builds a libtorch probe and
//! needs the `torch` feature.

use nalgebra::Point3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
#[cfg(feature = "torch")]
use tch::{Kind, Tensor};

#[cfg(feature = "torch")]
use crate::config::ProbeConfig;
use crate::dataset::MemoryFrame;
use crate::error::ProbeError;
#[cfg(feature = "torch")]
use crate::error::TorchContext;
use crate::hidden::{HiddenState, ImageTokens, TokenLayout};
#[cfg(feature = "torch")]
use crate::mlp::ProbeMlp;
#[cfg(feature = "torch")]
use crate::model::{TargetScaling, TrainedProbe};
#[cfg(feature = "torch")]
use crate::pca::Pca;

/// Settings of [`SyntheticScenes`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SyntheticConfig {
    /// Feature length `d`. Default 64.
    pub feature_dim: usize,
    /// Object types, and the most objects per frame (`K`). Default 4.
    pub slots: usize,
    /// Width `H` of each object type's random signature (`K·H` signal dimensions in all). Default 4.
    pub hidden: usize,
    /// Standard deviation of additive feature noise. Default 0.01.
    pub noise: f64,
    /// Gain of `W_t` (larger = more saturated, more nonlinear). Default 1.0.
    pub gain: f64,
    /// Lower corner of the workspace, metres. Default (−0.3, −0.3, 0.8).
    pub lo: [f64; 3],
    /// Upper corner of the workspace, metres. Default (0.3, 0.3, 1.1).
    pub hi: [f64; 3],
    /// When set, each object type lives in its own box of this half-extent (metres) around a centre
    /// drawn once from the workspace, as LIBERO places each object in its own init region; when `None`,
    /// every type ranges over the whole workspace (a harder problem: slots then specialise by region, not
    /// type). Default `Some([0.1, 0.1, 0.05])`.
    pub region_half_extent: Option<[f64; 3]>,
    /// Seed of the map and the regions. Default 7.
    pub seed: u64,
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        Self {
            feature_dim: 64,
            slots: 4,
            hidden: 4,
            noise: 0.01,
            gain: 1.0,
            lo: [-0.3, -0.3, 0.8],
            hi: [0.3, 0.3, 1.1],
            region_half_extent: Some([0.1, 0.1, 0.05]),
            seed: 7,
        }
    }
}

/// A fixed random scene-to-feature map.
#[derive(Debug)]
pub struct SyntheticScenes {
    config: SyntheticConfig,
    /// `W_t` of every type stacked, `[K·H, 3]` row-major: row `t·H + j` is hidden unit `j` of type `t`.
    w1: Vec<f32>,
    /// `b_t` of every type stacked, `[K·H]`.
    b1: Vec<f32>,
    /// `A_t` of every type side by side, `[d, K·H]` row-major.
    w2: Vec<f32>,
    /// Per type: the box `(lo, hi)` its positions are drawn from.
    regions: Vec<([f64; 3], [f64; 3])>,
}

fn normals(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<f32> {
    (0..n)
        .map(|_| (scale * Distribution::<f64>::sample(&StandardNormal, rng)) as f32)
        .collect()
}

impl SyntheticScenes {
    /// Draws the map from `config.seed`.
    pub fn new(config: SyntheticConfig) -> Result<Self, ProbeError> {
        if config.feature_dim == 0 || config.slots == 0 || config.hidden == 0 {
            return Err(ProbeError::config(
                "synthetic",
                "feature_dim, slots and hidden must be positive",
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let kh = config.slots * config.hidden;
        // W_t for every type stacked: row t·H + j is hidden unit j of type t.
        let w1 = normals(&mut rng, kh * 3, config.gain / 3f64.sqrt());
        let b1 = normals(&mut rng, kh, 0.5);
        let w2 = normals(&mut rng, kh * config.feature_dim, 1.0);
        let regions = (0..config.slots)
            .map(|_| match config.region_half_extent {
                Some(e) => {
                    let c: [f64; 3] = std::array::from_fn(|a| {
                        let (lo, hi) = (config.lo[a] + e[a], config.hi[a] - e[a]);
                        if lo < hi {
                            rng.random_range(lo..hi)
                        } else {
                            0.5 * (config.lo[a] + config.hi[a])
                        }
                    });
                    (
                        std::array::from_fn(|a| c[a] - e[a]),
                        std::array::from_fn(|a| c[a] + e[a]),
                    )
                }
                None => (config.lo, config.hi),
            })
            .collect();
        Ok(Self {
            config,
            w1,
            b1,
            w2,
            regions,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SyntheticConfig {
        &self.config
    }

    /// Noise-free features of frames given as `(type, position)` lists (types `< K`, distinct per frame).
    pub fn features(&self, frames: &[Vec<(usize, Point3<f64>)>]) -> Result<Vec<f32>, ProbeError> {
        let (k, hw, d) = (
            self.config.slots,
            self.config.hidden,
            self.config.feature_dim,
        );
        let kh = k * hw;
        let norm = (kh as f64).sqrt() as f32;
        let mut out = Vec::with_capacity(frames.len() * d);
        // Per frame: the hidden units `present_t · tanh(W_t p̃_t + b_t)` of every type (zeros when absent).
        let mut h = vec![0.0f32; kh];
        for objs in frames {
            h.fill(0.0);
            for &(t, p) in objs {
                if t >= k {
                    return Err(ProbeError::shape(
                        "synthetic object type",
                        format!("< {k}"),
                        t,
                    ));
                }
                let z: [f32; 3] = std::array::from_fn(|a| {
                    let (lo, hi) = (self.config.lo[a], self.config.hi[a]);
                    (2.0 * (p[a] - lo) / (hi - lo) - 1.0) as f32
                });
                let units = t * hw..(t + 1) * hw;
                let weights = self.w1[units.start * 3..units.end * 3].chunks_exact(3);
                for ((unit, w), b) in h[units.clone()]
                    .iter_mut()
                    .zip(weights)
                    .zip(&self.b1[units])
                {
                    *unit = (z[0] * w[0] + z[1] * w[1] + z[2] * w[2] + b).tanh();
                }
            }
            out.extend(
                self.w2
                    .chunks_exact(kh)
                    .map(|row| row.iter().zip(&h).map(|(a, x)| a * x).sum::<f32>() / norm),
            );
        }
        Ok(out)
    }

    /// `frames` noisy frames from `seed`, `frames_per_episode` consecutive frames per episode id.
    pub fn sample(
        &self,
        frames: usize,
        frames_per_episode: usize,
        seed: u64,
    ) -> Result<Vec<MemoryFrame>, ProbeError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let k = self.config.slots;
        let mut scenes = Vec::with_capacity(frames);
        for _ in 0..frames {
            let m = rng.random_range(1..=k);
            let mut types: Vec<usize> = (0..k).collect();
            types.shuffle(&mut rng);
            let objs: Vec<(usize, Point3<f64>)> = types[..m]
                .iter()
                .map(|&t| {
                    let (lo, hi) = self.regions[t];
                    let p = std::array::from_fn(|a| {
                        if lo[a] < hi[a] {
                            rng.random_range(lo[a]..hi[a])
                        } else {
                            lo[a]
                        }
                    });
                    (t, Point3::from(p))
                })
                .collect();
            scenes.push(objs);
        }
        let clean = self.features(&scenes)?;
        let d = self.config.feature_dim;
        let noise = normals(&mut rng, clean.len(), self.config.noise);
        Ok(scenes
            .into_iter()
            .enumerate()
            .map(|(i, objs)| MemoryFrame {
                episode: (i / frames_per_episode.max(1)) as u64,
                step: (i % frames_per_episode.max(1)) as u32,
                // `types` was shuffled, so this order is random with respect to type.
                positions: objs.iter().map(|(_, p)| *p).collect(),
                features: clean[i * d..(i + 1) * d]
                    .iter()
                    .zip(&noise[i * d..(i + 1) * d])
                    .map(|(c, e)| c + e)
                    .collect(),
            })
            .collect())
    }
}

/// A hidden state whose `ImgSpatial { grid }` pooling is exactly `features` (each grid cell's `2×2`
/// patch tokens all equal that cell's slice), followed by `language` tokens of zeros.
pub fn hidden_state_for(
    features: &[f32],
    grid: usize,
    language: usize,
) -> Result<HiddenState, ProbeError> {
    let cells = grid * grid;
    if cells == 0 || !features.len().is_multiple_of(cells) {
        return Err(ProbeError::shape(
            "features for a token grid",
            format!("a multiple of {cells}"),
            features.len(),
        ));
    }
    let dim = features.len() / cells;
    let side = 2 * grid;
    let mut data = Vec::with_capacity((side * side + language) * dim);
    for r in 0..side {
        for c in 0..side {
            let cell = (r / 2) * grid + c / 2;
            data.extend_from_slice(&features[cell * dim..(cell + 1) * dim]);
        }
    }
    data.resize((side * side + language) * dim, 0.0);
    let layout = TokenLayout {
        images: vec![ImageTokens {
            start: 0,
            rows: side,
            cols: side,
        }],
        language: (language > 0).then_some((side * side, language)),
    };
    HiddenState::new(side * side + language, dim, data, layout)
}

/// An untrained probe of the given shape with random PCA axes and freshly initialised MLP weights, for
/// benchmarks (its outputs mean nothing). Deterministic for a given `seed`. Needs the `torch` feature.
#[cfg(feature = "torch")]
pub fn random_probe(
    config: &ProbeConfig,
    feature_dim: usize,
    device: tch::Device,
    seed: u64,
) -> Result<TrainedProbe, ProbeError> {
    config.validate()?;
    let (k, d) = (config.pca.n_components as i64, feature_dim as i64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let comps = normals(
        &mut rng,
        config.pca.n_components * feature_dim,
        1.0 / (feature_dim as f64).sqrt(),
    );
    let comps = Tensor::from_slice(&comps)
        .f_view([k, d])
        .and_then(|t| t.f_to_device(device))
        .ctx("random PCA")?;
    let mean = Tensor::f_zeros([d], (Kind::Float, device)).ctx("random PCA")?;
    let pca = Pca::from_tensors(mean, comps, vec![1.0; config.pca.n_components])?;
    tch::manual_seed(seed as i64);
    let mlp = ProbeMlp::new(config.pca.n_components, &config.mlp, device)?;
    let target = TargetScaling {
        mean: [0.0, 0.0, 0.9],
        std: [0.2, 0.2, 0.1],
    };
    TrainedProbe::from_parts(config.clone(), pca, 1.0, target, mlp)
}
