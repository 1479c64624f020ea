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

use super::geometry::Obb;
use crate::error::EvalError;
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

#[cfg(test)]
#[path = "fixture_tests.rs"]
mod tests;
