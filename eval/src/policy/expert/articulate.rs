//! The fixture skills' controller (see [`super::fixture`] for the geometry): plan the grasp of the handle or
//! fin, approach (in front of a handle, pitched; above a fin), go in, close, drive the joint past LIBERO's
//! threshold, let go and retreat, re-planning on a slip as the pick-and-place does.

use super::config::{ExpertConfig, Phase};
use super::control::{angle_between, move_towards, turn_towards, yawed};
use super::fixture::{
    aim, axis_reach, body_boxes, body_pose, door_push_point, facing, goal_sign, handle_point,
    joint, knob_grasp, line_yaw, push_point, rotate_about, tilted, Articulation, Joint, JointGoal,
    DOOR_REACH,
};
use super::geometry::Obb;
use super::ScriptedExpert;
use crate::error::EvalError;
use crate::policy::Action;
use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector2, Vector3};
use probeact_sim_libero::catalog::Threshold;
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
    /// A push, not a grasp: the closed fingers point at the handle and push the drawer shut
    /// ([`push_shut_hold`]).
    pub(super) push: bool,
}

/// Finger span while the fingers go in over and under a drawer's bar (1.6 cm tall): 1.3 cm of air each side,
/// and the lower finger stays clear of the table under a low drawer.
pub(super) const FRONT_OPENING: f64 = 0.05;
/// How far in front of the handle the fingers line up before going in.
pub(super) const STANDOFF: f64 = 0.06;
/// How near the standoff point (and the retreat's back-off and rise points) is near enough, metres: they are
/// points passed through, not grasps; at the 8 mm of [`ExpertConfig::pos_tol`] the hand spent ~10 actions
/// settling at each (libero_goal task 3, the top drawer opened before the bowl goes in: 24 → 35 of 50 with
/// these and the handle's descent tolerance, 2026-12-22, `results/expert-2026-12-22/`).
pub(super) const PASS_TOL: (f64, f64) = (0.015, 0.02);
/// Past-threshold margins: metres for slides, radians for hinges.
pub(super) const MARGIN: (f64, f64) = (0.015, 0.15);
/// Air between the closed fingers and the handle's front when a push begins.
pub(super) const PUSH_GAP: f64 = 0.02;
/// Pitch of the hand pushing a drawer shut (45°: the fingertips then lead the palm's lower edge by ~1.3 cm
/// along the push; upright the palm leads by 2 cm).
pub(super) const PUSH_TILT: f64 = std::f64::consts::FRAC_PI_4;
/// Grip-site depth below a door's top when the closed fingers swing it (the palm, 3.9 cm above the site,
/// then passes 9 mm over the door and its handle).
pub(super) const DOOR_DEPTH: f64 = 0.03;
/// How far ahead of the door the hand is aimed while swinging it, radians about the hinge (~5 cm at the
/// panel's middle).
pub(super) const DOOR_LEAD: f64 = 0.3;

/// Everything one action of a fixture skill is decided from, read once at the start of the call (so every
/// phase sees the hold, the wrist orientation and the joint as they were before this action changed them).
struct FixtureStep<'a> {
    cfg: ExpertConfig,
    art: &'a Articulation,
    j: Joint,
    /// LIBERO's threshold for the goal.
    t: Threshold,
    /// +1 if the goal lies towards larger joint values, else −1.
    sign: f64,
    /// The joint is past the aim (or already satisfies the goal before anything was planned).
    reached: bool,
    timed_out: bool,
    bpos: Point3<f64>,
    brot: UnitQuaternion<f64>,
    hold: Option<FixtureHold>,
    /// The grasp point in the world now (it moves with the body).
    grasp: Option<Point3<f64>>,
    /// The hand orientation the skill holds (the hold's, else the yawed reference).
    orient: Matrix3<f64>,
    ee: Point3<f64>,
    r_cur: Matrix3<f64>,
    r_ref: Matrix3<f64>,
    settled: bool,
    fingers_still: bool,
    gripper_width: f64,
}

/// A planned hold: grasp point (world), hand orientation (drawers), pull direction (drawers), wrist yaw.
type Hold = (Point3<f64>, Option<Matrix3<f64>>, Vector3<f64>, f64);

