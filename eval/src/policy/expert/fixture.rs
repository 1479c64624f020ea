//! Fixture skills of the goal suite, derived from the joint and the collision boxes of the moving body.
//!
//! - A drawer (slide joint, `Open`/`Close` of a cabinet region): its handle is the drawer body's box that reaches
//!   farthest along the opening direction (the joint axis, signed by LIBERO's threshold). The hand is pitched
//!   90° so the fingers point into the cabinet and close vertically on the bar: a top-down grasp cannot work,
//!   because the palm (20 cm along the closing axis, 4 cm above the grip site) would sit inside the cabinet's
//!   front, and the 1.6 cm gap behind the bar is narrower than a finger. It then pulls (or pushes) along the
//!   axis until the joint is past the threshold, lets go and backs off.
//! - A knob (hinge joint about the vertical, `TurnOn`/`TurnOff`): its fin is the knob body's box that reaches
//!   highest along the axis; the fingers close across the fin's thin side at the point of its centre line
//!   nearest the axis, and the wrist turns about the axis (the hand's target circles the anchor) until the
//!   joint is past the threshold.

use super::config::Phase;
use super::control::{angle_between, move_towards, turn_towards, yawed};
use super::geometry::Obb;
use super::ScriptedExpert;
use crate::error::EvalError;
use crate::policy::Action;
use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Point3, Rotation3, Unit, UnitQuaternion, Vector2, Vector3};
use probeact_sim_libero::catalog::{articulation, Threshold};
use probeact_sim_libero::Env;

/// What a goal atom asks of a fixture joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointGoal {
    /// `Open` (LIBERO: any joint past the threshold).
    Open,
    /// `Close` (all joints).
    Close,
    /// `TurnOn` (any joint).
    TurnOn,
    /// `TurnOff` (all joints).
    TurnOff,
}

impl JointGoal {
    /// The goal of a BDDL predicate (lower case), if it is an articulation.
    pub fn from_predicate(p: &str) -> Option<Self> {
        match p {
            "open" => Some(Self::Open),
            "close" => Some(Self::Close),
            "turnon" => Some(Self::TurnOn),
            "turnoff" => Some(Self::TurnOff),
            _ => None,
        }
    }

    /// Whether one joint suffices (else every joint of the argument must pass).
    pub fn any(self) -> bool {
        matches!(self, Self::Open | Self::TurnOn)
    }

    /// LIBERO's test of `category` for this goal.
    pub fn threshold(self, category: &str) -> Option<Threshold> {
        let a = articulation(category);
        match self {
            Self::Open => a.open,
            Self::Close => a.close,
            Self::TurnOn => a.turn_on,
            Self::TurnOff => a.turn_off,
        }
    }
}

/// One fixture joint to drive past its threshold.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Articulation {
    /// Joint name in the compiled model.
    pub joint: String,
    /// The fixture's category (for the threshold).
    pub category: String,
    /// What is asked.
    pub goal: JointGoal,
}

/// +1 when the joint must increase for `t` to hold, −1 when it must decrease.
pub fn goal_sign(t: Threshold) -> f64 {
    match t {
        Threshold::Below(_) => -1.0,
        Threshold::Above(_) | Threshold::AtLeast(_) => 1.0,
    }
}

/// The joint value aimed at: `margin` past the threshold, kept 1 mm/mrad inside the joint's range.
pub fn aim(t: Threshold, margin: f64, range: [f64; 2]) -> f64 {
    let (v, s) = match t {
        Threshold::Below(v) | Threshold::Above(v) | Threshold::AtLeast(v) => (v, goal_sign(t)),
    };
    let (lo, hi) = (range[0].min(range[1]) + 1e-3, range[0].max(range[1]) - 1e-3);
    let x = v + s * margin;
    if lo <= hi {
        x.clamp(lo, hi)
    } else {
        x
    }
}

