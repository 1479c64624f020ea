//! Geometry queries of the place step and of the gripper: where the object goes and onto what surface, what
//! lies under the carry path, the hand's box.

use super::geometry::{self, Shape};
use super::grasp::HandBox;
use super::scene::{self, PlaceTarget};
use crate::error::EvalError;
use nalgebra::{Matrix3, Point3, Vector2, Vector3};
use probeact_sim_libero::Env;

/// The hand's collision geom (`gripper0_hand_collision`) as a box in the grip-site frame; robosuite's values
/// if the model has no such geom.
pub(super) fn hand_box(env: &Env) -> HandBox {
    use mujoco_rs::prelude::*;
    let m = env.model();
    let (Some(g), Some(site)) = (
        m.name_to_id(MjtObjBase::mjOBJ_GEOM, "gripper0_hand_collision"),
        m.name_to_id(MjtObjBase::mjOBJ_SITE, "gripper0_grip_site"),
    ) else {
        return HandBox::default();
    };
    let d = env.data();
    let sm = d.site_xmat()[site];
    let r_site = Matrix3::new(
        sm[0], sm[1], sm[2], sm[3], sm[4], sm[5], sm[6], sm[7], sm[8],
    );
    let p_site = Point3::from(d.site_xpos()[site]);
    let gm = d.geom_xmat()[g];
    let rot = Matrix3::new(
        gm[0], gm[1], gm[2], gm[3], gm[4], gm[5], gm[6], gm[7], gm[8],
    );
    let a = m.geom_aabb()[g];
    let obb = geometry::Obb {
        center: Point3::from(d.geom_xpos()[g]) + rot * Vector3::new(a[0], a[1], a[2]),
        rot,
        half: Vector3::new(a[3], a[4], a[5]),
    };
    let local: Vec<Vector3<f64>> = obb
        .corners()
        .map(|c| r_site.transpose() * (c - p_site))
        .collect();
    let max = |f: fn(&Vector3<f64>) -> f64| local.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    // Site z points from the hand to the fingertips: the hand's lowest point has the largest z.
    HandBox {
        half_along: max(|v| v.x.abs()),
        half_across: max(|v| v.y.abs()),
        bottom: -max(|v| v.z),
    }
}

/// Where `object`'s origin goes (xy) and the height of the surface it is put down on. A region's centre,
/// unless the object must stand on the region's surface (`On`, which LIBERO checks by contact with the
/// region's parent) and something already stands there (the first of two moka pots on the stove's cook
/// region): then the free spot of the region nearest its centre ([`free_spot`]). Into a container (`In`)
/// it goes at the centre, on whatever is there: a basket holds two boxes stacked, and a spot off its centre
/// brings the hand down on the basket's wall (libero_10's basket tasks, 2026-12-21).
///
/// `carried`: the object is carried and set down, so room is measured from its whole outline as it hangs
/// ([`outline`]; a moka pot's handle reaches past a circle round its body); otherwise (a push) from its origin,
/// half its footprint and a centimetre (pushing the plate to the front of the stove with the outline rule lost
/// 4 of libero_goal task 5's 50 episodes, 2026-12-22).
pub(super) fn place_point(
    env: &Env,
    target: &PlaceTarget,
    object: &str,
    carried: bool,
) -> Result<(Vector2<f64>, f64), EvalError> {
    Ok(match target {
        PlaceTarget::OnInstance(n) => {
            let t = scene::instance(env, n)?;
            let xy = t.xy();
            (xy, t.shape.top_at(xy).unwrap_or_else(|| t.top()))
        }
        PlaceTarget::OnSite(s) | PlaceTarget::InSite(s) => {
            let site = scene::site(env, s)?;
            let parent = match &site.parent {
                Some(p) => Some(scene::instance(env, p)?),
                None => None,
            };
            if matches!(target, PlaceTarget::InSite(_)) {
                let xy = site.pos.xy().coords;
                let floor = parent.as_ref().and_then(|t| t.shape.top_at(xy));
                return Ok((xy, floor.unwrap_or(site.pos.z - site.size[2])));
            }
            let held = scene::instance(env, object)?;
            let placed: Vec<scene::InstanceState> = env
                .scene
                .objects
                .iter()
                .filter(|i| i.name != object && Some(&i.name) != site.parent.as_ref())
                .map(|i| scene::instance(env, &i.name))
                .collect::<Result<_, _>>()?;
            let shapes: Vec<&Shape> = placed.iter().map(|i| &i.shape).collect();
            let axes = [
                site.rot.column(0).xy().into_owned(),
                site.rot.column(1).xy().into_owned(),
            ];
            let (outline, need) = if carried {
                (outline(&held), OUTLINE_MARGIN)
            } else {
                (vec![Vector2::zeros()], 0.5 * footprint(&held) + 0.01)
            };
            let xy = free_spot(
                site.pos.xy().coords,
                axes,
                [site.size[0], site.size[1]],
                &shapes,
                &outline,
                need,
                |p| parent.as_ref().is_none_or(|t| t.shape.top_at(p).is_some()),
            );
            let floor = parent.as_ref().and_then(|t| t.shape.top_at(xy));
            (xy, floor.unwrap_or(site.pos.z - site.size[2]))
        }
    })
}

