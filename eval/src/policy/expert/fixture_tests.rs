#![allow(clippy::unwrap_used)]
use super::*;
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn obb(c: [f64; 3], half: [f64; 3], yaw: f64) -> Obb {
    Obb {
        center: Point3::from(c),
        rot: *Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).matrix(),
        half: Vector3::from(half),
    }
}

/// LIBERO's wooden-cabinet drawer (top drawer boxes in the body frame, cabinet turned 180° as in libero_goal):
/// side walls, back, front panel, and the bar in front of it.
fn drawer() -> Vec<Obb> {
    let turn = |b: Obb| Obb {
        center: Point3::new(-b.center.x, -b.center.y, b.center.z),
        rot: Rotation3::from_axis_angle(&Vector3::z_axis(), PI).matrix() * b.rot,
        half: b.half,
    };
    [
        obb([0.003, -0.075, 0.183], [0.109, 0.0027, 0.034], 0.0),
        obb([0.003, 0.091, 0.184], [0.107, 0.0036, 0.032], 0.0),
        obb([-0.102, 0.011, 0.184], [0.0024, 0.081, 0.032], 0.0),
        obb([0.109, 0.011, 0.184], [0.0024, 0.081, 0.032], 0.0),
        obb([-0.003, -0.1016, 0.184], [0.0445, 0.0077, 0.0082], 0.0),
        obb([0.029, -0.083, 0.184], [0.005, 0.0105, 0.0055], 0.0),
    ]
    .into_iter()
    .map(turn)
    .collect()
}

#[test]
fn thresholds_give_direction_and_aim() {
    assert_eq!(goal_sign(Threshold::Below(-0.14)), -1.0);
    assert_eq!(goal_sign(Threshold::AtLeast(0.5)), 1.0);
    // Drawer open: 1.5 cm past −0.14, inside the range [−0.16, 0.01].
    assert!((aim(Threshold::Below(-0.14), 0.015, [-0.16, 0.01]) + 0.155).abs() < 1e-12);
    // Stove off: below 0 with the range ending at −0.005: the aim is clamped inside the range and still passes.
    let off = aim(Threshold::Below(0.0), 0.15, [-0.005, 2.1]);
    assert!((off + 0.004).abs() < 1e-12 && Threshold::Below(0.0).holds(off));
    let on = aim(Threshold::AtLeast(0.5), 0.15, [-0.005, 2.1]);
    assert!((on - 0.65).abs() < 1e-12);
}

#[test]
fn cabinet_predicates_map_to_goals() {
    assert!(JointGoal::Open.threshold("wooden_cabinet").is_some());
    assert!(JointGoal::TurnOn.threshold("wooden_cabinet").is_none());
    assert!(JointGoal::TurnOn.threshold("flat_stove").is_some());
    assert_eq!(
        JointGoal::from_predicate("turnoff"),
        Some(JointGoal::TurnOff)
    );
    assert_eq!(JointGoal::from_predicate("on"), None);
    assert!(JointGoal::Open.any() && !JointGoal::Close.any());
}

#[test]
fn handle_is_the_box_farthest_towards_the_front() {
    // The drawer opens towards world +y (its joint axis is body +y turned by 180°, opening at q < 0).
    let front = Vector3::y();
    let p = handle_point(&drawer(), front).unwrap();
    assert!((p - Point3::new(0.003, 0.1016, 0.184)).norm() < 1e-9, "{p}");
    assert!(handle_point(&[], front).is_none());
}

#[test]
fn facing_points_the_fingers_into_the_front_and_closes_vertically() {
    // Fingers down (site z = −z), closing along y = the front direction.
    let down = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let d = Vector3::y();
    let f = facing(&down, d);
    assert!((f.column(2) - (-d)).norm() < 1e-12, "{f}");
    assert!(f.column(0).z.abs() > 1.0 - 1e-12, "{f}");
    assert!((f.determinant() - 1.0).abs() < 1e-12);
}

#[test]
fn knob_grasp_takes_the_fin_at_the_axis() {
    // flat_stove's knob: a disc and a fin 6.8 cm long, 2.4 cm thick, centred 1.7 cm off the axis.
    let boxes = [
        obb([0.0, 0.0, 0.0066], [0.034, 0.034, 0.0062], 0.3),
        obb([0.0, 0.0, 0.0257], [0.012, 0.034, 0.024], 0.0),
    ]
    .map(|mut b| {
        if b.half.y > b.half.x * 2.0 {
            b.center.y = 0.017;
        }
        b
    });
    let g = knob_grasp(&boxes, Point3::origin(), Vector3::z(), 0.015).unwrap();
    assert!(
        (g.point - Point3::new(0.0, 0.0, 0.0497 - 0.015)).norm() < 1e-9,
        "{g:?}"
    );
    assert!((g.across.x.abs() - 1.0).abs() < 1e-9, "{g:?}");
    // An axis pointing down is the same line.
    let g2 = knob_grasp(&boxes, Point3::origin(), -Vector3::z(), 0.015).unwrap();
    assert!((g2.point - g.point).norm() < 1e-12);
}

proptest! {
    /// `reach` is the support of the box: every corner projects within ±reach of the centre, and one reaches it.
    #[test]
    fn reach_bounds_the_corners(yaw in -PI..PI, h in proptest::collection::vec(0.001f64..0.2, 3),
                                d in proptest::collection::vec(-1.0f64..1.0, 3)) {
        let d = Vector3::new(d[0], d[1], d[2]);
        prop_assume!(d.norm() > 1e-3);
        let d = d.normalize();
        let b = obb([0.1, -0.2, 0.3], [h[0], h[1], h[2]], yaw);
        let r = reach(&b, &d);
        let m = b.corners().map(|c| (c - b.center).dot(&d)).fold(f64::NEG_INFINITY, f64::max);
        prop_assert!((m - r).abs() < 1e-9);
    }

    /// The yaw puts the closing axis on the target line and never turns more than 90°.
    #[test]
    fn line_yaw_aligns(a0 in -PI..PI, a1 in -PI..PI) {
        let c0 = Vector2::new(a0.cos(), a0.sin());
        let a = Vector2::new(a1.cos(), a1.sin());
        let y = line_yaw(c0, a);
        prop_assert!(y.abs() <= FRAC_PI_2 + 1e-12);
        let c = nalgebra::Rotation2::new(y) * c0;
        prop_assert!((c.x * a.y - c.y * a.x).abs() < 1e-9);
    }

    /// Turning about an axis keeps the distance to the axis and the height along it, and moves the point
    /// along `axis × r` for a small angle (the direction a hinge's angle grows).
    #[test]
    fn rotate_about_is_a_rotation(angle in -1.0f64..1.0, p in proptest::collection::vec(-0.3f64..0.3, 3)) {
        let anchor = Point3::new(-0.4, 0.2, 0.9);
        let axis = Vector3::z();
        let p0 = anchor + Vector3::new(p[0], p[1], p[2]);
        let p1 = rotate_about(p0, anchor, axis, angle);
        let r0 = (p0 - anchor) - axis * (p0 - anchor).dot(&axis);
        let r1 = (p1 - anchor) - axis * (p1 - anchor).dot(&axis);
        prop_assert!((r0.norm() - r1.norm()).abs() < 1e-9);
        prop_assert!(((p1 - p0).dot(&axis)).abs() < 1e-9);
        let small = rotate_about(p0, anchor, axis, 1e-6);
        let v = (small - p0) / 1e-6;
        prop_assert!((v - axis.cross(&r0)).norm() < 1e-5);
    }
}
