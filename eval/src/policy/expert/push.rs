//! The push skill, for an `On(a, region)` atom that the instruction's plan reads as a push (`push the plate to
//! the front of the stove`, [`super::order::pushed_atoms`]): the object slides along its support to the
//! region without being lifted (a plate is wider than the open fingers and has no rim the rim grasp takes).
//!
//! The closed fingers point down and push along the line from the object's origin to the region's centre.
//! Where the object is a dish (a wall around a floor with room for the fingers inside, [`push_contact`]) they
//! come down inside it and push the far wall from within: the hand then comes down over the object, not behind
//! it where other things stand (libero_goal's plate has the cabinet's front 4 cm behind its rim), and a wall
//! in front of the fingers cannot slip under them. Otherwise they come down [`STANDOFF`] behind the object and
//! push its rear, the tips [`TIP_HEIGHT`] above its bottom. Every action the hand's target is aimed again
//! from where the object is now ([`push_aim`]), since a pushed object turns and drifts sideways. The push
//! ends when the origin is within [`ARRIVED`] of the centre; the hand rises straight up (sliding back would
//! drag the object) and the goal atom is checked. A hand that lost the object (it slid over the wall it was
//! pushing, or off to a side, [`lost`]) rises and plans again, as a failed grasp does.

use super::clear;
use super::config::Phase;
use super::control::{angle_between, move_towards, turn_towards, yawed};
use super::fixture::{line_yaw, Articulation};
use super::geometry::Shape;
use super::grasp::GraspConfig;
use super::scene::{self, PlaceTarget};
use super::world::{hand_box, place_point};
use super::ScriptedExpert;
use crate::error::EvalError;
use crate::policy::Action;
use nalgebra::{Matrix3, Point3, Vector2, Vector3};
use probeact_sim_libero::Env;

/// Air between the object's rear and the fingers when an outside push begins, metres.
pub(super) const STANDOFF: f64 = 0.02;
/// Half the closed fingers' thickness along the push (their centre is the grip site's xy), metres.
pub(super) const FINGER_HALF: f64 = 0.01;
/// Air between the fingers and a dish's wall when an inside push begins, metres.
pub(super) const INSIDE_GAP: f64 = 0.005;
/// How far ahead of the contact point the hand is aimed while pushing, metres (~1 cm per action).
pub(super) const LEAD: f64 = 0.03;
/// The push ends when the object's origin is this close to the region's centre, metres (LIBERO's table
/// regions are 8 cm squares: ±4 cm).
pub(super) const ARRIVED: f64 = 0.012;
/// Height of the fingertips above the object's bottom in an outside push, metres (at most half the object's
/// height, so the tips meet its side rather than ride over it).
pub(super) const TIP_HEIGHT: f64 = 0.008;
/// Height of the fingertips above a dish's floor in an inside push, metres: negative, they press on it (3 mm
/// above the plate's floor they rode up its flared rim and over it, libero_goal task 5 init 0, 2026-12-21).
pub(super) const TIP_ABOVE_FLOOR: f64 = -0.002;
/// Least wall above the fingertips for an inside push, metres.
pub(super) const MIN_WALL: f64 = 0.006;
/// A push that lost the object after bringing it this much nearer the goal does not count as a failed
/// attempt (an object that meets another on its way stops, the fingers slide over its wall, and the push goes
/// on from where it is), metres.
pub(super) const PROGRESS: f64 = 0.02;
/// Fingertips below the grip site, metres.
const TIP_BELOW_SITE: f64 = 0.01;

/// Where the fingers push an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Where the grip site pushes from: signed distance from the object's origin along the push (negative
    /// behind the object, positive inside a dish, at its far wall).
    pub at: f64,
    /// Height of the fingertips while pushing.
    pub tip_z: f64,
    /// Inside a dish, against its far wall.
    pub inside: bool,
}

