//! §3.5 multi-step support through the whole chain: taskparse's plan for a two-object instruction drives two
//! consecutive pick-place subtasks in the stand-in world. After each Placed the chain blacklists the placed
//! object in the fsm, resets the tracker and flushes the escalation (`probeact_loop::Intervention::step`); the
//! second pick must go for the other object, never back to the one already in the basket.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};
use probeact_cbf::QpFilter;
use probeact_fsm::Event;
use probeact_loop::intervention::{CommandKind, Gate};
use probeact_taskparse::{parse, Relation, Step};
use probeact_tests::chain::{probeact, run, Episode, ProbeAct, Scene};
use probeact_tests::policy::Subtask;
use probeact_tests::scenes::{CAN_WIDTH, CAN_Z, START};
use probeact_tests::world::{Object, World};

const INSTRUCTION: &str = "put both the alphabet soup and the tomato sauce in the basket";
const BUDGET: usize = 600;

/// Two cans 18 cm apart and a basket region 25 cm away; the soup is picked first by a policy with a 6 cm
/// phantom offset (so there are zones to flush), the sauce by a correct one.
fn scene(seed: u64) -> (Scene, Point3<f64>) {
    let plan = parse(INSTRUCTION).unwrap();
    let basket = Point3::new(0.20, 0.15, CAN_Z);
    let world = World::new(
        START,
        vec![
            Object::new("alphabet soup", Point3::new(-0.05, 0.10, CAN_Z), CAN_WIDTH),
            Object::new("tomato sauce", Point3::new(0.05, -0.08, CAN_Z), CAN_WIDTH),
        ],
    );
    // The basket is a fixture the caller knows, not something the probe reports.
    let fixtures = [("basket", basket)];
    let subtasks = plan
        .pick_place_pairs()
        .iter()
        .enumerate()
        .map(|(k, (object, target))| {
            let object = world.find(object).expect("the plan names a world object");
            let target = fixtures
                .iter()
                .find(|f| f.0 == *target)
                .expect("and a fixture")
                .1;
            // Side by side in the basket, 3 cm either side of its centre.
            let side = if k == 0 { -0.03 } else { 0.03 };
            Subtask {
                object,
                place: target + Vector3::new(side, 0.0, 0.0),
                memory_offset: if k == 0 {
                    Vector3::new(-0.06, 0.0, 0.0)
                } else {
                    Vector3::zeros()
                },
            }
        })
        .collect();
    (
        Scene {
            world,
            subtasks,
            seed,
        },
        basket,
    )
}

fn run_plan(seed: u64) -> (Episode, ProbeAct<QpFilter>) {
    let (scene, _) = scene(seed);
    let mut chain = probeact(QpFilter::new(10.0).unwrap(), Gate::UntilClose);
    let ep = run(&scene, Some(&mut chain), BUDGET).unwrap();
    (ep, chain)
}

/// Which world object each track id ever stood for; panics on an identity switch.
fn identities(ep: &Episode) -> HashMap<u64, usize> {
    let mut ids = HashMap::new();
    for s in &ep.steps {
        for &(id, obj) in &s.seen_objects {
            let prev = ids.insert(id, obj);
            assert!(prev.is_none_or(|p| p == obj), "track {id} switched objects");
        }
    }
    ids
}

#[test]
fn the_instruction_parses_into_two_pick_place_pairs() {
    let plan = parse(INSTRUCTION).unwrap();
    assert_eq!(
        plan.steps,
        [
            Step::PickPlace {
                object: "alphabet soup".into(),
                target: "basket".into(),
                relation: Relation::In,
            },
            Step::PickPlace {
                object: "tomato sauce".into(),
                target: "basket".into(),
                relation: Relation::In,
            },
        ]
    );
}

#[test]
fn both_cans_end_in_the_basket_one_after_the_other() {
    for seed in 0..6 {
        let (ep, chain) = run_plan(seed);
        let ids = identities(&ep);
        let placed: Vec<usize> = ep
            .events()
            .iter()
            .filter_map(|(_, e)| match e {
                Event::Placed { target_id, .. } => Some(ids[target_id]),
                _ => None,
            })
            .collect();
        assert_eq!(placed, [0, 1], "seed {seed}: soup first, then sauce");
        assert!(ep.policy.is_done(), "seed {seed}: ran out of steps");
        let (scene, basket) = scene(seed);
        for (k, o) in ep.world.objects.iter().enumerate() {
            assert!(!o.is_held() && o.position.z == o.rest_z, "seed {seed}");
            assert!(
                (o.position - scene.subtasks[k].place).xy().norm() <= 0.03,
                "seed {seed}: {} at {}",
                o.name,
                o.position
            );
            assert!((o.position - basket).xy().norm() <= 0.05, "seed {seed}");
        }
        // The chain's own blacklist is private: the fsm's must hold exactly the two placed track ids.
        let placed_ids: Vec<u64> = ep
            .events()
            .iter()
            .filter_map(|(_, e)| match e {
                Event::Placed { target_id, .. } => Some(*target_id),
                _ => None,
            })
            .collect();
        assert_eq!(placed_ids.len(), 2);
        assert_eq!(chain.detector.blacklist(), placed_ids.as_slice());
    }
}

#[test]
fn after_placed_the_tracker_is_reset_and_the_zones_are_gone() {
    for seed in 0..6 {
        let (ep, _) = run_plan(seed);
        let zones_before = ep
            .steps
            .iter()
            .any(|s| !s.chain.as_ref().unwrap().zones.is_empty());
        assert!(
            zones_before,
            "seed {seed}: the phantom first pick makes a zone"
        );
        let (first, _) = ep
            .events()
            .into_iter()
            .find(|(_, e)| matches!(e, Event::Placed { .. }))
            .expect("placed");
        let old_max = ep.steps[..=first]
            .iter()
            .flat_map(|s| s.seen_objects.iter().map(|p| p.0))
            .max()
            .unwrap();
        for (t, s) in ep.steps.iter().enumerate().skip(first + 1) {
            // Fresh identities only: the reset forgot every track, and ids are never reused.
            assert!(
                s.seen_objects.iter().all(|&(id, _)| id > old_max),
                "seed {seed} t{t}"
            );
            let c = s.chain.as_ref().unwrap();
            assert!(
                c.zones.is_empty(),
                "seed {seed} t{t}: a zone survived Placed"
            );
            assert!(!matches!(
                c.command,
                CommandKind::Filtered | CommandKind::PushBack
            ));
            assert_eq!(s.sent, s.policy.translation);
        }
    }
}

#[test]
fn the_second_pick_targets_the_other_can_never_the_placed_one() {
    for seed in 0..6 {
        let (ep, _) = run_plan(seed);
        let ids = identities(&ep);
        let (first, _) = ep
            .events()
            .into_iter()
            .find(|(_, e)| matches!(e, Event::Placed { .. }))
            .expect("placed");
        let mut targeted_sauce = 0;
        for (t, s) in ep.steps.iter().enumerate().skip(first + 1) {
            if let Some(id) = s.chain.as_ref().unwrap().target {
                assert_eq!(ids.get(&id), Some(&1), "seed {seed} t{t}: targets {id}");
                targeted_sauce += 1;
            }
        }
        assert!(targeted_sauce > 10, "seed {seed}");
        let second = ep.events().into_iter().rev().find_map(|(_, e)| match e {
            Event::GraspConfirmed { target_id, .. } => Some(ids[&target_id]),
            _ => None,
        });
        assert_eq!(second, Some(1), "seed {seed}");
    }
}
