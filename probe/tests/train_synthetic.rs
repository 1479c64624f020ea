//! Training on synthetic frames with a known answer (§3.2): the probe must learn positions and counts
//! from features, whatever the order of the ground-truth objects.
#![allow(clippy::unwrap_used)]

use probeact_probe::dataset::MemoryFrame;
use probeact_probe::synthetic::{SyntheticConfig, SyntheticScenes};
use probeact_probe::{
    evaluate_probe, optimal_assignment, train_probe, MemoryFrames, MlpConfig, PcaConfig,
    ProbeConfig, TrainConfig,
};
use rand::seq::SliceRandom;
use rand::SeedableRng;

fn ci_config() -> (ProbeConfig, TrainConfig) {
    let probe = ProbeConfig {
        layer: None,
        pca: PcaConfig {
            n_components: 16,
            ..PcaConfig::default()
        },
        mlp: MlpConfig {
            hidden: vec![256, 128, 64],
            slots: 4,
            dropout: 0.1,
        },
        ..ProbeConfig::default()
    };
    let train = TrainConfig {
        epochs: 40,
        batch_size: 128,
        lr: 3e-3,
        log_every: 0,
        ..TrainConfig::default()
    };
    (probe, train)
}

fn reorder(frames: &[MemoryFrame], seed: u64) -> Vec<MemoryFrame> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    frames
        .iter()
        .map(|f| {
            let mut g = f.clone();
            g.positions.shuffle(&mut rng);
            g
        })
        .collect()
}

#[test]
fn ci_sized_probe_learns_positions_independently_of_ground_truth_order() {
    tch::set_num_threads(1);
    let scenes = SyntheticScenes::new(SyntheticConfig::default()).unwrap();
    let train_frames = scenes.sample(3000, 20, 1).unwrap();
    let test_frames = scenes.sample(800, 20, 2).unwrap();
    let (pc, tc) = ci_config();
    let (probe, report) = train_probe(
        &mut MemoryFrames::new(train_frames.clone()).unwrap(),
        &pc,
        &tc,
    )
    .unwrap();
    assert_eq!(report.train_frames + report.val_frames, 3000);
    assert_eq!(report.history.len(), 40);

    let metrics = evaluate_probe(
        &probe,
        &mut MemoryFrames::new(test_frames.clone()).unwrap(),
        tc.beta,
    )
    .unwrap();
    // Positions are uniform over a 60 × 60 × 30 cm box: a constant guess is ~27 cm off on average.
    assert!(
        metrics.r_squared >= 0.95,
        "held-out R² {}",
        metrics.r_squared
    );
    assert!(
        metrics.median_error_cm < 3.0,
        "median error {} cm",
        metrics.median_error_cm
    );
    assert!(
        metrics.recall > 0.95 && metrics.precision > 0.95,
        "{metrics:?}"
    );

    // Evaluation does not depend on the order of the ground-truth lists.
    let shuffled = evaluate_probe(
        &probe,
        &mut MemoryFrames::new(reorder(&test_frames, 9)).unwrap(),
        tc.beta,
    )
    .unwrap();
    assert!((shuffled.r_squared - metrics.r_squared).abs() < 1e-9);
    assert!((shuffled.median_error_cm - metrics.median_error_cm).abs() < 1e-9);

    // Neither does training: the same frames with every list reordered give a probe of equal quality
    // whose confident detections land on the same objects.
    let (probe_b, _) = train_probe(
        &mut MemoryFrames::new(reorder(&train_frames, 3)).unwrap(),
        &pc,
        &tc,
    )
    .unwrap();
    let metrics_b = evaluate_probe(
        &probe_b,
        &mut MemoryFrames::new(test_frames.clone()).unwrap(),
        tc.beta,
    )
    .unwrap();
    assert!(
        metrics_b.r_squared >= 0.95,
        "reordered-training R² {}",
        metrics_b.r_squared
    );
    let mut gaps = Vec::new();
    for f in test_frames.iter().take(200) {
        let (a, b) = (
            probe.predict_slots(&f.features).unwrap(),
            probe_b.predict_slots(&f.features).unwrap(),
        );
        let k = a.len();
        let cost: Vec<f64> = (0..k * k)
            .map(|i| (a[i / k].position - b[i % k].position).norm())
            .collect();
        let m = optimal_assignment(&cost, k).unwrap();
        for (i, &j) in m.iter().enumerate() {
            if a[i].confidence >= 0.5 && b[j].confidence >= 0.5 {
                gaps.push(cost[i * k + j]);
            }
        }
    }
    gaps.sort_by(f64::total_cmp);
    let median_gap_cm = 100.0 * gaps[gaps.len() / 2];
    assert!(
        median_gap_cm < 3.0,
        "the two probes disagree by {median_gap_cm} cm (median)"
    );
}

