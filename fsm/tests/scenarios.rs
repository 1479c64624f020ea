//! The state machine on synthetic trajectories (paper §3.3): each scene, clean and under the design noise.
#![allow(clippy::unwrap_used)]

use nalgebra::Point3;
use probeact_fsm::synth::*;
use probeact_fsm::{Detector, DropCause, Event, KinematicFsm, Phase};

/// Seeds per noisy scene: enough that a 1 % false-alarm rate would show, fast enough for the default run.
const SEEDS: u64 = 200;

fn near(a: Point3<f64>, b: Point3<f64>, tol: f64) -> bool {
    nalgebra::distance(&a, &b) <= tol
}

#[test]
fn clean_pick_and_place_is_confirmed_then_placed_and_nothing_else() {
    for target in [Some(PLATE_AT), None] {
        let ev = run(&pick_and_place(target).frames());
        assert_eq!(
            kinds(&ev),
            ["GraspConfirmed", "Placed"],
            "target {target:?}: {ev:?}"
        );
        let Event::Placed { at, target_id, .. } = ev[1].1 else {
            unreachable!()
        };
        assert_eq!(target_id, BOWL);
        assert!(
            near(at, Point3::new(0.25, 0.12, 0.91), 0.005),
            "placed at {at}"
        );
        assert_eq!(ev[0].1.target_id(), BOWL);
    }
}

#[test]
fn placed_object_is_blacklisted_and_the_machine_is_back_in_pre_grasp() {
    let mut fsm = KinematicFsm::default();
    let ev = run_with(&mut fsm, &pick_and_place(Some(PLATE_AT)).frames());
    assert_eq!(kinds(&ev), ["GraspConfirmed", "Placed"]);
    assert_eq!(fsm.blacklist(), &[BOWL]);
    assert_eq!(fsm.placed_points().len(), 1);
    assert_ne!(fsm.phase(), Phase::Transporting);
}

#[test]
fn a_rim_grasp_is_a_grasp_not_a_hard_empty_one() {
    assert_eq!(
        kinds(&run(&rim_pick_and_place().frames())),
        ["GraspConfirmed", "Placed"]
    );
}

#[test]
fn hard_empty_grasp_reports_the_grasp_point_once() {
    let ev = run(&hard_empty().frames());
    assert_eq!(kinds(&ev), ["HardEmptyGrasp"], "{ev:?}");
    let Event::HardEmptyGrasp {
        at,
        target_id,
        target_at,
        ..
    } = ev[0].1
    else {
        unreachable!()
    };
    assert_eq!(target_id, BOWL);
    assert!(near(at, PHANTOM, 1e-9), "grasp point {at}");
    assert!(near(target_at, BOWL_AT, 1e-9));
}

#[test]
fn soft_empty_grasp_reports_the_grasp_point_once_at_any_lift_speed() {
    // 10 steps: a 1.7 cm/frame lift, caught by the window; 3 steps: 5.7 cm/frame (beyond the OSC's 5 cm),
    // out of ρ_exit before the window fills.
    for lift_steps in [10, 3] {
        let ev = run(&soft_empty(lift_steps).frames());
        assert_eq!(
            kinds(&ev),
            ["SoftEmptyGrasp"],
            "lift in {lift_steps}: {ev:?}"
        );
        let Event::SoftEmptyGrasp {
            at, target_id, ee, ..
        } = ev[0].1
        else {
            unreachable!()
        };
        assert_eq!(target_id, BOWL);
        assert!(near(at, PHANTOM, 1e-9), "grasp point {at}");
        assert!(
            ee.z - PHANTOM.z > 0.03,
            "detected only after a lift of tau_lift; ee at {ee}"
        );
    }
}

#[test]
fn mid_transport_drop_is_reported_where_it_happened() {
    let ev = run(&mid_transport_drop().frames());
    assert_eq!(kinds(&ev), ["GraspConfirmed", "Drop"], "{ev:?}");
    let Event::Drop {
        at,
        target_id,
        cause,
        ..
    } = ev[1].1
    else {
        unreachable!()
    };
    assert_eq!((target_id, cause), (BOWL, DropCause::GripperCollapse));
    // The fingers need 3 frames to close from 0.03 m; the arm moves 1.4 cm per frame meanwhile.
    assert!(near(at, SLIP_AT, 0.05), "drop at {at}");
}

