//! `PortableProbe` (plain Rust) against `TrainedProbe` (libtorch) on the shipped probe file: the same slots
//! to float32 rounding, for hidden states around the PCA mean and far from it.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use probeact_probe::{HiddenState, PortableProbe, Probe, TokenLayout, TrainedProbe};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn portable_and_libtorch_probes_agree_on_the_shipped_probe() {
    tch::set_num_threads(1);
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../eval/weights/probe_spatial.safetensors");
    let torch = TrainedProbe::load(&path, tch::Device::Cpu).unwrap();
    let portable = PortableProbe::load(&path).unwrap();
    assert_eq!(portable.feature_dim(), torch.feature_dim());
    let d = portable.feature_dim();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let (mut worst_pos, mut worst_conf) = (0.0f64, 0.0f64);
    for i in 0..200 {
        let scale = if i % 2 == 0 { 1.0 } else { 10.0 };
        let f: Vec<f32> = (0..d).map(|_| rng.random_range(-scale..scale)).collect();
        let a = torch.predict_slots(&f).unwrap();
        let b = portable.predict_slots(&f).unwrap();
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(&b) {
            worst_pos = worst_pos.max((a.position - b.position).norm());
            worst_conf = worst_conf.max((a.confidence - b.confidence).abs());
        }
        // Through the `Probe` trait too (the pooling is shared code): one token of width d.
        let h = HiddenState::new(1, d, f, TokenLayout::default()).unwrap();
        assert_eq!(
            torch.predict(&h).unwrap().len(),
            portable.predict(&h).unwrap().len()
        );
    }
    // Positions are metres: a micrometre is four orders below the probe's centimetre error.
    assert!(
        worst_pos < 1e-6,
        "largest position difference {worst_pos} m"
    );
    assert!(
        worst_conf < 1e-5,
        "largest confidence difference {worst_conf}"
    );
}
