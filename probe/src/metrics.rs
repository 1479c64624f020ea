//! Validation metrics of §4.4: `r_squared` (Eq. 3) on Hungarian-paired predictions, position errors, and
//! confidence precision/recall.

use serde::{Deserialize, Serialize};

use crate::error::ProbeError;

/// Eq. 3: `R² = 1 − Σ‖p̂_i − p_i‖² / Σ‖p_i − p̄‖²` over paired positions, `p̄` the per-axis mean of the
/// ground truth. Errors if the lists differ in length, are empty, or the ground truth has no spread.
pub fn r_squared(pred: &[[f64; 3]], truth: &[[f64; 3]]) -> Result<f64, ProbeError> {
    if pred.len() != truth.len() {
        return Err(ProbeError::shape(
            "r_squared pairs",
            truth.len(),
            pred.len(),
        ));
    }
    if truth.is_empty() {
        return Err(ProbeError::Empty {
            what: "r_squared of no pairs".into(),
        });
    }
    let n = truth.len() as f64;
    let mut mean = [0.0; 3];
    for p in truth {
        for a in 0..3 {
            mean[a] += p[a] / n;
        }
    }
    let (mut ss_res, mut ss_tot) = (0.0, 0.0);
    for (q, p) in pred.iter().zip(truth) {
        for a in 0..3 {
            ss_res += (q[a] - p[a]).powi(2);
            ss_tot += (p[a] - mean[a]).powi(2);
        }
    }
    if ss_tot <= 0.0 || !ss_tot.is_finite() || !ss_res.is_finite() {
        return Err(ProbeError::Empty {
            what: format!("r_squared: ground-truth spread {ss_tot}, residual {ss_res}"),
        });
    }
    Ok(1.0 - ss_res / ss_tot)
}

/// What [`evaluate`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProbeMetrics {
    /// Eq. 3 over all real objects, each paired with its matched slot.
    pub r_squared: f64,
    /// Mean Euclidean error of matched slots, centimetres.
    pub mean_error_cm: f64,
    /// Median Euclidean error of matched slots, centimetres.
    pub median_error_cm: f64,
    /// 90th percentile of the same errors (nearest rank), centimetres.
    #[serde(default)]
    pub p90_error_cm: f64,
    /// Of slots with confidence ≥ threshold, the share matched to a real object (0 when there are none).
    pub precision: f64,
    /// Of real objects, the share whose matched slot has confidence ≥ threshold.
    pub recall: f64,
    /// Real objects evaluated.
    pub objects: usize,
    /// Frames evaluated.
    pub frames: usize,
}

