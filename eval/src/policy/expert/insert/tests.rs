#![allow(clippy::unwrap_used)]
use super::plan::*;
use crate::policy::expert::geometry::{Obb, Shape};
use crate::policy::expert::grasp::HandBox;
use nalgebra::{Point3, Vector3};

fn aabb(lo: [f64; 3], hi: [f64; 3]) -> Obb {
    Obb::aabb(lo, hi)
}

/// A mug standing on z = 0, its body a 9 cm square of walls, its handle a bar 3 cm out on the −y side
/// (LIBERO's yellow-and-white mug as it stands in libero_10 task 9, roughly).
fn mug() -> Shape {
    Shape {
        boxes: vec![
            aabb([-0.045, -0.045, 0.0], [0.045, -0.037, 0.1]),
            aabb([-0.045, 0.037, 0.0], [0.045, 0.045, 0.1]),
            aabb([-0.045, -0.045, 0.0], [-0.037, 0.045, 0.1]),
            aabb([0.037, -0.045, 0.0], [0.045, 0.045, 0.1]),
            aabb([-0.009, -0.083, 0.027], [0.009, -0.075, 0.085]),
            aabb([-0.009, -0.075, 0.075], [0.009, -0.045, 0.083]),
            aabb([-0.009, -0.075, 0.027], [0.009, -0.045, 0.035]),
        ],
    }
}

#[test]
fn the_mug_is_taken_by_its_handle_with_the_fingers_pointing_at_it() {
    let hand = HandBox::default();
    let g = side_grasp(&mug(), Vector3::y(), 0.07, &hand, 0.008).unwrap();
    // Across the 1.8 cm bar, 8 mm behind its front face, at the middle of the handle's height.
    assert!((g.width - 0.018).abs() < 1e-9, "{}", g.width);
    assert!(
        (g.point - Point3::new(0.0, -0.075, 0.056)).norm() < 1e-9,
        "{:?}",
        g.point
    );
    // From the +x side the front part is a 9 cm wall: too wide.
    assert!(side_grasp(&mug(), -Vector3::x(), 0.07, &hand, 0.008).is_none());
    // Asked to keep the fingertips 7 cm up, the site would be above the bar's top less 8 mm: no grasp; 5 cm up
    // it is raised to 6.4 cm (the tips 1.4 cm below the site).
    assert!(side_grasp(&mug(), Vector3::y(), 0.07, &hand, 0.07).is_none());
    let high = side_grasp(&mug(), Vector3::y(), 0.07, &hand, 0.05).unwrap();
    assert!((high.point.z - (0.05 + 0.01 * std::f64::consts::SQRT_2)).abs() < 1e-9);
    assert!(side_grasp(&Shape::default(), Vector3::y(), 0.07, &hand, 0.008).is_none());
}

#[test]
fn the_mug_goes_in_behind_the_closed_door_from_straight_in_front() {
    use crate::policy::expert::fixture::enclosure::enclosure;
    use nalgebra::Vector2;
    let (fixed, door) = crate::policy::expert::fixture::enclosure::microwave();
    let c = Point3::new(0.0, 0.01, 0.096);
    let enc = enclosure(&fixed, &door, c, [Vector2::x(), Vector2::y()]).unwrap();
    // The mug turned so its handle faces the opening (−y), standing 40 cm in front of the microwave.
    let turn = |p: Point3<f64>| Point3::new(p.x, p.y - 0.4, p.z - 0.024);
    let shape = Shape {
        boxes: mug()
            .boxes
            .iter()
            .map(|b| Obb {
                center: turn(b.center),
                ..*b
            })
            .collect(),
    };
    let origin = Point3::new(0.0, -0.4, -0.024);
    let obj = crate::policy::expert::scene::InstanceState {
        pos: origin,
        rot: nalgebra::UnitQuaternion::identity(),
        shape,
    };
    let outline = crate::policy::expert::world::outline(&obj);
    let held = Held {
        outline: &outline,
        origin: origin.xy().coords,
        height: 0.1,
        grip: Vector3::new(0.0, -0.075, 0.056),
    };
    let p = insert_path(&enc, &held, &HandBox::default(), &fixed).unwrap();
    // The handle's tip (8.3 cm in front of the origin) 1.5 cm behind the door's inner face (y = −0.089).
    assert!(
        (p.at.y - (-0.089 + DOOR_CLEAR + 0.083)).abs() < 1e-9,
        "{:?}",
        p.at
    );
    // Before going in the whole mug (4.5 cm behind its origin) is 1 cm in front of that face.
    assert!(
        (p.pre.y - (-0.089 - WALL_CLEAR - 0.045)).abs() < 1e-9,
        "{:?}",
        p.pre
    );
    assert_eq!(p.pre.x, p.at.x);
    // Across: the mug 1 cm inside each side wall at most; the hand, 20 cm wide, best in the middle of the
    // 20.7 cm opening.
    assert!((p.at.x - (-0.04)).abs() <= 0.0026, "{:?}", p.at);
    assert!((p.slide - (0.024 + SLIDE_GAP)).abs() < 1e-12);
    assert!((p.release - (0.024 + RELEASE_GAP)).abs() < 1e-12);
    // A mug taller than the opening does not go in.
    let tall = Held {
        height: 0.14,
        ..held
    };
    assert!(insert_path(&enc, &tall, &HandBox::default(), &fixed).is_none());
}
