//! What this CPU attains on BcPolicy's matrices (issue 17): libtorch matmuls at the default architecture's
//! shapes (T = 545 padded tokens, d = 192, 6 heads of 32, MLP 4d), the attention and the convolutional stem, on
//! one libtorch thread, in f32 and bf16. Criterion's throughput is in FLOP ("elem/s" = FLOP/s); the floor of a
//! query is [`BcConfig::flops_per_query`] over these rates (BENCHMARKS.md, "BcPolicy query cost").
//!
//! `cargo bench -p probeact-eval --bench bc_floor -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use probeact_eval::policy::bc::BcConfig;
use std::hint::black_box;
use tch::{Device, Kind, Tensor};

fn randn(shape: &[i64], kind: Kind) -> Tensor {
    Tensor::randn(shape, (Kind::Float, Device::Cpu)).to_kind(kind)
}

fn kinds() -> [(&'static str, Kind); 2] {
    [("f32", Kind::Float), ("bf16", Kind::BFloat16)]
}

/// `[T, k] · [k, n]` as the model calls it (`linear`, weight stored `[n, k]`, with bias).
fn linears(c: &mut Criterion) {
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let cfg = BcConfig::default();
    let (t, d, h) = (
        cfg.seq_len() as i64,
        cfg.dim as i64,
        (cfg.dim * cfg.mlp_ratio) as i64,
    );
    let mut g = c.benchmark_group("bc_floor_linear");
    g.sample_size(20);
    for (name, k, n) in [
        ("qkv T×d·d×3d", d, 3 * d),
        ("proj T×d·d×d", d, d),
        ("fc1 T×d·d×4d", d, h),
        ("fc2 T×4d·4d×d", h, d),
    ] {
        g.throughput(Throughput::Elements((2 * t * k * n) as u64));
        for (kn, kind) in kinds() {
            let (x, w, b) = (
                randn(&[t, k], kind),
                randn(&[n, k], kind),
                randn(&[n], kind),
            );
            g.bench_function(BenchmarkId::new(name, kn), |bch| {
                bch.iter(|| black_box(x.linear(&w, Some(&b))))
            });
        }
    }
    g.finish();
}

/// Attention of one layer: scores `[H, T, hd] · [H, hd, T]` and the weighted sum `[H, T, T] · [H, T, hd]` as
/// batched matmuls (2 · 2 · T² · d FLOP), and `scaled_dot_product_attention` (same FLOP count, plus softmax),
/// with and without the key mask the padded instruction slots need.
fn attention(c: &mut Criterion) {
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let cfg = BcConfig::default();
    let (t, hh) = (cfg.seq_len() as i64, cfg.heads as i64);
    let hd = cfg.dim as i64 / hh;
    let mut g = c.benchmark_group("bc_floor_attention");
    g.sample_size(20);
    g.throughput(Throughput::Elements((2 * 2 * t * t * hh * hd) as u64));
    let mask = Tensor::ones([1, 1, 1, t], (Kind::Bool, Device::Cpu));
    let _ = mask.narrow(3, 520, 7).fill_(0);
    for (kn, kind) in kinds() {
        let (q, k, v) = (
            randn(&[1, hh, t, hd], kind),
            randn(&[1, hh, t, hd], kind),
            randn(&[1, hh, t, hd], kind),
        );
        let p = randn(&[1, hh, t, t], kind);
        g.bench_function(BenchmarkId::new("bmm scores + weighted sum", kn), |b| {
            b.iter(|| black_box((q.matmul(&k.transpose(-2, -1)), p.matmul(&v))))
        });
        let sdpa = |m: Option<&Tensor>| {
            Tensor::scaled_dot_product_attention(&q, &k, &v, m, 0.0, false, None, false)
        };
        g.bench_function(BenchmarkId::new("sdpa, no mask", kn), |b| {
            b.iter(|| black_box(sdpa(None)))
        });
        let m = mask.shallow_clone();
        g.bench_function(BenchmarkId::new("sdpa, key mask", kn), |b| {
            b.iter(|| black_box(sdpa(Some(&m))))
        });
    }
    g.finish();
}

/// The stem's three stride-2 3×3 convolutions on the two 128² images (FLOP: 2 · c_in · 9 · c_out per output
/// pixel), NCHW as the model runs them.
fn stem(c: &mut Criterion) {
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let cfg = BcConfig::default();
    let mut g = c.benchmark_group("bc_floor_conv");
    g.sample_size(20);
    let (mut side, mut c_in) = (cfg.image_size as i64, 3i64);
    let stages = cfg.stem_stages().unwrap_or(3);
    for i in 0..stages {
        let c_out = (cfg.dim >> (stages - 1 - i)) as i64;
        let out = side / 2;
        g.throughput(Throughput::Elements(
            (2 * 2 * c_in * 9 * c_out * out * out) as u64,
        ));
        for (kn, kind) in kinds() {
            let x = randn(&[2, c_in, side, side], kind);
            let (w, b) = (randn(&[c_out, c_in, 3, 3], kind), randn(&[c_out], kind));
            let name = format!("conv{i} {c_in}→{c_out} at {out}²");
            g.bench_function(BenchmarkId::new(name, kn), |bch| {
                bch.iter(|| black_box(x.conv2d(&w, Some(&b), [2, 2], [1, 1], [1, 1], 1)))
            });
        }
        side = out;
        c_in = c_out;
    }
    g.finish();
}

criterion_group!(benches, linears, attention, stem);
criterion_main!(benches);
