//! Clearing a drawer's sweep: an object that a later step picks and that stands under where a drawer will be
//! once it is open is first pushed out from under it, with the push skill's contact and control
//! ([`super::push`]), and the drawer is opened after that.
//!
//! Seen on libero_goal task 3 (`open the top drawer and put the bowl inside`, 2026-12-21): the open top
//! drawer's bottom, 10 cm above the bowl's rim, overhangs the bowl by up to 4-5 cm, and every rim grasp's palm
//! (20 cm × 6 cm, the hand 6-8 cm tall above it) then lies partly under the drawer: the descent is blocked or
//! the lift meets the drawer (0/50). With one hand the bowl cannot be held while the drawer opens, so it is
//! slid clear first, while the drawer is still shut and nothing overhangs it.
//!
//! The drawer's open footprint is its moving body's collision boxes slid along the joint to the end of its
//! range in the goal's direction ([`open_boxes`]). An object near it ([`in_the_way`]: within
//! [`CLEAR_MARGIN`] of its footprint) is cleared when the grasp planner, with the open drawer among the
//! obstacles, finds a grasp with [`GRASP_ROOM`] ([`graspable`]); the push goes the shortest way that gives
//! that room among eight directions around the drawer's opening direction, never closer than 1 cm to another
//! instance than it already is ([`clear_shift`]).

use super::fixture::{body_boxes, goal_sign, joint, Articulation};
use super::geometry::{Obb, Shape};
use super::grasp::{self, GraspConfig, HandBox};
use super::scene::{self, InstanceState};
use super::world::hand_box;
use crate::error::EvalError;
use nalgebra::{Matrix3, Quaternion, Rotation2, UnitQuaternion, Vector2, Vector3};
use probeact_sim_libero::Env;

/// Horizontal room between an object's footprint and the open drawer's below which the drawer may be in the
/// way of its grasp, metres: the rim grasp's fingers reach ~1 cm past the wall and the palm is 6 cm wide.
pub(super) const CLEAR_MARGIN: f64 = 0.03;
/// The score ([`grasp::plan_scored`]: room less the turning cost) the best grasp must have with the open
/// drawer among the obstacles, metres.
pub(super) const GRASP_ROOM: f64 = 0.02;
/// Horizontal room between the object's footprint and the open drawer's that a cleared object has, metres.
pub(super) const OVERHEAD_ROOM: f64 = 0.005;
/// The longest push considered, metres.
pub(super) const MAX_SHIFT: f64 = 0.25;
/// Step of the search along each direction, metres.
const STEP: f64 = 0.005;
/// Least room kept to another instance along the push (or the room it has now, if less), metres.
const NEIGHBOUR_ROOM: f64 = 0.005;

/// The footprint of box `b` shifted by `shift` on horizontal unit axis `u`: the interval of its corners.
fn interval(b: &Obb, shift: Vector2<f64>, u: Vector2<f64>) -> (f64, f64) {
    b.corners()
        .map(|p| (p.xy().coords + shift).dot(&u))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s), hi.max(s))
        })
}

/// The normals of the edges of a box's footprint (the horizontal projections of its axes, turned 90°).
fn edge_normals(b: &Obb) -> impl Iterator<Item = Vector2<f64>> + '_ {
    (0..3).filter_map(move |k| {
        let a = b.rot.column(k).xy().try_normalize(1e-6)?;
        Some(Vector2::new(-a.y, a.x))
    })
}

