//! `probeact eval` on LIBERO-plus's own variants (issue 18), through the real binary: an exact camera variant,
//! a light variant run on its rule-drawn substitute, and a motion-blur variant run by LIBERO-plus's rules with
//! its random draws made here; records say which, the instruction form is recorded in every record and in the
//! fingerprint, and a run is not resumed with the other form.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use probeact_eval::benchmark::{jsonl, EpisodeRecord};
use probeact_sim_libero::env::Instruction;
use probeact_sim_libero::perturb::Manifest;

mod common;
use common::{records, BIN};

fn eval(m: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(["eval", "--policy", "expert", "--oracle", "--max-steps", "5"])
        .args(["--arms", "baseline", "--quiet"])
        .arg("--manifest")
        .arg(m)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn liberoplus_variants_run_with_their_exactness_and_instruction_recorded() {
    let paths = probeact_sim_libero::DataPaths::from_env();
    if !probeact_sim_libero::liberoplus::task_map_path(&paths).is_file() {
        eprintln!("skipped: LIBERO-plus not installed (./setup.sh liberoplus)");
        return;
    }
    let d = common::dir("liberoplus", "eval");
    let full = d.join("full.json");
    let out = Command::new(BIN)
        .args(["manifest", "--liberoplus", "--suites", "libero_spatial"])
        .arg("--out")
        .arg(&full)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let mut m = Manifest::read_json(&full).unwrap();
    let pick = |pred: &dyn Fn(&str) -> bool| {
        m.episodes
            .iter()
            .position(|e| pred(&e.liberoplus.as_ref().unwrap().variant))
            .unwrap()
    };
    let cam = pick(&|v| v.ends_with("_view_11_15_100_0_0_initstate_0"));
    let light = pick(&|v| v.contains("_light_"));
    let motion = pick(&|v| v.ends_with("_noise_3"));
    m.episodes = [cam, light, motion]
        .iter()
        .map(|&i| m.episodes[i].clone())
        .collect();
    let small = d.join("m.json");
    m.write_json(&small).unwrap();

    let res = d.join("clean.jsonl");
    let o = eval(&small, &res, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let recs = records(&res);
    assert_eq!(recs.len(), 3);
    let by_id = |i: usize| {
        recs.iter()
            .find(|r| r.id == m.episodes[i].id)
            .unwrap()
            .liberoplus
            .clone()
            .unwrap()
    };
    let (c, l, n) = (by_id(0), by_id(1), by_id(2));
    assert!(c.exact && !c.substitute);
    assert_eq!(c.row, "camera");
    assert!(!l.exact && l.substitute);
    assert_eq!(l.row, "light · substitute");
    assert!(!n.exact && !n.substitute, "{n:?}");
    assert_eq!(n.row, "sensor_noise · own draws");
    for r in &recs {
        assert_eq!(
            r.liberoplus.as_ref().unwrap().instruction,
            Instruction::Clean
        );
        assert!(!r.instruction.contains(" view "), "{}", r.instruction);
        assert!(r.error.is_none(), "{:?}", r.error);
    }
    let header = jsonl::read::<EpisodeRecord>(&res).unwrap().header.unwrap();
    assert_eq!(
        header.fingerprint.protocol.liberoplus_instruction,
        Some(Instruction::Clean)
    );

    // The other form does not resume this run...
    let o = eval(&small, &res, &["--liberoplus-suffixed-instruction"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("liberoplus_instruction"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // ...and in a run of its own gives LIBERO-plus's file-name instruction.
    let res2 = d.join("suffixed.jsonl");
    let o = eval(&small, &res2, &["--liberoplus-suffixed-instruction"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cam_rec = records(&res2)
        .into_iter()
        .find(|r| r.id == m.episodes[0].id)
        .unwrap();
    assert!(
        cam_rec
            .instruction
            .ends_with(" view 11 15 100 0 0 initstate 0"),
        "{}",
        cam_rec.instruction
    );
    assert_eq!(
        cam_rec.liberoplus.unwrap().instruction,
        Instruction::Suffixed
    );
    std::fs::remove_dir_all(&d).unwrap();
}