impl FixtureStep<'_> {
    /// An action towards `to` at most `vmax`, turning towards `r_des`, with gripper command `g`.
    fn act(&self, to: Point3<f64>, vmax: f64, r_des: &Matrix3<f64>, g: f64) -> Action {
        let p = move_towards(&self.ee, &to, vmax);
        let r = turn_towards(&self.r_cur, r_des, 1.0);
        [p[0], p[1], p[2], r[0], r[1], r[2], g]
    }

    /// Stay where the hand is, in the skill's orientation.
    fn still(&self, g: f64) -> Action {
        self.act(self.ee, 1.0, &self.orient, g)
    }

    /// The finger span servoed to `w`: the filter moves ~1 cm per action and lags by ~2.
    fn span(&self, w: f64) -> f64 {
        if self.gripper_width > w + 0.006 {
            1.0
        } else if self.gripper_width < w - 0.006 {
            -1.0
        } else {
            0.0
        }
    }
}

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
        let j = joint(env, &art.joint)?;
        let t = art
            .goal
            .threshold(&art.category)
            .ok_or_else(|| unsupported(format!("{:?} of a {}", art.goal, art.category)))?;
        let sign = goal_sign(t);
        let target_q = aim(t, if j.hinge { MARGIN.1 } else { MARGIN.0 }, j.range);
        let reached = sign * (j.q - target_q) >= 0.0 || (t.holds(j.q) && self.phase == Phase::Plan);
        let (bpos, brot) = body_pose(env, j.body);
        let hold = self.fixture.clone();
        let s = FixtureStep {
            cfg: self.config.clone(),
            art,
            t,
            sign,
            reached,
            timed_out: self.phase_steps > self.config.phase_timeout,
            bpos,
            brot,
            grasp: hold.as_ref().map(|h| bpos + brot * h.local),
            orient: hold
                .as_ref()
                .and_then(|h| h.orient)
                .unwrap_or_else(|| yawed(&r_ref, self.yaw)),
            hold,
            j,
            ee,
            r_cur,
            r_ref,
            settled,
            fingers_still,
            gripper_width: obs.gripper_width,
        };
        Ok(match self.phase {
            Phase::Plan => self.plan_fixture(env, &s)?,
            Phase::Approach => self.approach_fixture(&s),
            Phase::Descend => self.descend_to_fixture(&s),
            Phase::Close => self.close_on_fixture(&s),
            Phase::Lift => self.actuate(&s),
            Phase::Release => self.release_fixture(&s),
            Phase::Retreat => self.retreat_from_fixture(&s),
            Phase::Recover => self.recover_from_fixture(&s),
            _ => {
                self.goto(Phase::Plan);
                s.still(-1.0)
            }
        })
    }

    /// The point this phase holds to, fixed at its first action.
    fn pin(&mut self, p: Point3<f64>) -> Point3<f64> {
        *self.hold_at.get_or_insert(p)
    }

    /// Plan: done already if the joint is there; else where to take the handle or fin, from the body's boxes.
    fn plan_fixture(&mut self, env: &Env, s: &FixtureStep) -> Result<Action, EvalError> {
        if s.reached {
            self.next_skill();
            return Ok(s.still(-1.0));
        }
        let boxes = body_boxes(env, s.j.body);
        let c0 = s
            .r_ref
            .column(0)
            .xy()
            .try_normalize(1e-6)
            .unwrap_or_else(Vector2::y);
        let door = s.j.hinge && axis_reach(&boxes, s.j.anchor, s.j.axis) > DOOR_REACH;
        let push = door || (!s.j.hinge && s.art.goal == JointGoal::Close);
        let (point, orient, out, yaw) = if door {
            door_hold(s, &boxes, c0)?
        } else if s.j.hinge {
            knob_hold(s, &boxes, c0)?
        } else if push {
            push_shut_hold(s, &boxes, c0)?
        } else {
            handle_hold(s, &boxes, c0)?
        };
        self.yaw = yaw;
        self.fixture = Some(FixtureHold {
            local: s.brot.inverse() * (point - s.bpos),
            orient,
            out,
            start: None,
            stage: 0,
            home: s.ee,
            push,
        });
        self.goto(Phase::Approach);
        Ok(s.still(-1.0))
    }

    /// Approach: line up in front of a handle (pitched, fingers at the bar's opening) or above a fin.
    fn approach_fixture(&mut self, s: &FixtureStep) -> Action {
        let (Some(g), Some(h)) = (s.grasp, s.hold.as_ref()) else {
            self.goto(Phase::Plan);
            return s.still(-1.0);
        };
        let cfg = &s.cfg;
        let ee = s.ee;
        let turned = angle_between(&s.r_cur, &s.orient) < cfg.yaw_tol * 2.0;
        if h.orient.is_some() {
            // In front of the handle, high first so the pitched hand clears the table's objects.
            let pre = g + h.out * STANDOFF;
            let far = (ee.xy() - pre.xy()).norm() > 0.02;
            let wp = if far {
                pre + Vector3::z() * cfg.approach_height
            } else {
                pre
            };
            if !far && (((ee - pre).norm() < PASS_TOL.0 && turned) || s.timed_out) {
                self.goto(Phase::Descend);
            }
            let wp = self.integrated(ee, wp);
            let g = if h.push { 1.0 } else { s.span(FRONT_OPENING) };
            s.act(wp, 1.0, &s.orient, g)
        } else {
            let pre = g + Vector3::z() * cfg.approach_height;
            let wp = if ee.z < pre.z - 0.02 && (ee.xy() - pre.xy()).norm() > 0.02 {
                Point3::new(ee.x, ee.y, pre.z)
            } else {
                pre
            };
            let xy_err = (ee.xy() - pre.xy()).norm();
            if (turned && (xy_err < cfg.pos_tol || (s.settled && xy_err < 0.015))) || s.timed_out {
                self.goto(Phase::Descend);
            }
            let wp = self.integrated(ee, wp);
            s.act(wp, 1.0, &s.orient, if h.push { 1.0 } else { -1.0 })
        }
    }

    /// Descend: slowly onto the grasp point, the fingers still held open around a handle's bar.
    fn descend_to_fixture(&mut self, s: &FixtureStep) -> Action {
        let (Some(g), Some(h)) = (s.grasp, s.hold.as_ref()) else {
            self.goto(Phase::Plan);
            return s.still(-1.0);
        };
        let cfg = &s.cfg;
        let err = (s.ee - g).norm();
        // A drawer's bar sits between fingers held 5 cm apart: the waypoint tolerance does; a fin needs the
        // fine one.
        let tol = if h.orient.is_some() {
            cfg.pos_tol
        } else {
            cfg.fine_tol
        };
        if err < tol || (s.settled && self.phase_steps > 5 && err < 0.015) || s.timed_out {
            if h.push {
                // Nothing to close on: the closed fingers push from here.
                if let Some(h) = self.fixture.as_mut() {
                    h.start = Some((s.j.q, self.yaw, s.ee));
                }
                self.goto(Phase::Lift);
            } else {
                self.goto(Phase::Close);
            }
        }
        let gripper = if h.push {
            1.0
        } else if h.orient.is_some() {
            s.span(FRONT_OPENING)
        } else {
            -1.0
        };
        let to = self.integrated(s.ee, g);
        s.act(to, cfg.slow, &s.orient, gripper)
    }

    /// Close: hold the hand on the grasp point until the fingers stop, then note where the joint started.
    fn close_on_fixture(&mut self, s: &FixtureStep) -> Action {
        let cfg = &s.cfg;
        let at = self.pin(s.grasp.unwrap_or(s.ee));
        if (self.phase_steps >= cfg.close_steps && s.fingers_still)
            || self.phase_steps >= 2 * cfg.close_steps
        {
            if let Some(h) = self.fixture.as_mut() {
                h.start = Some((s.j.q, self.yaw, s.ee));
            }
            self.goto(Phase::Lift);
        }
        let to = self.integrated(s.ee, at);
        s.act(to, cfg.slow, &s.orient, 1.0)
    }

    /// Actuate: drive the joint past the threshold (turn about a knob's axis, pull or push a drawer), or
    /// start over if the hand slipped off.
    fn actuate(&mut self, s: &FixtureStep) -> Action {
        let (Some(g), Some(h)) = (s.grasp, s.hold.as_ref()) else {
            self.fail_attempt();
            return s.still(-1.0);
        };
        let cfg = &s.cfg;
        if s.reached || self.phase_steps > 3 * cfg.phase_timeout {
            self.goto(Phase::Release);
            return s.still(1.0);
        }
        let j = &s.j;
        if h.push && j.hinge {
            // A door: the hand's target swings ahead of the door about the hinge. A door pushed swings on
            // ahead of the hand (its damping is light); that is no slip, the hand follows it.
            let to = rotate_about(g, j.anchor, j.axis, s.sign * DOOR_LEAD);
            return s.act(to, cfg.slow, &s.orient, 1.0);
        }
        if (s.ee - g).norm() > 0.04 {
            // The hand slipped off the handle or fin.
            self.fail_attempt();
            return s.still(-1.0);
        }
        if h.push {
            // Towards the cabinet along the joint at the handle's height, 5 cm ahead of the hand.
            let ahead = -h.out * 0.05;
            let to = Point3::new(s.ee.x + ahead.x, s.ee.y + ahead.y, g.z);
            return s.act(to, cfg.slow, &s.orient, 1.0);
        }
        match h.start {
            Some((q0, yaw0, p0)) if j.hinge => {
                let dq = j.q + s.sign * 0.3 - q0;
                self.yaw = yaw0 + dq * j.axis.z.signum();
                let to = rotate_about(p0, j.anchor, j.axis, dq);
                s.act(to, cfg.slow, &yawed(&s.r_ref, self.yaw), 1.0)
            }
            _ => {
                // 5 cm ahead at full speed: the drawer's damping (50 N·s/m) sets the pace, not the hand.
                let to = g + j.axis * s.sign * 0.05;
                s.act(to, 1.0, &s.orient, 1.0)
            }
        }
    }

    /// Release: open the fingers where the hand is, until they stop.
    fn release_fixture(&mut self, s: &FixtureStep) -> Action {
        let cfg = &s.cfg;
        let at = self.pin(s.ee);
        if s.hold.as_ref().is_some_and(|h| h.push) {
            self.goto(Phase::Retreat);
            return s.act(at, cfg.slow, &s.orient, 1.0);
        }
        if (self.phase_steps >= cfg.open_steps && s.fingers_still)
            || self.phase_steps >= 2 * cfg.open_steps
        {
            self.goto(Phase::Retreat);
        }
        s.act(at, cfg.slow, &s.orient, -1.0)
    }

    /// Retreat: get clear of the fixture, then check the goal: on to the next skill, or another attempt.
    fn retreat_from_fixture(&mut self, s: &FixtureStep) -> Action {
        // Drawers: back off along the pull direction (the lower finger is under the bar), rise with
        // the fingers turned down again, and go back to where the skill began, so that the next skill's
        // straight approach does not sweep through the open drawer. Knobs: rise.
        let (cfg, ee, hold) = (&s.cfg, s.ee, &s.hold);
        let front = hold.as_ref().is_some_and(|h| h.orient.is_some());
        let stage = hold.as_ref().map_or(1, |h| if front { h.stage } else { 1 });
        let home = hold.as_ref().map_or(ee, |h| h.home);
        let (to, r_des) = match (hold, stage) {
            (Some(h), 0) => (self.pin(ee + h.out * (0.5 * cfg.retreat_height)), s.orient),
            (_, 1) => (
                self.pin(ee + Vector3::z() * cfg.approach_height),
                yawed(&s.r_ref, self.yaw),
            ),
            _ => (
                Point3::new(home.x, home.y, home.z.max(ee.z)),
                yawed(&s.r_ref, self.yaw),
            ),
        };
        // Near home is enough (the next approach goes on from there), but turned back fully: a pitched wrist
        // left to the next approach can swing the arm into a bad posture.
        let tol = if stage == 2 { 0.03 } else { PASS_TOL.1 };
        let there = (ee - to).norm() < tol || s.timed_out;
        let turned = !front || angle_between(&s.r_cur, &r_des) < cfg.yaw_tol * 2.0 || s.timed_out;
        if there && turned && front && stage < 2 {
            if let Some(h) = self.fixture.as_mut() {
                h.stage += 1;
            }
            self.goto(Phase::Retreat);
        } else if there && turned {
            if s.t.holds(s.j.q) {
                self.next_skill();
            } else {
                self.fail_attempt();
                if self.phase == Phase::Recover {
                    self.goto(Phase::Plan);
                }
            }
        }
        s.act(to, 1.0, &r_des, -1.0)
    }

    /// Recover: rise clear of the fixture before planning again.
    fn recover_from_fixture(&mut self, s: &FixtureStep) -> Action {
        let cfg = &s.cfg;
        let up = self.pin(s.ee + Vector3::z() * cfg.approach_height);
        if ((s.ee - up).norm() < cfg.pos_tol && self.phase_steps >= cfg.open_steps) || s.timed_out {
            self.goto(Phase::Plan);
        }
        s.act(up, cfg.slow, &s.orient, -1.0)
    }
}

