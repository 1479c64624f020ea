//! The f32 query against a recorded fixture (issue 17): the shipped weights, fixed images, proprio and
//! instruction, and what `act` returned before the fast path existed (`eval/tests/data/bc_act_fixture.json`,
//! written by the ignored test `write_act_fixture` from the code of 2026-12-20, before any change).
//!
//! Tolerance: every recorded action component, standardised network output and hidden-state value within
//! `1e-5 · (1 + |recorded|)`, and each layer's sum of squares within `1e-5` relative. Speed-ups may reorder
//! floating-point sums (another matmul blocking, attention fused, padded keys dropped instead of masked), not
//! change the arithmetic.

#![allow(clippy::unwrap_used)]

use super::*;
use crate::libero::observation;
use probeact_sim_libero::{Images, RgbImage};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The fixture's instruction: libero_spatial task 0, 17 words, so 7 padded slots.
pub(crate) const INSTRUCTION: &str =
    "pick up the black bowl between the plate and the ramekin and place it on the plate";
/// Relative tolerance of the f32 path against the fixture.
const TOL: f64 = 1e-5;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// The shipped policy (f16 file, loaded into f32 weights) on one libtorch thread.
pub(crate) fn shipped() -> BcPolicy {
    tch::set_num_threads(1);
    BcPolicy::load(path("weights/bc_spatial.safetensors"), Device::Cpu)
        .unwrap()
        .0
}

/// Two 128² images: smooth colour ramps (different per camera) plus seeded noise of ±24 levels.
pub(crate) fn fixture_images() -> Images {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let s = 128usize;
    let mut img = |cam: usize| RgbImage {
        width: s,
        height: s,
        data: (0..s * s * 3)
            .map(|i| {
                let (y, x, c) = (i / (3 * s), (i / 3) % s, i % 3);
                let ramp = match (cam + c) % 3 {
                    0 => x * 2,
                    1 => y * 2,
                    _ => (x + y) % 256,
                } as i32;
                (ramp + rng.random_range(-24..=24)).clamp(0, 255) as u8
            })
            .collect(),
    };
    Images {
        agentview: img(0),
        eye_in_hand: img(1),
    }
}

/// A plausible LIBERO proprio: grip site, hand axis-angle, finger joints.
pub(crate) fn fixture_state() -> probeact_sim_libero::Observation {
    probeact_sim_libero::Observation {
        proprio: [-0.21, 0.02, 1.17, 3.05, -0.12, 0.04, 0.035, -0.035],
        eef_pos: [-0.21, 0.02, 1.17],
        eef_quat: [1.0, 0.0, 0.0, 0.0],
        hand_quat: [1.0, 0.0, 0.0, 0.0],
        arm_qpos: [0.0; 7],
        finger_qpos: [0.035, -0.035],
        gripper_width: 0.07,
        objects: BTreeMap::new(),
    }
}

/// What one layer's returned hidden state looked like.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct LayerRecord {
    layer: u32,
    tokens: usize,
    dim: usize,
    sum: f64,
    sum_sq: f64,
    /// Rows of the returned (unpadded) token grid kept in full: first image token, an image token of the hand
    /// camera, the first word, the proprio token, the last action query.
    rows: Vec<(usize, Vec<f32>)>,
}

#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Fixture {
    what: String,
    weights: String,
    instruction: String,
    /// `[chunk · 7]` standardised network output (before un-standardising, clipping, binarising).
    net_actions: Vec<f32>,
    /// The chunk as `act` returns it.
    actions: Vec<[f64; 7]>,
    hidden: Vec<LayerRecord>,
}

fn record(p: &mut BcPolicy) -> Fixture {
    let (s, imgs) = (fixture_state(), fixture_images());
    let obs = observation(&s, Some(&imgs), INSTRUCTION);
    let out = p.act(&obs).unwrap();
    // The standardised chunk of the same query `act` ran (in its precision).
    let net_actions = {
        let w = query::QueryWeights::new(p.net(), p.precision()).unwrap();
        let input = p.query_input(&obs).unwrap();
        let _g = tch::no_grad_guard();
        query::query(p.net(), &w, &input, &[]).unwrap().actions
    };
    let hidden = out
        .hidden
        .iter()
        .map(|h| {
            let (t, d) = (h.tokens(), h.dim());
            let data = h.data();
            let n_img = p.config().image_tokens();
            let rows = [0, n_img + 37, 2 * n_img, t - 1 - p.config().chunk, t - 1]
                .map(|r| (r, data[r * d..(r + 1) * d].to_vec()))
                .to_vec();
            LayerRecord {
                layer: h.layer().unwrap(),
                tokens: t,
                dim: d,
                sum: data.iter().map(|v| f64::from(*v)).sum(),
                sum_sq: data.iter().map(|v| f64::from(*v).powi(2)).sum(),
                rows,
            }
        })
        .collect();
    Fixture {
        what: "BcPolicy::act on the shipped weights, f32, one libtorch thread (issue 17 parity fixture)"
            .into(),
        weights: "eval/weights/bc_spatial.safetensors".into(),
        instruction: INSTRUCTION.into(),
        net_actions,
        actions: out.actions,
        hidden,
    }
}

fn fixture_path() -> PathBuf {
    path("tests/data/bc_act_fixture.json")
}