/// Half extent of box `b` along unit `d`.
pub fn reach(b: &Obb, d: &Vector3<f64>) -> f64 {
    (0..3)
        .map(|k| b.half[k] * b.rot.column(k).dot(d).abs())
        .sum()
}

/// The wrist yaw (within ±90°) that turns the closing axis `c0` onto the line along `a` (both horizontal).
pub fn line_yaw(c0: Vector2<f64>, a: Vector2<f64>) -> f64 {
    let mut y = (c0.x * a.y - c0.y * a.x).atan2(c0.dot(&a));
    if y > std::f64::consts::FRAC_PI_2 {
        y -= std::f64::consts::PI;
    } else if y <= -std::f64::consts::FRAC_PI_2 {
        y += std::f64::consts::PI;
    }
    y
}

/// `p` turned by `angle` about the line through `anchor` along unit `axis`.
pub fn rotate_about(
    p: Point3<f64>,
    anchor: Point3<f64>,
    axis: Vector3<f64>,
    angle: f64,
) -> Point3<f64> {
    let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle);
    anchor + r * (p - anchor)
}

/// The hand orientation for a front grasp: `r_down` (fingers down, closing axis along ±`d`) pitched 90° so the
/// fingers point along −`d` (into the fixture) and close vertically.
pub fn facing(r_down: &Matrix3<f64>, d: Vector3<f64>) -> Matrix3<f64> {
    let n = Vector3::z().cross(&d);
    if n.norm() < 1e-9 {
        return *r_down;
    }
    Rotation3::from_axis_angle(&Unit::new_normalize(n), std::f64::consts::FRAC_PI_2).matrix()
        * r_down
}

/// The handle of a drawer whose boxes are `boxes`, pulled along unit `d`: the box reaching farthest along `d`,
/// gripped at its centre.
pub fn handle_point(boxes: &[Obb], d: Vector3<f64>) -> Option<Point3<f64>> {
    boxes
        .iter()
        .max_by(|a, b| {
            (a.center.coords.dot(&d) + reach(a, &d))
                .total_cmp(&(b.center.coords.dot(&d) + reach(b, &d)))
        })
        .map(|b| b.center)
}

/// How a knob is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnobGrasp {
    /// Grip-site target, world frame.
    pub point: Point3<f64>,
    /// Closing axis (horizontal, unit): across the fin's thin side.
    pub across: Vector3<f64>,
}

/// The grasp of a knob turning about `axis` (unit, near vertical) through `anchor`: the box reaching highest
/// (the fin), at the point of its long horizontal centre line nearest the axis, `depth` below its top.
pub fn knob_grasp(
    boxes: &[Obb],
    anchor: Point3<f64>,
    axis: Vector3<f64>,
    depth: f64,
) -> Option<KnobGrasp> {
    let up = if axis.z < 0.0 { -axis } else { axis };
    let fin = boxes.iter().max_by(|a, b| {
        (a.center.coords.dot(&up) + reach(a, &up))
            .total_cmp(&(b.center.coords.dot(&up) + reach(b, &up)))
    })?;
    // The two box axes closest to horizontal; the longer is the fin's length.
    let mut ks = [0usize, 1, 2];
    ks.sort_by(|&i, &j| {
        fin.rot
            .column(i)
            .dot(&up)
            .abs()
            .total_cmp(&fin.rot.column(j).dot(&up).abs())
    });
    let (long, thin) = if fin.half[ks[0]] >= fin.half[ks[1]] {
        (ks[0], ks[1])
    } else {
        (ks[1], ks[0])
    };
    let flat = |v: Vector3<f64>| {
        let h = v - up * v.dot(&up);
        (h.norm() > 1e-9).then(|| h.normalize())
    };
    let l = flat(fin.rot.column(long).into_owned())?;
    let across = flat(fin.rot.column(thin).into_owned()).unwrap_or_else(|| up.cross(&l));
    let t = (anchor - fin.center)
        .dot(&l)
        .clamp(-fin.half[long], fin.half[long]);
    let top = fin.center.coords.dot(&up) + reach(fin, &up);
    let mut p = fin.center + l * t;
    p += up * (top - depth - p.coords.dot(&up));
    Some(KnobGrasp { point: p, across })
}

