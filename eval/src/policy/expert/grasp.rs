//! Choosing a grasp from an object's collision geometry: a whole-object grasp across its narrowest horizontal
//! width when that fits between the open fingers, else a handle grasp across a short part standing out of
//! the object's body (a moka pot's handle, [`handles`]) where the fingers and the palm have room from the
//! rest of the object, else a rim grasp that straddles the object's outer wall (a bowl's), on the side and at
//! the yaw that leave the fingers most room from the other instances.

use super::geometry::{Obb, Shape};
use super::scene::InstanceState;
use nalgebra::{Point3, Rotation2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Grasp geometry options (metres, radians).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GraspConfig {
    /// Widest object taken across whole (default 0.070: the Panda's fingers open to 0.080 apart, and 5 mm of
    /// air each side absorbs the approach error).
    pub max_whole_width: f64,
    /// Grip-site depth below the object's top for a whole grasp (default 0.030: the finger pads are 16 mm
    /// tall, so they close well inside the top of a can or box).
    pub grasp_depth: f64,
    /// Lowest grip-site height above the object's bottom (default 0.011: the fingertips reach ~10 mm below
    /// the grip site and must not dig into the table or floor).
    pub floor_clearance: f64,
    /// Grip-site depth below the top of a rim (default 0.015: the pads then cover the upper 12 mm of it).
    pub rim_depth: f64,
    /// Half the open finger span plus the finger's half width (default 0.045): where the outer finger lands.
    pub finger_reach: f64,
    /// Yaw candidates are `k · yaw_step` within ±90° (default 15° = 0.2618 rad).
    pub yaw_step: f64,
    /// Cost per radian of wrist turn, in metres of clearance (default 0.01: a 90° turn is worth 1.6 cm).
    pub yaw_cost: f64,
    /// Cost per metre of whole-grasp width above the narrowest, in metres of clearance (default 1.0: the pads
    /// should close on the faces of a box, not on its corners).
    pub width_cost: f64,
}

impl Default for GraspConfig {
    fn default() -> Self {
        Self {
            max_whole_width: 0.070,
            grasp_depth: 0.030,
            floor_clearance: 0.011,
            rim_depth: 0.015,
            finger_reach: 0.045,
            yaw_step: 15f64.to_radians(),
            yaw_cost: 0.01,
            width_cost: 1.0,
        }
    }
}

/// How the object is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GraspKind {
    /// Across the whole object.
    Whole,
    /// Across its outer wall.
    Rim,
    /// Across a handle: a short part that stands out of the object's body ([`handles`]).
    Handle,
}

/// A chosen grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasp {
    /// Grip-site target, world frame.
    pub point: Point3<f64>,
    /// Wrist yaw relative to the reference orientation, radians, within ±90°.
    pub yaw: f64,
    /// Whole or rim.
    pub kind: GraspKind,
    /// Object width between the fingers (whole grasps) or wall thickness at the pads (rim), metres.
    pub width: f64,
}

/// Height of the finger pads' centre above the grip site (robosuite's Panda gripper: pads at 0.0934 m from the
/// hand, grip site at 0.097 m).
const PAD_ABOVE_SITE: f64 = 0.0036;

/// The hand (palm) as a box in the grip-site frame, read from the gripper's collision geom: it must stay
/// above whatever is under it when the fingers go down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandBox {
    /// Half length along the closing axis, metres.
    pub half_along: f64,
    /// Half width across it, metres.
    pub half_across: f64,
    /// Height of the hand's lowest point above the grip site, metres.
    pub bottom: f64,
}

impl Default for HandBox {
    /// robosuite's Panda hand: 0.2 m × 0.06 m, its underside 0.039 m above the grip site.
    fn default() -> Self {
        Self {
            half_along: 0.10,
            half_across: 0.03,
            bottom: 0.039,
        }
    }
}