/// Where the closed fingers push an object of `shape` with origin `origin` along horizontal unit `dir`.
/// Inside, against the far wall, when a horizontal line [`TIP_ABOVE_FLOOR`] + 4 mm above the floor at the
/// origin meets a wall along `dir` with room for the fingers and [`INSIDE_GAP`] between it and the origin, and
/// the wall stands [`MIN_WALL`] above the tips; else behind the object's rear.
pub fn push_contact(shape: &Shape, origin: Point3<f64>, dir: Vector2<f64>) -> Contact {
    let c = origin.xy().coords;
    let bottom = shape.bounds().map_or(origin.z, |(lo, _)| lo.z);
    let top = shape.bounds().map_or(origin.z, |(_, hi)| hi.z);
    if let Some(floor) = shape.top_at(c) {
        let tip_z = floor + TIP_ABOVE_FLOOR;
        if let Some((outer, inner)) = shape.wall_along(c, dir, tip_z + 0.004) {
            let at = inner - FINGER_HALF - INSIDE_GAP;
            let wall_top = shape.top_at(c + dir * (0.5 * (outer + inner)));
            if at >= 0.0 && wall_top.is_some_and(|t| t >= tip_z + MIN_WALL) {
                return Contact {
                    at,
                    tip_z,
                    inside: true,
                };
            }
        }
    }
    let tip_z = bottom + TIP_HEIGHT.min(0.5 * (top - bottom));
    let rear = shape
        .wall_along(c, -dir, tip_z + 0.002)
        .map(|(outer, _)| outer)
        .or_else(|| {
            shape
                .extent_along(c, dir, f64::INFINITY, f64::NEG_INFINITY)
                .map(|(lo, _)| -lo)
        })
        .unwrap_or(0.0)
        .max(0.0);
    Contact {
        at: -(rear + FINGER_HALF),
        tip_z,
        inside: false,
    }
}

/// Where a push takes its object, and when it is done.
pub(super) enum PushTo<'a> {
    /// Into region site `site` (its centre, or the free spot nearest it when something stands there, as for
    /// a place), for goal atom `atom`.
    Region {
        /// The region site.
        site: &'a str,
        /// Index of the goal atom it achieves.
        atom: usize,
    },
    /// Out from under where `drawer` will be once open ([`super::clear`]), until the object has a roomy
    /// grasp with the open drawer among the obstacles.
    Clear {
        /// The opening that follows.
        drawer: &'a Articulation,
    },
}

impl PushTo<'_> {
    /// Where instance `object` goes (`c0`, `cfg`: the pick's reference closing axis and grasp options);
    /// `None` when there is nothing to push.
    fn goal(
        &self,
        env: &Env,
        object: &str,
        c0: Vector2<f64>,
        cfg: &GraspConfig,
    ) -> Result<Option<Vector2<f64>>, EvalError> {
        match self {
            Self::Region { site, .. } => Ok(Some(
                place_point(
                    env,
                    &PlaceTarget::OnSite((*site).to_string()),
                    object,
                    false,
                )?
                .0,
            )),
            Self::Clear { drawer } => {
                // Aimed ARRIVED past the first spot with the room: the push stops once it has it.
                clear::clear_goal(env, drawer, object, c0, cfg, ARRIVED)
            }
        }
    }

    /// Whether the push has done its job with instance `object` where it is now.
    fn done(
        &self,
        env: &Env,
        object: &str,
        c0: Vector2<f64>,
        cfg: &GraspConfig,
    ) -> Result<bool, EvalError> {
        match self {
            Self::Region { atom, .. } => Ok(env.atoms().get(*atom).copied().unwrap_or(true)),
            Self::Clear { drawer } => clear::cleared(env, drawer, object, c0, cfg),
        }
    }

    /// Whether the push stops as soon as it is done, short of its goal point.
    fn ends_early(&self) -> bool {
        matches!(self, Self::Clear { .. })
    }
}

/// The expert's push in progress.
#[derive(Debug, Clone)]
pub(super) struct PushHold {
    /// Push direction when planned (horizontal unit): the fallback once the object is near the centre.
    pub(super) dir: Vector2<f64>,
    /// Where the fingers push.
    pub(super) contact: Contact,
    /// Where the fingers come down (xy).
    pub(super) start: Vector2<f64>,
    /// Where the object's origin goes (xy).
    pub(super) goal: Vector2<f64>,
    /// The object's distance from `goal` when the push was planned.
    pub(super) dist0: f64,
    /// Lowest grip-site height at which the palm keeps [`PALM_GAP`] above the object under it.
    pub(super) palm_floor: f64,
}

