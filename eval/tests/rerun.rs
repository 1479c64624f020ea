//! `--rerun` end to end (the `rerun` feature): real episodes recorded to `.rrd` files and read back with
//! rerun's own decoder (re_log_encoding), entity by entity, on the `step` timeline.
//!
//! `cargo test -p probeact-eval --features rerun --test rerun`

#![cfg(feature = "rerun")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::Command;

use probeact_eval::benchmark::{run_arm_observed, Arm, EpisodeSpec, PerceptionSource, RunConfig};
use probeact_eval::cli::eval_cmd::{PolicyArgs, PolicyKind};
use probeact_eval::cli::video::episodes::Keep;
use probeact_eval::cli::video::recording::{EpisodeRecordings, TIMELINE};
use probeact_eval::cli::video::{run, VideoArgs};
use probeact_eval::episode::episode_seed;
use probeact_eval::intervention::{from_config, InterventionConfig};
use probeact_eval::policy::expert::{ExpertConfig, ExpertFault, ScriptedExpert};
use probeact_probe::FixedProbe;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Preset, Suite};
use re_log_encoding::DecoderApp;
use re_sdk::log::{Chunk, LogMsg};
use re_types::archetypes::{Image, Points3D, TextLog};

mod common;

const STEPS: usize = 20;
const INIT: usize = 15;

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("probeact-rerun-it-{}-{name}", std::process::id()))
}

fn args(rerun: PathBuf, policy: PolicyKind, steps: usize) -> VideoArgs {
    VideoArgs {
        policy: PolicyArgs {
            expert_grasp_offset: (policy == PolicyKind::Expert).then(|| vec![0.06, 0.0, 0.0]),
            ..PolicyArgs::new(policy)
        },
        oracle: false,
        probe: None,
        probe_layer: None,
        config: None,
        suite: "libero_spatial".into(),
        task: "0".into(),
        init: INIT,
        seed: None,
        perturbation: None,
        manifest: None,
        episode: None,
        arm: "probeact".into(),
        out: None,
        rerun: Some(rerun),
        size: 64,
        every: 1,
        max_steps: Some(steps),
        actions_per_query: Some(1),
        fast_render: true,
        mirrored: false,
        quant_speed: 10,
        quiet: true,
    }
}

/// What a file holds: per entity, the steps it was logged at and its chunks.
struct Read {
    steps: BTreeMap<String, BTreeSet<i64>>,
    chunks: BTreeMap<String, Vec<Chunk>>,
    recordings: BTreeSet<String>,
}

fn read(path: &Path) -> Read {
    let file = std::fs::File::open(path).unwrap();
    let (mut steps, mut chunks) = (BTreeMap::new(), BTreeMap::<String, Vec<Chunk>>::new());
    let mut recordings = BTreeSet::new();
    for msg in DecoderApp::decode_lazy(BufReader::new(file)) {
        let msg = msg.expect("a valid rrd stream");
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            recordings.insert(format!("{store:?}"));
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            let entity = chunk.entity_path().to_string();
            let at: &mut BTreeSet<i64> = steps.entry(entity.clone()).or_default();
            if let Some(t) = chunk.timelines().get(&TIMELINE.into()) {
                at.extend(t.times_raw());
            }
            chunks.entry(entity).or_default().push(chunk);
        }
    }
    Read {
        steps,
        chunks,
        recordings,
    }
}

fn strings(r: &Read, entity: &str, component: re_sdk::ComponentIdentifier) -> Vec<String> {
    r.chunks[entity]
        .iter()
        .flat_map(|c| c.iter_slices::<String>(component).collect::<Vec<_>>())
        .flatten()
        .map(|s| s.as_str().to_string())
        .collect()
}

