//! Property tests of the pairing and Table 1's counts on random synthetic benchmarks.
#![allow(clippy::unwrap_used)]

use super::pairing::pair;
use super::success::category_counts;
use super::tests::synthetic;
use crate::benchmark::Arm;

proptest::proptest! {
    /// On any synthetic benchmark: categories add up to the total, rescued − broken is the difference in
    /// successes, and every id is either paired or counted as excluded.
    #[test]
    fn synthetic_counts_add_up(eps in proptest::collection::vec((0u8..3, proptest::bool::ANY, proptest::bool::ANY, 0u8..6), 1..60)) {
        let mut recs = Vec::new();
        for (id, (cat, b, p, fate)) in eps.iter().enumerate() {
            let category = ["camera", "robot", "nominal"][*cat as usize];
            // fate: 0 baseline missing, 1 probeact missing, 2 probeact errored, else both fine.
            if *fate != 0 {
                recs.push(synthetic(id, Arm::Baseline, category, *b));
            }
            if *fate != 1 {
                let mut r = synthetic(id, Arm::Probeact, category, *p);
                if *fate == 2 {
                    (r.success, r.error) = (false, Some("x".into()));
                }
                recs.push(r);
            }
        }
        let paired = pair(&recs).unwrap();
        let counts = category_counts(&paired);
        let (total, cats) = counts.split_last().unwrap();
        proptest::prop_assert_eq!(total.n, cats.iter().map(|c| c.n).sum::<usize>());
        proptest::prop_assert_eq!(total.rescued, cats.iter().map(|c| c.rescued).sum::<usize>());
        proptest::prop_assert_eq!(
            total.rescued as i64 - total.broken as i64,
            total.probeact as i64 - total.baseline as i64
        );
        let excluded: usize = paired.excluded.values().map(|e| e.unpaired).sum::<usize>()
            + paired.excluded.values().map(|e| e.errored_probeact).sum::<usize>();
        proptest::prop_assert_eq!(paired.pairs.len() + excluded, eps.len());
    }
}
