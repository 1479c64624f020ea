//! The probe file: save → load → predict is bit-identical; corrupted or mismatched files are errors.
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use probeact_probe::file::{read_probe_header, PROBE_VERSION};
use probeact_probe::synthetic::{hidden_state_for, SyntheticConfig, SyntheticScenes};
use probeact_probe::{
    train_probe, MemoryFrames, MlpConfig, PcaConfig, Pooling, Probe, ProbeConfig, ProbeError,
    TrainConfig, TrainedProbe,
};
use safetensors::tensor::{SafeTensors, TensorView};
use tch::Device;

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("probe_file");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn small_probe() -> (TrainedProbe, Vec<Vec<f32>>) {
    tch::set_num_threads(1);
    let scenes = SyntheticScenes::new(SyntheticConfig {
        feature_dim: 32,
        slots: 3,
        ..SyntheticConfig::default()
    })
    .unwrap();
    let frames = scenes.sample(300, 10, 5).unwrap();
    let inputs = frames.iter().take(20).map(|f| f.features.clone()).collect();
    let config = ProbeConfig {
        layer: Some(3),
        pooling: Pooling::ImgSpatial { grid: 2 },
        pca: PcaConfig {
            n_components: 8,
            ..PcaConfig::default()
        },
        mlp: MlpConfig {
            hidden: vec![32, 16],
            slots: 3,
            dropout: 0.1,
        },
        confidence_threshold: 0.5,
    };
    let train = TrainConfig {
        epochs: 3,
        batch_size: 64,
        log_every: 0,
        ..TrainConfig::default()
    };
    let (probe, _) = train_probe(&mut MemoryFrames::new(frames).unwrap(), &config, &train).unwrap();
    (probe, inputs)
}

fn bits(p: &TrainedProbe, inputs: &[Vec<f32>]) -> Vec<u64> {
    inputs
        .iter()
        .flat_map(|x| p.predict_slots(x).unwrap())
        .flat_map(|d| {
            [
                d.position.x.to_bits(),
                d.position.y.to_bits(),
                d.position.z.to_bits(),
                d.confidence.to_bits(),
            ]
        })
        .collect()
}

/// Rewrites a saved probe with `edit` applied to its tensors and metadata.
fn rewrite(
    src: &Path,
    dst: &Path,
    edit: impl FnOnce(
        &mut Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)>,
        &mut HashMap<String, String>,
    ),
) {
    let bytes = std::fs::read(src).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut meta = meta.metadata().clone().unwrap();
    let mut tensors: Vec<_> = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    edit(&mut tensors, &mut meta);
    let views: Vec<_> = tensors
        .iter()
        .map(|(n, d, s, b)| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap()))
        .collect();
    safetensors::tensor::serialize_to_file(views, Some(meta), dst).unwrap();
}

#[test]
fn save_load_predict_is_bit_identical() {
    let (probe, inputs) = small_probe();
    let path = tmp("roundtrip.safetensors");
    probe
        .save(&path, serde_json::json!({"command": "test", "seed": 0}))
        .unwrap();
    let loaded = TrainedProbe::load(&path, Device::Cpu).unwrap();
    assert_eq!(bits(&probe, &inputs), bits(&loaded, &inputs));
    let moved = loaded.to_device(Device::Cpu).unwrap();
    assert_eq!(
        bits(&moved, &inputs),
        bits(&loaded, &inputs),
        "to_device copies weights exactly"
    );
    assert_eq!(loaded.config(), probe.config());
    let header = read_probe_header(&path).unwrap();
    assert_eq!(
        (header.version, header.feature_dim, header.pca_dim),
        (PROBE_VERSION, 32, 8)
    );
    assert_eq!(header.meta["command"], "test");
    // The trait path (pool → PCA → MLP) agrees with the pooled path.
    let h = hidden_state_for(&inputs[0], 2, 3).unwrap();
    assert_eq!(
        loaded.predict(&h).unwrap(),
        loaded.predict_features(&inputs[0]).unwrap()
    );
    assert!(loaded.predict_features(&inputs[0][..31]).is_err());
    let mut nan = inputs[0].clone();
    nan[4] = f32::NAN;
    assert!(matches!(
        loaded.predict_features(&nan),
        Err(ProbeError::NonFinite { index: 4, .. })
    ));
}

