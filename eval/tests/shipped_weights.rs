//! The shipped BcPolicy weights (`eval/weights/bc_spatial.safetensors`, trained on the GPU machine; see
//! `tools/bc_gpu/README.md`): the file is the one its manifest describes (sha256, size, dtype, architecture),
//! the existing loader reads it, and one `act` on a synthetic observation of the right shape gives a chunk of
//! finite LIBERO actions and a hidden state per layer. Fast (one CPU forward pass), so on by default.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_eval::cli::train_policy::sha256_file;
use probeact_eval::libero::observation;
use probeact_eval::policy::bc::file::WeightDtype;
use probeact_eval::policy::bc::{BcConfig, BcPolicy};
use probeact_eval::policy::Policy;
use probeact_sim_libero::{Images, RgbImage};
use std::collections::BTreeMap;
use std::path::PathBuf;
use tch::Device;

fn weights_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("weights")
}

fn manifest() -> serde_json::Value {
    let p = weights_dir().join("bc_spatial.safetensors.manifest.json");
    let text = std::fs::read_to_string(&p).expect("the manifest is committed beside the weights");
    serde_json::from_str(&text).expect("the manifest is JSON")
}

#[test]
fn shipped_file_matches_its_manifest() {
    let m = manifest();
    let (sha, size) = sha256_file(&weights_dir().join("bc_spatial.safetensors")).unwrap();
    assert_eq!(m["sha256"].as_str(), Some(sha.as_str()), "sha256");
    assert_eq!(m["size_bytes"].as_u64(), Some(size), "size_bytes");
    assert_eq!(m["weights"].as_str(), Some("f16"), "shipped in f16");
    assert!(m["seed"].is_u64(), "the manifest records the seed");
    assert!(
        m["command"]
            .as_str()
            .is_some_and(|c| c.contains("train-policy")),
        "the manifest records the command"
    );
    assert_eq!(
        m["file"].as_str(),
        Some("bc_spatial.safetensors"),
        "names the shipped file"
    );
    assert!(
        m["shipped"]["reason"]
            .as_str()
            .is_some_and(|r| !r.is_empty()),
        "says why the artifact is in git"
    );
}

#[test]
fn shipped_policy_loads_and_acts() {
    tch::set_num_threads(1);
    let (mut policy, header) =
        BcPolicy::load(weights_dir().join("bc_spatial.safetensors"), Device::Cpu).unwrap();
    assert_eq!(header.weights, WeightDtype::F16);
    let model: BcConfig = serde_json::from_value(manifest()["model"].clone()).unwrap();
    assert_eq!(policy.config(), &model, "architecture as in the manifest");
    // Every libero_spatial instruction starts with these words, so they are in the vocabulary.
    assert!(header.vocab.iter().any(|w| w == "pick"));

    let c = policy.config().clone();
    let s = c.image_size;
    let img = |o: u8| RgbImage {
        width: s,
        height: s,
        data: (0..s * s * 3)
            .map(|i| (i as u8).wrapping_mul(13).wrapping_add(o))
            .collect(),
    };
    let images = Images {
        agentview: img(0),
        eye_in_hand: img(90),
    };
    // A Panda near LIBERO's home pose: gripper above the table, fingers open.
    let state = probeact_sim_libero::Observation {
        proprio: [-0.2, 0.0, 1.17, std::f64::consts::PI, 0.0, 0.0, 0.04, -0.04],
        eef_pos: [-0.2, 0.0, 1.17],
        eef_quat: [1.0, 0.0, 0.0, 0.0],
        hand_quat: [1.0, 0.0, 0.0, 0.0],
        arm_qpos: [0.0, -0.16, 0.0, -2.44, 0.0, 2.23, 0.79],
        finger_qpos: [0.04, -0.04],
        gripper_width: 0.08,
        objects: BTreeMap::new(),
    };
    let obs = observation(
        &state,
        Some(&images),
        "pick up the black bowl between the plate and the ramekin and place it on the plate",
    );
    let out = policy.act(&obs).unwrap();
    assert_eq!(out.actions.len(), c.chunk, "one chunk of actions");
    for a in &out.actions {
        assert!(a.iter().all(|v| v.is_finite()), "finite action {a:?}");
    }
    assert_eq!(out.hidden.len(), c.layers + 1, "input and every layer");
    for h in &out.hidden {
        assert_eq!(h.dim(), c.dim);
        assert!(h.data().iter().all(|v| v.is_finite()));
    }
}

/// The shipped probe (`eval/weights/probe_spatial.safetensors`, the Table 5 sweep's best channel): the file its
/// manifest describes, trained on the shipped weights' hidden states, loads, and records the layer `eval` and
/// `demo` then read.
#[test]
fn shipped_probe_matches_its_manifest_and_records_its_layer() {
    let dir = weights_dir();
    let text = std::fs::read_to_string(dir.join("probe_spatial.safetensors.manifest.json"))
        .expect("the probe's manifest is committed beside it");
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let path = dir.join("probe_spatial.safetensors");
    let (sha, size) = sha256_file(&path).unwrap();
    assert_eq!(m["sha256"].as_str(), Some(sha.as_str()), "sha256");
    assert_eq!(m["size_bytes"].as_u64(), Some(size), "size_bytes");
    assert_eq!(
        m["data"]["weights_sha256"].as_str(),
        manifest()["sha256"].as_str(),
        "trained on the shipped policy's hidden states"
    );
    assert!(m["shipped"]["reason"]
        .as_str()
        .is_some_and(|r| !r.is_empty()));
    let layer = probeact_eval::cli::eval_cmd::resolve_probe_layer(&path, None).unwrap();
    assert_eq!(m["channel"]["layer"].as_u64(), Some(layer as u64), "layer");
    let model: BcConfig = serde_json::from_value(manifest()["model"].clone()).unwrap();
    assert!(layer <= model.layers, "a layer the policy exposes");
}