/// A fixture joint now.
pub(super) struct Joint {
    pub(super) body: usize,
    pub(super) hinge: bool,
    pub(super) anchor: Point3<f64>,
    pub(super) axis: Vector3<f64>,
    pub(super) q: f64,
    pub(super) range: [f64; 2],
}

pub(super) fn joint(env: &Env, name: &str) -> Result<Joint, EvalError> {
    let m = env.model();
    let missing = || EvalError::Unsupported {
        policy: "ScriptedExpert",
        what: format!("a scene without joint {name}"),
    };
    let id = m
        .name_to_id(MjtObjBase::mjOBJ_JOINT, name)
        .ok_or_else(missing)?;
    let adr = usize::try_from(m.jnt_qposadr()[id]).map_err(|_| missing())?;
    let body = usize::try_from(m.jnt_bodyid()[id]).map_err(|_| missing())?;
    let hinge = match m.jnt_type()[id] {
        MjtJoint::mjJNT_HINGE => true,
        MjtJoint::mjJNT_SLIDE => false,
        _ => {
            return Err(EvalError::Unsupported {
                policy: "ScriptedExpert",
                what: format!("joint {name}, which is neither a slide nor a hinge"),
            })
        }
    };
    let d = env.data();
    let axis = Vector3::from(d.xaxis()[id]);
    if axis.norm() < 1e-9 {
        return Err(missing());
    }
    Ok(Joint {
        body,
        hinge,
        anchor: Point3::from(d.xanchor()[id]),
        axis: axis.normalize(),
        q: d.qpos()[adr],
        range: m.jnt_range()[id],
    })
}

/// Collision boxes (group 0, colliding) of body `body` alone.
pub(super) fn body_boxes(env: &Env, body: usize) -> Vec<Obb> {
    let m = env.model();
    let d = env.data();
    let (gb, group, ct, ca, aabb) = (
        m.geom_bodyid(),
        m.geom_group(),
        m.geom_contype(),
        m.geom_conaffinity(),
        m.geom_aabb(),
    );
    let (xpos, xmat) = (d.geom_xpos(), d.geom_xmat());
    (0..gb.len())
        .filter(|&g| {
            usize::try_from(gb[g]).is_ok_and(|b| b == body)
                && group[g] == 0
                && (ct[g] != 0 || ca[g] != 0)
        })
        .map(|g| {
            let x = xmat[g];
            let rot = Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]);
            Obb {
                center: Point3::from(xpos[g])
                    + rot * Vector3::new(aabb[g][0], aabb[g][1], aabb[g][2]),
                rot,
                half: Vector3::new(aabb[g][3], aabb[g][4], aabb[g][5]),
            }
        })
        .collect()
}

pub(super) fn body_pose(env: &Env, body: usize) -> (Point3<f64>, UnitQuaternion<f64>) {
    let d = env.data();
    let q = d.xquat()[body];
    (
        Point3::from(d.xpos()[body]),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
    )
}

/// The expert's hold on a fixture.
#[derive(Debug, Clone)]
pub(super) struct FixtureHold {
    /// Grasp point in the moving body's frame.
    pub(super) local: Vector3<f64>,
    /// Hand orientation for a front grasp (drawers), else the yawed reference (knobs).
    pub(super) orient: Option<Matrix3<f64>>,
    /// Direction the grasp point moves in as the joint goes towards the goal (drawers).
    pub(super) out: Vector3<f64>,
    /// Joint value, wrist yaw and hand position when the fingers closed (knobs).
    pub(super) start: Option<(f64, f64, Point3<f64>)>,
    /// Stage of a drawer's retreat: 0 backing off the handle, 1 rising, 2 going home.
    pub(super) stage: u8,
    /// Where the hand was when the skill was planned.
    pub(super) home: Point3<f64>,
}