impl HandBox {
    /// The highest obstacle surface under the hand centred at `xy` with closing axis `c`.
    pub fn top_under(&self, obstacles: &[&Shape], xy: Vector2<f64>, c: Vector2<f64>) -> f64 {
        let p = Vector2::new(-c.y, c.x);
        let mut top = f64::NEG_INFINITY;
        for i in -4..=4 {
            for j in -1..=1 {
                let q = xy
                    + c * (self.half_along * f64::from(i) / 4.0)
                    + p * (self.half_across * f64::from(j));
                for s in obstacles {
                    if let Some(z) = s.top_at(q) {
                        top = top.max(z);
                    }
                }
            }
        }
        top
    }
}

/// The smallest distance from a finger coming down at `xy` to grip height `z` (sampled from 1 cm below to
/// 8 cm above) to any obstacle.
fn finger_room(obstacles: &[&Shape], xy: Vector2<f64>, z: f64) -> f64 {
    [-0.01, 0.0, 0.02, 0.04, 0.08]
        .iter()
        .flat_map(|dz| {
            obstacles
                .iter()
                .map(move |s| s.distance(&Point3::new(xy.x, xy.y, z + dz)))
        })
        .fold(f64::INFINITY, f64::min)
}

/// Room for the gripper at a grasp: the least of the fingers' distance to obstacles and the hand's height above
/// the obstacles under it.
fn room(
    obstacles: &[&Shape],
    hand: &HandBox,
    xy: Vector2<f64>,
    c: Vector2<f64>,
    z: f64,
    reach: f64,
) -> f64 {
    let fingers =
        finger_room(obstacles, xy + c * reach, z).min(finger_room(obstacles, xy - c * reach, z));
    fingers.min(palm_room(obstacles, hand, xy, c, z))
}

/// The palm's height above the obstacles under it, with the grip site at `xy`, `z` and closing axis `c`.
fn palm_room(
    obstacles: &[&Shape],
    hand: &HandBox,
    xy: Vector2<f64>,
    c: Vector2<f64>,
    z: f64,
) -> f64 {
    z + hand.bottom - hand.top_under(obstacles, xy, c)
}

fn consider(best: &mut Option<(f64, Grasp)>, score: f64, g: Grasp) {
    if best.as_ref().is_none_or(|(s, _)| score > *s) {
        *best = Some((score, g));
    }
}

fn yaws(step: f64) -> Vec<f64> {
    let step = if step > 1e-3 {
        step
    } else {
        std::f64::consts::FRAC_PI_2
    };
    let n = (std::f64::consts::FRAC_PI_2 / step).floor() as i32;
    let mut v: Vec<f64> = (-n..=n).map(|k| f64::from(k) * step).collect();
    v.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    v
}

/// Least room the fingers and palm must have from everything, the rest of the object included, for a
/// handle grasp, metres (the room is measured on each finger's centre line; the pads are ~2 cm wide: with
/// 1 cm a finger coming down knocked the moka pot over, libero_10 task 2 init 0, 2026-12-21).
pub const HANDLE_ROOM: f64 = 0.015;

/// The handles of an object of shape `shape`: its boxes less than half as tall as the tallest whose centre
/// lies outside the body (the boxes at least half as tall), horizontally farther from the body's centre than
/// any corner of the body. A moka pot's handle and spout; a bowl (walls all of one height, its floor inside
/// them) has none.
pub fn handles(shape: &Shape) -> Vec<(usize, Obb)> {
    let height = |b: &Obb| {
        let zs = b.corners().map(|p| p.z);
        let (lo, hi) = zs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), s| {
            (a.min(s), z.max(s))
        });
        hi - lo
    };
    let tallest = shape.boxes.iter().map(height).fold(0.0, f64::max);
    let body: Vec<&Obb> = shape
        .boxes
        .iter()
        .filter(|b| height(b) >= 0.5 * tallest)
        .collect();
    let (mut lo, mut hi) = (
        Vector2::repeat(f64::INFINITY),
        Vector2::repeat(f64::NEG_INFINITY),
    );
    for p in body.iter().flat_map(|b| b.corners()) {
        lo = lo.inf(&p.xy().coords);
        hi = hi.sup(&p.xy().coords);
    }
    let centre = 0.5 * (lo + hi);
    let radius = body
        .iter()
        .flat_map(|b| b.corners())
        .map(|p| (p.xy().coords - centre).norm())
        .fold(0.0, f64::max);
    shape
        .boxes
        .iter()
        .enumerate()
        .filter(|(_, b)| height(b) < 0.5 * tallest)
        .filter(|(_, b)| (b.center.xy().coords - centre).norm() > radius)
        .map(|(i, b)| (i, *b))
        .collect()
}

