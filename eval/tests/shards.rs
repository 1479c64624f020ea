//! Sharding, merging, crash safety and determinism of `probeact eval`, through the real binary as separate
//! processes (scripted expert, simulator-oracle perception, short episodes so the suite stays fast).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use probeact_eval::benchmark::EpisodeRecord;

mod common;
use common::{manifest, records as read, BIN};

fn dir(name: &str) -> PathBuf {
    common::dir("shards", name)
}

fn eval(m: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args([
        "eval",
        "--policy",
        "expert",
        "--oracle",
        "--max-steps",
        "30",
        "--limit",
        "3",
        "--quiet",
    ])
    .args(["--expert-grasp-offset", "0.06,0,0"])
    .arg("--manifest")
    .arg(m)
    .arg("--out")
    .arg(out)
    .args(extra);
    c
}

#[test]
fn shards_merged_equal_the_unsharded_run_and_worker_count_does_not_matter() {
    let d = dir("merge");
    let m = manifest(&d);
    let whole = d.join("whole.jsonl");
    assert!(eval(&m, &whole, &["--jobs", "1"])
        .status()
        .unwrap()
        .success());
    // Two shards as separate processes, one with two workers; the --limit applies per shard, so give each
    // the whole manifest's first 3 through the shard's own slice: use shard over a 3-episode limit instead.
    let s0 = d.join("s0.jsonl");
    let s1 = d.join("s1.jsonl");
    let mut a = eval(&m, &s0, &["--shard", "0/2", "--jobs", "2"])
        .spawn()
        .unwrap();
    let mut b = Command::new(BIN);
    b.env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2");
    let b = eval(&m, &s1, &["--jobs", "1"]);
    let mut b = {
        let mut b = b;
        b.env("SLURM_ARRAY_TASK_ID", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "2");
        b.spawn().unwrap()
    };
    assert!(a.wait().unwrap().success() && b.wait().unwrap().success());
    let merged = d.join("merged.jsonl");
    let st = Command::new(BIN)
        .args(["merge", "--allow-missing", "--manifest"])
        .arg(&m)
        .arg("--out")
        .arg(&merged)
        .arg("--results")
        .args([&s0, &s1])
        .status()
        .unwrap();
    assert!(st.success());
    let (w, g) = (read(&whole), read(&merged));
    // The unsharded run took the first 3 episodes; each shard took its first 3 of its own slice.
    let g: Vec<EpisodeRecord> = g
        .into_iter()
        .filter(|r| w.iter().any(|x| x.key() == r.key()))
        .collect();
    assert_eq!(w.len(), 6);
    assert_eq!(w, g, "episode for episode");
    // Merging a file twice is a duplicate, named.
    let out = Command::new(BIN)
        .args(["merge", "--allow-missing", "--manifest"])
        .arg(&m)
        .arg("--out")
        .arg(d.join("dup.jsonl"))
        .arg("--results")
        .args([&s0, &s0])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("duplicate"),
        "{out:?}"
    );
}

#[test]
fn a_sigkilled_eval_resumes_without_loss_or_duplicates() {
    let d = dir("kill");
    let m = manifest(&d);
    let reference = d.join("ref.jsonl");
    assert!(eval(&m, &reference, &[]).status().unwrap().success());
    let out = d.join("killed.jsonl");
    let mut child = eval(&m, &out, &[]).spawn().unwrap();
    // Kill it once at least one record is on disk (after the header line) and before it finishes.
    let t0 = Instant::now();
    loop {
        let n = std::fs::read_to_string(&out).map_or(0, |s| s.lines().count());
        if n >= 2 || t0.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill(); // SIGKILL on Unix
    let _ = child.wait();
    let before = std::fs::read_to_string(&out).unwrap().lines().count() - 1;
    assert!(
        before < 6,
        "killed too late to test anything ({before} records)"
    );
    assert!(eval(&m, &out, &[]).status().unwrap().success());
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.ends_with('\n'), "no torn last line");
    assert_eq!(
        read(&out),
        read(&reference),
        "same records as an uninterrupted run, none twice"
    );
}

