//! What the binary-level tests of `probeact eval` share: a scratch folder, a small robot-init manifest made by
//! the real binary, and the records of a results file without the fields that may differ between runs.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use probeact_eval::benchmark::{jsonl, EpisodeRecord};

/// The `probeact` binary of this build.
pub const BIN: &str = env!("CARGO_BIN_EXE_probeact");

/// A fresh folder `probeact-<suite>-<name>-<pid>` under the temp dir.
pub fn dir(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probeact-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A libero_spatial robot-init manifest (one episode per task) in `d`, from `probeact manifest`.
pub fn manifest(d: &Path) -> PathBuf {
    let m = d.join("m.json");
    let out = Command::new(BIN)
        .args([
            "manifest",
            "--suites",
            "libero_spatial",
            "--categories",
            "robot_init",
            "--per-category",
            "1",
        ])
        .arg("--out")
        .arg(&m)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    m
}

/// A record without its timings (the only fields allowed to differ between runs).
pub fn strip(mut r: EpisodeRecord) -> EpisodeRecord {
    r.wall_s = 0.0;
    r.chain_us = 0.0;
    r.policy_us = 0.0;
    r.timing = None;
    r
}

/// The records of a results file, stripped ([`strip`]) and sorted by (id, arm).
pub fn records(p: &Path) -> Vec<EpisodeRecord> {
    let mut v: Vec<EpisodeRecord> = jsonl::read(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .records
        .into_iter()
        .map(strip)
        .collect();
    v.sort_by_key(EpisodeRecord::key);
    v
}