/// Where a grasped object will be let go, for [`plan_for`]: the hand's room over what stands there counts as
/// much as its room at the pick.
#[derive(Debug, Clone, Copy)]
pub struct PlaceCheck<'a> {
    /// How the grip site moves from the pick to the release (the object's origin to its place, its bottom to
    /// the release height).
    pub shift: Vector3<f64>,
    /// What stands around the place (not the target itself: a container's rim is the lower phase's concern).
    pub obstacles: &'a [&'a Shape],
}

/// How much the palm may lack over what stands at the place, metres: the lower phase keeps the palm 1 cm
/// above whatever is under it and lets go from there, and a drop of 2-3 cm is harmless.
pub const PLACE_SLACK: f64 = 0.03;

/// [`plan_for`] without a place.
pub fn plan(
    obj: &InstanceState,
    c0: Vector2<f64>,
    hand: &HandBox,
    obstacles: &[&Shape],
    cfg: &GraspConfig,
) -> Option<Grasp> {
    plan_for(obj, c0, hand, obstacles, cfg, None)
}

/// The grasp for `obj` given the reference closing axis `c0` (unit, horizontal, world), the hand, the
/// other instances' shapes and, if known, the place it goes to; `None` if the object has no collision
/// geometry.
///
/// Whole grasps are tried first (at every yaw where the object fits between the fingers), then handle grasps
/// (with [`HANDLE_ROOM`]: the moka pot, 8 cm across its octagon, has a solid core that leaves its rim grasps
/// only odd candidates, on the spout or the handle's side, which did not lift it, libero_10 tasks 2 and 8,
/// 2026-12-21), then rim grasps;
/// each candidate is scored by the gripper's room (capped at 4 cm, where more stops mattering) less a cost for
/// turning the wrist. With a `place`, the room is the lesser of the room at the pick and the palm's room over
/// what stands at the place: a bowl held by the wall nearest a cabinet cannot be lowered onto a plate in
/// front of it, the palm's 20 cm length meeting the cabinet's handles (libero_goal task 8, 2026-12-21).
pub fn plan_for(
    obj: &InstanceState,
    c0: Vector2<f64>,
    hand: &HandBox,
    obstacles: &[&Shape],
    cfg: &GraspConfig,
    place: Option<PlaceCheck<'_>>,
) -> Option<Grasp> {
    plan_scored(obj, c0, hand, obstacles, cfg, place).map(|(_, g)| g)
}

