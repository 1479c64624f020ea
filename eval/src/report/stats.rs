//! The statistics of EXPERIMENT.md: 95 % Wilson score intervals for success rates and the exact two-sided
//! McNemar test on paired episodes, plus the mean and median the tables use.

/// The standard normal quantile for a two-sided 95 % interval (Φ⁻¹(0.975)).
pub const Z95: f64 = 1.959_963_984_540_054;

/// The 95 % Wilson score interval `(low, high)` for `successes` out of `n`, as fractions in [0, 1].
///
/// Wilson rather than the normal approximation because it stays inside [0, 1] and keeps its coverage at
/// 0 or n successes, which small per-category counts hit often. `None` for `n = 0` (no interval) or
/// `successes > n`.
#[must_use]
pub fn wilson(successes: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 || successes > n {
        return None;
    }
    let (k, n) = (successes as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // Clamp the rounding error at the ends (0/n and n/n give exactly 0 and 1 in exact arithmetic).
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// Exact two-sided McNemar p-value for `b` and `c` discordant pairs (one arm succeeded where the other
/// failed): under H0 the discordant pairs split Binomial(b + c, ½), p = min(1, 2·P(X ≤ min(b, c))).
/// Concordant pairs carry no information on the difference and do not enter. `1.0` when `b = c = 0`.
#[must_use]
pub fn mcnemar_exact(b: usize, c: usize) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    // Sum the binomial tail in log space: 0.5^n underflows an f64 beyond n ≈ 1074.
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_choose = 0.0; // ln C(n, 0)
    let mut terms = Vec::with_capacity(k + 1);
    for i in 0..=k {
        if i > 0 {
            ln_choose += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        terms.push(ln_choose + ln_half_n);
    }
    let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tail = max.exp() * terms.iter().map(|t| (t - max).exp()).sum::<f64>();
    (2.0 * tail).min(1.0)
}

/// The arithmetic mean; `None` for an empty slice.
#[must_use]
pub fn mean(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// The median (mean of the two middle values for an even count); `None` for an empty slice. Inputs are
/// finite (the report checks every record first), so the total order is the numeric one.
#[must_use]
pub fn median(xs: &[f64]) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len().is_multiple_of(2) {
        (v[m - 1] + v[m]) / 2.0
    } else {
        v[m]
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn wilson_matches_hand_computed_values() {
        // By hand with z = 1.959964: 0/10 → [0, z²/(n + z²)] = [0, 3.841459/13.841459] = [0, 0.277533].
        let (l, h) = wilson(0, 10).unwrap();
        assert!(close(l, 0.0, 1e-12) && close(h, 0.277_533, 1e-6), "{l} {h}");
        // 10/10 mirrors it: [1 − 0.277533, 1].
        let (l, h) = wilson(10, 10).unwrap();
        assert!(close(l, 0.722_467, 1e-6) && close(h, 1.0, 1e-12), "{l} {h}");
        // 5/10: 0.5 ± 1.959964/1.384146 · √(0.025 + 0.009604) = 0.5 ± 0.263407.
        let (l, h) = wilson(5, 10).unwrap();
        assert!(
            close(l, 0.236_593, 1e-6) && close(h, 0.763_407, 1e-6),
            "{l} {h}"
        );
        // 1/3: [0.0615, 0.7923] (same formula, evaluated by hand to 4 places).
        let (l, h) = wilson(1, 3).unwrap();
        assert!(
            close(l, 0.061_5, 1e-4) && close(h, 0.792_3, 1e-4),
            "{l} {h}"
        );
        assert!(wilson(0, 0).is_none() && wilson(4, 3).is_none());
    }

    #[test]
    fn mcnemar_matches_hand_computed_values() {
        // b = 5, c = 0: 2 · 0.5⁵ = 0.0625.
        assert!(close(mcnemar_exact(5, 0), 0.0625, 1e-12));
        assert!(close(mcnemar_exact(0, 5), 0.0625, 1e-12));
        // b = 3, c = 1: 2 · (1 + 4)/16 = 0.625.
        assert!(close(mcnemar_exact(3, 1), 0.625, 1e-12));
        // b = 10, c = 2: 2 · (1 + 12 + 66)/4096 = 0.0385742...
        assert!(close(mcnemar_exact(10, 2), 158.0 / 4096.0, 1e-12));
        // Balanced or empty: no evidence.
        assert_eq!(mcnemar_exact(4, 4), 1.0);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // Large n, where 0.5^n underflows: b = 1200, c = 0 is vanishingly small but not NaN.
        let p = mcnemar_exact(1200, 0);
        assert!(p.is_finite() && (0.0..1e-300).contains(&p), "{p}");
        // b = 1500, c = 1400: 0.065987 (exact rational sum of the binomial tail, evaluated separately).
        assert!(close(mcnemar_exact(1500, 1400), 0.065_987, 1e-5));
    }

    #[test]
    fn mean_and_median() {
        assert_eq!(mean(&[]), None);
        assert_eq!(median(&[]), None);
        assert_eq!(mean(&[1.0, 2.0, 6.0]), Some(3.0));
        assert_eq!(median(&[6.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
    }

    proptest! {
        #[test]
        fn wilson_contains_the_rate_and_stays_in_unit_interval(n in 1usize..2000, f in 0.0f64..=1.0) {
            let k = ((n as f64) * f).round() as usize;
            let (l, h) = wilson(k, n).unwrap();
            let p = k as f64 / n as f64;
            prop_assert!(0.0 <= l && l <= p + 1e-12 && p <= h + 1e-12 && h <= 1.0);
        }

        #[test]
        fn mcnemar_is_symmetric_a_probability_and_monotone(b in 0usize..300, c in 0usize..300) {
            let p = mcnemar_exact(b, c);
            prop_assert!((0.0..=1.0).contains(&p));
            prop_assert!((p - mcnemar_exact(c, b)).abs() < 1e-12);
            // More imbalance, less evidence for H0.
            if b >= c {
                prop_assert!(mcnemar_exact(b + 1, c) <= p + 1e-12);
            }
        }
    }
}