/// Horizontal room around `xy`: the least distance to any of `shapes`' boxes, measured at each box's own
/// height (infinite without boxes).
pub(super) fn room_at(shapes: &[&Shape], xy: Vector2<f64>) -> f64 {
    shapes
        .iter()
        .flat_map(|s| s.boxes.iter())
        .map(|b| b.distance(&Point3::new(xy.x, xy.y, b.center.z)))
        .fold(f64::INFINITY, f64::min)
}

/// Room left between `shapes` and an object whose outline points (offsets from its origin, horizontal) are
/// `outline`, set down with its origin at `xy`: the least [`room_at`] over the outline's points.
pub(super) fn room_for(shapes: &[&Shape], outline: &[Vector2<f64>], xy: Vector2<f64>) -> f64 {
    outline
        .iter()
        .map(|o| room_at(shapes, xy + o))
        .fold(f64::INFINITY, f64::min)
}

/// Air kept between a set-down object's outline and its neighbours, metres (default of the place step): the
/// held object swings by about a centimetre as it is lowered.
pub(super) const OUTLINE_MARGIN: f64 = 0.015;

/// The horizontal outline of `obj` as it stands now, as offsets from its origin: every box's centre, its
/// corners and the midpoint of every two of its corners (edges, face and space diagonals), projected onto the
/// horizontal plane, so that the gaps between points stay within what the place step's margin covers for
/// LIBERO's objects.
pub(super) fn outline(obj: &scene::InstanceState) -> Vec<Vector2<f64>> {
    let o = obj.xy();
    let mut pts = Vec::new();
    for b in &obj.shape.boxes {
        let c: Vec<Point3<f64>> = b.corners().collect();
        pts.push(b.center.xy().coords - o);
        for (i, p) in c.iter().enumerate() {
            pts.push(p.xy().coords - o);
            for q in &c[i + 1..] {
                pts.push(0.5 * (p.xy().coords + q.xy().coords) - o);
            }
        }
    }
    pts
}

/// A spot of the region centred at `center` (half sizes `half` along the horizontal axes `axes`) where an
/// object of outline `outline` (offsets from its origin; `[0, 0]` for the origin alone) keeps `need` of room
/// from `shapes` ([`room_for`]) and over the surface (`on_surface`): the centre if it has the room, else the
/// grid point (quarter steps, within ¾ of the half sizes) with the room nearest the centre, else the grid
/// point with the most room.
pub(super) fn free_spot(
    center: Vector2<f64>,
    axes: [Vector2<f64>; 2],
    half: [f64; 2],
    shapes: &[&Shape],
    outline: &[Vector2<f64>],
    need: f64,
    on_surface: impl Fn(Vector2<f64>) -> bool,
) -> Vector2<f64> {
    if room_for(shapes, outline, center) >= need {
        return center;
    }
    const F: [f64; 7] = [-0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75];
    let mut best: Option<(bool, f64, Vector2<f64>)> = None;
    for fx in F {
        for fy in F {
            let p = center + axes[0] * (fx * half[0]) + axes[1] * (fy * half[1]);
            if !on_surface(p) {
                continue;
            }
            let room = room_for(shapes, outline, p);
            let fits = room >= need;
            // Fitting spots by nearness to the centre, the others by room.
            let key = if fits { -(p - center).norm() } else { room };
            let better = match &best {
                None => true,
                Some((bf, bk, _)) => (fits && !bf) || (fits == *bf && key > *bk),
            };
            if better {
                best = Some((fits, key, p));
            }
        }
    }
    best.map_or(center, |(_, _, p)| p)
}

/// The object's larger horizontal extent.
pub(super) fn footprint(obj: &scene::InstanceState) -> f64 {
    obj.shape
        .bounds()
        .map_or(0.0, |(lo, hi)| (hi.x - lo.x).max(hi.y - lo.y))
}