/// A knob's grasp point across its fin and the wrist yaw (the knob must turn about the vertical).
fn knob_hold(s: &FixtureStep, boxes: &[Obb], c0: Vector2<f64>) -> Result<Hold, EvalError> {
    let (j, no) = (&s.j, |why| {
        unsupported(format!("turning {}, {why}", s.art.joint))
    });
    if j.axis.z.abs() < 0.9 {
        return Err(no("whose axis is not vertical"));
    }
    let g = knob_grasp(boxes, j.anchor, j.axis, s.cfg.grasp.rim_depth)
        .ok_or_else(|| no("whose body has no collision box"))?;
    Ok((g.point, None, Vector3::zeros(), line_yaw(c0, g.across.xy())))
}

/// Where the closed fingers, upright, stand to swing a door about its vertical hinge towards the goal
/// ([`door_push_point`]), the closing axis along the panel (the palm's 20 cm then lie along the door, over it),
/// the direction the door is pushed in and the wrist yaw. Only towards `Close`: a shut door would first need
/// its handle pulled.
fn door_hold(s: &FixtureStep, boxes: &[Obb], c0: Vector2<f64>) -> Result<Hold, EvalError> {
    let (j, no) = (&s.j, |why| {
        unsupported(format!("swinging the door of {}, {why}", s.art.joint))
    });
    if j.axis.z.abs() < 0.9 {
        return Err(no("whose hinge is not vertical"));
    }
    if s.art.goal != JointGoal::Close {
        return Err(no("which only closing is done for"));
    }
    let (point, n, u) = door_push_point(boxes, j.anchor, j.axis, s.sign, PUSH_GAP, DOOR_DEPTH)
        .ok_or_else(|| no("whose body has no collision box"))?;
    Ok((point, None, n, line_yaw(c0, u.xy())))
}