/// Writes the episodes of `m` with the ids in `keep` as a manifest of their own at `out` (a part).
fn part(m: &Path, keep: &[u64], out: &Path) -> PathBuf {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(m).unwrap()).unwrap();
    let eps = v["episodes"].as_array_mut().unwrap();
    eps.retain(|e| keep.contains(&e["id"].as_u64().unwrap()));
    std::fs::write(out, serde_json::to_string(&v).unwrap()).unwrap();
    out.to_path_buf()
}

fn merge_cmd(m: &Path, out: &Path, results: &[&PathBuf], extra: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(["merge", "--allow-missing", "--manifest"])
        .arg(m)
        .arg("--out")
        .arg(out)
        .args(extra)
        .arg("--results")
        .args(results)
        .output()
        .unwrap()
}

#[test]
fn runs_of_parts_of_a_manifest_merge_into_a_run_of_the_whole_and_a_foreign_part_is_refused() {
    let d = dir("parts");
    let m = manifest(&d);
    let (pa, pb) = (
        part(&m, &[0, 2], &d.join("part-a.json")),
        part(&m, &[1, 3], &d.join("part-b.json")),
    );
    let (ra, rb) = (d.join("a.jsonl"), d.join("b.jsonl"));
    for (p, r) in [(&pa, &ra), (&pb, &rb)] {
        assert!(eval(p, r, &["--jobs", "1"]).status().unwrap().success());
    }
    // Without --parts the two are runs of other manifests than the whole.
    let plain = merge_cmd(&m, &d.join("plain.jsonl"), &[&ra, &rb], &[]);
    assert!(!plain.status.success(), "{plain:?}");
    let merged = d.join("merged.jsonl");
    let out = merge_cmd(&m, &merged, &[&ra, &rb], &["--parts"]);
    assert!(out.status.success(), "{out:?}");
    let mut want = read(&ra);
    want.extend(read(&rb));
    want.sort_by_key(EpisodeRecord::key);
    assert_eq!(read(&merged), want, "every record of both parts, once");
    let header = probeact_eval::benchmark::jsonl::read::<EpisodeRecord>(&merged)
        .unwrap()
        .header
        .unwrap();
    assert_eq!(
        header.fingerprint.manifest_sha256,
        probeact_eval::checksum::sha256_file(&m).unwrap(),
        "the merged file is a run of the whole manifest"
    );
    // A part whose episode is not the whole's (another seed under the same id) is refused, named.
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&pb).unwrap()).unwrap();
    v["episodes"][0]["seed"] = serde_json::json!(7);
    let pc = d.join("part-c.json");
    std::fs::write(&pc, serde_json::to_string(&v).unwrap()).unwrap();
    let rc = d.join("c.jsonl");
    assert!(eval(&pc, &rc, &["--jobs", "1"]).status().unwrap().success());
    let bad = merge_cmd(&m, &d.join("bad.jsonl"), &[&ra, &rc], &["--parts"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && err.contains("differs") && err.contains("c.jsonl"),
        "{err}"
    );
    assert!(!d.join("bad.jsonl").exists(), "nothing written");
    // A part manifest changed after its run no longer hashes to what the run recorded.
    std::fs::write(&pa, std::fs::read_to_string(&pb).unwrap()).unwrap();
    let changed = merge_cmd(&m, &d.join("changed.jsonl"), &[&ra, &rb], &["--parts"]);
    let err = String::from_utf8_lossy(&changed.stderr);
    assert!(!changed.status.success() && err.contains("sha256"), "{err}");
}