impl PushHold {
    /// Grip-site height while pushing: the contact's, or higher where the palm would meet the object (a
    /// bowl is deeper than the fingers are long below the palm: pressed for its floor, the palm sat on the
    /// rim and the descent ran to its time limit, libero_goal task 3, 2026-12-21).
    fn z(&self) -> f64 {
        (self.contact.tip_z + TIP_BELOW_SITE).max(self.palm_floor)
    }
}

/// Air kept between the palm and the pushed object under it, metres.
pub(super) const PALM_GAP: f64 = 0.005;

/// Where the fingers come down for a push of an object at `obj` towards `goal` from `contact` (its offset
/// along the push, [`Contact::at`]; [`STANDOFF`] farther back behind the object), with the push direction.
/// `None` when the object is already at the goal.
pub fn push_start(
    obj: Vector2<f64>,
    goal: Vector2<f64>,
    contact: &Contact,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let dir = (goal - obj).try_normalize(1e-6)?;
    let back = if contact.inside { 0.0 } else { STANDOFF };
    Some((obj + dir * (contact.at - back), dir))
}

/// The direction from `obj` to `goal`, or `fallback` within 2 cm of it (where it turns with every millimetre).
pub fn push_dir(obj: Vector2<f64>, goal: Vector2<f64>, fallback: Vector2<f64>) -> Vector2<f64> {
    let d = goal - obj;
    if d.norm() < 0.02 {
        fallback
    } else {
        d.normalize()
    }
}

/// The hand's target while pushing an object at `obj` along `dir` from offset `at`: [`LEAD`] past the
/// contact point. A hand off the line is drawn back onto it as it pushes.
pub fn push_aim(obj: Vector2<f64>, dir: Vector2<f64>, at: f64) -> Vector2<f64> {
    obj + dir * (at + LEAD)
}

/// Whether the hand at `hand` no longer pushes the object at `obj` along `dir` from offset `at`: it is
/// 2.5 cm past the contact point (it slid over the wall it pushed), or more than `half_width` off the line
/// through the origin.
pub fn lost(
    hand: Vector2<f64>,
    obj: Vector2<f64>,
    dir: Vector2<f64>,
    at: f64,
    half_width: f64,
) -> bool {
    let r = hand - obj;
    let along = r.dot(&dir);
    let across = (r - dir * along).norm();
    along > at + 0.025 || across > half_width
}

/// Half the object's width across `dir` (over all its boxes).
fn half_width(shape: &Shape, obj: Vector2<f64>, dir: Vector2<f64>) -> f64 {
    let side = Vector2::new(-dir.y, dir.x);
    shape
        .extent_along(obj, side, f64::INFINITY, f64::NEG_INFINITY)
        .map_or(0.02, |(lo, hi)| 0.5 * (hi - lo))
}