/// `cargo test -p probeact-eval --lib policy::bc::parity::write_act_fixture -- --ignored` rewrites the fixture.
#[test]
#[ignore = "writes eval/tests/data/bc_act_fixture.json"]
fn write_act_fixture() {
    let f = record(&mut shipped());
    std::fs::create_dir_all(fixture_path().parent().unwrap()).unwrap();
    std::fs::write(fixture_path(), serde_json::to_string_pretty(&f).unwrap()).unwrap();
}

fn close(what: &str, got: f64, want: f64, tol: f64) -> f64 {
    let err = (got - want).abs() / (1.0 + want.abs());
    assert!(
        err <= tol,
        "{what}: got {got}, recorded {want} ({err:e} > {tol:e})"
    );
    err
}

/// Largest scaled deviation of `got` from the fixture; panics beyond `tol`.
fn compare(got: &Fixture, want: &Fixture, tol: f64) -> f64 {
    let mut worst = 0f64;
    assert_eq!(got.net_actions.len(), want.net_actions.len());
    for (i, (g, w)) in got.net_actions.iter().zip(&want.net_actions).enumerate() {
        worst = worst.max(close(
            &format!("net action {i}"),
            f64::from(*g),
            f64::from(*w),
            tol,
        ));
    }
    for (i, (g, w)) in got.actions.iter().zip(&want.actions).enumerate() {
        for k in 0..7 {
            worst = worst.max(close(&format!("action {i}[{k}]"), g[k], w[k], tol));
        }
    }
    assert_eq!(got.hidden.len(), want.hidden.len());
    for (g, w) in got.hidden.iter().zip(&want.hidden) {
        assert_eq!((g.layer, g.tokens, g.dim), (w.layer, w.tokens, w.dim));
        let rel = (g.sum_sq - w.sum_sq).abs() / w.sum_sq;
        assert!(
            rel <= tol,
            "layer {} sum of squares off by {rel:e}",
            w.layer
        );
        for ((r, gv), (_, wv)) in g.rows.iter().zip(&w.rows) {
            for (k, (a, b)) in gv.iter().zip(wv).enumerate() {
                let what = format!("layer {} row {r} [{k}]", w.layer);
                worst = worst.max(close(&what, f64::from(*a), f64::from(*b), tol));
            }
        }
    }
    worst
}

fn fixture() -> Fixture {
    serde_json::from_str(&std::fs::read_to_string(fixture_path()).unwrap()).unwrap()
}

#[test]
fn f32_act_matches_the_recorded_fixture() {
    let want = fixture();
    let mut p = shipped();
    let worst = compare(&record(&mut p), &want, TOL);
    eprintln!("f32 against the fixture: worst scaled deviation {worst:e}");
    // The batched training forward, on the padded sequence, still gives the same chunk.
    let (s, imgs) = (fixture_state(), fixture_images());
    let input = p
        .input(&observation(&s, Some(&imgs), INSTRUCTION), INSTRUCTION)
        .unwrap();
    let _g = tch::no_grad_guard();
    let a = p.net().forward(&input, false).unwrap().actions;
    for (i, (g, w)) in Vec::<f32>::try_from(a.flatten(0, -1))
        .unwrap()
        .iter()
        .zip(&want.net_actions)
        .enumerate()
    {
        close(
            &format!("forward action {i}"),
            f64::from(*g),
            f64::from(*w),
            TOL,
        );
    }
}

/// How far bf16 moves the query from the f32 fixture (figures for BENCHMARKS.md; bounds loose on purpose).
#[test]
fn bf16_act_stays_near_the_f32_fixture() {
    let want = fixture();
    let mut p = shipped();
    p.set_precision(Precision::Bf16).unwrap();
    let got = record(&mut p);
    let max_abs =
        |a: &mut dyn Iterator<Item = (f64, f64)>| a.map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let net = max_abs(
        &mut got
            .net_actions
            .iter()
            .zip(&want.net_actions)
            .map(|(a, b)| (f64::from(*a), f64::from(*b))),
    );
    let arm = max_abs(
        &mut got
            .actions
            .iter()
            .zip(&want.actions)
            .flat_map(|(a, b)| (0..6).map(move |k| (a[k], b[k]))),
    );
    let flips = got
        .actions
        .iter()
        .zip(&want.actions)
        .filter(|(a, b)| a[6] != b[6])
        .count();
    eprintln!("bf16 against f32: standardised chunk max |Δ| {net:.4}, arm actions max |Δ| {arm:.4}, gripper flips {flips} of {}", want.actions.len());
    for (g, w) in got.hidden.iter().zip(&want.hidden) {
        let rel = ((g.sum_sq.sqrt() - w.sum_sq.sqrt()) / w.sum_sq.sqrt()).abs();
        let last = (&g.rows[4].1, &w.rows[4].1);
        let num: f64 = last
            .0
            .iter()
            .zip(last.1)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let den: f64 = last
            .1
            .iter()
            .map(|b| f64::from(*b).powi(2))
            .sum::<f64>()
            .sqrt();
        eprintln!(
            "  layer {}: norm of the grid off by {rel:.2e}, last token relative L2 error {:.2e}",
            w.layer,
            num / den
        );
    }
    // Measured 0.0101 and 0.0044 on 2026-12-20; the bounds leave 5× room for other CPUs' bf16 kernels.
    assert!(net < 0.05, "bf16 chunk moved by {net}");
    assert!(arm < 0.02, "bf16 arm actions moved by {arm}");
}
