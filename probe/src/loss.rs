//! The Hungarian matching loss of §3.2, Eq. 1, and the exact per-frame assignment behind it.
//!
//! For frame `n` with ground truth padded to `K` slots (mask `m_i`), predicted positions `p̂_k` and
//! confidence logits `z_k` (`c_k = sigmoid(z_k)`), the matching cost of giving ground-truth slot `i` to
//! predicted slot `k` is
//!
//! `C[i][k] = m_i ‖p̂_k − p_i‖² + β BCE(c_k, m_i)`, with `BCE(c, m) = m·softplus(−z) + (1−m)·softplus(z)`.
//!
//! The bracket of Eq. 1 for a permutation `σ` is exactly `Σ_i C[i][σ(i)]` (the position term only counts
//! real objects because `m_i = 0` on padding; the BCE term counts every slot). So the cost the assignment
//! minimises *is* the per-frame loss: `min_σ [·] = Σ_i C[i][σ*(i)]` for the matched `σ*`, and recomputing
//! the loss with autograd at `σ*` gives the value of Eq. 1 and its (sub)gradient, with no gradient through
//! the discrete choice (it is piecewise constant).
//!
//! [`optimal_assignment`] needs no libtorch; [`hungarian_loss`] (on tensors, with autograd) needs the
//! `torch` feature.

use pathfinding::prelude::{kuhn_munkres_min, Matrix};
#[cfg(feature = "torch")]
use tch::{Kind, Tensor};

use crate::error::ProbeError;
#[cfg(feature = "torch")]
use crate::error::TorchContext;

/// Fixed-point range for the integer assignment solver: total cost of a frame maps into `0..=2^40`,
/// far from `i64` overflow, with rounding (≤ `K / 2^41` of the largest cost) far below f32 resolution.
const FIXED_POINT_RANGE: f64 = (1u64 << 40) as f64;

