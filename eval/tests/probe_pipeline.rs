//! The probe pipeline at toy scale, through the command functions: a BcPolicy from a tiny random config
//! (saved with the weight-file writer) → `collect-probe-data` (libero_spatial task 0, two 8-step episodes,
//! 64² cameras, two workers, so two shards) → `train-probe` on one channel → `train-probe --sweep` (Table 5:
//! one row per channel) → the probe files load back.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_eval::cli::probe_data::{self, CollectProbeDataArgs};
use probeact_eval::cli::train_probe::{self, TrainProbeArgs};
use probeact_eval::policy::bc::file::WeightDtype;
use probeact_eval::policy::bc::{BcConfig, BcNet, BcPolicy, Normalizer, Tokenizer};
use probeact_eval::policy::build::{PolicyArgs, PolicyKind};
use probeact_probe::{Dataset, Pooling, TrainedProbe};

fn tiny_weights(path: &std::path::Path) {
    let c = BcConfig {
        image_size: 64,
        grid: 16,
        dim: 16,
        layers: 1,
        heads: 2,
        mlp_ratio: 2,
        max_words: 12,
        hash_buckets: 8,
        chunk: 2,
    };
    let tok = Tokenizer::build(["pick up the black bowl and place it on the plate"], 8, 12);
    let net = BcNet::new(&c, tok.table_size(), tch::Device::Cpu, 5).unwrap();
    let policy = BcPolicy::new(net, tok, Normalizer::identity()).unwrap();
    policy
        .save(
            path,
            WeightDtype::F32,
            serde_json::json!({"test": "probe_pipeline"}),
        )
        .unwrap();
}

fn train_args(data: &std::path::Path) -> TrainProbeArgs {
    TrainProbeArgs {
        data: data.to_path_buf(),
        layer: None,
        pooling: None,
        out: None,
        sweep: false,
        out_dir: None,
        device: "cpu".into(),
        epochs: 3,
        batch_size: 4,
        lr: 1e-3,
        pca: 4,
        hidden: "16".into(),
        slots: 4,
        val_fraction: 0.5,
        test_fraction: 0.0,
        seed: 1,
        threads: Some(1),
        quiet: true,
    }
}

