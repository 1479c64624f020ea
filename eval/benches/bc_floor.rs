//! What this CPU attains on BcPolicy's matrices (issue 17): libtorch matrix products at the default
//! architecture's shapes (T = 545 padded tokens, d = 192, 6 heads of 32, MLP 4d), the attention and the
//! convolutional stem, on one libtorch thread, in f32 and bf16. Criterion's throughput is in FLOP ("elem/s"
//! reads FLOP/s); the floor of a query is `BcConfig::flops_per_query` over these rates (BENCHMARKS.md, "BcPolicy
//! query cost").
//!
//! Each product is timed twice: as the model calls it (allocating its output) and into a preallocated output
//! (`*_out`), the arithmetic alone. Attention is also timed as `scaled_dot_product_attention`, which adds the
//! softmax (T² exponentials per head), and the softmax alone.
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

fn ok<T>(r: Result<T, tch::TchError>) -> T {
    r.unwrap_or_else(|e| panic!("{e}"))
}

/// `[T, k] · [k, n]` with bias, weight stored `[n, k]` as the model's linear layers.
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
            let out = randn(&[t, n], kind);
            g.bench_function(BenchmarkId::new(format!("{name} linear"), kn), |bch| {
                bch.iter(|| black_box(x.linear(&w, Some(&b))))
            });
            g.bench_function(BenchmarkId::new(format!("{name} linear_out"), kn), |bch| {
                bch.iter(|| black_box(ok(x.f_linear_out(&out, &w, Some(&b)))))
            });
        }
    }
    g.finish();
}

/// One layer's attention over all heads: scores `[H, T, hd] · [H, hd, T]` and weighted sum
/// `[H, T, T] · [H, T, hd]` (2 · T² · d FLOP each), and `scaled_dot_product_attention` (both, plus the softmax),
/// with and without the key mask padded instruction slots need.
fn attention(c: &mut Criterion) {
    tch::set_num_threads(1);
    tch::manual_seed(0);
    let cfg = BcConfig::default();
    let (t, hh) = (cfg.seq_len() as i64, cfg.heads as i64);
    let hd = cfg.dim as i64 / hh;
    let one = (2 * t * t * hh * hd) as u64;
    let mut g = c.benchmark_group("bc_floor_attention");
    g.sample_size(20);
    let mask = Tensor::ones([1, 1, 1, t], (Kind::Bool, Device::Cpu));
    let _ = mask.narrow(3, 529, 7).fill_(0);
    for (kn, kind) in kinds() {
        let (q, k, v) = (
            randn(&[hh, t, hd], kind),
            randn(&[hh, t, hd], kind),
            randn(&[hh, t, hd], kind),
        );
        let (s, o) = (randn(&[hh, t, t], kind), randn(&[hh, t, hd], kind));
        let kt = k.transpose(-2, -1);
        g.throughput(Throughput::Elements(one));
        g.bench_function(BenchmarkId::new("scores Q·Kᵀ bmm", kn), |b| {
            b.iter(|| black_box(q.bmm(&kt)))
        });
        g.bench_function(BenchmarkId::new("scores Q·Kᵀ bmm_out", kn), |b| {
            b.iter(|| black_box(ok(q.f_bmm_out(&s, &kt))))
        });
        g.bench_function(BenchmarkId::new("weighted sum P·V bmm", kn), |b| {
            b.iter(|| black_box(s.bmm(&v)))
        });
        g.bench_function(BenchmarkId::new("weighted sum P·V bmm_out", kn), |b| {
            b.iter(|| black_box(ok(s.f_bmm_out(&o, &v))))
        });
        g.throughput(Throughput::Elements(2 * one));
        let (q4, k4, v4) = (q.unsqueeze(0), k.unsqueeze(0), v.unsqueeze(0));
        let sdpa = |m: Option<&Tensor>| {
            Tensor::scaled_dot_product_attention(&q4, &k4, &v4, m, 0.0, false, None, false)
        };
        g.bench_function(BenchmarkId::new("sdpa, no mask", kn), |b| {
            b.iter(|| black_box(sdpa(None)))
        });
        g.bench_function(BenchmarkId::new("sdpa, key mask", kn), |b| {
            b.iter(|| black_box(sdpa(Some(&mask))))
        });
    }
    // The exponentials attention cannot avoid: H · T² of them, in f32 (what the kernels compute them in).
    let s = randn(&[hh, t, t], Kind::Float);
    g.throughput(Throughput::Elements((hh * t * t) as u64));
    g.bench_function(BenchmarkId::new("softmax in place, elements", "f32"), |b| {
        b.iter(|| black_box(ok(s.f_internal_softmax_out(&s, -1, false))))
    });
    g.finish();
}

/// The stem's stride-2 3×3 convolutions on the two 128² images (2 · c_in · 9 · c_out FLOP per output pixel),
/// channels-last as the model runs them.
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
            // NHWC storage viewed as NCHW: the layout the model's permuted images have.
            let x = randn(&[2, side, side, c_in], kind).permute([0, 3, 1, 2]);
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
