//! Properties of the closed loop over random seeds and layouts (proptest): the zones are forward invariant
//! whenever the filter may act, and the chain never touches an action before anything has failed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use probeact_cbf::{ClosedForm, QpFilter, SafetyFilter};
use probeact_loop::intervention::{CommandKind, Gate};
use probeact_tests::chain::{probeact, run, Episode};
use probeact_tests::scenes;
use proptest::prelude::*;

const BUDGET: usize = 300;

fn episode<F: SafetyFilter>(
    seed: u64,
    can: [f64; 2],
    memory_offset: [f64; 2],
    filter: Option<F>,
    gate: Gate,
) -> Episode {
    let scene = scenes::single_pick(seed, can, [0.25, -0.20], memory_offset);
    match filter {
        Some(f) => {
            let mut chain = probeact(f, gate);
            run(&scene, Some(&mut chain), BUDGET).expect("no chain error")
        }
        None => run::<F>(&scene, None, BUDGET).unwrap(),
    }
}

/// For every step on which the filter may act (gate on, zones present, no push-back overriding it), the end
/// effector ends the step outside every zone; and it starts such a step outside (push-backs leave zones).
fn assert_forward_invariant(ep: &Episode) -> Result<usize, TestCaseError> {
    let mut filtered = 0;
    for (t, s) in ep.steps.iter().enumerate() {
        let c = s.chain.as_ref().unwrap();
        if !c.gate_on || c.zones.is_empty() || c.command == CommandKind::PushBack {
            continue;
        }
        filtered += 1;
        for z in &c.zones {
            prop_assert!(
                z.h(&s.ee) >= -1e-6,
                "t{t}: started inside, h = {:e}",
                z.h(&s.ee)
            );
            prop_assert!(
                z.h(&s.ee_after) >= -1e-6,
                "t{t}: entered the zone at {}, h = {:e}",
                z.center,
                z.h(&s.ee_after)
            );
        }
        prop_assert!(
            s.sent.amax() <= 1.0,
            "t{t}: {} leaves the action box",
            s.sent
        );
    }
    Ok(filtered)
}

fn phantom_offset(distance: f64, angle: f64) -> [f64; 2] {
    [distance * angle.cos(), distance * angle.sin()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Phantom grasps 5.5–9 cm off in any direction: whatever the gate, the QP filter keeps the end
    /// effector out of every active zone while it acts.
    #[test]
    fn zones_are_never_entered_while_the_qp_filter_acts(
        seed in any::<u64>(),
        x in -0.10..0.10f64,
        y in -0.10..0.10f64,
        distance in 0.055..0.09f64,
        angle in 0.0..std::f64::consts::TAU,
        literal in any::<bool>(),
    ) {
        let gate = if literal { Gate::Phase } else { Gate::UntilClose };
        let ep = episode(seed, [x, y], phantom_offset(distance, angle),
            Some(QpFilter::new(10.0).unwrap()), gate);
        assert_forward_invariant(&ep)?;
        // A repeat is always detected, so a zone always exists and the property is never vacuous.
        prop_assert!(ep.steps.iter().any(|s| !s.chain.as_ref().unwrap().zones.is_empty()));
    }

    /// The same with Eq. 2 and the gate that stops at closure (one zone per trap).
    #[test]
    fn zones_are_never_entered_while_the_closed_form_filter_acts(
        seed in any::<u64>(),
        x in -0.10..0.10f64,
        y in -0.10..0.10f64,
        distance in 0.055..0.09f64,
        angle in 0.0..std::f64::consts::TAU,
    ) {
        let ep = episode(seed, [x, y], phantom_offset(distance, angle),
            Some(ClosedForm::new(10.0).unwrap()), Gate::UntilClose);
        let filtered = assert_forward_invariant(&ep)?;
        prop_assert!(filtered >= 10, "held off for only {filtered} steps");
    }

    /// Correct and nearly correct policies (memorised spot within 1.5 cm, inside the fingers' reach): until a
    /// failure event, the chain's action is the policy's bit for bit; with none, the whole trajectory is the
    /// one without the chain, bit for bit.
    #[test]
    fn before_any_failure_probeact_changes_nothing(
        seed in any::<u64>(),
        x in -0.10..0.10f64,
        y in -0.10..0.10f64,
        distance in 0.0..0.015f64,
        angle in 0.0..std::f64::consts::TAU,
    ) {
        let offset = phantom_offset(distance, angle);
        let with = episode(seed, [x, y], offset, Some(QpFilter::new(10.0).unwrap()), Gate::UntilClose);
        let first_failure = with.events().iter().find(|(_, e)| e.is_failure()).map(|(t, _)| *t);
        for s in &with.steps[..first_failure.unwrap_or(with.steps.len())] {
            let bits = |v: &nalgebra::Vector3<f64>| v.map(f64::to_bits);
            prop_assert_eq!(bits(&s.sent), bits(&s.policy.translation));
        }
        if first_failure.is_none() {
            let without = episode::<QpFilter>(seed, [x, y], offset, None, Gate::UntilClose);
            let bits = |e: &Episode| -> Vec<[u64; 4]> {
                e.trajectory().iter()
                    .map(|(p, w)| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits(), w.to_bits()])
                    .collect()
            };
            prop_assert_eq!(bits(&with), bits(&without));
        }
    }
}
