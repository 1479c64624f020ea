//! Tests of [`BcPolicy`]: acting from an observation, the hidden-state layout the probe pools, and the weight
//! file (bit-identical f32 round trip, f16, errors on mismatch). Training tests are in `train/tests.rs`.

#![allow(clippy::unwrap_used)]

use super::file::{WeightDtype, BC_FORMAT};
use super::*;
use crate::libero::observation;
use probeact_probe::Pooling;
use probeact_sim_libero::{Images, RgbImage};
use std::collections::BTreeMap;

/// A small architecture for fast tests.
pub(crate) fn tiny_config() -> BcConfig {
    BcConfig {
        image_size: 32,
        grid: 8,
        dim: 32,
        layers: 2,
        heads: 4,
        max_words: 6,
        hash_buckets: 8,
        chunk: 4,
        mlp_ratio: 2,
    }
}

pub(crate) fn tiny_policy(seed: u64) -> BcPolicy {
    tch::set_num_threads(1);
    let c = tiny_config();
    let tok = Tokenizer::build(
        ["pick up the bowl", "open the drawer"],
        c.hash_buckets,
        c.max_words,
    );
    let net = BcNet::new(&c, tok.table_size(), Device::Cpu, seed).unwrap();
    let norm = Normalizer::fit(
        &[
            [0.1, 0.2, -0.1, 0.0, 0.0, 0.05, 1.0],
            [-0.3, 0.0, 0.2, 0.1, 0.0, 0.0, -1.0],
        ],
        &[[0.0; 8], [0.5; 8]],
    );
    BcPolicy::new(net, tok, norm).unwrap()
}

pub(crate) fn state() -> probeact_sim_libero::Observation {
    probeact_sim_libero::Observation {
        proprio: [0.1, -0.2, 1.0, 3.1, 0.0, 0.1, 0.02, -0.02],
        eef_pos: [0.0; 3],
        eef_quat: [1.0, 0.0, 0.0, 0.0],
        hand_quat: [1.0, 0.0, 0.0, 0.0],
        arm_qpos: [0.0; 7],
        finger_qpos: [0.02, -0.02],
        gripper_width: 0.04,
        objects: BTreeMap::new(),
    }
}

pub(crate) fn images(size: usize, k: u8) -> Images {
    let img = |o: u8| RgbImage {
        width: size,
        height: size,
        data: (0..size * size * 3)
            .map(|i| (i as u8).wrapping_mul(7).wrapping_add(o))
            .collect(),
    };
    Images {
        agentview: img(k),
        eye_in_hand: img(k.wrapping_add(100)),
    }
}

fn act(p: &mut BcPolicy, imgs: &Images, instruction: &str) -> PolicyOutput {
    let s = state();
    let obs = observation(&s, Some(imgs), "");
    p.act(&Observation {
        instruction,
        ..obs.clone()
    })
    .unwrap()
}

#[test]
fn act_gives_a_chunk_of_libero_actions_and_every_layer() {
    let mut p = tiny_policy(0);
    let imgs = images(32, 0);
    let out = act(&mut p, &imgs, "pick up the bowl");
    assert_eq!(out.actions.len(), 4);
    for a in &out.actions {
        assert!(a[..6].iter().all(|v| (-1.0..=1.0).contains(v)));
        assert!(a[6] == 1.0 || a[6] == -1.0);
    }
    assert_eq!(out.hidden.len(), 3);
    let words = 4;
    for (l, h) in out.hidden.iter().enumerate() {
        assert_eq!(h.layer(), Some(l as u32));
        assert_eq!(h.tokens(), 2 * 64 + words + 1 + 4);
        assert_eq!(h.dim(), 32);
        let lay = h.layout();
        assert_eq!(lay.images.len(), 2);
        assert_eq!(
            (lay.images[0].start, lay.images[0].rows, lay.images[0].cols),
            (0, 8, 8)
        );
        assert_eq!(lay.images[1].start, 64);
        assert_eq!(lay.language, Some((128, words)));
        // The four poolings of Table 5 all apply.
        for pooling in [
            Pooling::ImgSpatial { grid: 4 },
            Pooling::ImgMean,
            Pooling::LastToken,
            Pooling::LangMean,
        ] {
            assert!(pooling.pool(h).is_ok(), "{pooling}");
        }
    }
    // Layer 0 is the embedded input: its image tokens change with the image, its language tokens do not.
    let other = act(&mut p, &images(32, 9), "pick up the bowl");
    let h0 = (&out.hidden[0], &other.hidden[0]);
    assert_ne!(h0.0.data()[..32], h0.1.data()[..32]);
    assert_eq!(
        h0.0.data()[128 * 32..132 * 32],
        h0.1.data()[128 * 32..132 * 32]
    );
}