#[test]
fn a_short_expert_episode_becomes_a_recording_of_every_step() {
    let path = tmp("expert.rrd");
    let s = run(&args(path.clone(), PolicyKind::Expert, STEPS)).unwrap();
    let r = read(&path);
    let _ = std::fs::remove_file(&path);
    assert_eq!(s.records.len(), 1);
    assert_eq!(s.records[0].steps, STEPS);
    assert!(s.records[0].error.is_none(), "{:?}", s.records[0].error);
    assert_eq!(r.recordings.len(), 1, "{:?}", r.recordings);
    let every: BTreeSet<i64> = (0..STEPS as i64).collect();
    for e in [
        "/world/ee",
        "/world/detections",
        "/world/zones",
        "/world/action/vla",
        "/world/action/filtered",
        "/plot/correction",
    ] {
        assert_eq!(r.steps.get(e), Some(&every), "{e}: {:?}", r.steps.keys());
    }
    // The cameras: every step, then the final state one step after the last action.
    let mut shots = every.clone();
    shots.insert(STEPS as i64);
    for e in ["/camera/agentview", "/camera/wrist"] {
        assert_eq!(r.steps.get(e), Some(&shots), "{e}");
        let buffers: usize = r.chunks[e]
            .iter()
            .flat_map(|c| c.iter_slices::<&[u8]>(Image::descriptor_buffer().component))
            .flatten()
            .map(|b| b.len())
            .sum();
        assert_eq!(buffers, shots.len() * 64 * 64 * 3, "{e}: RGB 64² per shot");
    }
    // Tracks by id, the true objects by name: the oracle sees the task's objects from step 0.
    let tracks: Vec<&String> = r
        .steps
        .keys()
        .filter(|k| k.starts_with("/world/tracks/"))
        .collect();
    assert!(!tracks.is_empty(), "{:?}", r.steps.keys());
    let truth: Vec<&String> = r
        .steps
        .keys()
        .filter(|k| k.starts_with("/world/true/"))
        .collect();
    assert!(
        !truth.is_empty() && truth.iter().all(|k| r.steps[*k] == every),
        "{truth:?}"
    );
    // The phase log starts at step 0; the outcome closes the event log.
    assert!(r.steps["/text/phase"].contains(&0));
    let events = strings(&r, "/text/events", TextLog::descriptor_text().component);
    let end = events.last().unwrap();
    assert!(
        end.starts_with(&format!("END FAIL after {STEPS} steps")),
        "{events:?}"
    );
    // The end effector's positions are the chain's, metres in the robot's workspace.
    let ee: Vec<[f32; 3]> = r.chunks["/world/ee"]
        .iter()
        .flat_map(|c| c.iter_slices::<[f32; 3]>(Points3D::descriptor_positions().component))
        .flat_map(|rows| rows.to_vec())
        .collect();
    assert_eq!(ee.len(), STEPS);
    assert!(ee
        .iter()
        .all(|p| p.iter().all(|x| x.is_finite() && x.abs() < 2.0)));
}

#[test]
fn both_arms_share_one_file_under_their_names() {
    let path = tmp("both.rrd");
    let s = run(&VideoArgs {
        arm: "both".into(),
        ..args(path.clone(), PolicyKind::Expert, 8)
    })
    .unwrap();
    let r = read(&path);
    let _ = std::fs::remove_file(&path);
    assert_eq!(s.records.len(), 2);
    for arm in ["baseline", "probeact"] {
        let ee = format!("/{arm}/world/ee");
        assert_eq!(r.steps.get(&ee), Some(&(0..8).collect()), "{ee}");
        assert!(r.steps.contains_key(&format!("/{arm}/camera/wrist")));
    }
    assert!(!r.steps.contains_key("/world/ee"));
}

#[test]
fn the_probes_detections_carry_its_confidence() {
    // The shipped BcPolicy and probe: detections from hidden states, each labelled with its confidence.
    let path = tmp("bc.rrd");
    let s = run(&args(path.clone(), PolicyKind::Bc, 4)).unwrap();
    let r = read(&path);
    let _ = std::fs::remove_file(&path);
    assert!(s.records[0].error.is_none(), "{:?}", s.records[0].error);
    let labels = strings(
        &r,
        "/world/detections",
        Points3D::descriptor_labels().component,
    );
    assert!(!labels.is_empty(), "no labelled detections");
    for l in &labels {
        let c: f64 = l.parse().unwrap();
        assert!((0.0..=1.0).contains(&c), "{l}");
    }
}

