//! Regression (fixed: the default gate is now 0.12 m). Reported bug: the tracker's default gate (0.08 m = "0.05 m of OSC travel per step" + 0.03 m of jitter) is
//! smaller than one full-speed OSC step. robosuite clips each *component* of the action to [−1, 1], so one
//! 20 Hz step can move the end effector, and a held object, by up to 0.05·√2 = 0.071 m horizontally and
//! 0.05·√3 = 0.087 m in 3-D. A carried object then gets a fresh track id; the fsm, which follows its target
//! by id, stops seeing it in Transporting and never reports Placed (nor a release off target). In the
//! closed loop with 5 mm probe noise this happens in 12 of 300 clean pick-and-places (seeds listed below),
//! the transport moving at u = (0.75, −1, 0), i.e. 6.25 cm per step. A gate of 0.05·√3 + 0.03 = 0.117 m
//! fixes every one of them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use probeact_cbf::{Escalation, QpFilter};
use probeact_fsm::{Event, KinematicFsm};
use probeact_loop::intervention::Gate;
use probeact_loop::Intervention;
use probeact_probe::FixedProbe;
use probeact_tests::chain::{run, Episode, SeenTracker};
use probeact_tests::scenes;
use probeact_tests::world::ACTION_SCALE;
use probeact_tracker::{HungarianTracker, Tracker, TrackerConfig};

/// Seeds of `scenes::phantom(seed, 0.0)` (a correct policy) whose Placed goes unreported with the default
/// gate, found by running seeds 0..300.
const FAILING_SEEDS: [u64; 12] = [37, 45, 59, 170, 201, 209, 221, 232, 252, 262, 267, 268];

fn clean_pick_and_place(seed: u64, tracker: HungarianTracker) -> Episode {
    let mut chain = Intervention::new(
        FixedProbe::default(), // unused: the stand-in's detections come in as `Perception::Detections`
        SeenTracker::new(tracker),
        KinematicFsm::default(),
        Escalation::default(),
        QpFilter::new(10.0).unwrap(),
        Gate::UntilClose,
        1,
    );
    run(&scenes::phantom(seed, 0.0), Some(&mut chain), 400).unwrap()
}

fn reported_placed(ep: &Episode) -> bool {
    ep.events()
        .iter()
        .any(|(_, e)| matches!(e, Event::Placed { .. }))
}

fn placed_in_world(ep: &Episode, seed: u64) -> bool {
    let place = scenes::phantom(seed, 0.0).subtasks[0].place;
    let can = &ep.world.objects[0];
    !can.is_held() && (can.position - place).xy().norm() <= 0.03
}

/// The smallest failing input: no noise, one object carried one full-speed diagonal step.
#[test]
fn an_object_carried_one_full_speed_diagonal_step_keeps_its_id() {
    let mut tracker = HungarianTracker::default();
    let can = Point3::new(0.0, 0.0, 0.92);
    let before = tracker.update(&[can])[0].id;
    let step = Vector3::new(1.0, 1.0, 1.0) * ACTION_SCALE; // the largest displacement the OSC allows
    let tracks = tracker.update(&[can + step]);
    let after = tracks.iter().find(|t| t.detection == Some(0)).map(|t| t.id);
    assert_eq!(Some(before), after, "moved {:.4} m", step.norm());
}

#[test]
fn every_clean_pick_and_place_is_reported_as_placed() {
    for seed in FAILING_SEEDS {
        let ep = clean_pick_and_place(seed, HungarianTracker::default());
        assert!(
            placed_in_world(&ep, seed),
            "seed {seed}: the can is on target"
        );
        assert!(reported_placed(&ep), "seed {seed}: but no Placed event");
    }
}

/// The failing seeds really are placed in the world, and a gate sized for the OSC's largest step makes the
/// chain report it: the id switch is the whole cause.
#[test]
fn a_gate_of_one_diagonal_step_plus_jitter_reports_every_placement() {
    let gate = ACTION_SCALE * 3f64.sqrt() + 0.03;
    for seed in FAILING_SEEDS {
        let default = clean_pick_and_place(seed, HungarianTracker::default());
        assert!(placed_in_world(&default, seed), "seed {seed}");
        let wide = TrackerConfig {
            gate,
            ..TrackerConfig::default()
        };
        let ep = clean_pick_and_place(seed, HungarianTracker::new(wide).unwrap());
        assert!(reported_placed(&ep), "seed {seed}");
    }
}