#[test]
fn hidden_states_match_the_forward_pass_tokens() {
    let mut p = tiny_policy(1);
    p.set_hidden_layers(vec![2]).unwrap();
    assert!(p.set_hidden_layers(vec![3]).is_err());
    let imgs = images(32, 3);
    let out = act(&mut p, &imgs, "open the drawer");
    assert_eq!(out.hidden.len(), 1);
    // The last token is the last action query, whose final-layer state the head reads.
    let h = &out.hidden[0];
    let last = Pooling::LastToken.pool(h).unwrap();
    let s = state();
    let obs = observation(&s, Some(&imgs), "");
    let input = p.input(&obs, "open the drawer").unwrap();
    let full = p.net().forward(&input, true).unwrap();
    let want = Vec::<f32>::try_from(full.hidden[2].get(0).get(-1)).unwrap();
    // `act` runs the unpadded sequence without a key mask (`query`), the batched forward the padded one with
    // it: the same arithmetic, summed in another order.
    for (a, b) in last.iter().zip(&want) {
        assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
    }
}

#[test]
fn missing_or_wrong_images_are_errors() {
    let mut p = tiny_policy(0);
    let s = state();
    let obs = observation(&s, None, "");
    assert!(matches!(
        p.act(&Observation {
            instruction: "x",
            ..obs.clone()
        }),
        Err(PolicyError::MissingInput { .. })
    ));
    let big = images(64, 0);
    let obs = observation(&s, Some(&big), "");
    assert!(matches!(
        p.act(&Observation {
            instruction: "x",
            ..obs.clone()
        }),
        Err(PolicyError::Shape { .. })
    ));
    let mut bad = state();
    bad.proprio[3] = f64::NAN;
    let imgs = images(32, 0);
    let obs = observation(&bad, Some(&imgs), "");
    assert!(matches!(
        p.act(&Observation {
            instruction: "x",
            ..obs.clone()
        }),
        Err(PolicyError::NonFinite { .. })
    ));
}

fn tmp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("probeact-bc-{}-{name}", std::process::id()))
}