/// A test split is held out by episode, scored once with the kept weights, and changes nothing else.
#[test]
fn a_test_split_is_whole_episodes_scored_once() {
    tch::set_num_threads(1);
    let scenes = SyntheticScenes::new(SyntheticConfig::default()).unwrap();
    let frames = scenes.sample(600, 20, 5).unwrap();
    let (mut pc, mut tc) = ci_config();
    pc.pca.n_components = 8;
    tc.epochs = 3;
    tc.test_fraction = 0.25;
    let (_, r) = train_probe(&mut MemoryFrames::new(frames.clone()).unwrap(), &pc, &tc).unwrap();
    // 30 episodes of 20 frames: 3 validate, 7 of the other 27 test (a quarter, rounded).
    assert_eq!(
        (r.train_frames, r.val_frames, r.test_frames),
        (400, 60, 140)
    );
    let test = r.test.expect("a test split was asked for");
    assert_eq!(test.frames, 140);
    assert!(test.r_squared.is_finite() && test.p90_error_cm >= test.median_error_cm);
    tc.test_fraction = 0.0;
    let (_, r0) = train_probe(&mut MemoryFrames::new(frames).unwrap(), &pc, &tc).unwrap();
    assert_eq!((r0.val_frames, r0.test_frames, r0.test), (60, 0, None));
}

#[test]
fn frames_with_more_than_k_objects_are_rejected() {
    tch::set_num_threads(1);
    let scenes = SyntheticScenes::new(SyntheticConfig {
        slots: 4,
        ..SyntheticConfig::default()
    })
    .unwrap();
    let mut frames = scenes.sample(100, 10, 4).unwrap();
    frames[17].positions = vec![nalgebra::Point3::origin(); 5];
    let (mut pc, tc) = ci_config();
    pc.pca.n_components = 8;
    let err = train_probe(&mut MemoryFrames::new(frames).unwrap(), &pc, &tc).unwrap_err();
    assert!(err.to_string().contains("episode 1 step 7"), "{err}");
}

/// Paper dimensions: 16 × 4096 = 65,536 features → PCA 1024 → MLP [2048, 1024, 512, 256], K = 4, on a
/// modest synthetic set. Minutes on a 2-core CPU: `cargo test -p probeact-probe --release -- --ignored`.
#[test]
#[ignore = "paper dimensions: several minutes on CPU"]
fn paper_dims_probe_trains() {
    tch::set_num_threads(2);
    let cfg = SyntheticConfig {
        feature_dim: 16 * 4096,
        hidden: 16,
        ..SyntheticConfig::default()
    };
    let scenes = SyntheticScenes::new(cfg).unwrap();
    let train_frames = scenes.sample(2400, 20, 1).unwrap();
    let test_frames = scenes.sample(400, 20, 2).unwrap();
    let pc = ProbeConfig {
        layer: Some(8),
        ..ProbeConfig::default()
    };
    let tc = TrainConfig {
        epochs: 30,
        batch_size: 256,
        log_every: 5,
        ..TrainConfig::default()
    };
    let (probe, report) =
        train_probe(&mut MemoryFrames::new(train_frames).unwrap(), &pc, &tc).unwrap();
    let m = evaluate_probe(
        &probe,
        &mut MemoryFrames::new(test_frames).unwrap(),
        tc.beta,
    )
    .unwrap();
    eprintln!("paper dims: {report:?}\nheld-out {m:?}");
    assert_eq!(probe.pca().components().size(), vec![1024, 65536]);
    assert!(m.r_squared >= 0.9, "held-out R² {}", m.r_squared);
}
