//! The BcPolicy pipeline end to end at toy scale, through the command functions: `collect-demos` (one
//! demonstration, rendered), `train-policy` (a few CPU steps, f16 file and manifest), `bc-eval` (one short
//! episode). Slow on software GL (about a minute), so ignored by default:
//! `cargo test -p probeact-eval --release --test bc_pipeline -- --ignored`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_eval::cli::bc_eval::{self, BcEvalArgs};
use probeact_eval::cli::collect_demos::{self, CollectDemosArgs};
use probeact_eval::cli::train_policy::{self, TrainPolicyArgs};
use probeact_eval::cli::Range;
use probeact_eval::policy::bc::dataset::DemoDataset;
use probeact_eval::policy::bc::BcPolicy;

#[test]
#[ignore = "renders ~130 frames on software GL (about a minute)"]
fn collect_train_evaluate() {
    tch::set_num_threads(1);
    let dir = std::env::temp_dir().join(format!("probeact-bc-pipeline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let demos = dir.join("demos");
    let collect = CollectDemosArgs {
        suite: "libero_spatial".into(),
        tasks: "0".parse::<Range>().unwrap(),
        demos: 1,
        slots: None,
        out: demos.clone(),
        resume: false,
        image_size: 32,
        fast_render: true,
        seed: 1000,
        jitter: 0.01,
        attempts: 2,
        max_steps: None,
        jobs: 1,
        quiet: true,
    };
    assert_eq!(collect_demos::run(&collect).unwrap(), (1, 0));
    let ds = DemoDataset::open(&demos).unwrap();
    assert_eq!(ds.episodes().len(), 1);
    assert!(
        ds.episodes()[0].template_init >= 25,
        "demonstrations start from the demo split"
    );
    // Resuming with the same request adds nothing, nor does naming the slot held (--slots 0).
    assert_eq!(
        collect_demos::run(&CollectDemosArgs {
            resume: true,
            ..collect.clone()
        })
        .unwrap(),
        (0, 0)
    );
    assert_eq!(
        collect_demos::run(&CollectDemosArgs {
            resume: true,
            demos: 7,
            slots: Some("0".parse::<Range>().unwrap()),
            ..collect
        })
        .unwrap(),
        (0, 0)
    );

    let model = dir.join("model.json");
    std::fs::write(
        &model,
        r#"{"image_size": 32, "grid": 8, "dim": 32, "layers": 2, "heads": 4}"#,
    )
    .unwrap();
    let weights = dir.join("bc.safetensors");
    let train = TrainPolicyArgs {
        data: demos,
        out: weights.clone(),
        checkpoint: None,
        resume: false,
        device: "cpu".into(),
        model_config: Some(model),
        train_config: None,
        steps: Some(4),
        batch_size: Some(4),
        lr: None,
        seed: Some(3),
        log_every: Some(2),
        checkpoint_every: None,
        threads: Some(1),
        f16: true,
        stop_at: None,
        time_budget_s: None,
    };
    train_policy::run(&train).unwrap();
    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{}.manifest.json", weights.display())).unwrap(),
    )
    .unwrap();
    let (sha, size) = train_policy::sha256_file(&weights).unwrap();
    assert_eq!(manifest["sha256"], sha);
    assert_eq!(manifest["size_bytes"], size);
    assert_eq!(manifest["seed"], 3);
    let (policy, header) = BcPolicy::load(&weights, tch::Device::Cpu).unwrap();
    assert_eq!(policy.config().dim, 32);
    assert_eq!(header.meta["seed"], 3);

    let eval = BcEvalArgs {
        weights,
        suite: "libero_spatial".into(),
        tasks: "0".parse().unwrap(),
        inits: Some("0".parse().unwrap()),
        seed: 7,
        fast_render: true,
        jobs: 1,
        max_steps: Some(16),
        out: None,
        quiet: true,
    };
    let outcomes = bc_eval::run(&eval).unwrap();
    assert_eq!(outcomes.len(), 1);
    assert_eq!(outcomes[0].steps, 16);
    assert_eq!(
        outcomes[0].queries, 2,
        "chunks of 8 actions are executed in full"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
