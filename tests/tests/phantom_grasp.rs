//! The whole chain in a closed loop on the stand-in world with a phantom-grasp policy: a VLA stand-in that
//! keeps grasping at a memorised spot 6 cm beside the can (see `probeact_tests::policy` for the model and
//! its recovery assumption). Every assertion is something a user watching the robot would notice.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Point3;
use probeact_cbf::{CbfConfig, CbfError, ClosedForm, QpFilter, SafetyFilter};
use probeact_fsm::{Event, Phase};
use probeact_loop::intervention::{CommandKind, Gate};
use probeact_tests::chain::{probeact, run, Episode};
use probeact_tests::scenes;

/// Steps per episode: 20 s at 20 Hz. A clean pick-and-place takes ~30, the recovery ~90.
const BUDGET: usize = 400;
/// The phantom offset, metres: the memorised spot is this far beside the can, inside ρ_enter (0.10 m) so
/// the state machine sees the failed grasps, and outside r_safe (0.05 m) so a zone there leaves the can free.
const OFFSET: f64 = 0.06;
const SEEDS: std::ops::Range<u64> = 0..8;

fn with_chain<F: SafetyFilter>(seed: u64, offset: f64, filter: F, gate: Gate) -> Episode {
    let scene = scenes::phantom(seed, offset);
    let mut chain = probeact(filter, gate);
    run(&scene, Some(&mut chain), BUDGET).expect("the chain never errs here")
}

fn qp() -> QpFilter {
    QpFilter::new(CbfConfig::default().gamma).unwrap()
}

fn recovery(seed: u64) -> Episode {
    with_chain(seed, OFFSET, qp(), Gate::UntilClose)
}

fn without_chain(seed: u64, offset: f64) -> Episode {
    run::<QpFilter>(&scenes::phantom(seed, offset), None, BUDGET).unwrap()
}

fn p_mem(ep: &Episode) -> Point3<f64> {
    ep.policy.memory(0).unwrap()
}

/// Placed at the place point in the world: at rest, released, within LIBERO's 3 cm `On` tolerance.
fn placed_in_world(ep: &Episode) -> bool {
    let scene = scenes::phantom(0, OFFSET);
    let place = scene.subtasks[0].place;
    let can = &ep.world.objects[0];
    !can.is_held() && can.position.z == can.rest_z && (can.position - place).xy().norm() <= 0.03
}

fn bits(v: &nalgebra::Vector3<f64>) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

#[test]
fn first_empty_grasp_pushes_back_and_the_repeat_adds_a_zone_at_the_trap() {
    let cfg = CbfConfig::default();
    for seed in SEEDS {
        let ep = recovery(seed);
        let mem = p_mem(&ep);
        let failures: Vec<Event> = ep
            .events()
            .into_iter()
            .map(|(_, e)| e)
            .filter(Event::is_failure)
            .collect();
        assert_eq!(failures.len(), 2, "seed {seed}: {failures:?}");
        assert!(failures
            .iter()
            .all(|e| matches!(e, Event::HardEmptyGrasp { .. })));
        // The real chain records only whether a response added a zone (`StepRecord::zone_added`); the
        // push-back's origin is the failure point it was given (what `Response::PushBack::from` restated),
        // its length is counted from the commands actually sent, and the zone is the newest one in force.
        match ep.responses().as_slice() {
            &[(push, false), (added, true)] => {
                let from = ep.steps[push].chain.as_ref().unwrap().event.unwrap();
                let from = from.failure_location().unwrap();
                assert!(
                    (from - mem).norm() < 0.01,
                    "seed {seed}: push-back from {from}"
                );
                assert_eq!(ep.push_back_run(push), cfg.push_back_steps as usize);
                let record = ep.steps[added].chain.as_ref().unwrap();
                let zone = *record.zones.last().expect("the new zone is in force");
                assert!(
                    (zone.center - mem).norm() <= cfg.repeat_radius,
                    "seed {seed}: zone at {} vs p_mem {mem}",
                    zone.center
                );
                assert_eq!(zone.radius, cfg.r_safe);
            }
            other => panic!("seed {seed}: expected [push-back, zone], got {other:?}"),
        }
    }
}