#[test]
fn premature_release_is_a_drop_never_placed() {
    let ev = run(&premature_release(Some(PLATE_AT)).frames());
    assert_eq!(kinds(&ev), ["GraspConfirmed", "Drop"], "{ev:?}");
    let Event::Drop {
        at,
        cause,
        object_at,
        ..
    } = ev[1].1
    else {
        unreachable!()
    };
    assert_eq!(cause, DropCause::ReleasedOffTarget);
    assert!(near(at, RELEASE_AT, 1e-9), "release point {at}");
    assert!(
        (object_at.z - 0.90).abs() < 0.005,
        "object at rest on the table: {object_at}"
    );
}

#[test]
fn hovering_closing_and_holding_without_a_lift_raise_nothing() {
    assert!(run(&hover_close_hold_open().frames()).is_empty());
}

#[test]
fn design_noise_triggers_nothing_by_itself() {
    let script = hover_close_hold_open();
    for seed in 0..SEEDS {
        let ev = run(&script.noisy(DESIGN_NOISE, seed));
        assert!(ev.is_empty(), "seed {seed}: {ev:?}");
    }
}

#[test]
fn under_design_noise_every_scene_still_gives_exactly_its_events() {
    let scenes: [(&str, Script, &[&str]); 7] = [
        (
            "pick and place",
            pick_and_place(Some(PLATE_AT)),
            &["GraspConfirmed", "Placed"],
        ),
        (
            "rim grasp",
            rim_pick_and_place(),
            &["GraspConfirmed", "Placed"],
        ),
        (
            "pick and place, no target",
            pick_and_place(None),
            &["GraspConfirmed", "Placed"],
        ),
        ("hard empty", hard_empty(), &["HardEmptyGrasp"]),
        ("soft empty", soft_empty(10), &["SoftEmptyGrasp"]),
        ("drop", mid_transport_drop(), &["GraspConfirmed", "Drop"]),
        (
            "premature release",
            premature_release(Some(PLATE_AT)),
            &["GraspConfirmed", "Drop"],
        ),
    ];
    for (name, script, expected) in &scenes {
        for seed in 0..SEEDS {
            let ev = run(&script.noisy(DESIGN_NOISE, seed));
            assert_eq!(&kinds(&ev), expected, "{name}, seed {seed}: {ev:?}");
        }
    }
}

#[test]
fn without_a_known_target_a_premature_release_cannot_be_told_from_a_placement() {
    // Documented limitation: release + retreat + rest is all the machine has without a target.
    let ev = run(&premature_release(None).frames());
    assert_eq!(kinds(&ev), ["GraspConfirmed", "Placed"], "{ev:?}");
}

/// Issue 16 (per-episode state carried over to the next episode a worker ran; the bug was the tracker's ids,
/// this guards the machine): after a reset a machine that has run other episodes reports exactly what a
/// new one reports.
#[test]
fn a_reset_machine_behaves_as_a_new_one_whatever_ran_before() {
    let scene = hard_empty().frames();
    let mut fresh = KinematicFsm::default();
    let alone = run_with(&mut fresh, &scene);
    for before in [
        pick_and_place(Some(PLATE_AT)).frames(),
        hard_empty().frames(),
    ] {
        let mut fsm = KinematicFsm::default();
        run_with(&mut fsm, &before);
        fsm.reset();
        assert_eq!(run_with(&mut fsm, &scene), alone);
        assert_eq!(fsm.blacklist(), fresh.blacklist());
        assert_eq!(fsm.placed_points(), fresh.placed_points());
        assert_eq!(
            (fsm.skipped_frames(), fsm.skipped_objects()),
            (fresh.skipped_frames(), fresh.skipped_objects())
        );
    }
}