/// Computes [`ProbeMetrics`] from per-frame slot predictions and padded ground truth.
///
/// `pred_pos`, `gt_pos`: `n·K·3` values in metres; `conf`, `mask`: `n·K`; `assignment`: `n·K`, the
/// predicted slot matched to each ground-truth slot (from [`crate::loss::hungarian_loss`] or
/// [`crate::loss::optimal_assignment`]); `threshold`: the confidence cut (0.5 in the paper).
pub fn evaluate(
    pred_pos: &[f32],
    conf: &[f32],
    gt_pos: &[f32],
    mask: &[f32],
    assignment: &[usize],
    slots: usize,
    threshold: f64,
) -> Result<ProbeMetrics, ProbeError> {
    let n = mask.len() / slots.max(1);
    for (what, len, want) in [
        ("pred_pos", pred_pos.len(), n * slots * 3),
        ("conf", conf.len(), n * slots),
        ("gt_pos", gt_pos.len(), n * slots * 3),
        ("mask", mask.len(), n * slots),
        ("assignment", assignment.len(), n * slots),
    ] {
        if len != want || slots == 0 {
            return Err(ProbeError::shape(format!("evaluate {what}"), want, len));
        }
    }
    let (mut pred, mut truth, mut errors) = (Vec::new(), Vec::new(), Vec::new());
    let (mut tp, mut fp, mut fn_) = (0usize, 0usize, 0usize);
    for f in 0..n {
        for i in 0..slots {
            let s = assignment[f * slots + i];
            if s >= slots {
                return Err(ProbeError::shape(
                    "assignment entry",
                    format!("< {slots}"),
                    s,
                ));
            }
            let positive = f64::from(conf[f * slots + s]) >= threshold;
            if mask[f * slots + i] > 0.5 {
                let q: [f64; 3] =
                    std::array::from_fn(|a| f64::from(pred_pos[(f * slots + s) * 3 + a]));
                let p: [f64; 3] =
                    std::array::from_fn(|a| f64::from(gt_pos[(f * slots + i) * 3 + a]));
                errors.push(100.0 * (0..3).map(|a| (q[a] - p[a]).powi(2)).sum::<f64>().sqrt());
                pred.push(q);
                truth.push(p);
                if positive {
                    tp += 1;
                } else {
                    fn_ += 1;
                }
            } else if positive {
                fp += 1;
            }
        }
    }
    let r2 = r_squared(&pred, &truth)?;
    errors.sort_by(f64::total_cmp);
    let m = errors.len();
    let median = if m % 2 == 1 {
        errors[m / 2]
    } else {
        0.5 * (errors[m / 2 - 1] + errors[m / 2])
    };
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Ok(ProbeMetrics {
        r_squared: r2,
        mean_error_cm: errors.iter().sum::<f64>() / m as f64,
        median_error_cm: median,
        p90_error_cm: errors[((0.9 * m as f64).ceil() as usize).clamp(1, m) - 1],
        precision: ratio(tp, tp + fp),
        recall: ratio(tp, tp + fn_),
        objects: m,
        frames: n,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn perfect_predictions_score_one_and_the_mean_scores_zero() {
        let truth = [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [2.0, 1.0, 0.0]];
        assert!((r_squared(&truth, &truth).unwrap() - 1.0).abs() < 1e-12);
        let mean = [[1.0, 1.0, 1.0]; 3];
        assert!(r_squared(&mean, &truth).unwrap().abs() < 1e-12);
        assert!(r_squared(&truth[..1], &truth[..1]).is_err());
    }

    #[test]
    fn evaluate_pairs_through_the_assignment_and_counts_confidences() {
        // Two slots, one real object matched to slot 1 (2 cm off); slot 0 is a confident false positive.
        let pred = [9.0, 9.0, 9.0, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let conf = [0.9, 0.8, 0.1, 0.9];
        let gt = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        let mask = [1.0, 0.0, 1.0, 0.0];
        let m = evaluate(&pred, &conf, &gt, &mask, &[1, 0, 1, 0], 2, 0.5).unwrap();
        assert_eq!((m.objects, m.frames), (2, 2));
        assert!((m.median_error_cm - 1.0).abs() < 1e-5 && (m.mean_error_cm - 1.0).abs() < 1e-5);
        assert!(
            (m.p90_error_cm - 2.0).abs() < 1e-5,
            "nearest rank of two errors, 0 and 2 cm"
        );
        assert!((m.precision - 2.0 / 3.0).abs() < 1e-12 && (m.recall - 1.0).abs() < 1e-12);
        assert!(evaluate(&pred, &conf, &gt, &mask, &[1, 0, 1], 2, 0.5).is_err());
    }

    proptest! {
        /// R² is at most 1, and exactly 1 only for exact predictions.
        #[test]
        fn r_squared_is_at_most_one(pts in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 2..20),
                                    noise in proptest::collection::vec(-0.1f64..0.1, 60)) {
            let truth: Vec<[f64; 3]> = pts.iter().map(|&(a, b, c)| [a, b, c]).collect();
            let pred: Vec<[f64; 3]> = truth.iter().enumerate()
                .map(|(i, p)| [p[0] + noise[3 * i], p[1] + noise[3 * i + 1], p[2] + noise[3 * i + 2]]).collect();
            if let Ok(r2) = r_squared(&pred, &truth) {
                prop_assert!(r2 <= 1.0 + 1e-12);
            }
        }
    }
}