#[test]
fn runs_of_separate_arms_merge_into_one_paired_run_and_another_chain_is_refused() {
    let d = dir("separate-arms");
    let m = manifest(&d);
    let (rb, rp) = (d.join("baseline.jsonl"), d.join("probeact.jsonl"));
    for (arm, r) in [("baseline", &rb), ("probeact", &rp)] {
        assert!(eval(&m, r, &["--jobs", "1", "--arms", arm])
            .status()
            .unwrap()
            .success());
    }
    // Without --separate-arms the two are different runs (their arms differ).
    let plain = merge_cmd(&m, &d.join("plain.jsonl"), &[&rb, &rp], &[]);
    let err = String::from_utf8_lossy(&plain.stderr);
    assert!(!plain.status.success() && err.contains("arms"), "{err}");
    let merged = d.join("merged.jsonl");
    let out = merge_cmd(&m, &merged, &[&rb, &rp], &["--separate-arms"]);
    assert!(out.status.success(), "{out:?}");
    let mut want = read(&rb);
    want.extend(read(&rp));
    want.sort_by_key(EpisodeRecord::key);
    assert_eq!(read(&merged), want, "every record of both runs, once");
    let header = probeact_eval::benchmark::jsonl::read::<EpisodeRecord>(&merged)
        .unwrap()
        .header
        .unwrap();
    assert_eq!(
        header.fingerprint.arms,
        vec![
            probeact_eval::benchmark::Arm::Baseline,
            probeact_eval::benchmark::Arm::Probeact
        ]
    );
    // A ProbeAct run under another chain config is not the other arm of this run.
    let cfg = d.join("chain.toml");
    std::fs::write(&cfg, "[fsm]\nrearm_on_reopen = true\n").unwrap();
    let rc = d.join("other-chain.jsonl");
    assert!(eval(
        &m,
        &rc,
        &[
            "--jobs",
            "1",
            "--arms",
            "probeact",
            "--config",
            cfg.to_str().unwrap()
        ]
    )
    .status()
    .unwrap()
    .success());
    let bad = merge_cmd(&m, &d.join("bad.jsonl"), &[&rb, &rc], &["--separate-arms"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success()
            && err.contains("rearm_on_reopen")
            && err.contains("other-chain.jsonl"),
        "{err}"
    );
    assert!(!d.join("bad.jsonl").exists(), "nothing written");
}

#[test]
fn compare_sets_two_runs_of_one_arm_side_by_side_and_refuses_another_experiment() {
    let d = dir("compare");
    let m = manifest(&d);
    let (r1, r2) = (d.join("one.jsonl"), d.join("two.jsonl"));
    for r in [&r1, &r2] {
        assert!(eval(&m, r, &["--jobs", "1", "--arms", "baseline"])
            .status()
            .unwrap()
            .success());
    }
    let md = d.join("compare.md");
    let out = Command::new(BIN)
        .args(["compare", "--a"])
        .arg(&r1)
        .arg("--b")
        .arg(&r2)
        .arg("--out")
        .arg(&md)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = std::fs::read_to_string(&md).unwrap();
    let n = read(&r1).len();
    let ok = read(&r1).iter().filter(|r| r.success).count();
    // The same episodes on the same machine: every outcome and step count agrees.
    let all = text.lines().find(|l| l.starts_with("| **all**")).unwrap();
    assert!(
        all.starts_with(&format!("| **all** | {n} | {ok}/{n},"))
            && all.ends_with(&format!("| 0 | 0 | {n} | 1.000 |")),
        "{all}"
    );
    assert!(
        text.contains("Outcomes that differ (manifest ids): none"),
        "{text}"
    );
    // Every record names the machine that ran it; resuming a file begun on another machine says so.
    assert!(read(&r1)
        .iter()
        .all(|r| r.machine.as_deref().is_some_and(|m| m.ends_with(" cores"))));
    let edited = std::fs::read_to_string(&r1).unwrap().replacen(
        "\"machine\":\"",
        "\"machine\":\"Another CPU, 64 cores; was ",
        1,
    );
    std::fs::write(&r1, edited).unwrap();
    let resumed = eval(&m, &r1, &["--jobs", "1", "--arms", "baseline"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&resumed.stderr);
    assert!(
        resumed.status.success()
            && err.contains("holds records of another machine (1 on Another CPU"),
        "{err}"
    );
    // A run under another chain config is another experiment: refused unless asked, with the field named.
    let cfg = d.join("chain.toml");
    std::fs::write(&cfg, "[fsm]\nrearm_on_reopen = true\n").unwrap();
    let r3 = d.join("three.jsonl");
    assert!(eval(
        &m,
        &r3,
        &[
            "--jobs",
            "1",
            "--arms",
            "baseline",
            "--config",
            cfg.to_str().unwrap()
        ]
    )
    .status()
    .unwrap()
    .success());
    let refused = Command::new(BIN)
        .args(["compare", "--a"])
        .arg(&r1)
        .arg("--b")
        .arg(&r3)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && err.contains("rearm_on_reopen") && err.contains("--any-run"),
        "{err}"
    );
}
