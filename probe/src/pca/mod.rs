//! PCA by seeded randomized SVD over data streamed in row blocks (§3.2: 65,536-d pooled features → 1024).
//!
//! The algorithm is sklearn's `randomized_svd` (Halko, Martinsson & Tropp 2011, Alg. 4.4) on the centred
//! data matrix `M` (`n × d`): `l = n_components + n_oversamples` Gaussian test vectors, `n_iter` power
//! iterations (`auto`: 7 when `n_components < 0.1·min(n, d)`, else 4, as sklearn), each followed by a QR
//! normalisation, then an exact SVD of the projection. `torch.pca_lowrank`'s defaults (`q = 6`, `niter = 2`)
//! are not used.
//!
//! Streaming changes only the order of operations, not the result: the data arrive as row blocks through
//! [`RowSource`], and nothing `n × d` is ever held. One pass computes the mean; each power iteration is *one*
//! pass that accumulates both `Z = Mᵀ(MQ)` (`d × l`) and the Gram matrix `G = (MQ)ᵀ(MQ)` (`l × l`, f64). The
//! normalisation sklearn applies to `Y = MQ` (its QR, `Y = Q_Y R`) is applied implicitly as
//! `MᵀQ_Y = Z R⁻¹` with `R` the Cholesky factor of `G` (so `Y` itself is never stored), and `Q ← qr(Z R⁻¹)`.
//! The final pass accumulates `BᵀB` for `B = MQ` and takes its eigendecomposition in f64, which gives the
//! singular values and right singular vectors `V = Q W`. Total passes: `n_iter + 2`. Signs are fixed so the
//! largest-magnitude loading of each component is positive (sklearn's `svd_flip` on `V`).
//!
//! [`RowSource`], [`SliceRows`] and [`PcaConfig`] are always available; [`Pca`] itself (fitting and
//! transforms, on libtorch) needs the `torch` feature.

#[cfg(feature = "torch")]
use rand::SeedableRng;
#[cfg(feature = "torch")]
use rand_chacha::ChaCha8Rng;
#[cfg(feature = "torch")]
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
#[cfg(feature = "torch")]
use tch::{Device, Kind, Tensor};

use crate::error::ProbeError;
#[cfg(feature = "torch")]
use crate::error::{check_finite, TorchContext};

/// Data that can be read, in full, more than once, as blocks of rows.
pub trait RowSource {
    /// Width of each row.
    fn dim(&self) -> usize;
    /// Makes one full pass over the data, calling `f` with consecutive row-major blocks
    /// (`len = rows · dim`). Every pass must yield the same rows in the same order.
    fn for_each_block(
        &mut self,
        f: &mut dyn FnMut(&[f32]) -> Result<(), ProbeError>,
    ) -> Result<(), ProbeError>;
}

/// A [`RowSource`] over a row-major matrix already in memory, in blocks of `block_rows`.
#[derive(Debug, Clone, Copy)]
pub struct SliceRows<'a> {
    data: &'a [f32],
    dim: usize,
    block_rows: usize,
}

impl<'a> SliceRows<'a> {
    /// Wraps `data` (`len` a multiple of `dim`) to be read `block_rows` rows at a time.
    pub fn new(data: &'a [f32], dim: usize, block_rows: usize) -> Result<Self, ProbeError> {
        if dim == 0 || !data.len().is_multiple_of(dim) {
            return Err(ProbeError::shape(
                "SliceRows data",
                format!("a multiple of dim {dim}"),
                data.len(),
            ));
        }
        Ok(Self {
            data,
            dim,
            block_rows: block_rows.max(1),
        })
    }
}

impl RowSource for SliceRows<'_> {
    fn dim(&self) -> usize {
        self.dim
    }

    fn for_each_block(
        &mut self,
        f: &mut dyn FnMut(&[f32]) -> Result<(), ProbeError>,
    ) -> Result<(), ProbeError> {
        self.data.chunks(self.block_rows * self.dim).try_for_each(f)
    }
}

/// Settings of [`Pca::fit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PcaConfig {
    /// Output dimension `d_pca`. Default 1024 (the paper).
    pub n_components: usize,
    /// Extra test vectors beyond `n_components`. Default 10 (sklearn).
    pub n_oversamples: usize,
    /// Power iterations; `None` picks sklearn's rule (7 if `n_components < 0.1·min(n, d)`, else 4).
    pub n_iter: Option<usize>,
    /// Seed of the Gaussian test matrix (ChaCha8). Default 0.
    pub seed: u64,
}

