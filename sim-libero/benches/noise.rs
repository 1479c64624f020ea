//! The five sensor noises (severity 5, LIBERO-plus's tables) on 128² and 256² RGB images:
//! `cargo bench -p probeact-sim-libero --bench noise -- --warm-up-time 1 --measurement-time 3`.
//! Figures in the crate README.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use probeact_sim_libero::perturb::{NoiseKind, SensorNoise};
use probeact_sim_libero::RgbImage;
use std::hint::black_box;

/// A deterministic test card: gradients and a checkerboard, so blurs and fog have edges to act on.
fn card(n: usize) -> RgbImage {
    let data = (0..n * n)
        .flat_map(|i| {
            let (x, y) = (i % n, i / n);
            let check = if (x / 16 + y / 16) % 2 == 0 { 200 } else { 40 };
            [(x * 255 / n) as u8, (y * 255 / n) as u8, check]
        })
        .collect();
    RgbImage {
        width: n,
        height: n,
        data,
    }
}

fn noise(c: &mut Criterion) {
    let mut g = c.benchmark_group("sensor_noise");
    for n in [128usize, 256] {
        let img = card(n);
        for kind in NoiseKind::ALL {
            let s = SensorNoise {
                kind,
                severity: 5,
                seed: 1,
            };
            g.bench_with_input(BenchmarkId::new(format!("{kind:?}"), n), &img, |b, img| {
                let mut frame = 0u64;
                b.iter(|| {
                    frame += 1;
                    black_box(s.apply(black_box(img), frame))
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, noise);
criterion_main!(benches);
