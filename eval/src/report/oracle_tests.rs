//! The third arm's tables on synthetic records with hand-computed answers.
#![allow(clippy::unwrap_used)]

use super::oracle::{
    counterfactual_table, match_oracle, three_arm_table, three_counts, ThreeCounts,
};
use super::pairing::pair;
use super::tests::synthetic;
use super::*;
use crate::benchmark::PerceptionSource;

/// Eight episodes, one per outcome pattern (baseline, probe arm, oracle arm), in the order of `bits`.
fn patterns() -> (Vec<EpisodeRecord>, Vec<EpisodeRecord>) {
    let mut method = Vec::new();
    let mut oracle = Vec::new();
    for id in 0..8 {
        let (b, p, o) = (id & 4 != 0, id & 2 != 0, id & 1 != 0);
        method.push(synthetic(id, Arm::Baseline, "camera", b));
        method.push(synthetic(id, Arm::Probeact, "camera", p));
        let mut r = synthetic(id, Arm::Probeact, "camera", o);
        r.perception = PerceptionSource::Oracle;
        oracle.push(r);
    }
    (method, oracle)
}

#[test]
fn every_outcome_pattern_counts_once_and_the_probe_failures_split_by_the_oracle() {
    let (method, oracle) = patterns();
    let paired = pair(&method).unwrap();
    let three = match_oracle(&paired, &oracle).unwrap();
    assert_eq!(three.triples.len(), 8);
    assert_eq!(three.without_oracle, 0);
    // Baseline 4/8 (ids 4-7), probe 4/8 (2, 3, 6, 7), oracle 4/8 (odd ids); oracle only: probe fails and
    // oracle succeeds at ids 1 and 5; probe only at ids 2 and 6.
    let counts = three_counts(&three);
    let all = ThreeCounts {
        n: 8,
        baseline: 4,
        probe: 4,
        oracle: 4,
        oracle_only: 2,
        probe_only: 2,
    };
    // One category, so its row and the total are the same counts.
    assert_eq!(
        counts,
        vec![
            ("camera".to_string(), all.clone()),
            ("total".to_string(), all)
        ]
    );
    let md = three_arm_table(&three).to_markdown();
    assert!(
        md.contains("| total | 8 | 50.0 [21.5, 78.5] | 50.0 [21.5, 78.5] | 50.0 [21.5, 78.5] | 2 | 2 | 1.0000 |"),
        "{md}"
    );
    let cf = counterfactual_table(&three);
    assert_eq!(cf.rows.len(), 8);
    for r in &cf.rows {
        assert_eq!(r[3], "1", "{r:?}");
    }
    let md = cf.to_markdown();
    assert!(
        md.contains("| failure | failure | success | 1 | 1 | 0 | a rescue the probe's error cost: perception |"),
        "{md}"
    );
    assert!(
        md.contains("Of the probe arm's 4 failures, 2 succeed in the oracle arm"),
        "{md}"
    );
}

#[test]
fn oracle_records_missing_errored_or_with_a_baseline_are_counted_as_such() {
    let (method, mut oracle) = patterns();
    oracle.truncate(6); // ids 6, 7 not run
    oracle[0].error = Some("scene failed".into());
    let mut base = synthetic(3, Arm::Baseline, "camera", true); // the method's baseline of id 3 failed
    base.perception = PerceptionSource::Oracle;
    oracle.push(base);
    let mut base = synthetic(4, Arm::Baseline, "camera", true); // the same outcome as the method's
    base.perception = PerceptionSource::Oracle;
    oracle.push(base);
    let paired = pair(&method).unwrap();
    let three = match_oracle(&paired, &oracle).unwrap();
    assert_eq!(three.triples.len(), 5);
    assert_eq!(three.without_oracle, 3);
    assert_eq!((three.baselines_compared, three.baselines_differ), (2, 1));
    let md = three_arm_table(&three).to_markdown();
    assert!(
        md.contains("3 of the method's pairs have no finished oracle record"),
        "{md}"
    );
    assert!(
        md.contains("another outcome than the method file's in 1 of 2 episodes"),
        "{md}"
    );
}

#[test]
fn oracle_records_of_another_perception_episode_or_twice_are_refused() {
    let (method, oracle) = patterns();
    let paired = pair(&method).unwrap();
    let mut probe = oracle.clone();
    probe[2].perception = PerceptionSource::Probe;
    let e = match_oracle(&paired, &probe).unwrap_err().to_string();
    assert!(
        e.contains("record (id 2, probeact) is of Probe perception"),
        "{e}"
    );
    let mut other = oracle.clone();
    other[5].seed += 1;
    let e = match_oracle(&paired, &other).unwrap_err().to_string();
    assert!(
        e.contains("id 5: the oracle record is another episode"),
        "{e}"
    );
    let mut twice = oracle.clone();
    twice.push(oracle[1].clone());
    let e = match_oracle(&paired, &twice).unwrap_err().to_string();
    assert!(
        e.contains("duplicate record for (id 1, arm probeact)"),
        "{e}"
    );
    // The method's own records may not be the oracle's.
    let mut both = method.clone();
    for r in &mut both {
        r.perception = PerceptionSource::Oracle;
    }
    let paired = pair(&both).unwrap();
    let e = match_oracle(&paired, &oracle).unwrap_err().to_string();
    assert!(e.contains("oracle perception already"), "{e}");
}

#[test]
fn the_report_adds_the_two_tables_only_when_given_oracle_records() {
    let dir = std::env::temp_dir().join(format!("probeact-report-oracle-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (method, oracle) = patterns();
    let plain = report(&method, &dir.join("plain")).unwrap();
    assert!(!plain.markdown.contains("Three arms"));
    assert!(!dir.join("plain/three_arms.csv").exists());
    let options = ReportOptions {
        oracle,
        ..ReportOptions::default()
    };
    let s = report_with(&method, &dir.join("three"), &options).unwrap();
    assert!(
        s.markdown.contains("Three arms on the same episodes"),
        "{}",
        s.markdown
    );
    let csv = std::fs::read_to_string(dir.join("three/counterfactual.csv")).unwrap();
    assert_eq!(csv.lines().count(), 9, "{csv}");
    assert!(dir.join("three/three_arms.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
