//! The fixture skills' controller (see [`super::fixture`] for the geometry): plan the grasp of the handle or
//! fin, approach (in front of a handle, pitched; above a fin), go in, close, drive the joint past LIBERO's
//! threshold, let go and retreat, re-planning on a slip as the pick-and-place does.

use super::config::Phase;
use super::control::{angle_between, move_towards, turn_towards, yawed};
use super::fixture::{
    aim, body_boxes, body_pose, facing, goal_sign, handle_point, joint, knob_grasp, line_yaw,
    rotate_about, Articulation, JointGoal,
};
use super::ScriptedExpert;
use crate::error::EvalError;
use crate::policy::Action;
use nalgebra::{Matrix3, Point3, Vector2, Vector3};
use probeact_sim_libero::Env;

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
                let turned =
                    !front || angle_between(&r_cur, &r_des) < cfg.yaw_tol * 2.0 || timed_out;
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