/// Finger span while the fingers go in over and under a drawer's bar (1.6 cm tall): 1.3 cm of air each side,
/// and the lower finger stays clear of the table under a low drawer.
pub(super) const FRONT_OPENING: f64 = 0.05;
/// How far in front of the handle the fingers line up before going in.
pub(super) const STANDOFF: f64 = 0.06;
/// Past-threshold margins: metres for slides, radians for hinges.
pub(super) const MARGIN: (f64, f64) = (0.015, 0.15);

impl ScriptedExpert {
    /// The action of a fixture skill. `settled`/`fingers_still` as in `step`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn articulate(
        &mut self,
        env: &Env,
        obs: &probeact_sim_libero::Observation,
        ee: Point3<f64>,
        r_cur: Matrix3<f64>,
        r_ref: Matrix3<f64>,
        settled: bool,
        fingers_still: bool,
        art: &Articulation,
    ) -> Result<Action, EvalError> {
        let cfg = self.config.clone();
        let j = joint(env, &art.joint)?;
        let t = art
            .goal
            .threshold(&art.category)
            .ok_or_else(|| EvalError::Unsupported {
                policy: "ScriptedExpert",
                what: format!("{:?} of a {}", art.goal, art.category),
            })?;
        let sign = goal_sign(t);
        let target_q = aim(t, if j.hinge { MARGIN.1 } else { MARGIN.0 }, j.range);
        let reached = sign * (j.q - target_q) >= 0.0 || (t.holds(j.q) && self.phase == Phase::Plan);
        let timed_out = self.phase_steps > cfg.phase_timeout;
        let (bpos, brot) = body_pose(env, j.body);
        let hold = self.fixture.clone();
        let grasp = hold.as_ref().map(|h| bpos + brot * h.local);
        let orient = hold
            .as_ref()
            .and_then(|h| h.orient)
            .unwrap_or_else(|| yawed(&r_ref, self.yaw));
        let act = |to: Point3<f64>, vmax: f64, r_des: &Matrix3<f64>, g: f64| -> Action {
            let p = move_towards(&ee, &to, vmax);
            let r = turn_towards(&r_cur, r_des, 1.0);
            [p[0], p[1], p[2], r[0], r[1], r[2], g]
        };
        let still = |g: f64| act(ee, 1.0, &orient, g);
        // The finger span servoed to `w`: the filter moves ~1 cm per action and lags by ~2.
        let span = |w: f64| {
            if obs.gripper_width > w + 0.006 {
                1.0
            } else if obs.gripper_width < w - 0.006 {
                -1.0
            } else {
                0.0
            }
        };
        match self.phase {
            Phase::Plan => {
                if reached {
                    self.next_skill();
                    return Ok(still(-1.0));
                }
                let boxes = body_boxes(env, j.body);
                let c0 = r_ref.column(0).xy();
                let c0 = if c0.norm() > 1e-6 {
                    c0.normalize()
                } else {
                    Vector2::y()
                };
                let h = if j.hinge {
                    if j.axis.z.abs() < 0.9 {
                        return Err(EvalError::Unsupported {
                            policy: "ScriptedExpert",
                            what: format!("turning {}, whose axis is not vertical", art.joint),
                        });
                    }
                    let g = knob_grasp(&boxes, j.anchor, j.axis, cfg.grasp.rim_depth).ok_or_else(
                        || EvalError::Unsupported {
                            policy: "ScriptedExpert",
                            what: format!("turning {}, whose body has no collision box", art.joint),
                        },
                    )?;
                    self.yaw = line_yaw(c0, g.across.xy());
                    FixtureHold {
                        local: brot.inverse() * (g.point - bpos),
                        orient: None,
                        out: Vector3::zeros(),
                        start: None,
                        stage: 0,
                        home: ee,
                    }
                } else {
                    let out = j.axis * sign;
                    if out.z.abs() > 0.3 {
                        return Err(EvalError::Unsupported {
                            policy: "ScriptedExpert",
                            what: format!("sliding {}, whose axis is not horizontal", art.joint),
                        });
                    }
                    // The front is where the drawer opens to, whichever way this goal moves it.
                    let front =
                        j.axis * goal_sign(JointGoal::Open.threshold(&art.category).unwrap_or(t));
                    let g = handle_point(&boxes, front).ok_or_else(|| EvalError::Unsupported {
                        policy: "ScriptedExpert",
                        what: format!("sliding {}, whose body has no collision box", art.joint),
                    })?;
                    self.yaw = line_yaw(c0, front.xy());
                    FixtureHold {
                        local: brot.inverse() * (g - bpos),
                        orient: Some(facing(&yawed(&r_ref, self.yaw), front)),
                        out: front,
                        start: None,
                        stage: 0,
                        home: ee,
                    }
                };
                self.fixture = Some(h);
                self.goto(Phase::Approach);
                Ok(still(-1.0))
            }
            Phase::Approach => {
                let (Some(g), Some(h)) = (grasp, hold) else {
                    self.goto(Phase::Plan);
                    return Ok(still(-1.0));
                };
                let turned = angle_between(&r_cur, &orient) < cfg.yaw_tol * 2.0;
                if h.orient.is_some() {
                    // In front of the handle, high first so the pitched hand clears the table's objects.
                    let pre = g + h.out * STANDOFF;
                    let far = (ee.xy() - pre.xy()).norm() > 0.02;
                    let wp = if far {
                        pre + Vector3::z() * cfg.approach_height
                    } else {
                        pre
                    };
                    if !far && (((ee - pre).norm() < cfg.pos_tol && turned) || timed_out) {
                        self.goto(Phase::Descend);
                    }
                    let wp = self.integrated(ee, wp);
                    Ok(act(wp, 1.0, &orient, span(FRONT_OPENING)))
                } else {
                    let pre = g + Vector3::z() * cfg.approach_height;
                    let wp = if ee.z < pre.z - 0.02 && (ee.xy() - pre.xy()).norm() > 0.02 {
                        Point3::new(ee.x, ee.y, pre.z)
                    } else {
                        pre
                    };
                    let xy_err = (ee.xy() - pre.xy()).norm();
                    if (turned && (xy_err < cfg.pos_tol || (settled && xy_err < 0.015)))
                        || timed_out
                    {
                        self.goto(Phase::Descend);
                    }
                    let wp = self.integrated(ee, wp);
                    Ok(act(wp, 1.0, &orient, -1.0))
                }
            }
            Phase::Descend => {
                let (Some(g), Some(h)) = (grasp, hold) else {
                    self.goto(Phase::Plan);
                    return Ok(still(-1.0));
                };
                let err = (ee - g).norm();
                if err < cfg.fine_tol
                    || (settled && self.phase_steps > 5 && err < 0.015)
                    || timed_out
                {
                    self.goto(Phase::Close);
                }
                let gripper = if h.orient.is_some() {
                    span(FRONT_OPENING)
                } else {
                    -1.0
                };
                let to = self.integrated(ee, g);
                Ok(act(to, cfg.slow, &orient, gripper))
            }
            Phase::Close => {
                let at = *self.hold_at.get_or_insert(grasp.unwrap_or(ee));
                if (self.phase_steps >= cfg.close_steps && fingers_still)
                    || self.phase_steps >= 2 * cfg.close_steps
                {
                    if let Some(h) = self.fixture.as_mut() {
                        h.start = Some((j.q, self.yaw, ee));
                    }
                    self.goto(Phase::Lift);
                }
                let to = self.integrated(ee, at);
                Ok(act(to, cfg.slow, &orient, 1.0))
            }
            // Lift is the fixture skills' actuation: pull, push or turn, holding on.
            Phase::Lift => {
                let (Some(g), Some(h)) = (grasp, hold) else {
                    self.fail_attempt();
                    return Ok(still(-1.0));
                };
                if reached || self.phase_steps > 3 * cfg.phase_timeout {
                    self.goto(Phase::Release);
                    return Ok(still(1.0));
                }
                if (ee - g).norm() > 0.04 {
                    // The hand slipped off the handle or fin.
                    self.fail_attempt();
                    return Ok(still(-1.0));
                }
                match h.start {
                    Some((q0, yaw0, p0)) if j.hinge => {
                        let dq = j.q + sign * 0.3 - q0;
                        self.yaw = yaw0 + dq * j.axis.z.signum();
                        let to = rotate_about(p0, j.anchor, j.axis, dq);
                        Ok(act(to, cfg.slow, &yawed(&r_ref, self.yaw), 1.0))
                    }
                    _ => {
                        // 5 cm ahead at full speed: the drawer's damping (50 N·s/m) sets the pace, not the hand.
                        let to = g + j.axis * sign * 0.05;
                        Ok(act(to, 1.0, &orient, 1.0))
                    }
                }
            }
            Phase::Release => {
                let at = *self.hold_at.get_or_insert(ee);
                if (self.phase_steps >= cfg.open_steps && fingers_still)
                    || self.phase_steps >= 2 * cfg.open_steps
                {
                    self.goto(Phase::Retreat);
                }
                Ok(act(at, cfg.slow, &orient, -1.0))
            }
            Phase::Retreat => {
                // Drawers: back off along the pull direction (the lower finger is under the bar), rise with
                // the fingers turned down again, and go back to where the skill began, so that the next skill's
                // straight approach does not sweep through the open drawer. Knobs: rise.
                let front = hold.as_ref().is_some_and(|h| h.orient.is_some());
                let stage = hold.as_ref().map_or(1, |h| if front { h.stage } else { 1 });
                let home = hold.as_ref().map_or(ee, |h| h.home);
                let (to, r_des) = match (&hold, stage) {
                    (Some(h), 0) => (
                        *self
                            .hold_at
                            .get_or_insert(ee + h.out * (0.5 * cfg.retreat_height)),
                        orient,
                    ),
                    (_, 1) => (
                        *self
                            .hold_at
                            .get_or_insert(ee + Vector3::z() * cfg.approach_height),
                        yawed(&r_ref, self.yaw),
                    ),
                    _ => (
                        Point3::new(home.x, home.y, home.z.max(ee.z)),
                        yawed(&r_ref, self.yaw),
                    ),
                };
                // Near home is enough (the next approach goes on from there), but turned back fully: a pitched wrist
                // left to the next approach can swing the arm into a bad posture.
                let tol = if stage == 2 { 0.03 } else { cfg.pos_tol };
                let there = (ee - to).norm() < tol || timed_out;
                let turned = !front || angle_between(&r_cur, &r_des) < cfg.yaw_tol * 2.0 || timed_out;
                if there && turned && front && stage < 2 {
                    if let Some(h) = self.fixture.as_mut() {
                        h.stage += 1;
                    }
                    self.goto(Phase::Retreat);
                } else if there && turned {
                    if t.holds(j.q) {
                        self.next_skill();
                    } else {
                        self.fail_attempt();
                        if self.phase == Phase::Recover {
                            self.goto(Phase::Plan);
                        }
                    }
                }
                Ok(act(to, 1.0, &r_des, -1.0))
            }
            Phase::Recover => {
                let up = *self
                    .hold_at
                    .get_or_insert(ee + Vector3::z() * cfg.approach_height);
                if ((ee - up).norm() < cfg.pos_tol && self.phase_steps >= cfg.open_steps)
                    || timed_out
                {
                    self.goto(Phase::Plan);
                }
                Ok(act(up, cfg.slow, &orient, -1.0))
            }
            _ => {
                self.goto(Phase::Plan);
                Ok(still(-1.0))
            }
        }
    }
}

#[cfg(test)]
#[path = "fixture_tests.rs"]
mod tests;
