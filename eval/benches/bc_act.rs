//! `BcPolicy::act` on the CPU at the default architecture (two 128² images → 2 × 16 × 16 patch tokens, d = 192,
//! 6 layers, chunk of 8, a 17-word instruction), on one libtorch thread (the machine is shared; a worker of
//! `bc-eval` runs one thread): with the hidden states of all 7 layers, of layer 5 only (what ProbeAct reads with
//! the shipped probe), and none (`bc-eval`), in f32 (the default) and bf16 (`BcPolicy::set_precision`).
//!
//! `cargo bench -p probeact-eval --bench bc_act -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use probeact_eval::libero::observation;
use probeact_eval::policy::bc::{BcConfig, BcNet, BcPolicy, Normalizer, Precision, Tokenizer};
use probeact_eval::policy::Policy;
use probeact_sim_libero::{Images, RgbImage};
use std::collections::BTreeMap;
use std::hint::black_box;

fn act(c: &mut Criterion) {
    tch::set_num_threads(1);
    let config = BcConfig::default();
    let tok = Tokenizer::build(
        ["pick up the black bowl between the plate and the ramekin and place it on the plate"],
        config.hash_buckets,
        config.max_words,
    );
    let net = match BcNet::new(&config, tok.table_size(), tch::Device::Cpu, 0) {
        Ok(n) => n,
        Err(e) => panic!("building the network: {e}"),
    };
    let mut policy = match BcPolicy::new(net, tok, Normalizer::identity()) {
        Ok(p) => p,
        Err(e) => panic!("building the policy: {e}"),
    };
    let s = config.image_size;
    let img = |k: u8| RgbImage {
        width: s,
        height: s,
        data: (0..s * s * 3)
            .map(|i| (i as u8).wrapping_mul(31).wrapping_add(k))
            .collect(),
    };
    let images = Images {
        agentview: img(0),
        eye_in_hand: img(7),
    };
    let state = probeact_sim_libero::Observation {
        proprio: [0.0, 0.0, 1.0, 3.1, 0.0, 0.0, 0.02, -0.02],
        eef_pos: [0.0; 3],
        eef_quat: [1.0, 0.0, 0.0, 0.0],
        hand_quat: [1.0, 0.0, 0.0, 0.0],
        arm_qpos: [0.0; 7],
        finger_qpos: [0.02, -0.02],
        gripper_width: 0.04,
        objects: BTreeMap::new(),
    };
    let instruction =
        "pick up the black bowl between the plate and the ramekin and place it on the plate";
    let obs = observation(&state, Some(&images), instruction);
    let mut g = c.benchmark_group("bc_act_cpu_1_thread");
    g.sample_size(20);
    for precision in [Precision::F32, Precision::Bf16] {
        if let Err(e) = policy.set_precision(precision) {
            panic!("{e}");
        }
        // The f32 names are the ones the benchmark had before bf16 and layer 5 existed.
        let tag = match precision {
            Precision::F32 => "",
            Precision::Bf16 => ", bf16",
        };
        for (name, layers) in [
            ("act + hidden states of 7 layers", (0..=6).collect()),
            ("act + hidden state of layer 5", vec![5]),
            ("act, no hidden states", Vec::new()),
        ] {
            if let Err(e) = policy.set_hidden_layers(layers) {
                panic!("{e}");
            }
            g.bench_function(format!("{name}{tag}"), |b| {
                b.iter(|| black_box(policy.act(&obs).map(|o| o.actions.len())))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, act);
criterion_main!(benches);
