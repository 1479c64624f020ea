//! Regression (the chain issue, 2026-12-21): a held bowl read as a soft empty grasp because the probe's
//! height estimate lagged it.
//!
//! Recorded on the tuning split (`results/detector-tuning-2026-12-21/`, episode 22, libero_spatial, language
//! perturbation, init 25–49; the shipped BcPolicy and probe, baseline arm, `probeact eval --trace`): the
//! fingers settle on the black bowl's rim at 5.05 mm from step 61 and the hand rises 6 cm; the bowl truly
//! rises with it (0.917 → 0.955 m), but the probe's track stays at 0.90–0.92 m, so as the hand carries the
//! bowl sideways out of ρ_exit (step 72) the machine reported a soft empty grasp. The probe only updates
//! the tracks at policy queries (every 8 control steps), as here. With
//! `fsm.soft_requires_unsettled_grip` a grip that has settled at a steady width above ε_limit is not
//! reported as a soft empty grasp; the paper's test (the default) still reports it.

#![allow(clippy::unwrap_used)]

use nalgebra::Point3;
use probeact_fsm::{Detector, Event, FsmConfig, KinematicFsm, KinematicObs, ObjectObs};

type Row = (f64, f64, f64, f64, &'static [(u64, f64, f64, f64)]);

/// Steps 20–75: end-effector xyz, gripper width, and at policy queries the tracks seen (id, xyz), metres.
const ROWS: &[Row] = &[
    (-0.1428, 0.2539, 1.0340, 0.07908, &[]),
    (-0.1385, 0.2657, 1.0298, 0.07912, &[]),
    (-0.1344, 0.2755, 1.0271, 0.07916, &[]),
    (-0.1315, 0.2820, 1.0260, 0.07920, &[]),
    (
        -0.1294,
        0.2858,
        1.0236,
        0.07923,
        &[(0, -0.1579, 0.2701, 0.9006), (1, 0.0600, 0.2031, 0.9044)],
    ),
    (-0.1276, 0.2880, 1.0195, 0.07926, &[]),
    (-0.1260, 0.2894, 1.0147, 0.07930, &[]),
    (-0.1247, 0.2904, 1.0095, 0.07933, &[]),
    (-0.1236, 0.2911, 1.0040, 0.07936, &[]),
    (-0.1228, 0.2914, 0.9985, 0.07938, &[]),
    (-0.1223, 0.2915, 0.9929, 0.07941, &[]),
    (-0.1222, 0.2912, 0.9873, 0.07943, &[]),
    (
        -0.1224,
        0.2908,
        0.9816,
        0.07946,
        &[(0, -0.1494, 0.2237, 0.9070), (1, 0.0656, 0.2041, 0.9045)],
    ),
    (-0.1227, 0.2901, 0.9757, 0.07948, &[]),
    (-0.1232, 0.2891, 0.9696, 0.07950, &[]),
    (-0.1241, 0.2880, 0.9634, 0.07953, &[]),
    (-0.1250, 0.2869, 0.9574, 0.07997, &[]),
    (-0.1246, 0.2864, 0.9532, 0.08015, &[]),
    (-0.1231, 0.2865, 0.9506, 0.08014, &[]),
    (-0.1213, 0.2868, 0.9489, 0.08020, &[]),
    (
        -0.1199,
        0.2873,
        0.9470,
        0.08023,
        &[(0, -0.2179, 0.3002, 0.9100), (1, 0.0499, 0.1962, 0.9078)],
    ),
    (-0.1181, 0.2879, 0.9448, 0.08023, &[]),
    (-0.1162, 0.2885, 0.9419, 0.08020, &[]),
    (-0.1162, 0.2881, 0.9369, 0.08002, &[]),
    (-0.1172, 0.2872, 0.9309, 0.07997, &[]),
    (-0.1171, 0.2867, 0.9269, 0.07955, &[]),
    (-0.1167, 0.2872, 0.9258, 0.07684, &[]),
    (-0.1165, 0.2882, 0.9267, 0.07145, &[]),
    (
        -0.1162,
        0.2892,
        0.9289,
        0.06315,
        &[(0, -0.2056, 0.3550, 0.9076), (1, 0.0478, 0.2156, 0.9070)],
    ),
    (-0.1156, 0.2901, 0.9314, 0.05277, &[]),
    (-0.1149, 0.2910, 0.9338, 0.04232, &[]),
    (-0.1142, 0.2919, 0.9363, 0.03336, &[]),
    (-0.1137, 0.2926, 0.9386, 0.02644, &[]),
    (-0.1132, 0.2931, 0.9409, 0.02154, &[]),
    (-0.1124, 0.2935, 0.9433, 0.01804, &[]),
    (-0.1112, 0.2939, 0.9456, 0.01485, &[]),
    (
        -0.1102,
        0.2938,
        0.9476,
        0.00993,
        &[(0, -0.2032, 0.3097, 0.9072), (1, 0.0492, 0.1933, 0.9040)],
    ),
    (-0.1089, 0.2942, 0.9494, 0.00789, &[]),
    (-0.1085, 0.2943, 0.9498, 0.00747, &[]),
    (-0.1083, 0.2945, 0.9528, 0.00676, &[]),
    (-0.1082, 0.2949, 0.9588, 0.00516, &[]),
    (-0.1081, 0.2954, 0.9654, 0.00502, &[]),
    (-0.1081, 0.2957, 0.9721, 0.00504, &[]),
    (-0.1081, 0.2958, 0.9787, 0.00505, &[]),
    (
        -0.1083,
        0.2959,
        0.9852,
        0.00505,
        &[(0, -0.1934, 0.2869, 0.9193), (1, 0.0607, 0.2138, 0.9029)],
    ),
    (-0.1084, 0.2955, 0.9889, 0.00505, &[]),
    (-0.1051, 0.2943, 0.9899, 0.00505, &[]),
    (-0.0978, 0.2917, 0.9893, 0.00505, &[]),
    (-0.0885, 0.2881, 0.9879, 0.00505, &[]),
    (-0.0783, 0.2839, 0.9867, 0.00505, &[]),
    (-0.0676, 0.2795, 0.9858, 0.00505, &[]),
    (-0.0566, 0.2751, 0.9851, 0.00505, &[]),
    (
        -0.0454,
        0.2707,
        0.9848,
        0.00505,
        &[
            (0, -0.2082, 0.2255, 0.9007),
            (1, 0.0326, 0.2038, 0.9002),
            (2, -0.1143, 0.1851, 0.9316),
        ],
    ),
    (-0.0388, 0.2684, 0.9843, 0.00505, &[]),
    (-0.0343, 0.2680, 0.9846, 0.00505, &[]),
    (-0.0284, 0.2679, 0.9851, 0.00505, &[]),
];

fn events(config: FsmConfig) -> Vec<(usize, &'static str)> {
    let mut fsm = KinematicFsm::new(config).unwrap();
    let mut out = Vec::new();
    for (i, (x, y, z, q, tracks)) in ROWS.iter().enumerate() {
        let objects: Vec<ObjectObs> = tracks
            .iter()
            .map(|&(id, ox, oy, oz)| ObjectObs {
                id,
                position: Point3::new(ox, oy, oz),
            })
            .collect();
        let e = fsm.observe(&KinematicObs {
            ee: Point3::new(*x, *y, *z),
            gripper_width: *q,
            objects: &objects,
            place_target: None,
        });
        if let Some(e) = e {
            let kind = match e {
                Event::SoftEmptyGrasp { .. } => "soft",
                Event::HardEmptyGrasp { .. } => "hard",
                Event::GraspConfirmed { .. } => "confirmed",
                _ => "other",
            };
            out.push((20 + i, kind));
        }
    }
    out
}

#[test]
fn regression_a_settled_grip_under_a_lagging_probe_is_not_a_soft_empty_grasp() {
    // The frozen chain's machine (closing entry, re-arm on reopen), as in the run.
    let frozen = FsmConfig {
        close_enter_radius: 0.20,
        rearm_on_reopen: true,
        ..FsmConfig::default()
    };
    assert_eq!(events(frozen), vec![(72, "soft")], "the run's report");
    let fixed = FsmConfig {
        soft_requires_unsettled_grip: true,
        ..frozen
    };
    assert!(
        !events(fixed).iter().any(|e| e.1 == "soft"),
        "{:?}",
        events(fixed)
    );
}