impl Default for PcaConfig {
    fn default() -> Self {
        Self {
            n_components: 1024,
            n_oversamples: 10,
            n_iter: None,
            seed: 0,
        }
    }
}

/// A fitted PCA: `transform(x) = (x − mean) · componentsᵀ`.
#[cfg(feature = "torch")]
#[derive(Debug)]
pub struct Pca {
    mean: Tensor,
    components: Tensor,
    mean_proj: Tensor,
    explained_variance: Vec<f64>,
}

#[cfg(feature = "torch")]
impl Pca {
    /// Fits `config.n_components` principal components of the rows of `source`, computing on `device`.
    ///
    /// # Errors
    /// [`ProbeError::Rank`] when the data have fewer independent directions than `n_components`: singular
    /// values at or below `σ_max · √max(n, d) · ε_f32` (the float32 rounding floor of the streamed products)
    /// do not count. A deficiency hidden under larger rounding noise (rows with a large common offset) is
    /// not detected; the trailing components are then noise directions, as sklearn returns them.
    /// [`ProbeError::Config`] for `n_components` outside `1..=min(n, d)`, [`ProbeError::NonFinite`] for a
    /// NaN or infinite input.
    pub fn fit(
        source: &mut dyn RowSource,
        config: &PcaConfig,
        device: Device,
    ) -> Result<Self, ProbeError> {
        let d = source.dim();
        let (mean, n) = column_mean(source)?;
        let k = config.n_components;
        if k == 0 || k > n.min(d) {
            return Err(ProbeError::config(
                "n_components",
                format!("{k} must be in 1..={} (min(n, d))", n.min(d)),
            ));
        }
        let l = (k + config.n_oversamples).min(n.min(d));
        let n_iter = config
            .n_iter
            .unwrap_or(if (k as f64) < 0.1 * n.min(d) as f64 {
                7
            } else {
                4
            });
        let di = d as i64;
        let li = l as i64;
        let mean_t = Tensor::from_slice(&mean)
            .f_to_device(device)
            .ctx("pca mean")?;

        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let omega: Vec<f32> = (0..d * l)
            .map(|_| Distribution::<f32>::sample(&StandardNormal, &mut rng))
            .collect();
        let mut q = Tensor::from_slice(&omega)
            .f_view([di, li])
            .and_then(|t| t.f_to_device(device))
            .ctx("omega")?;
        let _guard = tch::no_grad_guard();
        for _ in 0..n_iter {
            let mut z = Tensor::f_zeros([di, li], (Kind::Float, device)).ctx("pca Z")?;
            let mut g = Tensor::f_zeros([li, li], (Kind::Double, device)).ctx("pca G")?;
            source.for_each_block(&mut |block| {
                let xc = centred_block(block, d, &mean_t)?;
                let y = xc.f_matmul(&q).ctx("pca Y")?;
                // In place: no d×l temporary per block.
                let _ = z.f_addmm_(&xc.f_tr()?, &y).ctx("pca Z")?;
                let y64 = y.f_to_kind(Kind::Double).ctx("pca G")?;
                let _ = g.f_addmm_(&y64.f_tr()?, &y64).ctx("pca G")?;
                Ok(())
            })?;
            q = normalise(&z, &g)?;
        }
        let mut gb = Tensor::f_zeros([li, li], (Kind::Double, device)).ctx("pca BᵀB")?;
        source.for_each_block(&mut |block| {
            let b64 = centred_block(block, d, &mean_t)?
                .f_matmul(&q)
                .and_then(|b| b.f_to_kind(Kind::Double))
                .ctx("pca B")?;
            let _ = gb.f_addmm_(&b64.f_tr()?, &b64).ctx("pca BᵀB")?;
            Ok(())
        })?;
        rank::check_variance(&gb, n, d, k)?;
        let (evals, evecs) = gb.f_linalg_eigh("L").ctx("pca eigh")?;
        rank::check_rank(&evals, n, d, k)?;
        // eigh sorts ascending: the top k are the last k columns, reversed.
        let top = Tensor::f_arange_start_step(li - 1, li - 1 - k as i64, -1, (Kind::Int64, device))
            .ctx("pca top")?;
        let w = evecs
            .f_index_select(1, &top)
            .and_then(|w| w.f_to_kind(Kind::Float))
            .ctx("pca W")?;
        let components = q
            .f_matmul(&w)
            .and_then(|v| v.f_tr()?.f_contiguous())
            .ctx("pca V")?;
        let components = flip_signs(&components)?;
        let lambdas = Vec::<f64>::try_from(
            evals
                .f_index_select(0, &top)
                .and_then(|e| e.f_to_device(Device::Cpu))
                .ctx("pca S")?,
        )
        .ctx("pca S")?;
        let denom = (n.max(2) - 1) as f64;
        let explained_variance = lambdas.iter().map(|s2| s2.max(0.0) / denom).collect();
        Self::assemble(mean_t, components, explained_variance)
    }