/// A drawer's handle, the pitched hand facing it, the pull direction and the wrist yaw (the drawer must
/// slide horizontally).
fn handle_hold(s: &FixtureStep, boxes: &[Obb], c0: Vector2<f64>) -> Result<Hold, EvalError> {
    let (j, no) = (&s.j, |why| {
        unsupported(format!("sliding {}, {why}", s.art.joint))
    });
    if (j.axis * s.sign).z.abs() > 0.3 {
        return Err(no("whose axis is not horizontal"));
    }
    // The front is where the drawer opens to, whichever way this goal moves it.
    let front = j.axis * goal_sign(JointGoal::Open.threshold(&s.art.category).unwrap_or(s.t));
    let g = handle_point(boxes, front).ok_or_else(|| no("whose body has no collision box"))?;
    let yaw = line_yaw(c0, front.xy());
    Ok((g, Some(facing(&yawed(&s.r_ref, yaw), front)), front, yaw))
}

/// Where the closed fingers stand to push a drawer shut: pointing down and into the cabinet (the hand
/// pitched by [`PUSH_TILT`]), their tips [`PUSH_GAP`] in front of the handle (the box reaching farthest
/// towards where the drawer opens to), at its height. Upright, the forearm meets the cabinet's top before a
/// low drawer is in; pitched 90° as for pulling, it meets what stands behind the open drawer (libero_10's
/// bottom drawer and wine rack, 2026-12-21). Returns the grip site's point, the orientation, the opening
/// direction and the wrist yaw.
fn push_shut_hold(s: &FixtureStep, boxes: &[Obb], c0: Vector2<f64>) -> Result<Hold, EvalError> {
    let (j, no) = (&s.j, |why| {
        unsupported(format!("pushing {} shut, {why}", s.art.joint))
    });
    let front = j.axis * goal_sign(JointGoal::Open.threshold(&s.art.category).unwrap_or(s.t));
    if front.z.abs() > 0.3 {
        return Err(no("whose axis is not horizontal"));
    }
    let front = Vector3::new(front.x, front.y, 0.0).normalize();
    let point =
        push_point(boxes, front, PUSH_GAP).ok_or_else(|| no("whose body has no collision box"))?;
    // The closing axis along the front: the palm's narrow side, not its 20 cm length, leads the push.
    let yaw = line_yaw(c0, Vector2::new(-front.y, front.x));
    let orient = tilted(&yawed(&s.r_ref, yaw), front, PUSH_TILT);
    Ok((point, Some(orient), front, yaw))
}