#[test]
fn before_the_grasp_the_end_effector_never_enters_a_zone() {
    for seed in SEEDS {
        let ep = recovery(seed);
        let mut filtered = 0;
        let mut was_pushing = false;
        for (t, s) in ep.steps.iter().enumerate() {
            let c = s.chain.as_ref().unwrap();
            let pushing = c.command == CommandKind::PushBack;
            if was_pushing && !pushing {
                // A push-back out of a fresh zone must end outside it, or the filter would start inside.
                for z in &c.zones {
                    assert!(
                        z.h(&s.ee) >= 0.0,
                        "seed {seed} t{t}: push-back ended inside"
                    );
                }
            }
            was_pushing = pushing;
            if c.gate_on && !pushing && !c.zones.is_empty() {
                filtered += 1;
                for z in &c.zones {
                    assert!(
                        z.h(&s.ee_after) >= -1e-6,
                        "seed {seed} t{t}: entered zone at {} (h = {:e})",
                        z.center,
                        z.h(&s.ee_after)
                    );
                }
            }
        }
        // The trap is approached and held off for the policy's N = 10 steps at least.
        assert!(
            filtered >= 10,
            "seed {seed}: only {filtered} filtered steps"
        );
    }
}

#[test]
fn without_zones_the_chain_is_the_identity_bit_for_bit() {
    for seed in SEEDS {
        let ep = recovery(seed);
        let mut checked = 0;
        for (t, s) in ep.steps.iter().enumerate() {
            let c = s.chain.as_ref().unwrap();
            if c.zones.is_empty() && c.command != CommandKind::PushBack {
                assert_eq!(c.command, CommandKind::Passthrough, "seed {seed} t{t}");
                assert_eq!(
                    bits(&s.sent),
                    bits(&s.policy.translation),
                    "seed {seed} t{t}"
                );
                checked += 1;
            }
        }
        assert!(checked > 30, "seed {seed}: {checked}");
    }
}

#[test]
fn zones_are_flushed_once_the_end_effector_is_within_rho_clear_of_the_can() {
    let rho_clear = CbfConfig::default().rho_clear;
    for seed in SEEDS {
        let ep = recovery(seed);
        let added = ep
            .responses()
            .into_iter()
            .find(|&(_, zone)| zone)
            .map(|(t, _)| t)
            .expect("a zone was added");
        let can = scenes::phantom(seed, OFFSET).world.objects[0].position;
        let near = (added..ep.steps.len())
            .find(|&t| (ep.steps[t].ee - can).norm() <= rho_clear)
            .expect("the end effector reached the can");
        for t in added + 1..near {
            assert!(
                !ep.steps[t].chain.as_ref().unwrap().zones.is_empty(),
                "seed {seed}: zone gone at t{t}, before reaching the can at t{near}"
            );
        }
        let c = ep.steps[near].chain.as_ref().unwrap();
        assert!(c.flushed && c.zones.is_empty(), "seed {seed} t{near}");
    }
}

#[test]
fn probeact_places_the_can_and_the_untouched_policy_never_does() {
    for seed in SEEDS {
        let ep = recovery(seed);
        assert!(
            ep.events()
                .iter()
                .any(|(_, e)| matches!(e, Event::Placed { target_id: 0, .. })),
            "seed {seed}: no Placed event"
        );
        assert!(
            placed_in_world(&ep),
            "seed {seed}: {:?}",
            ep.world.objects[0]
        );
        assert_eq!(ep.policy.switched_at.len(), 1, "seed {seed}");

        let bare = without_chain(seed, OFFSET);
        assert_eq!(
            bare.steps.len(),
            BUDGET,
            "seed {seed}: the bare policy stops early"
        );
        assert!(bare.policy.switched_at.is_empty(), "seed {seed}");
        let place = scenes::phantom(seed, OFFSET).subtasks[0].place;
        for s in &bare.steps {
            assert!((s.objects_after[0] - place).xy().norm() > 0.05);
        }
        assert!(!placed_in_world(&bare), "seed {seed}");
    }
}