    /// Rebuilds a PCA from its stored parts (`mean`: `[d]`, `components`: `[k, d]`, both f32).
    pub fn from_tensors(
        mean: Tensor,
        components: Tensor,
        explained_variance: Vec<f64>,
    ) -> Result<Self, ProbeError> {
        let (ms, cs) = (mean.size(), components.size());
        if ms.len() != 1
            || cs.len() != 2
            || cs[1] != ms[0]
            || cs[0] as usize != explained_variance.len()
        {
            return Err(ProbeError::shape(
                "pca parts",
                "mean [d], components [k, d], k variances",
                format!(
                    "mean {ms:?}, components {cs:?}, {} variances",
                    explained_variance.len()
                ),
            ));
        }
        Self::assemble(mean, components, explained_variance)
    }

    fn assemble(
        mean: Tensor,
        components: Tensor,
        explained_variance: Vec<f64>,
    ) -> Result<Self, ProbeError> {
        let mean_proj = mean
            .f_matmul(&components.f_tr().ctx("pca")?)
            .ctx("pca mean projection")?;
        Ok(Self {
            mean,
            components,
            mean_proj,
            explained_variance,
        })
    }

    /// Input width `d`.
    pub fn input_dim(&self) -> usize {
        self.mean.size()[0] as usize
    }

    /// Output width `k`.
    pub fn n_components(&self) -> usize {
        self.components.size()[0] as usize
    }

    /// Column means, `[d]`.
    pub fn mean(&self) -> &Tensor {
        &self.mean
    }

    /// Principal axes, `[k, d]`, ordered by decreasing variance.
    pub fn components(&self) -> &Tensor {
        &self.components
    }

    /// Variance of the data along each component (sample variance, `n − 1`).
    pub fn explained_variance(&self) -> &[f64] {
        &self.explained_variance
    }

    /// Projects `[B, d]` (or `[d]`) rows to `[B, k]` (or `[k]`) on the PCA's device.
    pub fn transform(&self, x: &Tensor) -> Result<Tensor, ProbeError> {
        let s = x.size();
        let d = self.input_dim() as i64;
        if s.last() != Some(&d) || s.len() > 2 {
            return Err(ProbeError::shape(
                "pca input",
                format!("[B, {d}] or [{d}]"),
                format!("{s:?}"),
            ));
        }
        // x·Cᵀ − mean·Cᵀ: avoids materialising x − mean and reads C once, the bandwidth floor.
        x.f_matmul(&self.components.f_tr().ctx("pca")?)
            .and_then(|y| y.f_sub(&self.mean_proj))
            .ctx("pca transform")
    }

    /// Moves the PCA to `device`.
    pub fn to_device(&self, device: Device) -> Result<Self, ProbeError> {
        let mv = |t: &Tensor| t.f_to_device(device).ctx("pca to device");
        Ok(Self {
            mean: mv(&self.mean)?,
            components: mv(&self.components)?,
            mean_proj: mv(&self.mean_proj)?,
            explained_variance: self.explained_variance.clone(),
        })
    }
}