#[test]
fn corrupted_and_mismatched_files_are_errors() {
    let (probe, _) = small_probe();
    let good = tmp("good.safetensors");
    probe.save(&good, serde_json::Value::Null).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let bad = tmp("bad.safetensors");
    let load = |p: &PathBuf| TrainedProbe::load(p, Device::Cpu);

    std::fs::write(&bad, &bytes[..bytes.len() / 2]).unwrap();
    assert!(
        matches!(load(&bad), Err(ProbeError::Format { .. })),
        "truncated"
    );
    std::fs::write(&bad, b"garbage").unwrap();
    assert!(
        matches!(load(&bad), Err(ProbeError::Format { .. })),
        "garbage"
    );
    assert!(matches!(
        load(&tmp("missing.safetensors")),
        Err(ProbeError::Io { .. })
    ));

    rewrite(&good, &bad, |_, meta| {
        let mut h: serde_json::Value = serde_json::from_str(&meta["probeact_probe"]).unwrap();
        h["version"] = serde_json::json!(PROBE_VERSION + 1);
        meta.insert("probeact_probe".into(), h.to_string());
    });
    let err = load(&bad).unwrap_err();
    assert!(
        matches!(&err, ProbeError::Format { reason, .. } if reason.contains("version")),
        "{err}"
    );

    rewrite(&good, &bad, |_, meta| {
        meta.clear();
    });
    assert!(
        matches!(load(&bad), Err(ProbeError::Format { .. })),
        "no probe header"
    );

    rewrite(&good, &bad, |tensors, _| {
        let t = tensors
            .iter_mut()
            .find(|t| t.0 == "pca.components")
            .unwrap();
        t.2 = vec![4, 64]; // same bytes, wrong shape
    });
    assert!(
        matches!(load(&bad), Err(ProbeError::Shape { .. })),
        "wrong PCA shape"
    );

    rewrite(&good, &bad, |tensors, _| {
        tensors.retain(|t| t.0 != "mlp.head.bias")
    });
    assert!(load(&bad).is_err(), "missing MLP tensor");

    rewrite(&good, &bad, |_, meta| {
        let mut h: serde_json::Value = serde_json::from_str(&meta["probeact_probe"]).unwrap();
        h["config"]["mlp"]["hidden"] = serde_json::json!([32, 17]);
        meta.insert("probeact_probe".into(), h.to_string());
    });
    assert!(
        matches!(load(&bad), Err(ProbeError::Shape { .. })),
        "architecture mismatch"
    );
}

/// Regression: loading errors that came from the header's config, the PCA parts or the MLP weights did not
/// name the file (`invalid config `confidence_threshold``, `shape mismatch in mlp.head.bias`), and NaN
/// weights loaded silently. Every one now carries the path.
#[test]
fn regression_probe_load_errors_name_the_file() {
    let (probe, _) = small_probe();
    let good = tmp("named_good.safetensors");
    probe.save(&good, serde_json::Value::Null).unwrap();
    let bad = tmp("named_bad.safetensors");
    let shown = bad.display().to_string();
    let load_err = || TrainedProbe::load(&bad, Device::Cpu).unwrap_err();

    rewrite(&good, &bad, |_, meta| {
        let mut h: serde_json::Value = serde_json::from_str(&meta["probeact_probe"]).unwrap();
        h["config"]["confidence_threshold"] = serde_json::json!(2.0);
        meta.insert("probeact_probe".into(), h.to_string());
    });
    let e = load_err();
    assert!(matches!(e, ProbeError::Format { .. }), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains(&shown) && text.contains("confidence_threshold"),
        "{text}"
    );

    rewrite(&good, &bad, |tensors, _| {
        tensors.retain(|t| t.0 != "mlp.head.bias")
    });
    let text = load_err().to_string();
    assert!(
        text.contains(&shown) && text.contains("mlp.head.bias") && text.contains("missing"),
        "{text}"
    );

    rewrite(&good, &bad, |_, meta| {
        let mut h: serde_json::Value = serde_json::from_str(&meta["probeact_probe"]).unwrap();
        h["config"]["mlp"]["hidden"] = serde_json::json!([32, 17]);
        meta.insert("probeact_probe".into(), h.to_string());
    });
    let e = load_err();
    assert!(matches!(e, ProbeError::Shape { .. }), "{e:?}");
    assert!(e.to_string().contains(&shown), "{e}");

    // A NaN in a weight (a flipped exponent bit): named, with the tensor and the index.
    rewrite(&good, &bad, |tensors, _| {
        let t = tensors
            .iter_mut()
            .find(|t| t.0 == "mlp.head.weight")
            .unwrap();
        t.3[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    match load_err() {
        ProbeError::NonFinite { what, index } => {
            assert!(
                what.contains(&shown) && what.contains("mlp.head.weight"),
                "{what}"
            );
            assert_eq!(index, 2);
        }
        other => panic!("{other:?}"),
    }
    rewrite(&good, &bad, |tensors, _| {
        let t = tensors
            .iter_mut()
            .find(|t| t.0 == "pca.components")
            .unwrap();
        t.3[0..4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    });
    assert!(
        matches!(load_err(), ProbeError::NonFinite { index: 0, .. }),
        "infinite PCA loading"
    );
    rewrite(&good, &bad, |tensors, _| {
        let t = tensors
            .iter_mut()
            .find(|t| t.0 == "scale.target_mean")
            .unwrap();
        t.3[0..8].copy_from_slice(&f64::NAN.to_le_bytes());
    });
    assert!(load_err().to_string().contains("scale.target_mean"));

    // Another dtype than the format's: the PCA mean as f64 (same element count), an MLP weight as f16.
    rewrite(&good, &bad, |tensors, _| {
        let t = tensors.iter_mut().find(|t| t.0 == "pca.mean").unwrap();
        let v: Vec<u8> =
            t.3.chunks_exact(4)
                .flat_map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])).to_le_bytes())
                .collect();
        t.1 = safetensors::Dtype::F64;
        t.3 = v;
    });
    let e = load_err();
    assert!(
        matches!(&e, ProbeError::Shape { what, got, .. } if what.contains(&shown) && got.contains("F64")),
        "{e}"
    );
    rewrite(&good, &bad, |tensors, _| {
        let t = tensors.iter_mut().find(|t| t.0 == "mlp.head.bias").unwrap();
        t.3.truncate(t.3.len() / 2);
        t.1 = safetensors::Dtype::F16;
    });
    let text = load_err().to_string();
    assert!(
        text.contains(&shown) && text.contains("mlp.head.bias") && text.contains("F16"),
        "{text}"
    );
}