/// The expert cannot do `what`.
fn unsupported(what: String) -> EvalError {
    EvalError::Unsupported {
        policy: "ScriptedExpert",
        what,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use crate::policy::expert::scene::{self, Skill};
    use probeact_sim_libero::{DataPaths, EnvConfig, Suite};

    fn microwave_task() -> Env {
        let mut env = Env::new(
            &DataPaths::from_env(),
            Suite::Ten,
            "KITCHEN_SCENE6_put_the_yellow_and_white_mug_in_the_microwave_and_close_it",
            EnvConfig::default(),
        )
        .unwrap();
        env.reset(0, crate::episode::episode_seed(7, env.task.index, 0))
            .unwrap();
        env
    }

    #[test]
    fn the_mug_goes_in_sideways_and_the_door_is_closed_after() {
        let env = microwave_task();
        let skills = scene::skills_for(&env, &env.goal_atoms()).unwrap();
        assert!(
            matches!(&skills[..], [Skill::Insert { object, site, .. }, Skill::Articulate(a)]
                if object == "white_yellow_mug_1"
                    && site == "microwave_1_heating_region"
                    && a.goal == JointGoal::Close
                    && a.category == "microwave"),
            "{skills:?}"
        );
    }

    /// What the insert skill and the door push rely on, over all 50 init states of libero_10 task 9 (after
    /// the reset, before the settle): the door open (LIBERO's test: q < −1.3; here −2.06 to −1.32), and the
    /// mug's handle towards the opening's side (−y: the mug turned −90°). Inits 11 and 25, the two the
    /// expert fails, have doors among the least open (q > −1.34).
    #[test]
    fn every_init_of_the_microwave_task_starts_with_the_door_open_and_the_handle_out() {
        let mut env = microwave_task();
        for init in 0..50 {
            env.reset(init, crate::episode::episode_seed(7, env.task.index, init))
                .unwrap();
            let q = joint(&env, "microwave_1_microjoint").unwrap().q;
            assert!((-2.07..-1.32).contains(&q), "init {init}: {q}");
            if init == 11 || init == 25 {
                assert!(q > -1.34, "init {init}: {q}");
            }
            let mug = scene::instance(&env, "white_yellow_mug_1").unwrap();
            let handle = mug.rot * Vector3::x();
            assert!(handle.y < -0.999, "init {init}: {handle:?}");
        }
    }

    /// Seen on libero_10 task 9 (2026-12-22): the microwave's door, once pushed, swings on ahead of the hand
    /// (its damping is 0.5 N·m·s/rad); the hand, more than 4 cm from its contact point, took that for a slip,
    /// rose and planned again, three times in init 0 (the door shut at action 348 instead of 237). A door
    /// push follows the door instead.
    #[test]
    fn regression_a_door_that_swings_ahead_of_the_hand_is_no_slip() {
        let env = microwave_task();
        let skills = scene::skills_for(&env, &env.goal_atoms()).unwrap();
        let close = skills
            .iter()
            .position(|s| matches!(s, Skill::Articulate(_)))
            .unwrap();
        let mut expert = ScriptedExpert {
            skills: Some(skills),
            current: close,
            ..Default::default()
        };
        let obs = env.observation();
        expert.step(&env, &obs).unwrap();
        assert_eq!(expert.phase(), Phase::Approach);
        let hold = expert.fixture.clone().unwrap();
        assert!(hold.push && hold.orient.is_none());
        // Pushing, with the hand where the episode began: some 25 cm from the point it pushes from.
        let (bpos, brot) = {
            let j = joint(&env, "microwave_1_microjoint").unwrap();
            body_pose(&env, j.body)
        };
        let g = bpos + brot * hold.local;
        assert!((Point3::from(obs.eef_pos) - g).norm() > 0.1);
        expert.phase = Phase::Lift;
        let a = expert.step(&env, &obs).unwrap();
        assert_eq!(expert.phase(), Phase::Lift, "no new attempt");
        assert_eq!(expert.attempts, 0);
        // The hand heads for the door, the fingers closed.
        let to = Vector3::new(a[0], a[1], a[2]);
        assert!(to.dot(&(g - Point3::from(obs.eef_pos))) > 0.0 && a[6] > 0.0);
    }
}