/// One pass: column means in f64 and the row count; rejects non-finite values and ragged blocks.
#[cfg(feature = "torch")]
fn column_mean(source: &mut dyn RowSource) -> Result<(Vec<f32>, usize), ProbeError> {
    let d = source.dim();
    if d == 0 {
        return Err(ProbeError::shape("pca rows", "dim ≥ 1", 0));
    }
    let mut acc = vec![0.0f64; d];
    let mut n = 0usize;
    source.for_each_block(&mut |block| {
        if !block.len().is_multiple_of(d) {
            return Err(ProbeError::shape(
                "pca row block",
                format!("a multiple of {d}"),
                block.len(),
            ));
        }
        check_finite(&format!("pca rows from row {n}"), block)?;
        for row in block.chunks(d) {
            for (a, v) in acc.iter_mut().zip(row) {
                *a += f64::from(*v);
            }
        }
        n += block.len() / d;
        Ok(())
    })?;
    if n == 0 {
        return Err(ProbeError::Empty {
            what: "pca input has no rows".into(),
        });
    }
    Ok((acc.iter().map(|a| (a / n as f64) as f32).collect(), n))
}

#[cfg(feature = "torch")]
fn centred_block(block: &[f32], d: usize, mean: &Tensor) -> Result<Tensor, ProbeError> {
    if !block.len().is_multiple_of(d) {
        return Err(ProbeError::shape(
            "pca row block",
            format!("a multiple of {d}"),
            block.len(),
        ));
    }
    Tensor::from_slice(block)
        .f_view([(block.len() / d) as i64, d as i64])
        .and_then(|x| x.f_to_device(mean.device())?.f_sub(mean))
        .ctx("pca block")
}

/// `qr(Z R⁻¹)` with `RᵀR = G` (Cholesky, f64): sklearn's QR normalisation of `MQ` applied implicitly.
/// A rank-deficient `G` (fewer informative directions than `l`) gets a relative jitter; if even that fails,
/// `qr(Z)` spans the same space.
#[cfg(feature = "torch")]
fn normalise(z: &Tensor, g: &Tensor) -> Result<Tensor, ProbeError> {
    let l = g.size()[0];
    let trace = g.f_trace().ctx("pca G")?.double_value(&[]);
    // No variance along Q (constant data): nothing to scale, and a Cholesky factor of the bare jitter would
    // underflow to zero in f32 and turn Z R⁻¹ into NaN.
    if !(trace.is_finite() && trace > 0.0) {
        let (q, _) = Tensor::f_linalg_qr(z, "reduced").ctx("pca QR")?;
        return Ok(q);
    }
    let jitter = 1e-12 * trace / l as f64;
    let eye = Tensor::f_eye(l, (Kind::Double, g.device())).ctx("pca G")?;
    let scaled = match g
        .f_add(&eye.f_mul_scalar(jitter).ctx("pca G")?)
        .and_then(|gj| gj.f_linalg_cholesky(true))
    {
        Ok(r) => {
            let r32 = r.f_to_kind(Kind::Float).ctx("pca R")?;
            let s = r32
                .f_linalg_solve_triangular(z, true, false, false)
                .ctx("pca Z R⁻¹")?;
            // A factor too small for f32 gives inf or NaN: qr(Z) spans the same space.
            let finite = s
                .f_isfinite()
                .and_then(|f| f.f_all())
                .ctx("pca Z R⁻¹")?
                .int64_value(&[])
                != 0;
            if finite {
                s
            } else {
                z.shallow_clone()
            }
        }
        Err(_) => z.shallow_clone(),
    };
    let (q, _) = Tensor::f_linalg_qr(&scaled, "reduced").ctx("pca QR")?;
    Ok(q)
}

/// Makes the largest-magnitude entry of each row of `[k, d]` positive.
#[cfg(feature = "torch")]
fn flip_signs(components: &Tensor) -> Result<Tensor, ProbeError> {
    let idx = components
        .f_abs()
        .and_then(|a| a.f_argmax(1, true))
        .ctx("svd_flip")?;
    let signs = components
        .f_gather(1, &idx, false)
        .and_then(|v| v.f_sign())
        .ctx("svd_flip")?;
    // A zero row has sign 0: keep it as it is rather than zeroing it.
    let signs = signs
        .f_where_scalarother(&signs.f_ne(0.0).ctx("svd_flip")?, 1.0)
        .ctx("svd_flip")?;
    components.f_mul(&signs).ctx("svd_flip")
}

#[cfg(feature = "torch")]
mod rank;
#[cfg(all(test, feature = "torch"))]
mod tests;
