//! One `KinematicFsm::observe` per phase, on a frame taken from a synthetic pick-and-place with 8 objects.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use probeact_fsm::{synth, Detector, KinematicFsm, Phase};
use std::hint::black_box;

fn bench_step(c: &mut Criterion) {
    let frames = synth::pick_and_place_with_clutter(8).frames();
    let mut group = c.benchmark_group("fsm_step");
    for phase in [Phase::PreGrasp, Phase::Grasping, Phase::Transporting] {
        // Run the machine up to the middle of the phase, then time the next frame from that state.
        let mut fsm = KinematicFsm::default();
        let mut seen = Vec::new();
        for (i, f) in frames.iter().enumerate() {
            fsm.observe(&f.obs());
            if fsm.phase() == phase {
                seen.push(i);
            }
        }
        let Some(&i) = seen.get(seen.len() / 2) else {
            continue;
        };
        let mut at = KinematicFsm::default();
        for f in &frames[..i] {
            at.observe(&f.obs());
        }
        let next = &frames[i];
        group.bench_function(format!("{phase:?}"), |b| {
            b.iter_batched_ref(
                || at.clone(),
                |m| black_box(m.observe(black_box(&next.obs()))),
                BatchSize::SmallInput,
            );
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