#[test]
fn save_load_act_is_bit_identical_in_f32() {
    let mut p = tiny_policy(2);
    let imgs = images(32, 5);
    let before = act(&mut p, &imgs, "pick up the bowl quickly");
    let path = tmp("f32.safetensors");
    p.save(&path, WeightDtype::F32, serde_json::json!({"test": 1}))
        .unwrap();
    let (mut q, header) = BcPolicy::load(&path, Device::Cpu).unwrap();
    assert_eq!(header.format, BC_FORMAT);
    assert_eq!(header.meta["test"], 1);
    assert_eq!(q.tokenizer(), p.tokenizer());
    assert_eq!(q.normalizer(), p.normalizer());
    let after = act(&mut q, &imgs, "pick up the bowl quickly");
    assert_eq!(before, after);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn f16_files_are_smaller_stable_and_close() {
    let mut p = tiny_policy(3);
    let (a, b) = (tmp("a16.safetensors"), tmp("b16.safetensors"));
    p.save(&a, WeightDtype::F16, serde_json::Value::Null)
        .unwrap();
    let f32_path = tmp("a32.safetensors");
    p.save(&f32_path, WeightDtype::F32, serde_json::Value::Null)
        .unwrap();
    let (s16, s32) = (
        std::fs::metadata(&a).unwrap().len(),
        std::fs::metadata(&f32_path).unwrap().len(),
    );
    assert!(s16 * 10 < s32 * 6, "{s16} vs {s32}");
    let (mut q, h) = BcPolicy::load(&a, Device::Cpu).unwrap();
    assert_eq!(h.weights, WeightDtype::F16);
    // Re-saving the half-precision weights in f16 gives the same bytes.
    q.save(&b, WeightDtype::F16, serde_json::Value::Null)
        .unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let s = state();
    let imgs = images(32, 1);
    let obs = observation(&s, Some(&imgs), "");
    let (x, y) = (
        p.act(&Observation {
            instruction: "open the drawer",
            ..obs.clone()
        })
        .unwrap(),
        q.act(&Observation {
            instruction: "open the drawer",
            ..obs.clone()
        })
        .unwrap(),
    );
    let last = |o: &PolicyOutput| Pooling::LastToken.pool(o.hidden.last().unwrap()).unwrap();
    let (lx, ly) = (last(&x), last(&y));
    let err = lx
        .iter()
        .zip(&ly)
        .map(|(u, v)| (u - v).abs())
        .fold(0.0f32, f32::max);
    assert!(err < 0.05, "max deviation {err}");
    for f in [a, b, f32_path] {
        std::fs::remove_file(f).unwrap();
    }
}

#[test]
fn corrupt_or_mismatched_files_are_format_errors() {
    let p = tiny_policy(4);
    let path = tmp("bad.safetensors");
    assert!(matches!(
        BcPolicy::load(&path, Device::Cpu),
        Err(EvalError::Io { .. })
    ));
    std::fs::write(&path, b"not a safetensors file").unwrap();
    assert!(matches!(
        BcPolicy::load(&path, Device::Cpu),
        Err(EvalError::Format { .. })
    ));
    // Truncated.
    p.save(&path, WeightDtype::F32, serde_json::Value::Null)
        .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
    assert!(matches!(
        BcPolicy::load(&path, Device::Cpu),
        Err(EvalError::Format { .. })
    ));
    // A header whose architecture does not match the tensors.
    let blobs = super::file::model_blobs(&p, WeightDtype::F32).unwrap();
    let mut header = super::file::BcFileHeader {
        format: BC_FORMAT.into(),
        version: super::file::BC_VERSION,
        config: BcConfig {
            dim: 64,
            heads: 4,
            ..tiny_config()
        },
        vocab: p.tokenizer().words().to_vec(),
        weights: WeightDtype::F32,
        meta: serde_json::Value::Null,
    };
    super::file::write_file(&path, "probeact_bc", &header, &blobs).unwrap();
    let err = BcPolicy::load(&path, Device::Cpu).unwrap_err();
    assert!(err.to_string().contains("weight"), "{err}");
    // A vocabulary of another size than the embedding table.
    header.config = tiny_config();
    header.vocab.push("zzz".into());
    super::file::write_file(&path, "probeact_bc", &header, &blobs).unwrap();
    assert!(BcPolicy::load(&path, Device::Cpu).is_err());
    // Another dtype than the header says.
    header.vocab.pop();
    header.weights = WeightDtype::F16;
    super::file::write_file(&path, "probeact_bc", &header, &blobs).unwrap();
    let err = BcPolicy::load(&path, Device::Cpu).unwrap_err();
    assert!(err.to_string().contains("F32"), "{err}");
    // An unknown version.
    header.weights = WeightDtype::F32;
    header.version = 99;
    super::file::write_file(&path, "probeact_bc", &header, &blobs).unwrap();
    assert!(matches!(
        BcPolicy::load(&path, Device::Cpu),
        Err(EvalError::Format { .. })
    ));
    std::fs::remove_file(&path).unwrap();
}