/// The minimum-cost perfect assignment of an `n × n` cost matrix (row-major): `assignment[row] = column`.
///
/// Solved exactly by Kuhn–Munkres on costs scaled to fixed point per matrix. Costs must be finite
/// (a non-finite entry is an error, never an infinite pad).
pub fn optimal_assignment(cost: &[f64], n: usize) -> Result<Vec<usize>, ProbeError> {
    if cost.len() != n * n {
        return Err(ProbeError::shape(
            "cost matrix",
            format!("{n}×{n}"),
            cost.len(),
        ));
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    if let Some(index) = cost.iter().position(|c| !c.is_finite()) {
        return Err(ProbeError::NonFinite {
            what: "matching cost".into(),
            index,
        });
    }
    // Shifting all costs by a constant does not change the optimal assignment; it keeps them ≥ 0.
    let lo = cost.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = cost.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let scale = FIXED_POINT_RANGE / (span * n as f64);
    let weights: Vec<i64> = cost
        .iter()
        .map(|c| ((c - lo) * scale).round() as i64)
        .collect();
    let matrix = Matrix::from_vec(n, n, weights)
        .map_err(|e| ProbeError::shape("cost matrix", format!("{n}×{n}"), format!("{e:?}")))?;
    let (_, assignment) = kuhn_munkres_min(&matrix);
    Ok(assignment)
}

/// The value of Eq. 1 and the matching that produced it.
#[cfg(feature = "torch")]
#[derive(Debug)]
pub struct HungarianLoss {
    /// Scalar loss (mean over frames), differentiable with respect to the predictions.
    pub loss: Tensor,
    /// `B × K`, row-major: `assignment[b*K + i]` is the predicted slot matched to ground-truth slot `i`.
    pub assignment: Vec<usize>,
}

/// Per-slot binary cross-entropy from logits, `m·softplus(−z) + (1−m)·softplus(z)`: stable for large `|z|`.
#[cfg(feature = "torch")]
fn bce_with_logits(z: &Tensor, m: &Tensor) -> Result<Tensor, ProbeError> {
    let pos = z.f_neg().and_then(|t| t.f_softplus()).ctx("bce")?;
    let neg = z.f_softplus().ctx("bce")?;
    let one_minus = m.f_neg().and_then(|t| t.f_add_scalar(1.0)).ctx("bce")?;
    pos.f_mul(m)
        .and_then(|a| a.f_add(&neg.f_mul(&one_minus)?))
        .ctx("bce")
}

/// Hungarian matching loss (Eq. 1).
///
/// * `pred_pos`: `[B, K, 3]` predicted positions; `conf_logits`: `[B, K]` confidence logits.
/// * `gt_pos`: `[B, K, 3]` ground truth padded with finite values (zeros); `mask`: `[B, K]`, 1 for a real
///   object, 0 for padding (float).
/// * `beta`: weight of the confidence term.
///
/// The assignment is solved per frame on the CPU from detached costs ([`optimal_assignment`]); the loss
/// is then recomputed from the gathered predictions so gradients flow through the matched terms only.
#[cfg(feature = "torch")]
pub fn hungarian_loss(
    pred_pos: &Tensor,
    conf_logits: &Tensor,
    gt_pos: &Tensor,
    mask: &Tensor,
    beta: f64,
) -> Result<HungarianLoss, ProbeError> {
    let size = pred_pos.size();
    let [b, k, three] = size[..] else {
        return Err(ProbeError::shape(
            "pred_pos",
            "[B, K, 3]",
            format!("{size:?}"),
        ));
    };
    if three != 3 {
        return Err(ProbeError::shape(
            "pred_pos",
            "[B, K, 3]",
            format!("{size:?}"),
        ));
    }
    for (what, t, want) in [
        ("conf_logits", conf_logits, vec![b, k]),
        ("gt_pos", gt_pos, vec![b, k, 3]),
        ("mask", mask, vec![b, k]),
    ] {
        if t.size() != want {
            return Err(ProbeError::shape(
                what,
                format!("{want:?}"),
                format!("{:?}", t.size()),
            ));
        }
    }
    if b == 0 {
        return Err(ProbeError::Empty {
            what: "hungarian_loss batch".into(),
        });
    }
    let assignment = {
        let _guard = tch::no_grad_guard();
        let cost = cost_matrices(pred_pos, conf_logits, gt_pos, mask, beta)?;
        let flat: Vec<f64> = Vec::<f64>::try_from(
            cost.f_to_kind(Kind::Double)
                .and_then(|c| c.f_to_device(tch::Device::Cpu))?
                .f_flatten(0, -1)?,
        )
        .ctx("copying matching costs to the CPU")?;
        let (bu, ku) = (b as usize, k as usize);
        let mut assignment = Vec::with_capacity(bu * ku);
        for frame in flat.chunks(ku * ku) {
            assignment.extend(optimal_assignment(frame, ku)?);
        }
        assignment
    };
    let idx: Vec<i64> = assignment.iter().map(|&a| a as i64).collect();
    let idx = Tensor::from_slice(&idx)
        .f_view([b, k])
        .and_then(|t| t.f_to_device(pred_pos.device()))
        .ctx("index")?;
    let loss = matched_loss(pred_pos, conf_logits, gt_pos, mask, beta, &idx)?;
    Ok(HungarianLoss { loss, assignment })
}

/// `[B, K, K]` costs `C[b][i][k]` (ground-truth slot `i`, predicted slot `k`) as in the module docs.
#[cfg(feature = "torch")]
pub(crate) fn cost_matrices(
    pred_pos: &Tensor,
    conf_logits: &Tensor,
    gt_pos: &Tensor,
    mask: &Tensor,
    beta: f64,
) -> Result<Tensor, ProbeError> {
    let ctx = "matching costs";
    let diff = pred_pos
        .f_unsqueeze(1)
        .and_then(|p| p.f_sub(&gt_pos.f_unsqueeze(2)?))
        .ctx(ctx)?;
    let d2 = diff
        .f_square()
        .and_then(|d| d.f_sum_dim_intlist(-1, false, Kind::Float))
        .ctx(ctx)?;
    let m = mask.f_unsqueeze(2).ctx(ctx)?; // [B, K(i), 1]
    let z = conf_logits.f_unsqueeze(1).ctx(ctx)?; // [B, 1, K(k)]
    let bce = bce_with_logits(&z, &m)?; // broadcasts to [B, K, K]
    d2.f_mul(&m)
        .and_then(|pos| pos.f_add(&bce.f_mul_scalar(beta)?))
        .ctx(ctx)
}

/// Eq. 1 at a fixed assignment `idx` (`[B, K]` int64, predicted slot per ground-truth slot).
#[cfg(feature = "torch")]
pub(crate) fn matched_loss(
    pred_pos: &Tensor,
    conf_logits: &Tensor,
    gt_pos: &Tensor,
    mask: &Tensor,
    beta: f64,
    idx: &Tensor,
) -> Result<Tensor, ProbeError> {
    let ctx = "matched loss";
    let size = pred_pos.size();
    let idx3 = idx
        .f_unsqueeze(2)
        .and_then(|i| i.f_expand([size[0], size[1], 3], false))
        .ctx(ctx)?;
    let pos = pred_pos.f_gather(1, &idx3, false).ctx(ctx)?;
    let z = conf_logits.f_gather(1, idx, false).ctx(ctx)?;
    let d2 = pos
        .f_sub(gt_pos)
        .and_then(|d| d.f_square()?.f_sum_dim_intlist(-1, false, Kind::Float))
        .ctx(ctx)?;
    let bce = bce_with_logits(&z, mask)?.f_mul_scalar(beta).ctx(ctx)?;
    let per_slot = d2.f_mul(mask).and_then(|p| p.f_add(&bce)).ctx(ctx)?;
    // Sum over slots, mean over frames: the 1/N Σ_n of Eq. 1.
    per_slot
        .f_sum_dim_intlist(1, false, Kind::Float)
        .and_then(|f| f.f_mean(Kind::Float))
        .ctx(ctx)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn permutations(n: usize) -> Vec<Vec<usize>> {
        if n == 0 {
            return vec![vec![]];
        }
        let mut out = Vec::new();
        for p in permutations(n - 1) {
            for pos in 0..n {
                let mut q = p.clone();
                q.insert(pos, n - 1);
                out.push(q);
            }
        }
        out
    }

    fn brute_min(cost: &[f64], n: usize) -> f64 {
        permutations(n)
            .iter()
            .map(|s| {
                s.iter()
                    .enumerate()
                    .map(|(i, &k)| cost[i * n + k])
                    .sum::<f64>()
            })
            .fold(f64::INFINITY, f64::min)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The integer solver finds the true minimum of random real cost matrices.
        #[test]
        fn assignment_matches_brute_force(n in 1usize..6, seed in proptest::collection::vec(0.0f64..10.0, 25)) {
            let cost = &seed[..n * n];
            let a = optimal_assignment(cost, n).unwrap();
            let got: f64 = a.iter().enumerate().map(|(i, &k)| cost[i * n + k]).sum();
            prop_assert!((got - brute_min(cost, n)).abs() < 1e-9, "got {got}");
        }

        /// Eq. 1 from `hungarian_loss` equals the mean over frames of the brute-force minimum over all
        /// K! permutations of the bracket, computed independently in f64.
        #[cfg(feature = "torch")]
        #[test]
        fn loss_equals_brute_force_minimum(
            k in 1usize..6,
            b in 1usize..4,
            counts in proptest::collection::vec(1usize..6, 3),
            vals in proptest::collection::vec(-1.0f64..1.0, 3 * 5 * 7),
            beta in 0.0f64..3.0,
        ) {
            let (mut pp, mut zz, mut gg, mut mm) = (vec![], vec![], vec![], vec![]);
            let mut it = vals.iter().copied().cycle();
            for &count in counts.iter().take(b) {
                let m_count = count.min(k);
                for i in 0..k {
                    for _ in 0..3 { pp.push(it.next().unwrap() as f32); }
                    zz.push(3.0 * it.next().unwrap() as f32);
                    for _ in 0..3 { gg.push(if i < m_count { it.next().unwrap() as f32 } else { 0.0 }); }
                    mm.push(if i < m_count { 1.0f32 } else { 0.0 });
                }
            }
            let (bi, ki) = (b as i64, k as i64);
            let t = |v: &[f32], s: &[i64]| Tensor::from_slice(v).view(s);
            let out = hungarian_loss(&t(&pp, &[bi, ki, 3]), &t(&zz, &[bi, ki]), &t(&gg, &[bi, ki, 3]),
                &t(&mm, &[bi, ki]), beta).unwrap();
            let mut want = 0.0;
            for f in 0..b {
                let mut cost = vec![0.0f64; k * k];
                for i in 0..k {
                    let m = f64::from(mm[f * k + i]);
                    for s in 0..k {
                        let d2: f64 = (0..3).map(|a| {
                            let d = f64::from(pp[(f * k + s) * 3 + a]) - f64::from(gg[(f * k + i) * 3 + a]);
                            d * d
                        }).sum();
                        let z = f64::from(zz[f * k + s]);
                        let sp = |x: f64| x.max(0.0) + (-x.abs()).exp().ln_1p();
                        cost[i * k + s] = m * d2 + beta * (m * sp(-z) + (1.0 - m) * sp(z));
                    }
                }
                want += brute_min(&cost, k) / b as f64;
            }
            let got = out.loss.double_value(&[]);
            prop_assert!((got - want).abs() < 1e-4 * (1.0 + want), "got {got}, want {want}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// Eq. 1 does not depend on the order of the ground-truth slots (objects and padding together).
        #[cfg(feature = "torch")]
        #[test]
        fn loss_is_invariant_to_ground_truth_order(
            vals in proptest::collection::vec(-1.0f32..1.0, 4 * 7),
            m_count in 1usize..5,
            perm_seed in 0usize..24,
        ) {
            let k = 4usize;
            let pred: Vec<f32> = vals[..12].to_vec();
            let z: Vec<f32> = vals[12..16].iter().map(|v| 4.0 * v).collect();
            let gt: Vec<f32> = (0..12).map(|i| if i / 3 < m_count { vals[16 + i % 12] } else { 0.0 }).collect();
            let mask: Vec<f32> = (0..k).map(|i| if i < m_count { 1.0 } else { 0.0 }).collect();
            let perm = &permutations(k)[perm_seed];
            let gt_p: Vec<f32> = perm.iter().flat_map(|&i| gt[i * 3..i * 3 + 3].to_vec()).collect();
            let mask_p: Vec<f32> = perm.iter().map(|&i| mask[i]).collect();
            let t = |v: &[f32], s: &[i64]| Tensor::from_slice(v).view(s);
            let a = hungarian_loss(&t(&pred, &[1, 4, 3]), &t(&z, &[1, 4]), &t(&gt, &[1, 4, 3]), &t(&mask, &[1, 4]), 1.0).unwrap();
            let b = hungarian_loss(&t(&pred, &[1, 4, 3]), &t(&z, &[1, 4]), &t(&gt_p, &[1, 4, 3]), &t(&mask_p, &[1, 4]), 1.0).unwrap();
            prop_assert!((a.loss.double_value(&[]) - b.loss.double_value(&[])).abs() < 1e-5);
        }
    }

    #[cfg(feature = "torch")]
    #[test]
    fn gradients_flow_through_matched_predictions_only() {
        tch::set_num_threads(1);
        // One object at the origin, two slots: slot 1 is the close one and must take the position gradient.
        let pred = Tensor::from_slice(&[5.0f32, 5.0, 5.0, 0.1, 0.0, 0.0])
            .view([1, 2, 3])
            .set_requires_grad(true);
        let z = Tensor::from_slice(&[0.0f32, 0.0])
            .view([1, 2])
            .set_requires_grad(true);
        let gt = Tensor::zeros([1, 2, 3], (Kind::Float, tch::Device::Cpu));
        let mask = Tensor::from_slice(&[1.0f32, 0.0]).view([1, 2]);
        let out = hungarian_loss(&pred, &z, &gt, &mask, 1.0).unwrap();
        assert_eq!(out.assignment, vec![1, 0]);
        out.loss.backward();
        let g = Vec::<f32>::try_from(pred.grad().flatten(0, -1)).unwrap();
        assert_eq!(&g[..3], &[0.0, 0.0, 0.0]);
        assert!((g[3] - 0.2).abs() < 1e-6);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(optimal_assignment(&[1.0, f64::NAN, 0.0, 1.0], 2).is_err());
        assert!(optimal_assignment(&[1.0, 2.0], 2).is_err());
        #[cfg(feature = "torch")]
        {
            let p = Tensor::zeros([2, 3, 3], (Kind::Float, tch::Device::Cpu));
            let z = Tensor::zeros([2, 2], (Kind::Float, tch::Device::Cpu));
            assert!(matches!(
                hungarian_loss(&p, &z, &p, &z, 1.0),
                Err(ProbeError::Shape { .. })
            ));
        }
    }
}