#[test]
fn collect_then_train_then_sweep() {
    tch::set_num_threads(1);
    let dir = std::env::temp_dir().join(format!("probeact-probe-pipeline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let weights = dir.join("bc.safetensors");
    tiny_weights(&weights);

    let data = dir.join("data");
    let collect = CollectProbeDataArgs {
        policy: PolicyArgs {
            weights: Some(weights.clone()),
            ..PolicyArgs::new(PolicyKind::Bc)
        },
        hidden_dim: 4096,
        hidden_grid: 4,
        suite: "libero_spatial".into(),
        tasks: "0".parse().unwrap(),
        inits: "0,1".parse().unwrap(),
        episodes_per_init: 1,
        seed: probe_data::DEFAULT_SEED,
        jobs: 2,
        out: data.clone(),
        layers: "all".into(),
        poolings: "all".into(),
        dtype: "f16".into(),
        max_steps: Some(8),
        perturbed: false,
        categories: Vec::new(),
        fast_render: true,
        shard: None,
        quiet: true,
    };
    let summary = probe_data::run(&collect).unwrap();
    assert_eq!(summary.episodes.len(), 2);
    assert_eq!(
        summary.frames,
        summary.episodes.iter().map(|e| e.steps).sum::<usize>()
    );
    assert!(summary.episodes.iter().all(|e| e.steps == 8 || e.success));
    assert_ne!(summary.episodes[0].seed, summary.episodes[1].seed);
    assert_eq!(summary.shards.len(), 2, "one shard per worker");
    // A second run into the same folder is refused rather than mixing datasets.
    assert!(probe_data::run(&collect).is_err());

    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["split"], "probe-train");
    assert_eq!(meta["base_seed"], probe_data::DEFAULT_SEED);
    let (sha, _) = probeact_eval::cli::train_policy::sha256_file(&weights).unwrap();
    assert_eq!(meta["policy"]["weights_sha256"], sha);
    assert_eq!(meta["summary"]["episodes"].as_array().unwrap().len(), 2);

    let ds = Dataset::open(&train_probe::dataset_files(&data).unwrap()).unwrap();
    // Layers 0 and 1 × four poolings; img-spatial is 4×4 cells of 16 features.
    assert_eq!(ds.header().channels.len(), 8);
    let spatial = ds
        .header()
        .channel_index(Some(1), Pooling::ImgSpatial { grid: 4 })
        .unwrap();
    assert_eq!(ds.header().channels[spatial].dim, 16 * 16);
    let mut frames = 0;
    ds.for_each_frame(&[spatial], &mut |f| {
        frames += 1;
        // libero_spatial task 0: the bowl to pick and the plate to place it on.
        assert_eq!(f.positions.len(), 2);
        let names = f.names.unwrap();
        assert!(
            names[0].contains("bowl") && names[1].contains("plate"),
            "{names:?}"
        );
        assert!(f.features[0].iter().all(|v| v.is_finite()));
        Ok(())
    })
    .unwrap();
    assert_eq!(frames, summary.frames);

    // Two shards as if from two processes, written into one folder: the same episodes (global ids, same
    // seeds, same lengths) as the unsharded run, and one dataset.
    let joined = dir.join("joined");
    let mut parts = Vec::new();
    for i in 0..2 {
        parts.extend(
            probe_data::run(&CollectProbeDataArgs {
                out: joined.clone(),
                jobs: 1,
                shard: Some(format!("{i}/2").parse().unwrap()),
                ..collect.clone()
            })
            .unwrap()
            .episodes,
        );
    }
    parts.sort_by_key(|e| e.id);
    let key = |e: &probe_data::ProbeEpisode| (e.id, e.seed, e.steps, e.success);
    assert_eq!(
        parts.iter().map(key).collect::<Vec<_>>(),
        summary.episodes.iter().map(key).collect::<Vec<_>>()
    );
    let files = train_probe::dataset_files(&joined).unwrap();
    assert_eq!(files.len(), 2, "{files:?}");
    let joined_ds = Dataset::open(&files).unwrap();
    let mut n = 0;
    joined_ds
        .for_each_frame(&[spatial], &mut |_| {
            n += 1;
            Ok(())
        })
        .unwrap();
    assert_eq!(n, summary.frames);

    // One channel.
    let one = dir.join("probe.safetensors");
    let rows = train_probe::run(&TrainProbeArgs {
        layer: Some(1),
        pooling: Some("img-mean".into()),
        out: Some(one.clone()),
        ..train_args(&data)
    })
    .unwrap();
    assert_eq!(rows.len(), 1);
    let r = rows[0].result.as_ref().unwrap();
    assert!(r.val.r_squared.is_finite());
    assert_eq!(r.report.val_frames + r.report.train_frames, frames);
    assert!(r.report.val_frames > 0 && r.report.train_frames > 0);
    let probe = TrainedProbe::load(&one, tch::Device::Cpu).unwrap();
    assert_eq!(probe.config().layer, Some(1));
    assert_eq!(probe.config().pooling, Pooling::ImgMean);
    let header = probeact_probe::file::read_probe_header(&one).unwrap();
    assert_eq!(header.meta["dataset_meta"]["split"], "probe-train");
    // No test split was asked for: none is recorded.
    assert!(header.meta["test"].is_null() && header.meta["test_frames"] == 0);
    // A channel the dataset lacks is named in the error.
    let err = train_probe::run(&TrainProbeArgs {
        layer: Some(5),
        pooling: Some("img-mean".into()),
        out: Some(dir.join("none.safetensors")),
        ..train_args(&data)
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("no channel L5"), "{err}");

    // The sweep: Table 5 with one row per channel, one probe per trained channel. Layer 0's last token
    // (a learned action query) and language mean (word embeddings of one instruction) are the same in
    // every frame: reported as untrained, not fitted.
    let table = dir.join("table");
    let rows = train_probe::run(&TrainProbeArgs {
        sweep: true,
        out_dir: Some(table.clone()),
        ..train_args(&data)
    })
    .unwrap();
    assert_eq!(rows.len(), 8);
    let csv = std::fs::read_to_string(table.join("table5.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8);
    let md = std::fs::read_to_string(table.join("table5.md")).unwrap();
    assert!(md.contains("| 0 |") && md.contains("| 1 |") && md.contains("img-spatial-4x4"));
    for r in &rows {
        let constant =
            r.layer == Some(0) && matches!(r.pooling, Pooling::LastToken | Pooling::LangMean);
        match &r.result {
            Ok(c) => {
                assert!(!constant, "{:?} {} was fitted", r.layer, r.pooling);
                assert!(c.file.exists(), "{}", c.file.display());
                assert!(c.val.r_squared.is_finite());
                // Every channel is judged on the same held-out episodes.
                assert_eq!(
                    c.report.val_frames,
                    rows[0].result.as_ref().unwrap().report.val_frames
                );
            }
            Err(why) => assert!(constant && why.contains("same in every frame"), "{why}"),
        }
    }
    assert_eq!(rows.iter().filter(|r| r.result.is_ok()).count(), 6);
    std::fs::remove_dir_all(&dir).unwrap();
}
