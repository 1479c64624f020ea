//! The chain issue's positive control end to end: the memory-trap expert on the demo's fixed tuning-split
//! episode. The baseline misses three times at its memorised point; ProbeAct sees the repeated empty grasps
//! (closing entry: they are 14.2 cm from the bowl, beyond ρ_enter), makes a zone there, bends the expert
//! away, and the expert, unable to reach its memorised point, grasps the bowl. Slow (two 600-step episodes):
//! `cargo test -p probeact-eval --test positive_control -- --ignored`.
#![allow(clippy::unwrap_used)]

mod common;

use probeact_eval::benchmark::{jsonl, Arm, EpisodeRecord};
use probeact_eval::cli::demo::positive_control;

#[test]
#[ignore = "slow: two 600-step episodes (~1 min)"]
fn the_memory_trap_expert_is_rescued_by_a_zone_at_its_memorised_point() {
    let d = common::dir("spatial", "positive-control");
    let md = positive_control::run(&d, 1, 1).unwrap();
    let recs: Vec<EpisodeRecord> = jsonl::read(&d.join("results.jsonl")).unwrap().records;
    let arm = |a| recs.iter().find(|r| r.arm == a).unwrap();
    let (b, p) = (arm(Arm::Baseline), arm(Arm::Probeact));
    assert!(!b.success && b.attempts.iter().all(|a| !a.lifted), "{b:?}");
    assert_eq!(
        b.attempts.len(),
        3,
        "the expert's three attempts, all at its memorised point"
    );
    assert!(p.success, "{p:?}");
    assert!(!p.zones.is_empty(), "a zone at the memorised point");
    for (_, d) in &p.zones {
        assert!(d.unwrap() > 0.05, "the zone is away from the bowl: {d:?}");
    }
    assert!(md.contains("rescued"), "{md}");
    let _ = std::fs::remove_dir_all(&d);
}
