//! `probeact replay-detector` on real traces: the scripted expert with every grasp shifted 6 cm (empty
//! grasps on purpose) under simulator-oracle perception, baseline arm, `eval --trace`. The recorded config's
//! replay must equal the run's own detection counts; another config must change them; a trace that does not
//! reproduce its record, or one of the old format, is refused naming the file.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use probeact_eval::benchmark::replay::ReplayPerception;
use probeact_eval::cli::replay_detector::{run, ReplayDetectorArgs};
use probeact_eval::report::chain::{confusion, Confusion};

mod common;
use common::{manifest, records, BIN};

/// Traces of 3 robot-init episodes (300 steps) in `d`: (results file, trace dir).
fn traced(d: &Path) -> (PathBuf, PathBuf) {
    let m = manifest(d);
    let out = d.join("r.jsonl");
    let traces = d.join("traces");
    let o = Command::new(BIN)
        .args(["eval", "--policy", "expert", "--oracle", "--quiet"])
        .args(["--expert-grasp-offset", "0.06,0,0", "--arms", "baseline"])
        .args(["--max-steps", "300", "--limit", "3", "--jobs", "2"])
        .arg("--manifest")
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .arg("--trace")
        .arg(&traces)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (out, traces)
}

/// `c` with its delays sorted: the replay keeps the file's order of episodes, `records` sorts them.
fn sorted(mut c: Confusion) -> Confusion {
    c.delays.sort_by(f64::total_cmp);
    c
}

fn args(results: &Path, traces: &Path, config: Vec<PathBuf>) -> ReplayDetectorArgs {
    ReplayDetectorArgs {
        results: results.to_path_buf(),
        traces: traces.to_path_buf(),
        config,
        perception: vec![ReplayPerception::Trace, ReplayPerception::Truth],
        out: None,
    }
}

#[test]
fn replay_reproduces_the_run_and_another_config_changes_the_counts() {
    let d = common::dir("replay", "counts");
    let (results, traces) = traced(&d);
    let recs = records(&results);
    let refs: Vec<_> = recs.iter().collect();
    let run_hard = confusion(&refs, Some("hard"));
    assert!(
        run_hard.tp + run_hard.fp > 0,
        "the shifted grasps must give hard empty grasps to replay"
    );
    // ε_limit below any width the fingers reach: no hard empty grasp can be reported.
    let strict = d.join("no-hard.toml");
    std::fs::write(&strict, "[fsm]\neps_limit = 0.00001\n").unwrap();
    let r = run(&args(&results, &traces, vec![strict])).unwrap();
    assert_eq!(r.episodes, 3);
    let recorded = &r.rows[0];
    assert_eq!(
        (recorded.config.as_str(), recorded.perception),
        ("recorded", ReplayPerception::Trace)
    );
    assert_eq!(
        sorted(recorded.any.clone()),
        sorted(confusion(&refs, None)),
        "the recorded config"
    );
    assert_eq!(sorted(recorded.hard.clone()), sorted(run_hard));
    // Oracle perception in the run: the truth replay sees the same positions.
    assert_eq!(
        r.rows[1].any, recorded.any,
        "truth = the oracle's positions"
    );
    let changed = &r.rows[2];
    assert_eq!(changed.config, "no-hard");
    assert_eq!(changed.hard.tp + changed.hard.fp, 0);
    assert_eq!(changed.attempts, recorded.attempts, "attempts are truth's");
}

fn rewrite(p: &Path, f: impl Fn(usize, &mut serde_json::Value)) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
        f(i, &mut v);
        out.push_str(&serde_json::to_string(&v).unwrap());
        out.push('\n');
    }
    std::fs::write(p, out).unwrap();
}

#[test]
fn a_trace_that_does_not_reproduce_its_record_or_of_the_old_format_is_refused() {
    let d = common::dir("replay", "refused");
    let (results, traces) = traced(&d);
    let recs = records(&results);
    let with_event = recs.iter().find(|r| !r.events.is_empty()).unwrap();
    let p = traces.join(format!("ep{:05}-baseline.jsonl", with_event.id));
    let original = std::fs::read_to_string(&p).unwrap();
    // The fingers read as shut all episode long: the replay reports what the run did not.
    rewrite(&p, |_, v| v["q"] = serde_json::json!(0.0));
    let e = run(&args(&results, &traces, vec![]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&p.display().to_string()) && e.contains("does not reproduce"),
        "{e}"
    );
    std::fs::write(&p, &original).unwrap();
    rewrite(&p, |i, v| {
        if i == 4 {
            v.as_object_mut().unwrap().remove("after_ee_z");
        }
    });
    let e = run(&args(&results, &traces, vec![]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 5") && e.contains("after_ee_z"), "{e}");
    std::fs::write(&p, &original).unwrap();
    assert!(run(&args(&results, &traces, vec![])).is_ok());
}
