//! The rank checks of [`Pca::fit`](super::Pca::fit): data with fewer independent directions than the
//! components asked for are an error naming the rank, not a libtorch failure in `linalg.eigh` (which a
//! constant `BᵀB` can trigger) nor components made of rounding noise.

use tch::{Device, Tensor};

use crate::error::{ProbeError, TorchContext};

/// Rejects `BᵀB` with no variance at all (every row equal to the mean) before `linalg.eigh` sees it, and a
/// non-finite one (which only an upstream numerical failure could give).
pub(super) fn check_variance(gb: &Tensor, n: usize, d: usize, k: usize) -> Result<(), ProbeError> {
    let trace = gb.f_trace().ctx("pca BᵀB")?.double_value(&[]);
    if !trace.is_finite() {
        return Err(ProbeError::NonFinite {
            what: "pca BᵀB (projected data)".into(),
            index: 0,
        });
    }
    if trace <= 0.0 {
        return Err(ProbeError::Rank {
            rows: n,
            dim: d,
            rank: 0,
            n_components: k,
        });
    }
    Ok(())
}

/// Counts the eigenvalues of `BᵀB` (squared singular values, ascending) above `λ_max · (√max(n, d) · ε_f32)²`
/// and rejects fewer than `k`.
pub(super) fn check_rank(evals: &Tensor, n: usize, d: usize, k: usize) -> Result<(), ProbeError> {
    let lambdas =
        Vec::<f64>::try_from(evals.f_to_device(Device::Cpu).ctx("pca S")?).ctx("pca S")?;
    let max = lambdas.iter().copied().fold(0.0f64, f64::max);
    let floor = (n.max(d) as f64).sqrt() * f64::from(f32::EPSILON);
    let tol = max * floor * floor;
    let rank = lambdas.iter().filter(|l| **l > tol).count();
    if rank < k {
        return Err(ProbeError::Rank {
            rows: n,
            dim: d,
            rank,
            n_components: k,
        });
    }
    Ok(())
}
