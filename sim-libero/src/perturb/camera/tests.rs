#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;

/// LIBERO's tabletop `agentview` (LIBERO_NOTES.md).
const NOMINAL: CameraPose = CameraPose {
    pos: [0.658_613_174_683_477_1, 0.0, 1.610_350_024_037_242_3],
    quat: [
        0.638_017_773_628_234_9,
        0.304_849_743_843_078_6,
        0.304_849_863_052_368_16,
        0.638_017_773_628_234_9,
    ],
};

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Rotation angle between two unit quaternions (sign-insensitive), radians.
fn angle(a: [f64; 4], b: [f64; 4]) -> f64 {
    let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / (na * nb);
    2.0 * d.abs().min(1.0).acos()
}

#[test]
fn nominal_perturbation_is_identity() {
    let p = camera_pose(&NOMINAL, &CameraPerturb::default()).unwrap();
    assert!(dist(p.pos, NOMINAL.pos) < 1e-12);
    assert!(angle(p.quat, NOMINAL.quat) < 1e-7);
}

#[test]
fn azimuth_90_swings_camera_to_plus_y() {
    let p = CameraPerturb {
        azimuth_deg: 90.0,
        ..Default::default()
    };
    let c = camera_pose(&NOMINAL, &p).unwrap();
    assert!(c.pos[0].abs() < 1e-12 && (c.pos[1] - NOMINAL.pos[0]).abs() < 1e-12);
    assert!((c.pos[2] - NOMINAL.pos[2]).abs() < 1e-12);
}

#[test]
fn elevation_lifts_camera_keeping_pivot_distance() {
    let p = CameraPerturb {
        elevation_deg: 15.0,
        ..Default::default()
    };
    let c = camera_pose(&NOMINAL, &p).unwrap();
    assert!(c.pos[2] > NOMINAL.pos[2], "{:?}", c.pos);
    assert!((dist(c.pos, PIVOT) - dist(NOMINAL.pos, PIVOT)).abs() < 1e-12);
    assert!((angle(c.quat, NOMINAL.quat) - 15f64.to_radians()).abs() < 1e-7);
}

#[test]
fn jitter_changes_orientation_only() {
    let p = CameraPerturb {
        jitter_z_deg: 6.0,
        ..Default::default()
    };
    let c = camera_pose(&NOMINAL, &p).unwrap();
    assert!(dist(c.pos, NOMINAL.pos) < 1e-12);
    assert!((angle(c.quat, NOMINAL.quat) - 6f64.to_radians()).abs() < 1e-7);
}

#[test]
fn bad_input_is_an_error() {
    let p = CameraPerturb {
        distance_scale: f64::NAN,
        ..Default::default()
    };
    assert!(camera_pose(&NOMINAL, &p).is_err());
    let p = CameraPerturb {
        distance_scale: 0.0,
        ..Default::default()
    };
    assert!(camera_pose(&NOMINAL, &p).is_err());
    let bad = CameraPose {
        pos: NOMINAL.pos,
        quat: [0.0; 4],
    };
    assert!(camera_pose(&bad, &CameraPerturb::default()).is_err());
    assert!(CameraPerturb::sample(0, 1).is_err());
    assert!(CameraPerturb::sample(6, 1).is_err());
}

proptest! {
    #[test]
    fn distance_to_pivot_scales_exactly(az in -75.0..75.0f64, el in prop::sample::select(vec![0.0, 15.0]),
                                        s in 0.5..2.0f64, jz in -10.0..10.0f64, jy in -10.0..10.0f64) {
        let p = CameraPerturb { azimuth_deg: az, elevation_deg: el, distance_scale: s, jitter_z_deg: jz, jitter_y_deg: jy };
        let c = camera_pose(&NOMINAL, &p).unwrap();
        let d0 = dist(NOMINAL.pos, PIVOT);
        prop_assert!((dist(c.pos, PIVOT) - s * d0).abs() < 1e-12);
        let n: f64 = c.quat.iter().map(|x| x * x).sum::<f64>();
        prop_assert!((n - 1.0).abs() < 1e-9);
    }

    #[test]
    fn samples_follow_value_sets(level in 1u8..=5, seed in any::<u64>()) {
        let p = CameraPerturb::sample(level, seed).unwrap();
        prop_assert_eq!(p, CameraPerturb::sample(level, seed).unwrap());
        let k = f64::from(level);
        let changed = [p.azimuth_deg != 0.0, p.distance_scale != 1.0, p.jitter_z_deg != 0.0 || p.jitter_y_deg != 0.0];
        prop_assert_eq!(changed.iter().filter(|c| **c).count(), 1);
        prop_assert!(p.elevation_deg == 0.0 || (p.elevation_deg == 15.0 && p.azimuth_deg != 0.0));
        if p.azimuth_deg != 0.0 {
            prop_assert!(p.azimuth_deg.abs() > 15.0 * (k - 1.0) && p.azimuth_deg.abs() <= 15.0 * k);
        }
        prop_assert!(p.distance_scale == 1.0 || (1.15..=2.0).contains(&p.distance_scale));
        for j in [p.jitter_z_deg, p.jitter_y_deg] {
            prop_assert!(j == 0.0 || j.abs() == 2.0 * k);
        }
    }
}
