//! `probeact eval --policy remote` end to end: a whole paired episode (baseline and ProbeAct, the shipped
//! probe on the hidden states the server returns) through the command, against a local **stand-in** for an
//! OpenVLA-OFT deploy server that wraps the shipped BcPolicy, must give the same records as `probeact eval
//! --policy bc` in process: outcomes, steps, queries, events, zones, interventions, detections.
//!
//! The stand-in answers as OpenVLA-OFT's deploy server does: a json_numpy request (`full_image`,
//! `wrist_image`, `state`, `instruction`) in, un-normalised actions out, the gripper in the training data's
//! convention (1 = open, 0 = close), so the client's LIBERO gripper post-processing (`g ← −sign(2g − 1)`)
//! runs on every action. BcPolicy's binarised gripper (±1) survives that round trip exactly; its hidden
//! states travel as float32 with their token layout (the `hidden_layout` extension), so the probe reads the
//! same last token it reads in process.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use probeact_eval::benchmark::EpisodeRecord;
use probeact_eval::cli::demo::{demo_manifest, SHIPPED_PROBE, SHIPPED_WEIGHTS};
use probeact_eval::policy::bc::BcPolicy;
use probeact_eval::policy::remote::json_numpy::{decode, encode_f32, encode_f64};
use probeact_eval::policy::remote::stand_in::StandInServer;
use probeact_eval::policy::{cameras, CameraImage, Observation, Policy};
use probeact_sim_libero::DataPaths;
use serde_json::{json, Value};

const MAX_STEPS: &str = "24";

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probeact-remote-it-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The stand-in's answer to one request: BcPolicy's chunk and hidden states in OpenVLA-OFT's reply format.
fn answer(policy: &Mutex<BcPolicy>, req: &Value) -> (u16, String) {
    let image = |field: &str| -> (Vec<u8>, usize, usize) {
        let a = decode(&req[field]).expect(field);
        let bytes = a.data.iter().map(|v| *v as u8).collect();
        (bytes, a.shape[1], a.shape[0])
    };
    let (full, fw, fh) = image("full_image");
    let (wrist, ww, wh) = image("wrist_image");
    let state = decode(&req["state"]).expect("state").data;
    let instruction = req["instruction"].as_str().unwrap_or_default().to_string();
    let obs = Observation {
        images: vec![
            CameraImage {
                name: cameras::AGENTVIEW,
                width: fw,
                height: fh,
                rgb: &full,
            },
            CameraImage {
                name: cameras::EYE_IN_HAND,
                width: ww,
                height: wh,
                rgb: &wrist,
            },
        ],
        proprio: &state,
        ee: nalgebra::Point3::new(state[0], state[1], state[2]),
        gripper_width: state[6] - state[7],
        instruction: &instruction,
        step: 0,
    };
    let out = match policy.lock().unwrap().act(&obs) {
        Ok(o) => o,
        // deploy.py's answer to any exception.
        Err(_) => return (200, "\"error\"".into()),
    };
    let actions: Vec<Value> = out
        .actions
        .iter()
        .map(|a| {
            let mut a = *a;
            a[6] = (1.0 - a[6]) / 2.0; // LIBERO's −1 open / +1 close → the training data's 1 open / 0 close
            encode_f64(&a, &[7])
        })
        .collect();
    let hidden: Vec<Value> = out
        .hidden
        .iter()
        .map(|h| encode_f32(h.data(), &[h.tokens(), h.dim()]))
        .collect();
    let layers: Vec<u32> = out.hidden.iter().map(|h| h.layer().unwrap_or(0)).collect();
    let layout = out.hidden.first().map(|h| h.layout().clone());
    let reply = json!({
        "actions": actions,
        "hidden_states": hidden,
        "hidden_layer": layers,
        "hidden_layout": layout,
    });
    (200, reply.to_string())
}

fn eval(manifest: &Path, out: &Path, policy: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_probeact"))
        .args(["eval", "--manifest"])
        .arg(manifest)
        .args(policy)
        .arg("--probe")
        .arg(SHIPPED_PROBE)
        .args(["--max-steps", MAX_STEPS, "--quiet", "--out"])
        .arg(out)
        .status()
        .unwrap();
    assert!(
        status.success(),
        "probeact eval {policy:?} failed: {status}"
    );
}

fn records(path: &Path) -> Vec<EpisodeRecord> {
    probeact_eval::benchmark::jsonl::read::<EpisodeRecord>(path)
        .unwrap()
        .records
        .into_iter()
        .map(|mut r| {
            // Timing fields aside.
            r.wall_s = 0.0;
            r.chain_us = 0.0;
            r.policy_us = 0.0;
            r.timing = None;
            r
        })
        .collect()
}

/// About 70 s here (two paired runs of the binary, rendering every step): a slow suite, which `.ci/run` runs
/// with the other `--ignored` tests.
#[test]
#[ignore = "slow: two paired probeact eval runs (~70 s)"]
fn a_paired_episode_through_a_stand_in_server_gives_the_in_process_records() {
    let mut m = demo_manifest(&DataPaths::from_env(), 1).unwrap();
    m.episodes.truncate(1);
    let manifest = tmp("manifest.json");
    m.write_json(&manifest).unwrap();

    // One libtorch thread, as `eval`'s workers run: a multi-threaded product sums in another order.
    tch::set_num_threads(1);
    let (mut policy, _) = BcPolicy::load(SHIPPED_WEIGHTS, tch::Device::Cpu).unwrap();
    // As `eval --policy bc` does in process: only the probe's layer, which the server then returns alone
    // (recorded as that layer, as OpenVLA-OFT's server does for `--hidden_layer L`).
    let layer =
        probeact_eval::cli::eval_cmd::resolve_probe_layer(Path::new(SHIPPED_PROBE), None).unwrap();
    policy
        .set_hidden_layers(vec![u32::try_from(layer).unwrap()])
        .unwrap();
    let size = policy.config().image_size.to_string();
    let policy = Mutex::new(policy);
    let server = StandInServer::start(move |req| answer(&policy, req)).unwrap();

    let local = tmp("local.jsonl");
    eval(
        &manifest,
        &local,
        &["--policy", "bc", "--weights", SHIPPED_WEIGHTS],
    );
    let remote = tmp("remote.jsonl");
    eval(
        &manifest,
        &remote,
        &[
            "--policy",
            "remote",
            "--url",
            server.url(),
            "--image-size",
            &size,
            "--retries",
            "0",
        ],
    );
    let (a, b) = (records(&local), records(&remote));
    assert_eq!(a.len(), 2, "both arms in process");
    assert!(a.iter().all(|r| r.error.is_none()), "{a:?}");
    assert_eq!(
        a, b,
        "the remote run's records differ from the in-process run's"
    );
    let _ = std::fs::remove_dir_all(local.parent().unwrap());
}