/// The highest surface of `shapes` under the segment `from → to`, swept `half_width` to either side.
pub(super) fn corridor_top(
    shapes: &[&Shape],
    from: Vector2<f64>,
    to: Vector2<f64>,
    half_width: f64,
) -> f64 {
    let d = to - from;
    let n = (d.norm() / 0.01).ceil().max(1.0) as usize;
    let side = if d.norm() > 1e-9 {
        Vector2::new(-d.y, d.x).normalize() * half_width
    } else {
        Vector2::zeros()
    };
    let mut top = f64::NEG_INFINITY;
    for i in 0..=n {
        let p = from + d * (i as f64 / n as f64);
        for o in [-1.0, -0.5, 0.0, 0.5, 1.0] {
            for s in shapes {
                if let Some(z) = s.top_at(p + side * o) {
                    top = top.max(z);
                }
            }
        }
    }
    top
}

/// Least height of the grip site over anything under the hand while the approach travels (the fingertips
/// hang 1 cm below it: 2 cm of air), metres.
pub(super) const TRAVEL_CLEARANCE: f64 = 0.03;

/// The approach's next waypoint from `ee` towards the pre-grasp point `pre`, the hand's closing axis `c`.
/// Straight there (rising first when below it), unless the hand would pass less than [`TRAVEL_CLEARANCE`]
/// over something of `shapes` in the first 80 % of the way (the last part is the neighbourhood of the
/// object, which the descent meets anyway): then up to a height that clears the way, across at it, and
/// down onto `pre`. Going straight from above the basket to the next object, the open fingers caught the
/// basket's rim and dragged it, spilling the can already in it (libero_10 task 7 init 0, 2026-12-21).
pub(super) fn travel_waypoint(
    shapes: &[&Shape],
    hand: &HandBox,
    c: Vector2<f64>,
    ee: Point3<f64>,
    pre: Point3<f64>,
) -> Point3<f64> {
    if (ee.xy() - pre.xy()).norm() <= 0.02 {
        return pre;
    }
    let mut cruise = pre.z;
    let mut low = false;
    for k in 0..=8 {
        let t = f64::from(k) / 10.0;
        let p = ee.xy().coords + (pre.xy() - ee.xy()) * t;
        let need = hand.top_under(shapes, p, c) + TRAVEL_CLEARANCE;
        low |= ee.z + (pre.z - ee.z) * t < need;
        cruise = cruise.max(need);
    }
    if !low {
        return if ee.z < pre.z - 0.02 {
            Point3::new(ee.x, ee.y, pre.z)
        } else {
            pre
        };
    }
    if ee.z < cruise - 0.01 {
        Point3::new(ee.x, ee.y, cruise)
    } else {
        Point3::new(pre.x, pre.y, cruise)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::super::geometry::Obb;
    use super::*;

    fn block(x: f64, y: f64, half: f64) -> Shape {
        Shape {
            boxes: vec![Obb {
                center: Point3::new(x, y, 0.05),
                rot: Matrix3::identity(),
                half: Vector3::new(half, half, 0.05),
            }],
        }
    }

    const AXES: [Vector2<f64>; 2] = [Vector2::new(1.0, 0.0), Vector2::new(0.0, 1.0)];
    /// An object's origin alone as its outline: room measured from the origin.
    const ORIGIN: [Vector2<f64>; 1] = [Vector2::new(0.0, 0.0)];

    /// libero_10 task 8 (inits 14 and 22, traced 2026-12-22): the second moka pot, set down where its *origin* had
    /// half its footprint of room from the first, struck the first with its handle and knocked it off the
    /// stove. Room is measured from the held object's whole outline: a spot where the origin has the room but
    /// a handle reaching towards the neighbour does not is refused.
    #[test]
    fn regression_room_is_measured_from_the_held_objects_whole_outline() {
        // A 6 cm pot at the centre of a 30 x 10 cm region.
        let placed = block(0.0, 0.0, 0.03);
        // The held pot: a 6 cm body, origin at its centre, and a 5 cm handle reaching out along +x.
        let held = scene::InstanceState {
            pos: Point3::new(0.5, 0.5, 0.05),
            rot: nalgebra::UnitQuaternion::identity(),
            shape: Shape {
                boxes: vec![
                    block(0.5, 0.5, 0.03).boxes[0],
                    Obb {
                        center: Point3::new(0.5 + 0.055, 0.5, 0.05),
                        rot: Matrix3::identity(),
                        half: Vector3::new(0.025, 0.005, 0.01),
                    },
                ],
            },
        };
        let outline = outline(&held);
        // The handle's tip is 8 cm from the origin.
        let reach = outline.iter().map(|o| o.norm()).fold(0.0, f64::max);
        assert!((reach - 0.0802).abs() < 1e-3, "{reach}");
        let region = |outline: &[Vector2<f64>], need: f64| {
            free_spot(
                Vector2::zeros(),
                AXES,
                [0.15, 0.05],
                &[&placed],
                outline,
                need,
                |_| true,
            )
        };
        // From the origin alone, 4.4 cm of room (half a 6 cm footprint and a margin) is first found on the -x
        // side, where the handle reaches back over the placed pot.
        let origin_only = region(&ORIGIN, 0.044);
        assert!(
            (origin_only - Vector2::new(-0.075, 0.0)).norm() < 1e-9,
            "{origin_only}"
        );
        assert!(
            room_for(&[&placed], &outline, origin_only) < 0.01,
            "the handle would strike the pot"
        );
        // With the whole outline: the +x side, the handle pointing away.
        let whole = region(&outline, 0.01);
        assert!((whole - Vector2::new(0.075, 0.0)).norm() < 1e-9, "{whole}");
        assert!(room_for(&[&placed], &outline, whole) >= 0.01, "{whole}");
    }

    #[test]
    fn an_empty_region_is_used_at_its_centre() {
        let far = block(1.0, 1.0, 0.03);
        let c = Vector2::new(0.1, -0.2);
        assert_eq!(
            free_spot(c, AXES, [0.1, 0.1], &[&far], &ORIGIN, 0.05, |_| true),
            c
        );
        assert_eq!(
            free_spot(c, AXES, [0.1, 0.1], &[], &ORIGIN, 0.05, |_| true),
            c
        );
    }

    #[test]
    fn a_taken_centre_gives_the_nearest_free_spot() {
        // A 6 cm pot at the centre of a 20 × 10 cm region; the next one needs 4.4 cm of room.
        let pot = block(0.0, 0.0, 0.03);
        let spot = |shape: &Shape, on: &dyn Fn(Vector2<f64>) -> bool| {
            free_spot(
                Vector2::zeros(),
                AXES,
                [0.1, 0.05],
                &[shape],
                &ORIGIN,
                0.044,
                on,
            )
        };
        let p = spot(&pot, &|_| true);
        assert!(room_at(&[&pot], p) >= 0.044, "{p}");
        // Along the long side, as near the centre as the quarter grid allows (0.075 m off).
        assert!((p.x.abs() - 0.075).abs() < 1e-9 && p.y.abs() < 1e-9, "{p}");
        // Only the +x half is over the surface.
        let q = spot(&pot, &|p| p.x > 0.0);
        assert!((q - Vector2::new(0.075, 0.0)).norm() < 1e-9, "{q}");
        // Nowhere fits: the spot with the most room (the −x edge, 2.5 cm from the block).
        let big = block(0.02, 0.0, 0.07);
        let r = spot(&big, &|_| true);
        assert!((r.x + 0.075).abs() < 1e-9, "{r}");
        assert!((room_at(&[&big], r) - 0.025).abs() < 1e-9, "{r}");
    }

    #[test]
    /// libero_10 task 7 init 0, 2026-12-21: going straight from above the basket to the cream cheese, the open
    /// fingers caught the basket's rim and dragged it, spilling the soup already in it.
    fn regression_the_approach_goes_over_the_basket_rim() {
        let hand = HandBox::default();
        let pre = Point3::new(0.4, 0.0, 0.55);
        // Nothing on the way: straight to the pre-grasp point, or straight up first when below it.
        let ee = Point3::new(0.0, 0.0, 0.60);
        assert_eq!(travel_waypoint(&[], &hand, Vector2::y(), ee, pre), pre);
        let low = Point3::new(0.0, 0.0, 0.50);
        assert_eq!(
            travel_waypoint(&[], &hand, Vector2::y(), low, pre),
            Point3::new(0.0, 0.0, 0.55)
        );
        // A 60 cm tall basket rim halfway: up to 3 cm over it, across, then down.
        let rim = Shape {
            boxes: vec![Obb {
                center: Point3::new(0.2, 0.0, 0.55),
                rot: Matrix3::identity(),
                half: Vector3::new(0.01, 0.1, 0.05),
            }],
        };
        let wp = travel_waypoint(&[&rim], &hand, Vector2::y(), ee, pre);
        assert!((wp - Point3::new(0.0, 0.0, 0.63)).norm() < 1e-9, "{wp}");
        let high = Point3::new(0.0, 0.0, 0.63);
        let wp = travel_waypoint(&[&rim], &hand, Vector2::y(), high, pre);
        assert!((wp - Point3::new(0.4, 0.0, 0.63)).norm() < 1e-9, "{wp}");
        let over = Point3::new(0.39, 0.0, 0.63);
        assert_eq!(
            travel_waypoint(&[&rim], &hand, Vector2::y(), over, pre),
            pre
        );
    }
}