/// [`plan_for`] with the chosen grasp's score: its room (capped at 4 cm) less the turning cost (and, for a
/// whole grasp, the width cost), metres.
pub fn plan_scored(
    obj: &InstanceState,
    c0: Vector2<f64>,
    hand: &HandBox,
    obstacles: &[&Shape],
    cfg: &GraspConfig,
    place: Option<PlaceCheck<'_>>,
) -> Option<(f64, Grasp)> {
    let room = |obstacles: &[&Shape],
                hand: &HandBox,
                xy: Vector2<f64>,
                c: Vector2<f64>,
                z: f64,
                reach: f64| {
        let r = room(obstacles, hand, xy, c, z, reach);
        match &place {
            Some(p) => {
                let at_place = palm_room(p.obstacles, hand, xy + p.shift.xy(), c, z + p.shift.z);
                r.min(at_place + PLACE_SLACK)
            }
            None => r,
        }
    };
    let (lo, hi) = obj.shape.bounds()?;
    let (bottom, top) = (lo.z, hi.z);
    let pts: Vec<Vector2<f64>> = obj
        .shape
        .points()
        .filter(|p| p.z > bottom + 0.002)
        .map(|p| p.xy().coords)
        .collect();
    let axis = |yaw: f64| Rotation2::new(yaw) * c0;
    let range = |u: Vector2<f64>| {
        pts.iter()
            .map(|p| p.dot(&u))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s), b.max(s))
            })
    };
    let score = |room: f64, yaw: f64| room.min(0.04) - cfg.yaw_cost * yaw.abs();
    let cands = yaws(cfg.yaw_step);
    let mut best: Option<(f64, Grasp)> = None;
    // Whole grasps: every yaw at which the object fits between the open fingers.
    let min_width = cands
        .iter()
        .map(|y| {
            let (a, b) = range(axis(*y));
            b - a
        })
        .fold(f64::INFINITY, f64::min);
    let z_whole = (top - cfg.grasp_depth)
        .max(bottom + cfg.floor_clearance)
        .min(top - 0.004);
    for &yaw in &cands {
        let c = axis(yaw);
        let (ca, cb) = range(c);
        if cb - ca > cfg.max_whole_width {
            continue;
        }
        let p = Vector2::new(-c.y, c.x);
        let (pa, pb) = range(p);
        let xy = c * (0.5 * (ca + cb)) + p * (0.5 * (pa + pb));
        let r = room(obstacles, hand, xy, c, z_whole, cfg.finger_reach);
        consider(
            &mut best,
            score(r, yaw) - cfg.width_cost * (cb - ca - min_width),
            Grasp {
                point: Point3::new(xy.x, xy.y, z_whole),
                yaw,
                kind: GraspKind::Whole,
                width: cb - ca,
            },
        );
    }
    if best.is_some() {
        return best;
    }
    // Handle grasps: across a part standing out of the body, where the fingers and the palm have room from
    // the rest of the object too.
    for (k, b) in handles(&obj.shape) {
        let rest: Vec<Obb> = obj
            .shape
            .boxes
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, b)| *b)
            .collect();
        let rest = Shape { boxes: rest };
        let mut around: Vec<&Shape> = obstacles.to_vec();
        around.push(&rest);
        let z = (b.center.z - PAD_ABOVE_SITE).max(bottom + cfg.floor_clearance);
        for &yaw in &cands {
            let c = axis(yaw);
            let (lo, hi) = b
                .corners()
                .map(|p| p.xy().coords.dot(&c))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, z), s| {
                    (a.min(s), z.max(s))
                });
            if hi - lo > cfg.max_whole_width {
                continue;
            }
            let xy = b.center.xy().coords;
            let r = room(&around, hand, xy, c, z, cfg.finger_reach);
            if r < HANDLE_ROOM {
                continue;
            }
            consider(
                &mut best,
                score(r, yaw),
                Grasp {
                    point: Point3::new(xy.x, xy.y, z),
                    yaw,
                    kind: GraspKind::Handle,
                    width: hi - lo,
                },
            );
        }
    }
    if best.is_some() {
        return best;
    }
    // Rim grasps: over every yaw and side, the outer wall on the line through the centre, centred between the
    // wall's surfaces at the height of the pads' centre.
    let center = Vector2::new(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
    let z = top - cfg.rim_depth;
    for &yaw in &cands {
        for side in [1.0, -1.0] {
            let u = axis(yaw) * side;
            let Some((outer, inner)) = obj.shape.wall_along(center, u, z + PAD_ABOVE_SITE) else {
                continue;
            };
            let xy = center + u * (0.5 * (outer + inner));
            // The inner finger must come down into free space (a bowl's cavity), not onto the object.
            if obj
                .shape
                .top_at(xy - u * cfg.finger_reach)
                .is_some_and(|t| t > z - 0.012)
            {
                continue;
            }
            let r = room(obstacles, hand, xy, u, z, cfg.finger_reach);
            consider(
                &mut best,
                score(r, yaw),
                Grasp {
                    point: Point3::new(xy.x, xy.y, z),
                    yaw,
                    kind: GraspKind::Rim,
                    width: outer - inner,
                },
            );
        }
    }
    best
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    fn boxed(center: [f64; 3], half: [f64; 3], yaw: f64) -> Obb {
        Obb {
            center: Point3::from(center),
            rot: *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).matrix(),
            half: Vector3::from(half),
        }
    }

    fn inst(boxes: Vec<Obb>) -> InstanceState {
        InstanceState {
            pos: Point3::origin(),
            rot: UnitQuaternion::identity(),
            shape: Shape { boxes },
        }
    }

    #[test]
    fn whole_grasp_turns_to_the_narrow_side() {
        // A 0.08 × 0.04 box turned 30°: the gripper (closing along y) must turn to take the 0.04 side.
        let b = inst(vec![boxed(
            [0.1, 0.2, 0.01],
            [0.04, 0.02, 0.01],
            30f64.to_radians(),
        )]);
        let g = plan(
            &b,
            Vector2::y(),
            &HandBox::default(),
            &[],
            &GraspConfig::default(),
        )
        .unwrap();
        assert_eq!(g.kind, GraspKind::Whole);
        assert!((g.width - 0.04).abs() < 1e-9, "{}", g.width);
        assert!(
            (g.yaw - 30f64.to_radians()).abs() < 1e-9,
            "{}",
            g.yaw.to_degrees()
        );
        assert!((g.point.xy() - Point3::new(0.1, 0.2, 0.0).xy()).norm() < 1e-9);
        // Flat: the grip site stays 11 mm above the bottom.
        assert!((g.point.z - 0.011).abs() < 1e-9);
    }

    /// A ring of 16 thin wall boxes, radius 0.047, on a floor plate: a bowl.
    fn ring_bowl() -> InstanceState {
        let mut boxes: Vec<Obb> = (0..16)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 16.0;
                boxed(
                    [0.047 * a.cos(), 0.047 * a.sin(), 0.035],
                    [0.0013, 0.01, 0.018],
                    a,
                )
            })
            .collect();
        boxes.push(boxed([0.0, 0.0, 0.005], [0.03, 0.03, 0.004], 0.0));
        inst(boxes)
    }

    #[test]
    fn ring_gets_a_rim_grasp_away_from_obstacles() {
        let bowl = ring_bowl();
        // An obstacle on the +y side: the grasp goes to −y (no turn needed).
        let wall = Shape {
            boxes: vec![boxed([0.0, 0.12, 0.03], [0.05, 0.01, 0.03], 0.0)],
        };
        let g = plan(
            &bowl,
            Vector2::y(),
            &HandBox::default(),
            &[&wall],
            &GraspConfig::default(),
        )
        .unwrap();
        assert_eq!(g.kind, GraspKind::Rim);
        assert!(g.point.y < -0.04, "{:?}", g.point);
        assert!(g.point.x.abs() < 1e-6 && g.yaw == 0.0);
        let _ = Matrix3::<f64>::identity();
    }

    /// A moka pot's shape (libero_10, in its own frame at the origin): a solid 5 cm core, eight 13 cm tall wall
    /// boxes around it (8 cm across), a spout on +y and a handle of short boxes on −y.
    fn moka_pot() -> InstanceState {
        let mut boxes = vec![boxed([0.0, 0.0, 0.0665], [0.025, 0.025, 0.0665], 0.0)];
        for k in 0..8 {
            let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
            boxes.push(boxed(
                [0.03 * a.cos(), 0.03 * a.sin(), 0.0665],
                [0.0042, 0.0172, 0.0665],
                a,
            ));
        }
        boxes.push(boxed([0.0, 0.049, 0.11], [0.008, 0.0072, 0.0137], 0.0));
        boxes.push(boxed([0.0, -0.042, 0.052], [0.0066, 0.0102, 0.0137], 0.0));
        boxes.push(boxed([0.0, -0.058, 0.06], [0.0066, 0.007, 0.0141], 0.0));
        boxes.push(boxed([0.0, -0.075, 0.062], [0.0066, 0.007, 0.0141], 0.0));
        inst(boxes)
    }

    #[test]
    fn a_part_standing_out_of_the_body_is_a_handle_and_a_bowl_has_none() {
        let pot = moka_pot();
        let h: Vec<usize> = handles(&pot.shape).into_iter().map(|(i, _)| i).collect();
        // The spout and the three handle boxes: short, their centres outside the octagon's corners (3.8 cm).
        assert_eq!(h, vec![9, 10, 11, 12]);
        assert!(handles(&ring_bowl().shape).is_empty());
        // Too wide for a whole grasp (8 cm): taken by the handle box farthest out (1.3 cm × 1.4 cm), the fingers
        // clear of the body.
        let g = plan(
            &pot,
            Vector2::y(),
            &HandBox::default(),
            &[],
            &GraspConfig::default(),
        )
        .unwrap();
        assert_eq!(g.kind, GraspKind::Handle, "{g:?}");
        assert!(g.width < 0.02, "{g:?}");
        assert!(
            (g.point.xy().coords - Vector2::new(0.0, -0.075)).norm() < 1e-9,
            "{g:?}"
        );
        // Closing mostly across the handle, both fingers outside the octagon (its corners 3.8 cm out).
        let c = Rotation2::new(g.yaw) * Vector2::y();
        assert!(c.x.abs() > 0.7, "closing across the handle: {c}");
        let cfg = GraspConfig::default();
        for f in [
            g.point.xy().coords + c * cfg.finger_reach,
            g.point.xy().coords - c * cfg.finger_reach,
        ] {
            assert!(f.norm() > 0.05, "{f}");
        }
    }

    /// libero_goal task 8 (bowl on the plate), 2026-12-21: the bowl was taken by the wall nearest the cabinet,
    /// and over the plate the palm's 20 cm length met the cabinet's handles, so the bowl could not be lowered
    /// and was let go 12 cm up (5/10). The palm's room at the place now counts.
    #[test]
    fn regression_the_palm_has_room_at_the_place_too() {
        let bowl = ring_bowl();
        let (hand, cfg) = (HandBox::default(), GraspConfig::default());
        // Nothing around the pick: the +y wall, no turn.
        let g = plan(&bowl, Vector2::y(), &hand, &[], &cfg).unwrap();
        assert!(g.point.y > 0.04 && g.yaw == 0.0, "{g:?}");
        // The place is 30 cm along x, and a cabinet stands 10-20 cm on its +y side, 30 cm tall.
        let cabinet = Shape {
            boxes: vec![boxed([0.3, 0.15, 0.15], [0.1, 0.05, 0.15], 0.0)],
        };
        let place = PlaceCheck {
            shift: Vector3::new(0.3, 0.0, 0.0),
            obstacles: &[&cabinet],
        };
        let g = plan_for(&bowl, Vector2::y(), &hand, &[], &cfg, Some(place)).unwrap();
        // The palm (10 cm each way along the closing axis, 3 cm across) stays clear of y >= 0.1 at the place.
        let c = Rotation2::new(g.yaw) * Vector2::y();
        let across = Vector2::new(-c.y, c.x);
        let reach = (c * hand.half_along).y.abs() + (across * hand.half_across).y.abs();
        assert!(g.point.y + reach < 0.1, "{g:?}");
    }
}
