//! One whole intervention step of the real chain, `probeact_loop::Intervention::step` (as
//! `probeact_tests::chain::ProbeAct`): tracker update with K = 4 detections, fsm observe, the escalation's
//! ρ_clear check and `apply` with 4 active zones, through `QpFilter` (Clarabel) and through `ClosedForm`; and
//! the same step with no zone (the filter bypassed, the common case in an episode).
//!
//! The scene: four cans 0.15 m apart on a row, jittered ±5 mm and shuffled every frame (64 frames cycled);
//! the end effector 0.3 m from every can (so the fsm stays in Pre-grasp) descends at one action unit onto a
//! ring of four 5 cm zones whose CBF constraints it all violates, so every QP step calls Clarabel. The step
//! also builds its `StepRecord` (detections, tracks, zones) and the test tracker's list of matches.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Point3, Vector3};
use probeact_cbf::{ClosedForm, QpFilter, SafetyFilter};
use probeact_fsm::Phase;
use probeact_loop::intervention::{CommandKind, Gate, Perception, StepInput};
use probeact_tests::chain::{probeact, ProbeAct};
use std::hint::black_box;

const FRAMES: usize = 64;
const GAMMA: f64 = 10.0;

/// splitmix64, so the bench needs no RNG setup and is the same on every run.
fn next(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn frames() -> Vec<Vec<Point3<f64>>> {
    let mut s = 11u64;
    (0..FRAMES)
        .map(|f| {
            let mut pts: Vec<Point3<f64>> = (0..4)
                .map(|i| {
                    Point3::new(
                        0.30 + 0.15 * i as f64 + 0.01 * (next(&mut s) - 0.5),
                        0.01 * (next(&mut s) - 0.5),
                        0.92 + 0.01 * (next(&mut s) - 0.5),
                    )
                })
                .collect();
            pts.rotate_left(f % 4);
            pts
        })
        .collect()
}

const EE: Point3<f64> = Point3::new(0.0, 0.0, 1.02);

/// A chain with `zones` zones on a ring 10 cm below the end effector and no push-back running.
fn chain<F: SafetyFilter>(filter: F, zones: usize) -> ProbeAct<F> {
    let mut c = probeact(filter, Gate::UntilClose);
    if zones > 0 {
        // A first failure only pushes back; every repeat within 5 cm adds a zone at its own point.
        let ring = |k: usize| {
            let a = std::f64::consts::TAU * k as f64 / zones as f64;
            Point3::new(0.03 * a.cos(), 0.03 * a.sin(), 0.92)
        };
        let _ = c.escalation.record_failure(ring(0));
        for k in 0..zones {
            let _ = c.escalation.record_failure(ring(k));
        }
        while c.escalation.push_back_remaining() > 0 {
            let _ = c
                .escalation
                .apply(&mut c.filter, &EE, &Vector3::zeros(), true);
        }
    }
    c
}

/// Checks once, untimed, that the scene exercises what the bench claims: `zones` zones, Pre-grasp, and the
/// filter actually correcting the action when there are zones.
fn check<F: SafetyFilter>(c: &mut ProbeAct<F>, input: &StepInput<'_>, zones: usize) {
    let (_, out) = c.step(input);
    if let Some(e) = out.error {
        panic!("bench scene errs: {e}");
    }
    assert_eq!(out.zones.len(), zones);
    assert_eq!(out.phase, Phase::PreGrasp);
    assert_eq!(out.tracks.iter().filter(|t| t.seen).count(), 4);
    match out.command {
        CommandKind::Filtered => assert!(zones > 0 && out.correction > 0.0),
        CommandKind::Passthrough => assert_eq!(zones, 0),
        CommandKind::PushBack => panic!("a push-back is running"),
        CommandKind::Stopped => panic!("the filter failed"),
    }
}

fn bench(c: &mut Criterion) {
    let frames = frames();
    // Straight down at one action unit, gripper open.
    let action = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0];
    let input = |i: usize| StepInput {
        ee: EE,
        gripper_width: 0.08,
        action: &action,
        perception: Perception::Detections(&frames[i % FRAMES]),
        place_target: Some(Point3::new(-0.3, 0.3, 0.92)),
        // The true target far from the end effector, so ρ_clear never flushes the zones.
        true_target: Some(Point3::new(0.30, 0.0, 0.92)),
    };
    let (Ok(qp_a), Ok(qp_b), Ok(cf)) = (
        QpFilter::new(GAMMA),
        QpFilter::new(GAMMA),
        ClosedForm::new(GAMMA),
    ) else {
        return;
    };
    let mut qp4 = chain(qp_a, 4);
    let mut cf4 = chain(cf, 4);
    let mut none = chain(qp_b, 0);
    check(&mut qp4, &input(0), 4);
    check(&mut cf4, &input(0), 4);
    check(&mut none, &input(0), 0);

    let mut group = c.benchmark_group("intervention_step");
    let mut i = 0;
    group.bench_function("qp/4_zones", |b| {
        b.iter(|| {
            i += 1;
            black_box(qp4.step(black_box(&input(i))))
        })
    });
    group.bench_function("closed_form/4_zones", |b| {
        b.iter(|| {
            i += 1;
            black_box(cf4.step(black_box(&input(i))))
        })
    });
    group.bench_function("no_zone", |b| {
        b.iter(|| {
            i += 1;
            black_box(none.step(black_box(&input(i))))
        })
    });
    group.finish();
    // Still the scene it was: the timed steps changed neither phase nor zones.
    check(&mut qp4, &input(0), 4);
    check(&mut cf4, &input(0), 4);
}

criterion_group!(benches, bench);
criterion_main!(benches);
