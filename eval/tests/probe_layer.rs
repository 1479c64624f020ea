//! Regression: `--probe-layer` used to be taken on trust. Every BcPolicy layer has the same width, so a probe
//! trained on layer 3 and fed layer 1 ran without complaint and predicted garbage (the demo's default was a
//! fixed `1` whatever the shipped probe had been trained on). `eval`, `demo` and `video` now take the layer the
//! probe file records, and refuse a flag that disagrees with it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use probeact_eval::cli::eval_cmd::resolve_probe_layer;
use probeact_eval::EvalError;
use probeact_probe::synthetic::{SyntheticConfig, SyntheticScenes};
use probeact_probe::{
    train_probe, MemoryFrames, MlpConfig, PcaConfig, Pooling, ProbeConfig, TrainConfig,
};

/// A small probe on synthetic frames (a stand-in for a trained one: only its header matters here).
fn probe_file(name: &str, layer: Option<u32>) -> PathBuf {
    tch::set_num_threads(1);
    let scenes = SyntheticScenes::new(SyntheticConfig {
        feature_dim: 16,
        slots: 2,
        ..SyntheticConfig::default()
    })
    .unwrap();
    let frames = scenes.sample(120, 6, 7).unwrap();
    let config = ProbeConfig {
        layer,
        pooling: Pooling::ImgSpatial { grid: 2 },
        pca: PcaConfig {
            n_components: 4,
            ..PcaConfig::default()
        },
        mlp: MlpConfig {
            hidden: vec![8],
            slots: 2,
            dropout: 0.0,
        },
        confidence_threshold: 0.5,
    };
    let train = TrainConfig {
        epochs: 1,
        batch_size: 32,
        log_every: 0,
        ..TrainConfig::default()
    };
    let (probe, _) = train_probe(&mut MemoryFrames::new(frames).unwrap(), &config, &train).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("probe_layer");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    probe
        .save(&path, serde_json::json!({"stand_in": "synthetic frames"}))
        .unwrap();
    path
}

#[test]
fn regression_probe_layer_comes_from_the_probe_file_and_a_disagreeing_flag_is_refused() {
    let p = probe_file("layer3.safetensors", Some(3));
    assert_eq!(
        resolve_probe_layer(&p, None).unwrap(),
        3,
        "the file's layer"
    );
    assert_eq!(
        resolve_probe_layer(&p, Some(3)).unwrap(),
        3,
        "an agreeing flag"
    );
    match resolve_probe_layer(&p, Some(1)) {
        Err(EvalError::Config { field, reason }) => {
            assert_eq!(field, "--probe-layer");
            assert!(
                reason.contains("layer 3") && reason.contains("says 1"),
                "{reason}"
            );
            assert!(
                reason.contains("layer3.safetensors"),
                "names the file: {reason}"
            );
        }
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn a_probe_without_a_recorded_layer_needs_the_flag() {
    let p = probe_file("nolayer.safetensors", None);
    assert_eq!(resolve_probe_layer(&p, Some(2)).unwrap(), 2);
    match resolve_probe_layer(&p, None) {
        Err(EvalError::Config { field, reason }) => {
            assert_eq!(field, "--probe-layer");
            assert!(reason.contains("records no layer"), "{reason}");
        }
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn a_missing_probe_file_is_an_error_naming_it() {
    let err = resolve_probe_layer(std::path::Path::new("/nonexistent/probe.safetensors"), None)
        .expect_err("no file");
    assert!(
        err.to_string().contains("/nonexistent/probe.safetensors"),
        "{err}"
    );
}