#[test]
fn eval_keeps_failures_only_as_asked_and_leaves_no_partial_file() {
    let dir = tmp("eval");
    std::fs::create_dir_all(&dir).unwrap();
    let run_config = RunConfig {
        max_steps: Some(6),
        perception: PerceptionSource::Oracle,
        ..RunConfig::default()
    };
    let spec = EpisodeSpec {
        id: 4,
        init: INIT,
        seed: episode_seed(7, 0, INIT),
        category: "none".into(),
        level: 1,
        split: "rerun".into(),
    };
    // One scene for both episodes (each starts from its init state): only the files are under test here.
    let mut env = Env::new(
        &DataPaths::from_env(),
        Suite::Spatial,
        "0",
        EnvConfig::default(),
    )
    .unwrap();
    let mut episode = |keep: Keep, pretend_success: bool| {
        let rec = EpisodeRecordings {
            dir: dir.clone(),
            keep,
            preset: Preset::Fast,
        };
        let mut chain =
            from_config(FixedProbe::default(), &InterventionConfig::default(), 1).unwrap();
        let mut expert = ScriptedExpert::new(ExpertConfig {
            fault: Some(ExpertFault::GraspOffset(nalgebra::Vector3::new(
                0.06, 0.0, 0.0,
            ))),
            ..ExpertConfig::default()
        });
        let mut on = rec.start(&env, spec.id, Arm::Probeact).unwrap();
        let mut record = run_arm_observed(
            &mut env,
            &mut expert,
            &mut chain,
            &spec,
            Arm::Probeact,
            &run_config,
            &mut |env, v| on.observe(env, v),
        );
        record.success = pretend_success;
        rec.finish(on, &mut env, &record).unwrap()
    };
    let file = EpisodeRecordings::path(&dir, 4, Arm::Probeact);
    // A success under `failures`: nothing kept, nothing left behind.
    assert_eq!(episode(Keep::Failures, true), None);
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
    // A failure: the whole recording under its final name.
    assert_eq!(episode(Keep::Failures, false), Some(file.clone()));
    let r = read(&file);
    assert_eq!(r.steps["/world/ee"], (0..6).collect());
    assert_eq!(r.steps["/camera/agentview"], (0..=6).collect());
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("ep4-probeact.rrd")]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn eval_writes_a_recording_per_episode_arm_through_the_binary() {
    let d = common::dir("rerun", "eval");
    let m = common::manifest(&d);
    let (out, rrd) = (d.join("r.jsonl"), d.join("rrd"));
    let o = Command::new(common::BIN)
        .args([
            "eval",
            "--policy",
            "expert",
            "--oracle",
            "--quiet",
            "--fast-render",
        ])
        .args([
            "--expert-grasp-offset",
            "0.06,0,0",
            "--max-steps",
            "5",
            "--limit",
            "1",
        ])
        .args(["--rerun-of", "all"])
        .arg("--manifest")
        .arg(&m)
        .arg("--out")
        .arg(&out)
        .arg("--rerun")
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let records = common::records(&out);
    assert_eq!(records.len(), 2, "one episode, both arms");
    let mut files: Vec<_> = std::fs::read_dir(&rrd)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    let mut want: Vec<String> = records
        .iter()
        .map(|r| format!("ep{}-{}.rrd", r.id, r.arm.name()))
        .collect();
    want.sort();
    assert_eq!(files, want);
    for r in &records {
        let read = read(&EpisodeRecordings::path(&rrd, r.id, r.arm));
        assert_eq!(
            read.steps["/world/ee"],
            (0..5).collect(),
            "{}",
            r.arm.name()
        );
        assert_eq!(read.steps["/camera/wrist"], (0..=5).collect());
    }
    let _ = std::fs::remove_dir_all(&d);
}