/// Horizontal separation of the footprints of `a` (shifted by `shift`) and `b` by the separating-axis test:
/// the largest gap between their intervals over the edge normals of both; negative when they overlap. A lower
/// bound of their distance (equal to it where the nearest features are parallel edges).
pub fn separation(a: &Obb, shift: Vector2<f64>, b: &Obb) -> f64 {
    edge_normals(a)
        .chain(edge_normals(b))
        .map(|u| {
            let (alo, ahi) = interval(a, shift, u);
            let (blo, bhi) = interval(b, Vector2::zeros(), u);
            (blo - ahi).max(alo - bhi)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The least horizontal separation ([`separation`]) between `shape` shifted by `shift` and those of `boxes`
/// that rise above its bottom (what it stands on does not count); infinite if none does.
pub fn footprint_gap(shape: &Shape, shift: Vector2<f64>, boxes: &[Obb]) -> f64 {
    let Some((lo, _)) = shape.bounds() else {
        return f64::INFINITY;
    };
    boxes
        .iter()
        .filter(|b| b.corners().any(|p| p.z > lo.z + 0.005))
        .flat_map(|b| shape.boxes.iter().map(move |a| separation(a, shift, b)))
        .fold(f64::INFINITY, f64::min)
}

/// The boxes of the drawer that `art` opens as they will be once it is open: its moving body's collision
/// boxes slid along the joint to the end of the joint's range in the goal's direction. `None` for a hinge
/// (a door sweeps an arc; not handled), an articulation without a threshold, or a drawer open already,
/// which will not move (libero_10 task 3's bottom drawer on some inits, 2026-12-21: a bowl beside it was
/// pushed for nothing, and init 28 then ran out of time).
pub(super) fn open_boxes(env: &Env, art: &Articulation) -> Result<Option<Vec<Obb>>, EvalError> {
    let j = joint(env, &art.joint)?;
    let Some(t) = art.goal.threshold(&art.category) else {
        return Ok(None);
    };
    if j.hinge || t.holds(j.q) {
        return Ok(None);
    }
    let end = if goal_sign(t) > 0.0 {
        j.range[0].max(j.range[1])
    } else {
        j.range[0].min(j.range[1])
    };
    let travel: Vector3<f64> = j.axis * (end - j.q);
    Ok(Some(
        body_boxes(env, j.body)
            .into_iter()
            .map(|b| Obb {
                center: b.center + travel,
                ..b
            })
            .collect(),
    ))
}

/// Whether `obj` stands within [`CLEAR_MARGIN`] of the footprint `open` (the open drawer's boxes).
pub fn in_the_way(obj: &InstanceState, open: &[Obb]) -> bool {
    footprint_gap(&obj.shape, Vector2::zeros(), open) < CLEAR_MARGIN
}

/// `obj` moved horizontally by `shift`.
pub fn shifted(obj: &InstanceState, shift: Vector2<f64>) -> InstanceState {
    let d = Vector3::new(shift.x, shift.y, 0.0);
    InstanceState {
        pos: obj.pos + d,
        rot: obj.rot,
        shape: Shape {
            boxes: obj
                .shape
                .boxes
                .iter()
                .map(|b| Obb {
                    center: b.center + d,
                    ..*b
                })
                .collect(),
        },
    }
}

/// Whether `obj` moved by `shift` can be taken with the drawer open (`open`, its boxes): nothing of the
/// drawer over it ([`OVERHEAD_ROOM`] between the footprints: held by its rim, a bowl tilts as it rises, and
/// one half under the drawer met it, init 0 traced) and a grasp ([`grasp::plan_scored`], reference closing
/// axis `c0`) scoring [`GRASP_ROOM`] among `obstacles` (the other instances and the open drawer).
pub fn graspable(
    obj: &InstanceState,
    shift: Vector2<f64>,
    open: &Shape,
    obstacles: &[&Shape],
    c0: Vector2<f64>,
    hand: &HandBox,
    cfg: &GraspConfig,
) -> bool {
    footprint_gap(&obj.shape, shift, &open.boxes) >= OVERHEAD_ROOM
        && grasp::plan_scored(&shifted(obj, shift), c0, hand, obstacles, cfg, None)
            .is_some_and(|(score, _)| score >= GRASP_ROOM)
}

/// The shortest horizontal shift of `obj` after which `clear(shift)` holds: along eight directions 45° apart
/// starting from `out` (the drawer's opening direction, horizontal), in 5 mm steps up to [`MAX_SHIFT`], each
/// step keeping every one of `others` at least [`NEIGHBOUR_ROOM`] away (or as far as it is now, if nearer).
/// `Some(zero)` when it holds already; `None` when no direction gives it.
pub fn clear_shift(
    obj: &InstanceState,
    others: &[&Shape],
    out: Vector2<f64>,
    clear: impl Fn(Vector2<f64>) -> bool,
) -> Option<Vector2<f64>> {
    let shape = &obj.shape;
    if clear(Vector2::zeros()) {
        return Some(Vector2::zeros());
    }
    let out = out.try_normalize(1e-9)?;
    // What each neighbour must keep: its room now, capped at NEIGHBOUR_ROOM.
    let keep: Vec<f64> = others
        .iter()
        .map(|o| footprint_gap(shape, Vector2::zeros(), &o.boxes).min(NEIGHBOUR_ROOM) - 1e-4)
        .collect();
    let blocked = |shift: Vector2<f64>| {
        others
            .iter()
            .zip(&keep)
            .any(|(o, k)| footprint_gap(shape, shift, &o.boxes) < *k)
    };
    let steps = (MAX_SHIFT / STEP).round() as usize;
    let mut best: Option<Vector2<f64>> = None;
    for k in 0..8 {
        let dir = Rotation2::new(f64::from(k) * std::f64::consts::FRAC_PI_4) * out;
        for i in 1..=steps {
            let s = STEP * i as f64;
            if best.is_some_and(|b| b.norm() <= s) {
                break;
            }
            let shift = dir * s;
            if blocked(shift) {
                break;
            }
            if clear(shift) {
                best = Some(shift);
                break;
            }
        }
    }
    best
}

/// Whether instance `object` needs no (more) clearing before `drawer` opens: it is not near the open
/// drawer's footprint ([`in_the_way`]), or it has a grasp with room with the open drawer among the obstacles
/// ([`graspable`]; reference closing axis `c0`).
pub(super) fn cleared(
    env: &Env,
    drawer: &Articulation,
    object: &str,
    c0: Vector2<f64>,
    cfg: &GraspConfig,
) -> Result<bool, EvalError> {
    let Some(open) = open_boxes(env, drawer)? else {
        return Ok(true);
    };
    let obj = scene::instance(env, object)?;
    if !in_the_way(&obj, &open) {
        return Ok(true);
    }
    let open = Shape { boxes: open };
    let others = scene::others(env, &[object])?;
    let mut shapes: Vec<&Shape> = others.iter().map(|(_, s)| &s.shape).collect();
    shapes.push(&open);
    Ok(graspable(
        &obj,
        Vector2::zeros(),
        &open,
        &shapes,
        c0,
        &hand_box(env),
        cfg,
    ))
}

/// Where instance `object` must be pushed before `drawer` opens ([`clear_shift`] to a [`graspable`] spot,
/// aimed `beyond` farther along the way); `None` when it needs no push or none gives the room.
pub(super) fn clear_goal(
    env: &Env,
    drawer: &Articulation,
    object: &str,
    c0: Vector2<f64>,
    cfg: &GraspConfig,
    beyond: f64,
) -> Result<Option<Vector2<f64>>, EvalError> {
    let Some(open) = open_boxes(env, drawer)? else {
        return Ok(None);
    };
    let obj = scene::instance(env, object)?;
    let open = Shape { boxes: open };
    let others = scene::others(env, &[object])?;
    let neighbours: Vec<&Shape> = others.iter().map(|(_, s)| &s.shape).collect();
    let mut shapes = neighbours.clone();
    shapes.push(&open);
    let hand = hand_box(env);
    let out = opening_direction(env, drawer)?;
    let shift = clear_shift(&obj, &neighbours, out, |s| {
        graspable(&obj, s, &open, &shapes, c0, &hand, cfg)
    });
    Ok(shift
        .and_then(|s| s.try_normalize(1e-9).map(|u| s + u * beyond))
        .map(|s| obj.xy() + s))
}

/// The reference closing axis (horizontal unit) of a hand with orientation `r`, as the pick plans it.
pub(super) fn closing_axis(r: &Matrix3<f64>) -> Vector2<f64> {
    r.column(0)
        .xy()
        .try_normalize(1e-6)
        .unwrap_or_else(Vector2::y)
}

/// The closing axis of the hand now (at an episode's first action: the reference).
pub(super) fn closing_axis_now(env: &Env) -> Vector2<f64> {
    let q = env.observation().eef_quat;
    let r = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    closing_axis(r.to_rotation_matrix().matrix())
}

/// The horizontal opening direction of the drawer `art` opens (the joint axis signed by the goal), if it
/// is a drawer.
pub(super) fn opening_direction(env: &Env, art: &Articulation) -> Result<Vector2<f64>, EvalError> {
    let j = joint(env, &art.joint)?;
    let sign = art.goal.threshold(&art.category).map_or(1.0, goal_sign);
    Ok((j.axis * sign).xy())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use nalgebra::{Point3, UnitQuaternion};

    fn slab(c: Point3<f64>, half: Vector3<f64>) -> Obb {
        Obb {
            center: c,
            rot: nalgebra::Matrix3::identity(),
            half,
        }
    }

    fn shape(b: Obb) -> Shape {
        Shape { boxes: vec![b] }
    }

    fn inst(boxes: Vec<Obb>) -> InstanceState {
        let pos = boxes[0].center;
        InstanceState {
            pos,
            rot: UnitQuaternion::identity(),
            shape: Shape { boxes },
        }
    }

    /// A 10 cm bowl-sized block on the table (z 0.90-0.95) at `xy`.
    fn bowl(x: f64, y: f64) -> InstanceState {
        inst(vec![slab(
            Point3::new(x, y, 0.925),
            Vector3::new(0.05, 0.05, 0.025),
        )])
    }

    /// An open drawer 20 cm wide (x ±0.1) whose front reaches y = 0.10, its bottom 10 cm above the bowl's
    /// rim; it opens towards +y.
    fn drawer() -> Vec<Obb> {
        vec![slab(
            Point3::new(0.0, 0.0, 1.06),
            Vector3::new(0.1, 0.1, 0.01),
        )]
    }

    /// A ring of 16 thin wall boxes, radius 0.047, 4.5 cm tall, on a floor plate, at (x, 0.07): a bowl.
    fn ring_bowl(x: f64) -> InstanceState {
        let mut boxes: Vec<Obb> = (0..16)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::TAU / 16.0;
                Obb {
                    center: Point3::new(x + 0.047 * a.cos(), 0.07 + 0.047 * a.sin(), 0.925),
                    rot: *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix(),
                    half: Vector3::new(0.0013, 0.01, 0.0225),
                }
            })
            .collect();
        boxes.push(slab(
            Point3::new(x, 0.07, 0.905),
            Vector3::new(0.03, 0.03, 0.004),
        ));
        InstanceState {
            pos: Point3::new(x, 0.07, 0.9),
            rot: UnitQuaternion::identity(),
            shape: Shape { boxes },
        }
    }

    /// A bowl half under the open drawer has no grasp that the drawer leaves room for (every rim grasp's
    /// palm, 20 cm long, reaches under it, or the bowl itself does); moved out sideways it has.
    #[test]
    fn a_bowl_under_the_open_drawer_is_graspable_only_once_clear_of_it() {
        let (hand, cfg) = (HandBox::default(), GraspConfig::default());
        let open = Shape { boxes: drawer() };
        let bowl = ring_bowl(-0.1);
        assert!(in_the_way(&bowl, &open.boxes));
        let obstacles = [&open];
        assert!(!graspable(
            &bowl,
            Vector2::zeros(),
            &open,
            &obstacles,
            Vector2::y(),
            &hand,
            &cfg
        ));
        // Out to the side: the bowl's wall 6 cm from the drawer's side.
        let shift = Vector2::new(-0.11, 0.0);
        assert!(footprint_gap(&bowl.shape, shift, &open.boxes) > OVERHEAD_ROOM);
        assert!(graspable(
            &bowl,
            shift,
            &open,
            &obstacles,
            Vector2::y(),
            &hand,
            &cfg
        ));
        // The search finds a shift no longer than that one, with the room.
        let s = clear_shift(&bowl, &[], Vector2::y(), |s| {
            graspable(&bowl, s, &open, &obstacles, Vector2::y(), &hand, &cfg)
        })
        .unwrap();
        assert!(s.norm() <= 0.11 + 1e-9, "{s}");
        assert!(graspable(
            &bowl,
            s,
            &open,
            &obstacles,
            Vector2::y(),
            &hand,
            &cfg
        ));
    }

    #[test]
    fn separation_is_the_gap_between_footprints() {
        let a = slab(Point3::new(0.0, 0.0, 0.0), Vector3::new(0.05, 0.05, 0.01));
        let b = slab(Point3::new(0.2, 0.0, 1.0), Vector3::new(0.05, 0.05, 0.01));
        assert!((separation(&a, Vector2::zeros(), &b) - 0.1).abs() < 1e-12);
        // Overlapping by 2 cm.
        assert!((separation(&a, Vector2::new(0.12, 0.0), &b) + 0.02).abs() < 1e-12);
        // A thin wall crossing a box, neither's corner inside the other: still an overlap.
        let wall = slab(Point3::new(0.0, 0.0, 1.0), Vector3::new(0.002, 0.2, 0.01));
        assert!(separation(&a, Vector2::zeros(), &wall) < 0.0);
        // Turned 45°: a diamond 7.07 cm in half diagonal.
        let d = Obb {
            rot: *nalgebra::Rotation3::from_axis_angle(
                &Vector3::z_axis(),
                std::f64::consts::FRAC_PI_4,
            )
            .matrix(),
            ..b
        };
        let s = separation(&a, Vector2::zeros(), &d);
        assert!((s - (0.2 - 0.05 - 0.05 * 2f64.sqrt())).abs() < 1e-6, "{s}");
    }

    #[test]
    fn what_it_stands_on_does_not_count() {
        let b = bowl(0.0, 0.0);
        let table = slab(Point3::new(0.0, 0.0, 0.89), Vector3::new(0.5, 0.5, 0.01));
        assert_eq!(
            footprint_gap(&b.shape, Vector2::zeros(), &[table]),
            f64::INFINITY
        );
        assert!(footprint_gap(&b.shape, Vector2::zeros(), &drawer()) < 0.0);
    }

    #[test]
    fn an_object_under_the_open_drawer_is_shifted_the_shortest_way_clear() {
        // The bowl's centre 3 cm inside the drawer's front: it overlaps by 8 cm along y, by 15 cm along x.
        let b = bowl(0.0, 0.07);
        assert!(in_the_way(&b, &drawer()));
        let open = drawer();
        let roomy = |shift: Vector2<f64>| footprint_gap(&b.shape, shift, &open) >= CLEAR_MARGIN;
        let s = clear_shift(&b, &[], Vector2::y(), roomy).unwrap();
        // Out along +y by 8 cm + the margin (to the 5 mm step).
        assert!((s - Vector2::new(0.0, 0.11)).norm() < 1e-9, "{s}");
        // Something 3 cm in front of the bowl blocks that way: it goes sideways instead.
        let block = slab(
            Point3::new(0.0, 0.22, 0.925),
            Vector3::new(0.3, 0.05, 0.025),
        );
        let block = shape(block);
        let s = clear_shift(&b, &[&block], Vector2::y(), roomy).unwrap();
        // Sideways by 15 cm of overlap + the margin.
        assert!(s.y.abs() < 1e-9 && (s.x.abs() - 0.18).abs() < 1e-9, "{s}");
        assert!(footprint_gap(&b.shape, s, &drawer()) >= CLEAR_MARGIN);
        // Clear already: no shift; boxed in on every side: none.
        let free = bowl(0.0, 0.3);
        let roomy_free =
            |shift: Vector2<f64>| footprint_gap(&free.shape, shift, &open) >= CLEAR_MARGIN;
        assert_eq!(
            clear_shift(&free, &[], Vector2::y(), roomy_free),
            Some(Vector2::zeros())
        );
        let ring: Vec<Shape> = (0..8)
            .map(|k| {
                let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
                shape(slab(
                    Point3::new(0.1 * a.cos(), 0.07 + 0.1 * a.sin(), 0.925),
                    Vector3::new(0.02, 0.02, 0.025),
                ))
            })
            .collect();
        let refs: Vec<&Shape> = ring.iter().collect();
        assert_eq!(clear_shift(&b, &refs, Vector2::y(), roomy), None);
    }
}