#[test]
fn the_closed_form_filter_recovers_the_same_way() -> Result<(), CbfError> {
    for seed in SEEDS {
        let ep = with_chain(seed, OFFSET, ClosedForm::new(10.0)?, Gate::UntilClose);
        assert!(placed_in_world(&ep), "seed {seed}");
        let max_zones = ep
            .steps
            .iter()
            .map(|s| s.chain.as_ref().map_or(0, |c| c.zones.len()))
            .max();
        assert_eq!(max_zones, Some(1), "one zone: Eq. 2 is exact");
    }
    Ok(())
}

#[test]
fn a_correct_policy_is_left_exactly_alone() {
    for seed in SEEDS {
        let with = with_chain(seed, 0.0, qp(), Gate::UntilClose);
        let without = without_chain(seed, 0.0);
        assert!(
            placed_in_world(&with) && placed_in_world(&without),
            "seed {seed}"
        );
        assert!(
            with.events().iter().all(|(_, e)| !e.is_failure()),
            "seed {seed}: false alarm {:?}",
            with.events()
        );
        assert!(with
            .events()
            .iter()
            .any(|(_, e)| matches!(e, Event::Placed { .. })));
        assert_eq!(with.steps.len(), without.steps.len(), "seed {seed}");
        for (a, b) in with.steps.iter().zip(&without.steps) {
            assert_eq!(a.chain.as_ref().unwrap().command, CommandKind::Passthrough);
            assert_eq!(bits(&a.sent), bits(&b.sent));
            assert_eq!(bits(&a.ee.coords), bits(&b.ee.coords));
            assert_eq!(a.width.to_bits(), b.width.to_bits());
        }
    }
}

/// The mechanism behind the ignored test below, pinned down: with the literal gate the end effector gets
/// into the zone only while the state machine is in Grasping (the filter bypassed), never in Pre-grasp.
#[test]
fn with_the_literal_phase_gate_the_trap_is_reentered_only_in_grasping() {
    for seed in SEEDS {
        let ep = with_chain(seed, OFFSET, qp(), Gate::Phase);
        let mut entered_in_grasping = 0;
        for s in &ep.steps {
            let c = s.chain.as_ref().unwrap();
            let inside = c.zones.iter().any(|z| z.h(&s.ee_after) < -1e-6);
            if inside && c.command != CommandKind::PushBack {
                assert!(!c.gate_on && c.phase == Phase::Grasping, "seed {seed}");
                entered_in_grasping += 1;
            }
        }
        assert!(entered_in_grasping > 0, "seed {seed}");
    }
}

/// Reported bug (integration of fsm defaults with the cbf crate's documented wiring): the cbf docs say to
/// pass "`pre_grasp` from the state machine's phase", and the fsm enters Grasping within ρ_enter = 0.10 m
/// of the can. A zone (r_safe = 0.05 m) at a phantom-grasp point 6 cm from the can then lies almost wholly
/// inside that 10 cm ball (its top is 7.8 cm from the can), so the filter is bypassed exactly where it
/// should hold the arm off: the policy descends into the trap again, fails again, a 3rd, 4th, … identical
/// zone is stacked at the same point, and the can is never placed. `Gate::UntilClose` (filter on until the
/// policy commands the fingers closed) recovers every seed above. Failing input: `scenes::phantom(seed, 0.06)`
/// for any seed 0..8, `Gate::Phase`, default configs.
#[test]
#[ignore = "bug: fsm rho_enter 0.10 m + cbf phase gate bypass the zone around a 6 cm phantom grasp"]
fn the_literal_phase_gate_recovers_a_phantom_grasp_six_centimetres_off() {
    for seed in SEEDS {
        let ep = with_chain(seed, OFFSET, qp(), Gate::Phase);
        assert!(
            placed_in_world(&ep),
            "seed {seed}: not placed in {BUDGET} steps"
        );
    }
}
