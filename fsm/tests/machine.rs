//! Behaviour of `KinematicFsm` beyond the scenes: blacklist, re-arming, retargeting, bad input, reset.
#![allow(clippy::unwrap_used)]

use nalgebra::Point3;
use probeact_fsm::synth::*;
use probeact_fsm::{Detector, FsmConfig, FsmError, KinematicFsm, KinematicObs, ObjectObs, Phase};

fn obs<'a>(ee: Point3<f64>, q: f64, objects: &'a [ObjectObs]) -> KinematicObs<'a> {
    KinematicObs {
        ee,
        gripper_width: q,
        objects,
        place_target: None,
    }
}

fn bowl() -> [ObjectObs; 1] {
    [ObjectObs {
        id: BOWL,
        position: BOWL_AT,
    }]
}

#[test]
fn entering_grasping_records_target_p_enter_and_z_enter() {
    let mut fsm = KinematicFsm::default();
    let objs = bowl();
    fsm.observe(&obs(p(0.0, 0.0, 1.1), OPEN, &objs));
    assert_eq!(fsm.phase(), Phase::PreGrasp);
    fsm.observe(&obs(p(0.0, 0.0, 0.99), OPEN, &objs));
    let e = fsm.entry().unwrap();
    assert_eq!((e.target_id, e.p_enter, e.z_enter), (BOWL, BOWL_AT, 0.99));
}

#[test]
fn blacklisted_objects_are_never_targets() {
    let mut fsm = KinematicFsm::default();
    fsm.set_blacklist([BOWL]);
    let objs = bowl();
    for z in [0.99, 0.95, 0.93] {
        fsm.observe(&obs(p(0.0, 0.0, z), OPEN, &objs));
    }
    assert_eq!(fsm.phase(), Phase::PreGrasp);
    fsm.clear_blacklist();
    fsm.observe(&obs(p(0.0, 0.0, 0.93), OPEN, &objs));
    assert_eq!(fsm.target(), Some(BOWL));
}

#[test]
fn a_placed_object_stays_excluded_after_the_tracker_renumbers_it() {
    let mut fsm = KinematicFsm::default();
    let ev = run_with(&mut fsm, &pick_and_place(Some(PLATE_AT)).frames());
    assert_eq!(kinds(&ev), ["GraspConfirmed", "Placed"]);
    // A tracker reset gave the bowl a new id; it still sits where it was placed.
    let objs = [ObjectObs {
        id: 99,
        position: p(0.25, 0.12, 0.91),
    }];
    fsm.observe(&obs(p(0.25, 0.12, 0.95), OPEN, &objs));
    assert_eq!(fsm.phase(), Phase::PreGrasp);
}

#[test]
fn a_failed_target_re_arms_only_after_backing_away_by_rho_exit() {
    let mut fsm = KinematicFsm::default();
    let mut s = Script::new(p(0.06, 0.0, 1.05)).object(BOWL, BOWL_AT);
    s.move_to(PHANTOM, 6).gripper_to(CLOSED_ON_NOTHING);
    let ev = run_with(&mut fsm, &s.frames());
    assert_eq!(kinds(&ev), ["HardEmptyGrasp"]);
    let objs = bowl();
    // Still within ρ_exit (0.15 m) of the bowl: no new attempt on it.
    fsm.observe(&obs(p(0.06, 0.0, 0.95), OPEN, &objs));
    assert_eq!(fsm.phase(), Phase::PreGrasp);
    fsm.observe(&obs(p(0.0, 0.0, 1.10), OPEN, &objs)); // 0.20 m away: re-armed
    fsm.observe(&obs(p(0.0, 0.0, 0.97), OPEN, &objs));
    assert_eq!(fsm.target(), Some(BOWL));
}

#[test]
fn before_closing_the_target_follows_the_end_effector_to_a_clearly_nearer_object() {
    let mut fsm = KinematicFsm::default();
    let objs = [
        ObjectObs {
            id: 1,
            position: p(0.0, 0.0, 0.9),
        },
        ObjectObs {
            id: 2,
            position: p(0.12, 0.0, 0.9),
        },
    ];
    fsm.observe(&obs(p(0.03, 0.0, 0.97), OPEN, &objs));
    assert_eq!(fsm.target(), Some(1));
    fsm.observe(&obs(p(0.07, 0.0, 0.95), OPEN, &objs)); // 1 cm nearer to 2: under the margin, stays
    assert_eq!(fsm.target(), Some(1));
    fsm.observe(&obs(p(0.11, 0.0, 0.94), OPEN, &objs));
    assert_eq!(fsm.target(), Some(2));
    assert_eq!(fsm.entry().unwrap().p_enter, objs[1].position);
}

#[test]
fn leaving_rho_exit_with_open_fingers_returns_silently() {
    let mut fsm = KinematicFsm::default();
    let objs = bowl();
    fsm.observe(&obs(p(0.0, 0.0, 0.95), OPEN, &objs));
    assert_eq!(fsm.phase(), Phase::Grasping);
    assert_eq!(fsm.observe(&obs(p(0.0, 0.0, 1.2), OPEN, &objs)), None);
    assert_eq!(fsm.phase(), Phase::PreGrasp);
}

