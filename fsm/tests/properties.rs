//! Property tests of the state machine's invariants.
#![allow(clippy::unwrap_used)]

use nalgebra::{Point3, Vector3};
use probeact_fsm::synth::*;
use probeact_fsm::{Detector, FsmConfig, KinematicFsm, KinematicObs, ObjectObs, Phase};
use proptest::prelude::*;

fn table_point() -> impl Strategy<Value = Point3<f64>> {
    (-0.4..0.4f64, -0.4..0.4f64, 0.85..0.95f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

/// One arm step: a displacement of at most the OSC's 0.05 m, and what the fingers read.
fn arm_step() -> impl Strategy<Value = (Vector3<f64>, f64)> {
    let d = 0.05 / 3f64.sqrt();
    let width = prop_oneof![
        Just(OPEN),
        Just(CLOSED_ON_NOTHING),
        0.0..0.08f64, // anywhere in the stroke, including snaps between extremes
        Just(0.0),
    ];
    (
        (-d..d, -d..d, -d..d).prop_map(|(x, y, z)| Vector3::new(x, y, z)),
        width,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Whatever the fingers do (open, close on nothing, snap), no event fires and the machine stays in
    /// Pre-grasp while the end-effector is farther than ρ_enter from every object.
    #[test]
    fn no_event_while_the_end_effector_stays_beyond_rho_enter(
        objects in prop::collection::vec(table_point(), 1..6),
        start in (-0.6..0.6f64, -0.6..0.6f64, 0.9..1.4f64),
        steps in prop::collection::vec((arm_step(), prop::collection::vec(-0.005..0.005f64, 18)), 1..120),
        blacklist_first in any::<bool>(),
        closing_entry in prop::option::of((0.10..0.30f64, any::<bool>())),
    ) {
        // With closing entry on (radius R), the same holds beyond max(ρ_enter, R): the gate only widens.
        let config = match closing_entry {
            Some((r, rearm)) => FsmConfig { close_enter_radius: r, rearm_on_reopen: rearm, ..FsmConfig::default() },
            None => FsmConfig::default(),
        };
        let rho = config.rho_enter.max(config.close_enter_radius);
        let mut ee = Point3::new(start.0, start.1, start.2);
        let mut fsm = KinematicFsm::new(config).unwrap();
        if blacklist_first {
            fsm.set_blacklist([0]);
        }
        let far = |ee: &Point3<f64>, objs: &[ObjectObs]| {
            objs.iter().all(|o| nalgebra::distance(ee, &o.position) > rho)
        };
        for ((step, q), jitter) in steps {
            let next = ee + step;
            // The probe jitters the objects by up to 5 mm per axis, like the design noise.
            let objs: Vec<ObjectObs> = objects
                .iter()
                .enumerate()
                .map(|(i, o)| ObjectObs {
                    id: i as u64,
                    position: o + Vector3::new(jitter[3 * i], jitter[3 * i + 1], jitter[3 * i + 2]),
                })
                .collect();
            // The premise: stop the trajectory where it would come within ρ_enter.
            if !far(&next, &objs) { break; }
            ee = next;
            let obs = KinematicObs { ee, gripper_width: q, objects: &objs, place_target: Some(objects[0]) };
            prop_assert_eq!(fsm.observe(&obs), None);
            prop_assert_eq!(fsm.phase(), Phase::PreGrasp);
        }
    }

    /// Noise at the design level never makes a scene produce more, fewer or other events, for any seed.
    #[test]
    fn design_noise_never_changes_the_events_of_a_clean_pick_and_place(seed in any::<u64>()) {
        let ev = run(&pick_and_place(Some(PLATE_AT)).noisy(DESIGN_NOISE, seed));
        prop_assert_eq!(kinds(&ev), vec!["GraspConfirmed", "Placed"]);
    }

    /// With `lift_from_closed`, a hand that rises up to 4 cm while its fingers close is judged by what
    /// follows: a grasp whose bowl comes along is confirmed and nothing else, one beside the bowl that stops
    /// on something 2 cm wide is a soft empty grasp, and the clean pick-and-place keeps its events.
    #[test]
    fn lift_from_closed_judges_what_follows_the_closure(seed in any::<u64>(), rise in 0.0..0.04f64) {
        let config = FsmConfig { lift_from_closed: true, ..FsmConfig::default() };
        let run_on = |frames: &[Frame]| run_with(&mut KinematicFsm::new(config).unwrap(), frames);
        let held = run_on(&rise_while_closing(rise, RIM_WIDTH, true).noisy(DESIGN_NOISE, seed));
        prop_assert_eq!(kinds(&held), vec!["GraspConfirmed"]);
        let empty = run_on(&rise_while_closing(rise, 0.02, false).noisy(DESIGN_NOISE, seed));
        prop_assert_eq!(kinds(&empty).first().copied(), Some("SoftEmptyGrasp"));
        let clean = run_on(&pick_and_place(Some(PLATE_AT)).noisy(DESIGN_NOISE, seed));
        prop_assert_eq!(kinds(&clean), vec!["GraspConfirmed", "Placed"]);
    }

    /// With `soft_requires_unsettled_grip`, for any design-level noise: the clean pick-and-place, a held rim
    /// grasp and a hard empty grasp keep exactly the default machine's events; a soft empty grasp whose
    /// fingers slip while the hand rises is still reported; fingers settled at 2 cm beside the bowl are not
    /// (the rule's price: with perception alone to tell them apart, a settled grip is taken as holding).
    #[test]
    fn unsettled_grip_rule_only_drops_soft_reports_of_settled_grips(seed in any::<u64>(), rise in 0.0..0.02f64) {
        let config = FsmConfig { soft_requires_unsettled_grip: true, ..FsmConfig::default() };
        let run_on = |frames: &[Frame]| run_with(&mut KinematicFsm::new(config).unwrap(), frames);
        for script in [
            pick_and_place(Some(PLATE_AT)),
            rise_while_closing(rise, RIM_WIDTH, true),
            hard_empty(),
        ] {
            let frames = script.noisy(DESIGN_NOISE, seed);
            prop_assert_eq!(kinds(&run_on(&frames)), kinds(&run(&frames)));
        }
        let slipping = run_on(&slipping_soft_empty().noisy(DESIGN_NOISE, seed));
        prop_assert_eq!(kinds(&slipping).first().copied(), Some("SoftEmptyGrasp"));
        let settled = soft_empty(10).noisy(DESIGN_NOISE, seed);
        prop_assert_eq!(kinds(&run(&settled)).first().copied(), Some("SoftEmptyGrasp"));
        prop_assert!(!kinds(&run_on(&settled)).contains(&"SoftEmptyGrasp"));
    }

    /// Reordering the objects in the observation changes nothing.
    #[test]
    fn object_order_is_irrelevant(seed in any::<u64>(), rotate in 1usize..3) {
        let frames = hard_empty().noisy(DESIGN_NOISE, seed);
        let rotated: Vec<Frame> = frames
            .iter()
            .map(|f| {
                let mut g = f.clone();
                g.objects.rotate_left(rotate);
                g
            })
            .collect();
        prop_assert_eq!(run(&frames), run(&rotated));
    }
}