impl ScriptedExpert {
    /// The action of a push skill: `object` to where `to` says.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn push(
        &mut self,
        env: &Env,
        ee: Point3<f64>,
        r_cur: Matrix3<f64>,
        r_ref: Matrix3<f64>,
        settled: bool,
        object: &str,
        to: &PushTo<'_>,
    ) -> Result<Action, EvalError> {
        let cfg = self.config.clone();
        let obj = scene::instance(env, object)?;
        let goal = match &self.push_hold {
            Some(h) => Some(h.goal),
            None => to.goal(env, object, clear::closing_axis(&r_ref), &cfg.grasp)?,
        };
        let Some(goal) = goal else {
            // Nothing to push (clear already), or no way to clear it: on to the next skill.
            self.next_skill();
            return Ok(self.hold(ee, r_cur, r_ref, 1.0));
        };
        let done = |env: &Env| to.done(env, object, clear::closing_axis(&r_ref), &cfg.grasp);
        let timed_out = self.phase_steps > cfg.phase_timeout;
        let orient = yawed(&r_ref, self.yaw);
        let act = |to: Point3<f64>, vmax: f64| -> Action {
            let p = move_towards(&ee, &to, vmax);
            let r = turn_towards(&r_cur, &orient, 1.0);
            [p[0], p[1], p[2], r[0], r[1], r[2], 1.0]
        };
        let still = act(ee, 1.0);
        let hold = self.push_hold.clone();
        match (self.phase, hold) {
            (Phase::Plan, _) => {
                let probe = push_dir(obj.xy(), goal, Vector2::x());
                let contact = push_contact(&obj.shape, obj.pos, probe);
                let Some((start, dir)) = push_start(obj.xy(), goal, &contact) else {
                    // Already at the centre: nothing to push.
                    self.goto(Phase::Retreat);
                    return Ok(still);
                };
                let c0 = r_ref
                    .column(0)
                    .xy()
                    .try_normalize(1e-6)
                    .unwrap_or_else(Vector2::y);
                // The closing axis along the push: the palm's 20 cm length runs along the path, not across
                // the object's neighbours.
                self.yaw = line_yaw(c0, dir);
                let hand = *self.hand.get_or_insert_with(|| hand_box(env));
                let palm_floor = hand.top_under(&[&obj.shape], start, dir) - hand.bottom + PALM_GAP;
                self.push_hold = Some(PushHold {
                    dir,
                    contact,
                    start,
                    goal,
                    dist0: (obj.xy() - goal).norm(),
                    palm_floor,
                });
                self.goto(Phase::Approach);
                Ok(still)
            }
            (Phase::Approach, Some(h)) => {
                // Above the start point, high enough that the fingers clear the object on the way.
                let high = (obj.top() + cfg.approach_height).max(h.z() + cfg.approach_height);
                let pre = Point3::new(h.start.x, h.start.y, high);
                let wp = if ee.z < high - 0.02 && (ee.xy() - pre.xy()).norm() > 0.02 {
                    Point3::new(ee.x, ee.y, high)
                } else {
                    pre
                };
                let turned = angle_between(&r_cur, &orient) < cfg.yaw_tol;
                let xy_err = (ee.xy() - pre.xy()).norm();
                if (turned && (xy_err < cfg.pos_tol || (settled && xy_err < 0.015))) || timed_out {
                    self.goto(Phase::Descend);
                }
                let wp = self.integrated(ee, wp);
                Ok(act(wp, 1.0))
            }
            (Phase::Descend, Some(h)) => {
                let at = Point3::new(h.start.x, h.start.y, h.z());
                let err = (ee - at).norm();
                if err < cfg.pos_tol
                    || (settled && self.phase_steps > 5 && err < 0.015)
                    || timed_out
                {
                    self.goto(Phase::Lift);
                }
                let to = self.integrated(ee, at);
                Ok(act(to, cfg.slow))
            }
            (Phase::Lift, Some(h)) => {
                // Pushing.
                if (obj.xy() - goal).norm() < ARRIVED
                    || (to.ends_early() && done(env)?)
                    || self.phase_steps > 3 * cfg.phase_timeout
                {
                    self.goto(Phase::Retreat);
                    return Ok(still);
                }
                let dir = push_dir(obj.xy(), goal, h.dir);
                let half = half_width(&obj.shape, obj.xy(), dir);
                if self.phase_steps > 3 && lost(ee.xy().coords, obj.xy(), dir, h.contact.at, half) {
                    // A push that brought the object PROGRESS nearer is not a failed attempt: plan the rest.
                    self.push_hold = None;
                    if h.dist0 - (obj.xy() - goal).norm() > PROGRESS {
                        self.goto(Phase::Recover);
                    } else {
                        self.fail_attempt();
                    }
                    return Ok(still);
                }
                let aim = push_aim(obj.xy(), dir, h.contact.at);
                Ok(act(Point3::new(aim.x, aim.y, h.z()), cfg.slow))
            }
            (Phase::Retreat, _) => {
                let up = *self
                    .hold_at
                    .get_or_insert(ee + Vector3::z() * cfg.retreat_height);
                if (ee - up).norm() < cfg.pos_tol || timed_out {
                    if done(env)? {
                        self.next_skill();
                    } else {
                        self.push_hold = None;
                        self.fail_attempt();
                        if self.phase == Phase::Recover {
                            self.goto(Phase::Plan);
                        }
                    }
                }
                Ok(act(up, 1.0))
            }
            (Phase::Recover, _) => {
                let up = *self
                    .hold_at
                    .get_or_insert(ee + Vector3::z() * cfg.approach_height);
                if ((ee - up).norm() < cfg.pos_tol && self.phase_steps >= cfg.open_steps)
                    || timed_out
                {
                    self.goto(Phase::Plan);
                }
                Ok(act(up, cfg.slow))
            }
            // Out of attempts: a clearing push gives up and lets the drawer open (the pick may still
            // work); a push to a region has failed.
            (Phase::Done, _) => {
                if matches!(to, PushTo::Clear { .. }) {
                    self.next_skill();
                }
                Ok(still)
            }
            // A phase the push has no use for, or a push phase without its plan: plan again.
            _ => {
                self.goto(Phase::Plan);
                Ok(still)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::super::geometry::Obb;
    use super::super::grasp::HandBox;
    use super::*;

    fn slab(center: Point3<f64>, half: Vector3<f64>) -> Obb {
        Obb {
            center,
            rot: Matrix3::identity(),
            half,
        }
    }

    /// A square dish 12 cm across: a 4 mm floor and 2 cm walls 3 mm thick, its origin at the floor's centre.
    fn dish(x: f64, y: f64) -> Shape {
        let (h, t) = (0.06, 0.0015);
        let wall = |cx: f64, cy: f64, hx: f64, hy: f64| {
            slab(
                Point3::new(x + cx, y + cy, 0.91),
                Vector3::new(hx, hy, 0.01),
            )
        };
        Shape {
            boxes: vec![
                slab(Point3::new(x, y, 0.902), Vector3::new(h, h, 0.002)),
                wall(h - t, 0.0, t, h),
                wall(-h + t, 0.0, t, h),
                wall(0.0, h - t, h, t),
                wall(0.0, -h + t, h, t),
            ],
        }
    }

    fn block(x: f64, y: f64) -> Shape {
        Shape {
            boxes: vec![slab(
                Point3::new(x, y, 0.92),
                Vector3::new(0.03, 0.03, 0.02),
            )],
        }
    }

    #[test]
    fn a_dish_is_pushed_from_inside_against_its_far_wall() {
        let s = dish(0.1, 0.2);
        let dir = Vector2::new(0.0, 1.0);
        let c = push_contact(&s, Point3::new(0.1, 0.2, 0.9), dir);
        assert!(c.inside, "{c:?}");
        // The far wall's inner face is 5.7 cm out: the grip site 1.5 cm short of it.
        assert!(
            (c.at - (0.057 - FINGER_HALF - INSIDE_GAP)).abs() < 1e-9,
            "{c:?}"
        );
        // The tips on the floor's top (0.904), pressing, below the wall's top (0.92).
        assert!((c.tip_z - (0.904 + TIP_ABOVE_FLOOR)).abs() < 1e-9, "{c:?}");
        let (start, d) = push_start(Vector2::new(0.1, 0.2), Vector2::new(0.1, 0.5), &c).unwrap();
        assert!((d - dir).norm() < 1e-12);
        assert!((start - Vector2::new(0.1, 0.2 + c.at)).norm() < 1e-12);
    }

    #[test]
    fn a_solid_object_is_pushed_from_behind() {
        let s = block(0.0, 0.0);
        let dir = Vector2::new(1.0, 0.0);
        let c = push_contact(&s, Point3::new(0.0, 0.0, 0.9), dir);
        assert!(!c.inside, "{c:?}");
        // The rear face is 3 cm back; the tips 8 mm above the bottom (0.90).
        assert!((c.at + 0.03 + FINGER_HALF).abs() < 1e-9, "{c:?}");
        assert!((c.tip_z - 0.908).abs() < 1e-9, "{c:?}");
        let (start, _) = push_start(Vector2::zeros(), Vector2::new(0.3, 0.0), &c).unwrap();
        assert!((start.x - (c.at - STANDOFF)).abs() < 1e-12 && start.y.abs() < 1e-12);
        // Nothing to push at the goal itself.
        assert!(push_start(Vector2::zeros(), Vector2::zeros(), &c).is_none());
    }

    #[test]
    fn the_aim_leads_the_contact_point_towards_the_goal() {
        let obj = Vector2::new(0.0, 0.0);
        let dir = Vector2::new(0.0, 1.0);
        let aim = push_aim(obj, dir, -0.10);
        assert!((aim - Vector2::new(0.0, -0.10 + LEAD)).norm() < 1e-12);
        // Near the goal the last direction is kept.
        let d = push_dir(Vector2::new(0.0, 0.0), Vector2::new(0.01, 0.0), dir);
        assert_eq!(d, dir);
        let d = push_dir(Vector2::new(0.0, 0.0), Vector2::new(0.0, -0.2), dir);
        assert!((d - Vector2::new(0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn a_hand_past_the_contact_or_off_to_a_side_has_lost_the_object() {
        let obj = Vector2::new(0.0, 0.0);
        let dir = Vector2::new(1.0, 0.0);
        // Pushing the rear from 10 cm back, or a dish's far wall from 4 cm in.
        assert!(!lost(Vector2::new(-0.10, 0.0), obj, dir, -0.10, 0.09));
        assert!(!lost(Vector2::new(-0.11, 0.05), obj, dir, -0.10, 0.09));
        assert!(!lost(Vector2::new(0.04, 0.0), obj, dir, 0.04, 0.05));
        // Slid 3 cm over the object, or over the dish's wall.
        assert!(lost(Vector2::new(-0.07, 0.0), obj, dir, -0.10, 0.09));
        assert!(lost(Vector2::new(0.07, 0.0), obj, dir, 0.04, 0.05));
        // Off the side.
        assert!(lost(Vector2::new(-0.10, 0.10), obj, dir, -0.10, 0.09));
    }

    /// libero_goal task 3 (2026-12-21): pushing a bowl, the palm (20 cm along the push) sat on its rim while
    /// the descent pressed for the contact height, and the descent ran to its time limit. The push height now
    /// keeps the palm PALM_GAP above the object under it; a shallow dish keeps the contact's height.
    #[test]
    fn regression_the_palm_stays_above_a_deep_object() {
        let hand = HandBox::default();
        let dir = Vector2::new(1.0, 0.0);
        let hold = |s: &Shape, start: Vector2<f64>| {
            let contact = push_contact(s, Point3::new(0.0, 0.0, 0.9), dir);
            let palm_floor = hand.top_under(&[s], start, dir) - hand.bottom + PALM_GAP;
            PushHold {
                dir,
                contact,
                start,
                goal: Vector2::new(0.3, 0.0),
                dist0: 0.3,
                palm_floor,
            }
        };
        // A block 6 cm tall (z 0.90-0.96) pushed from behind: the palm over it keeps 5 mm above its top.
        let tall = Shape {
            boxes: vec![slab(
                Point3::new(0.0, 0.0, 0.93),
                Vector3::new(0.03, 0.03, 0.03),
            )],
        };
        let h = hold(&tall, Vector2::new(-0.06, 0.0));
        assert!(
            (h.z() - (0.96 - hand.bottom + PALM_GAP)).abs() < 1e-9,
            "{}",
            h.z()
        );
        assert!(h.z() > h.contact.tip_z + TIP_BELOW_SITE);
        // The square dish, 2 cm walls: the palm clears them at the contact's height.
        let d = dish(0.0, 0.0);
        let c = push_contact(&d, Point3::new(0.0, 0.0, 0.9), dir);
        let h = hold(&d, Vector2::new(c.at, 0.0));
        assert!((h.z() - (h.contact.tip_z + TIP_BELOW_SITE)).abs() < 1e-12);
    }

    #[test]
    fn half_width_comes_from_the_boxes() {
        let s = dish(0.3, 0.1);
        let w = half_width(&s, Vector2::new(0.3, 0.1), Vector2::new(0.0, 1.0));
        assert!((w - 0.06).abs() < 1e-12);
    }
}