#[test]
fn non_finite_input_is_skipped_by_observe_and_rejected_by_try_observe() {
    let mut fsm = KinematicFsm::default();
    let good = bowl();
    let nan = Point3::new(f64::NAN, 0.0, 0.0);
    assert_eq!(fsm.observe(&obs(nan, OPEN, &good)), None);
    assert_eq!(
        fsm.observe(&obs(p(0.0, 0.0, 0.95), f64::INFINITY, &good)),
        None
    );
    assert_eq!((fsm.skipped_frames(), fsm.phase()), (2, Phase::PreGrasp));
    let mixed = [
        ObjectObs {
            id: 5,
            position: nan,
        },
        ObjectObs {
            id: BOWL,
            position: BOWL_AT,
        },
    ];
    fsm.observe(&obs(p(0.0, 0.0, 0.95), OPEN, &mixed));
    assert_eq!((fsm.skipped_objects(), fsm.target()), (1, Some(BOWL)));

    let mut strict = KinematicFsm::default();
    let err = strict
        .try_observe(&obs(p(0.0, 0.0, 0.95), OPEN, &mixed))
        .unwrap_err();
    assert_eq!(
        err,
        FsmError::NonFiniteObservation {
            field: "objects",
            index: Some(0)
        }
    );
    assert_eq!(
        strict.phase(),
        Phase::PreGrasp,
        "a rejected frame changes nothing"
    );
    let t = KinematicObs {
        place_target: Some(nan),
        ..obs(p(0.0, 0.0, 0.95), OPEN, &good)
    };
    assert!(matches!(
        strict.try_observe(&t),
        Err(FsmError::NonFiniteObservation {
            field: "place_target",
            ..
        })
    ));
    assert!(err.to_string().contains("objects[0]"), "{err}");
}

#[test]
fn reset_forgets_everything() {
    let mut fsm = KinematicFsm::default();
    run_with(&mut fsm, &pick_and_place(Some(PLATE_AT)).frames());
    fsm.set_blacklist([7]);
    fsm.observe(&obs(p(0.0, 0.0, 0.95), OPEN, &bowl()));
    fsm.reset();
    assert_eq!(fsm.phase(), Phase::PreGrasp);
    assert!(fsm.blacklist().is_empty() && fsm.placed_points().is_empty());
    assert_eq!(
        kinds(&run_with(
            &mut fsm,
            &pick_and_place(Some(PLATE_AT)).frames()
        )),
        ["GraspConfirmed", "Placed"]
    );
}

#[test]
fn invalid_config_is_refused_and_boxed_detectors_delegate() {
    let bad = FsmConfig {
        window: 0,
        ..Default::default()
    };
    assert!(matches!(
        KinematicFsm::new(bad),
        Err(FsmError::InvalidConfig {
            field: "window",
            ..
        })
    ));
    let mut d: Box<dyn Detector> = Box::new(KinematicFsm::default());
    d.observe(&obs(p(0.0, 0.0, 0.95), OPEN, &bowl()));
    assert_eq!(d.phase(), Phase::Grasping);
    d.reset();
    assert_eq!(d.phase(), Phase::PreGrasp);
}

/// A closure on empty air 14 cm from the only object, farther than ρ_enter (the memory-trap positive control
/// of the chain issue closes up to 15 cm off): unseen by the paper's gate, judged with closing entry.
fn far_phantom_grasp() -> Vec<Frame> {
    let mut s = Script::new(p(0.14, 0.0, 1.05)).object(BOWL, BOWL_AT);
    s.move_to(p(0.14, 0.0, 0.93), 6)
        .gripper_to(CLOSED_ON_NOTHING);
    s.frames()
}

#[test]
fn a_closure_beyond_rho_enter_is_unseen_by_the_paper_gate_and_caught_by_closing_entry() {
    let frames = far_phantom_grasp();
    let mut paper = KinematicFsm::default();
    assert!(run_with(&mut paper, &frames).is_empty());
    let mut fsm = KinematicFsm::new(FsmConfig {
        close_enter_radius: 0.20,
        ..FsmConfig::default()
    })
    .unwrap();
    let ev = run_with(&mut fsm, &frames);
    assert_eq!(kinds(&ev), ["HardEmptyGrasp"]);
    let (_, probeact_fsm::Event::HardEmptyGrasp { at, target_id, .. }) = ev[0] else {
        unreachable!()
    };
    assert_eq!(target_id, BOWL);
    assert!(
        (at - p(0.14, 0.0, 0.93)).norm() < 0.02,
        "failure at the closure: {at}"
    );
    // Out of that radius, still nothing.
    let mut near_only = KinematicFsm::new(FsmConfig {
        close_enter_radius: 0.12,
        ..FsmConfig::default()
    })
    .unwrap();
    assert!(run_with(&mut near_only, &frames).is_empty());
}

#[test]
fn rearm_on_reopen_reports_a_second_closure_at_the_same_spot() {
    let config = FsmConfig {
        close_enter_radius: 0.20,
        ..FsmConfig::default()
    };
    let twice = {
        let mut s = Script::new(p(0.12, 0.0, 1.0)).object(BOWL, BOWL_AT);
        s.move_to(p(0.12, 0.0, 0.93), 6)
            .gripper_to(CLOSED_ON_NOTHING)
            .gripper_to(OPEN)
            .move_to(p(0.12, 0.0, 0.97), 4)
            .move_to(p(0.12, 0.0, 0.93), 4)
            .gripper_to(CLOSED_ON_NOTHING);
        s.frames()
    };
    let mut backing_away_only = KinematicFsm::new(config).unwrap();
    assert_eq!(
        kinds(&run_with(&mut backing_away_only, &twice)),
        ["HardEmptyGrasp"],
        "never 15 cm from the bowl: the target stays disarmed"
    );
    let mut fsm = KinematicFsm::new(FsmConfig {
        rearm_on_reopen: true,
        ..config
    })
    .unwrap();
    assert_eq!(
        kinds(&run_with(&mut fsm, &twice)),
        ["HardEmptyGrasp", "HardEmptyGrasp"]
    );
}
