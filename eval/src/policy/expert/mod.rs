//! [`ScriptedExpert`]: privileged-state pick-and-place on LIBERO's OSC_POSE action space.
//!
//! For each goal atom `On(a, b)` / `In(a, site)` the expert runs the phases approach (above the grasp, wrist
//! turned), descend, close, lift (so the held object clears everything on its way by
//! [`ExpertConfig::carry_clearance`]), carry (closed loop on the object's position, not the hand's), lower
//! (until the object is [`ExpertConfig::release_gap`] above the target surface), open and retreat. Grasps come
//! from the object's collision geometry ([`grasp::plan`]); the target surface from the target's geometry under
//! the drop point. A failed grasp (the object did not rise with the hand) or a drop re-plans, up to
//! [`ExpertConfig::max_attempts`] times.
//!
//! It reads the simulator directly ([`Policy::act_privileged`], whose world must be a sim-libero [`Env`]),
//! returns one action per call, and can be made to fail on purpose with an [`ExpertFault`].
//!
//! The goal suite's fixture atoms (`Open`/`Close` of a drawer region, `TurnOn`/`TurnOff` of a stove) are
//! [`fixture`] skills: handle or knob fin and motion direction come from the joint (`xaxis`, `xanchor`, range)
//! and the moving body's collision boxes, the stop from LIBERO's own threshold; `In(a, drawer region)` first
//! opens the drawer ([`scene::skills_for`]); `Close` of a drawer pushes it shut with the closed fingers, the
//! hand pitched 45° (`articulate`). An `On(a, region)` atom that the instruction's plan reads as a push
//! (`push the plate to the front of the stove`) is the push skill (`push`): the closed fingers slide the
//! object there without lifting it, from inside a dish against its far wall, else from behind.
//!
//! `In(a, region)` where the region lies under a roof with one open side (the microwave's heating region) is the
//! insert skill ([`insert`]): the hand, pitched, takes the part of the object facing the opening and slides it
//! in level behind where the closed door will be; `Close` of a hinged door swings it shut with the closed fingers
//! (`articulate`).
//!
//! An object that a later step picks and that a drawer, once open, would stand over (libero_goal's bowl
//! under the top drawer) is first pushed out of the drawer's sweep, while the drawer is still shut (`clear`,
//! with the push skill's control).
//!
//! The goal atoms are worked through in the order of the instruction's plan ([`order`], from
//! `probeact_taskparse`), so `put the bowl in the bottom drawer and close it` closes the drawer last although
//! its BDDL goal lists `Close` first. `On(a, region)` goes to the region's centre, or to the free spot nearest
//! it when something already stands there (the second moka pot on the stove).
//!
//! The grasp is chosen for the place too ([`grasp::plan_for`]): the palm must have room over what stands
//! where the object is let go, not only at the pick. The approach goes over what stands on its way
//! (`world::travel_waypoint`) instead of straight down to the pre-grasp point, and a drop that leaves the
//! object where it was going counts as done.
//!
//! Measured success per suite and task, libero_goal's fixture tasks included, is in `eval/README.md`.

mod articulate;
mod clear;
mod config;
pub mod control;
pub mod fixture;
pub mod geometry;
pub mod grasp;
pub mod insert;
pub mod order;
mod push;
pub mod scene;
mod world;

pub use config::{ExpertConfig, ExpertFault, MemoryTrap, Phase};

use crate::error::EvalError;
use crate::policy::PolicyError;
use crate::policy::{Action, Observation, Policy, PolicyOutput, Privileged};
use control::{angle_between, move_towards, turn_towards, yawed};
use geometry::Shape;
use grasp::{Grasp, HandBox};
use nalgebra::{Matrix3, Point3, Quaternion, UnitQuaternion, Vector2, Vector3};
use probeact_sim_libero::Env;
use scene::{PlaceTarget, Skill};
use world::{corridor_top, footprint, hand_box, place_point};

struct Held {
    /// Carry height of the grip site.
    z_carry: f64,
    /// Horizontal distance to the target when the carry began (for the premature-release fault).
    carry_dist: f64,
    /// How far the object's bottom hangs below the grip site.
    hang: f64,
}

/// The scripted expert.
pub struct ScriptedExpert {
    config: ExpertConfig,
    skills: Option<Vec<Skill>>,
    current: usize,
    phase: Phase,
    phase_steps: usize,
    attempts: usize,
    reference: Option<Matrix3<f64>>,
    hand: Option<HandBox>,
    grasp: Option<(Grasp, Vector3<f64>)>,
    yaw: f64,
    held: Option<Held>,
    hold_at: Option<Point3<f64>>,
    prev_ee: Option<Point3<f64>>,
    prev_width: Option<f64>,
    bias: Vector3<f64>,
    faulted: bool,
    fixture: Option<articulate::FixtureHold>,
    push_hold: Option<push::PushHold>,
    insert_hold: Option<insert::InsertHold>,
    trap: TrapState,
}

/// Where the memory-trap fault ([`MemoryTrap`]) stands in the current pick.
#[derive(Debug, Clone, Default)]
struct TrapState {
    /// The memorised point of this pick (world frame), once drawn.
    point: Option<Point3<f64>>,
    /// The expert gave up on it and aims at the object it sees.
    escaped: bool,
    /// The nearest the hand has come to its waypoint since progress was last made.
    best: f64,
    /// Actions since then.
    stalled: usize,
    /// The waypoint progress is measured to (a jump of more than 1 cm restarts the count).
    waypoint: Option<Point3<f64>>,
    /// Picks of this episode on which the expert fell back to the true object.
    escapes: usize,
}

impl ScriptedExpert {
    /// An expert with `config`.
    pub fn new(config: ExpertConfig) -> Self {
        Self {
            config,
            skills: None,
            current: 0,
            phase: Phase::Plan,
            phase_steps: 0,
            attempts: 0,
            reference: None,
            hand: None,
            grasp: None,
            yaw: 0.0,
            held: None,
            hold_at: None,
            prev_ee: None,
            prev_width: None,
            bias: Vector3::zeros(),
            faulted: false,
            fixture: None,
            push_hold: None,
            insert_hold: None,
            trap: TrapState::default(),
        }
    }

    /// How many times in this episode the memory-trap expert gave up on its memorised point and went for the
    /// object ([`MemoryTrap`]; 0 without that fault).
    pub fn trap_escapes(&self) -> usize {
        self.trap.escapes
    }

    /// The memorised point of the current pick, while the memory-trap expert still aims at it.
    pub fn memorised_point(&self) -> Option<Point3<f64>> {
        self.trap.point.filter(|_| !self.trap.escaped)
    }

    /// Memory trap: a phase that timed out more than 1.5 cm short of `waypoint` on the way to the memorised
    /// point is a failure to make progress too, so the expert gives up on the point rather than closing
    /// wherever the timeout found it (a hand sliding around a barrier keeps gaining a few millimetres, and
    /// before this rule the timeout closed it beside the zone; the chain issue's tuning run, 2026-12-20).
    fn trap_timed_out(&mut self, ee: Point3<f64>, waypoint: Point3<f64>) -> bool {
        if self.memorised_point().is_none() || (ee - waypoint).norm() <= 0.015 {
            return false;
        }
        self.trap.escaped = true;
        self.trap.escapes += 1;
        true
    }

    /// Memory trap: counts an action without progress towards `waypoint`; true once the expert gives up on
    /// the memorised point (then the pick is planned again, on the object).
    fn trap_stalled(&mut self, ee: Point3<f64>, waypoint: Point3<f64>) -> bool {
        let Some(ExpertFault::MemoryTrap(trap)) = self.config.fault else {
            return false;
        };
        if self.memorised_point().is_none() {
            return false;
        }
        let d = (ee - waypoint).norm();
        let moved = self
            .trap
            .waypoint
            .is_none_or(|w| (w - waypoint).norm() > 0.01);
        if moved {
            self.trap.waypoint = Some(waypoint);
        }
        if d < self.trap.best - trap.progress_tol || self.phase_steps <= 1 || moved {
            self.trap.best = d;
            self.trap.stalled = 0;
            return false;
        }
        self.trap.stalled += 1;
        if self.trap.stalled >= trap.stall_actions && d > 0.015 {
            self.trap.escaped = true;
            self.trap.escapes += 1;
            return true;
        }
        false
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Index of the skill being executed (= number of skills done; a goal atom `In(a, drawer)` is preceded
    /// by opening the drawer).
    pub fn skill_index(&self) -> usize {
        self.current
    }

    /// The grasp being executed, if one is planned.
    pub fn grasp(&self) -> Option<Grasp> {
        self.grasp.as_ref().map(|(g, _)| *g)
    }

    /// The options.
    pub fn config(&self) -> &ExpertConfig {
        &self.config
    }

    fn goto(&mut self, phase: Phase) {
        self.phase = phase;
        self.phase_steps = 0;
        self.hold_at = None;
        // The hand must not sag back while the fingers close: the descent's integral carries over.
        if phase != Phase::Close {
            self.bias = Vector3::zeros();
        }
    }

    /// `target` corrected by an integral of the remaining error near it: the OSC's null-space posture torque
    /// and an outstretched arm leave ~1 cm of steady-state error, which a rim grasp cannot afford.
    fn integrated(&mut self, ee: Point3<f64>, target: Point3<f64>) -> Point3<f64> {
        let err = target - ee;
        if err.norm() < 0.03 {
            self.bias += err * 0.5;
            let n = self.bias.norm();
            if n > 0.03 {
                self.bias *= 0.03 / n;
            }
        }
        target + self.bias
    }

    fn fail_attempt(&mut self) {
        self.attempts += 1;
        self.held = None;
        self.grasp = None;
        self.fixture = None;
        self.push_hold = None;
        self.insert_hold = None;
        self.goto(if self.attempts >= self.config.max_attempts {
            Phase::Done
        } else {
            Phase::Recover
        });
    }

    /// On to the next skill.
    fn next_skill(&mut self) {
        self.current += 1;
        self.attempts = 0;
        self.fixture = None;
        self.push_hold = None;
        self.insert_hold = None;
        self.trap = TrapState {
            escapes: self.trap.escapes,
            ..TrapState::default()
        };
        self.goto(Phase::Plan);
    }

    /// One action from the privileged state.
    fn step(
        &mut self,
        env: &Env,
        obs: &probeact_sim_libero::Observation,
    ) -> Result<Action, EvalError> {
        let ee = Point3::from(obs.eef_pos);
        let q = obs.eef_quat;
        let r_cur = *UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
            .to_rotation_matrix()
            .matrix();
        let r_ref = *self.reference.get_or_insert(r_cur);
        // Settled: the hand moved less than 1.5 mm during the last action (the controller has converged as far
        // as it will, e.g. at the edge of the workspace).
        let settled = self.prev_ee.is_some_and(|p| (p - ee).norm() < 0.0015);
        self.prev_ee = Some(ee);
        // The fingers lag their command by ~2 actions; a grasp is made once they stop moving.
        let fingers_still = self
            .prev_width
            .is_some_and(|w| (w - obs.gripper_width).abs() < 0.0004);
        self.prev_width = Some(obs.gripper_width);
        if self.skills.is_none() {
            self.skills = Some(scene::skills_for(env, &env.goal_atoms())?);
        }
        let skill = match self.skills.as_ref().and_then(|s| s.get(self.current)) {
            Some(s) => s.clone(),
            None => {
                self.phase = Phase::Done;
                return Ok(self.hold(ee, r_cur, r_ref, -1.0));
            }
        };
        self.phase_steps += 1;
        let (object, target, atom) = match skill {
            Skill::PickPlace {
                object,
                target,
                atom,
            } => (object, target, atom),
            Skill::Articulate(a) => {
                return self.articulate(env, obs, ee, r_cur, r_ref, settled, fingers_still, &a)
            }
            Skill::Push { object, site, atom } => {
                let to = push::PushTo::Region { site: &site, atom };
                return self.push(env, ee, r_cur, r_ref, settled, &object, &to);
            }
            Skill::Insert { object, site, atom } => {
                return self.insert(
                    env,
                    ee,
                    r_cur,
                    r_ref,
                    settled,
                    fingers_still,
                    &object,
                    &site,
                    atom,
                );
            }
            Skill::Clear { object, drawer } => {
                let to = push::PushTo::Clear { drawer: &drawer };
                return self.push(env, ee, r_cur, r_ref, settled, &object, &to);
            }
        };
        let cfg = self.config.clone();
        let obj = scene::instance(env, &object)?;
        let target_name = match &target {
            PlaceTarget::OnInstance(n) => n.clone(),
            PlaceTarget::OnSite(s) | PlaceTarget::InSite(s) => {
                scene::site(env, s)?.parent.unwrap_or_default()
            }
        };
        let (place_xy, surface) = place_point(env, &target, &object, true)?;
        let timed_out = self.phase_steps > cfg.phase_timeout;
        match self.phase {
            Phase::Plan => {
                let others = scene::others(env, &[object.as_str()])?;
                let shapes: Vec<&Shape> = others.iter().map(|(_, s)| &s.shape).collect();
                let c0 = r_ref.column(0).xy();
                let c0 = if c0.norm() > 1e-6 {
                    c0.normalize()
                } else {
                    Vector2::y()
                };
                let hand = *self.hand.get_or_insert_with(|| hand_box(env));
                let around: Vec<&Shape> = others
                    .iter()
                    .filter(|(n, _)| *n != target_name)
                    .map(|(_, s)| &s.shape)
                    .collect();
                let place = grasp::PlaceCheck {
                    shift: Vector3::new(
                        place_xy.x - obj.pos.x,
                        place_xy.y - obj.pos.y,
                        surface + cfg.release_gap - obj.bottom(),
                    ),
                    obstacles: &around,
                };
                let Some(mut g) =
                    grasp::plan_for(&obj, c0, &hand, &shapes, &cfg.grasp, Some(place))
                else {
                    let why = if obj.shape.is_empty() {
                        "which has no collision geometry"
                    } else {
                        "which fits neither between the fingers nor as a rim"
                    };
                    return Err(EvalError::Unsupported {
                        policy: "ScriptedExpert",
                        what: format!("grasping {object}, {why}"),
                    });
                };
                if let Some(ExpertFault::GraspOffset(off)) = &cfg.fault {
                    g.point += off;
                }
                // Kept in the object's frame so the target follows the object if it is nudged.
                let local = obj.rot.inverse() * (g.point - obj.pos);
                if let Some(ExpertFault::MemoryTrap(trap)) = &cfg.fault {
                    if self.trap.point.is_none() {
                        self.trap.point = Some(trap.point(self.current, &obj.pos, &g.point));
                    }
                    self.trap.best = f64::INFINITY;
                    self.trap.stalled = 0;
                }
                self.yaw = g.yaw;
                self.grasp = Some((g, local));
                self.goto(Phase::Approach);
                Ok(self.hold(ee, r_cur, r_ref, -1.0))
            }
            Phase::Approach => {
                let g = self.grasp_point(&obj);
                let pre = g + Vector3::z() * cfg.approach_height;
                // Rise before travelling when low, and over what stands on the way, so the open fingers do
                // not sweep through other objects.
                let others = scene::others(env, &[object.as_str()])?;
                let shapes: Vec<&Shape> = others.iter().map(|(_, s)| &s.shape).collect();
                let hand = *self.hand.get_or_insert_with(|| hand_box(env));
                let c = r_cur
                    .column(0)
                    .xy()
                    .try_normalize(1e-6)
                    .unwrap_or_else(Vector2::y);
                // The open fingers' span (the palm above them is the lift's and the place's concern).
                let fingers = HandBox {
                    half_along: cfg.grasp.finger_reach,
                    half_across: 0.01,
                    bottom: hand.bottom,
                };
                let wp = world::travel_waypoint(&shapes, &fingers, c, ee, pre);
                if self.trap_stalled(ee, wp) || (timed_out && self.trap_timed_out(ee, pre)) {
                    self.goto(Phase::Approach);
                    return Ok(self.hold(ee, r_cur, r_ref, -1.0));
                }
                let yaw_ok = angle_between(&r_cur, &yawed(&r_ref, self.yaw)) < cfg.yaw_tol;
                let xy_err = (ee.xy() - pre.xy()).norm();
                let close = xy_err < cfg.pos_tol && (ee.z - pre.z).abs() < 0.02;
                if (yaw_ok && (close || (settled && xy_err < 0.015))) || timed_out {
                    self.goto(Phase::Descend);
                }
                let wp = self.integrated(ee, wp);
                Ok(self.action(ee, wp, 1.0, r_cur, r_ref, -1.0))
            }
            Phase::Descend => {
                let g = self.grasp_point(&obj);
                if self.trap_stalled(ee, g) || (timed_out && self.trap_timed_out(ee, g)) {
                    self.goto(Phase::Approach);
                    return Ok(self.hold(ee, r_cur, r_ref, -1.0));
                }
                let err = (ee - g).norm();
                if err < cfg.fine_tol
                    || (settled && self.phase_steps > 5 && err < 0.015)
                    || timed_out
                {
                    self.goto(Phase::Close);
                }
                let g = self.integrated(ee, g);
                Ok(self.action(ee, g, cfg.slow, r_cur, r_ref, -1.0))
            }
            Phase::Close => {
                let g = self.grasp_point(&obj);
                let at = *self.hold_at.get_or_insert(g);
                if (self.phase_steps >= cfg.close_steps && fingers_still)
                    || self.phase_steps >= 2 * cfg.close_steps
                {
                    let others = scene::others(env, &[object.as_str()])?;
                    let mut shapes: Vec<&Shape> = others.iter().map(|(_, s)| &s.shape).collect();
                    if let Some(t) = others.iter().find(|(n, _)| *n == target_name) {
                        shapes.push(&t.1.shape);
                    }
                    let hang = ee.z - obj.bottom();
                    let top = corridor_top(&shapes, obj.xy(), place_xy, 0.5 * footprint(&obj));
                    let z_carry = (top + cfg.carry_clearance + hang).max(ee.z + 0.05);
                    self.held = Some(Held {
                        z_carry,
                        carry_dist: 0.0,
                        hang,
                    });
                    self.goto(Phase::Lift);
                }
                let t = self.integrated(ee, at);
                Ok(self.action(ee, t, cfg.slow, r_cur, r_ref, 1.0))
            }
            Phase::Lift => {
                let at = *self.hold_at.get_or_insert(ee);
                let (z_carry, hang) = self
                    .held
                    .as_ref()
                    .map_or((ee.z, 0.0), |h| (h.z_carry, h.hang));
                // The object must rise with the hand: its bottom may trail the grip site by a few mm only.
                if ee.z - at.z > 0.04 && ee.z - obj.bottom() > hang + 0.02 {
                    self.fail_attempt();
                    return Ok(self.hold(ee, r_cur, r_ref, -1.0));
                }
                if ee.z > z_carry - cfg.pos_tol || timed_out {
                    if let Some(h) = self.held.as_mut() {
                        h.carry_dist = (place_xy - obj.xy()).norm();
                    }
                    self.goto(Phase::Carry);
                }
                // Gently for the first 5 cm: a rim grasp holds a bowl by friction on a 2.6 mm wall.
                let vmax = if ee.z - at.z < 0.05 { cfg.slow } else { 1.0 };
                Ok(self.action(
                    ee,
                    Point3::new(at.x, at.y, z_carry),
                    vmax,
                    r_cur,
                    r_ref,
                    1.0,
                ))
            }
            Phase::Carry => {
                let Some((z_carry, dist0, hang)) = self
                    .held
                    .as_ref()
                    .map(|h| (h.z_carry, h.carry_dist, h.hang))
                else {
                    self.fail_attempt();
                    return Ok(self.hold(ee, r_cur, r_ref, -1.0));
                };
                if ee.z - obj.bottom() > hang + 0.03 {
                    self.fail_attempt();
                    return Ok(self.hold(ee, r_cur, r_ref, -1.0));
                }
                let err = place_xy - obj.xy();
                if let Some(ExpertFault::PrematureRelease { at }) = cfg.fault {
                    if !self.faulted && dist0 > 0.0 && 1.0 - err.norm() / dist0 >= at {
                        self.faulted = true;
                        self.goto(Phase::Release);
                        return Ok(self.hold(ee, r_cur, r_ref, -1.0));
                    }
                }
                if err.norm() < cfg.pos_tol || timed_out {
                    self.goto(Phase::Lower);
                }
                let t = Point3::new(ee.x + err.x, ee.y + err.y, z_carry);
                Ok(self.action(ee, t, 1.0, r_cur, r_ref, 1.0))
            }
            Phase::Lower => {
                let err = place_xy - obj.xy();
                let mut dz = surface + cfg.release_gap - obj.bottom();
                // The palm stays 1 cm above the container's rim (or anything else under it): a short object is
                // dropped from there rather than jammed in.
                let others = scene::others(env, &[object.as_str()])?;
                let shapes: Vec<&Shape> = others.iter().map(|(_, s)| &s.shape).collect();
                let hand = *self.hand.get_or_insert_with(|| hand_box(env));
                let c = r_cur.column(0).xy();
                let c = if c.norm() > 1e-6 {
                    c.normalize()
                } else {
                    Vector2::y()
                };
                let palm_floor = hand.top_under(&shapes, ee.xy().coords, c) - hand.bottom + 0.01;
                dz = dz.max(palm_floor - ee.z);
                // Let go only over the target (the object can swing during a long descent).
                if (dz > -0.004 && err.norm() < cfg.pos_tol) || timed_out {
                    self.goto(Phase::Release);
                }
                let t = Point3::new(ee.x + err.x, ee.y + err.y, ee.z + dz.min(0.0));
                // Full speed while the object is more than 5 cm above where it is let go.
                let vmax = if dz < -0.05 { 1.0 } else { cfg.slow };
                Ok(self.action(ee, t, vmax, r_cur, r_ref, 1.0))
            }
            Phase::Release => {
                let at = *self.hold_at.get_or_insert(ee);
                if (self.phase_steps >= cfg.open_steps && fingers_still)
                    || self.phase_steps >= 2 * cfg.open_steps
                {
                    self.goto(Phase::Retreat);
                }
                Ok(self.action(ee, at, cfg.slow, r_cur, r_ref, -1.0))
            }
            Phase::Retreat => {
                let up = *self
                    .hold_at
                    .get_or_insert(ee + Vector3::z() * cfg.retreat_height);
                if (ee - up).norm() < cfg.pos_tol || timed_out {
                    // The goal atom this skill was for must hold now; if the object missed, pick it again.
                    let achieved = env.atoms().get(atom).copied().unwrap_or(true);
                    if self.faulted {
                        self.goto(Phase::Done);
                    } else if achieved {
                        self.next_skill();
                    } else {
                        self.fail_attempt();
                        if self.phase == Phase::Recover {
                            self.goto(Phase::Plan);
                        }
                    }
                }
                Ok(self.action(ee, up, 1.0, r_cur, r_ref, -1.0))
            }
            Phase::Recover => {
                let up = *self
                    .hold_at
                    .get_or_insert(ee + Vector3::z() * cfg.approach_height);
                if ((ee - up).norm() < cfg.pos_tol && self.phase_steps >= cfg.open_steps)
                    || timed_out
                {
                    // An object dropped where it was going counts: pick it again and the next skill (the
                    // drawer's close) never comes.
                    if self.atom_holds(env, atom) {
                        self.next_skill();
                    } else {
                        self.goto(Phase::Plan);
                    }
                }
                Ok(self.action(ee, up, cfg.slow, r_cur, r_ref, -1.0))
            }
            Phase::Done => {
                // Out of attempts, but the last drop landed it: on to the next skill.
                if self.atom_holds(env, atom) {
                    self.next_skill();
                }
                Ok(self.hold(ee, r_cur, r_ref, -1.0))
            }
        }
    }

    /// Whether goal atom `atom` holds now and the expert may go on (never after a deliberate fault, which
    /// ends the episode's work).
    fn atom_holds(&self, env: &Env, atom: usize) -> bool {
        !self.faulted && env.atoms().get(atom).copied().unwrap_or(false)
    }

    fn grasp_point(&self, obj: &scene::InstanceState) -> Point3<f64> {
        if let Some(m) = self.memorised_point() {
            return m;
        }
        match &self.grasp {
            Some((_, local)) => obj.pos + obj.rot * local,
            None => obj.pos,
        }
    }

    fn action(
        &self,
        ee: Point3<f64>,
        target: Point3<f64>,
        vmax: f64,
        r_cur: Matrix3<f64>,
        r_ref: Matrix3<f64>,
        gripper: f64,
    ) -> Action {
        let p = move_towards(&ee, &target, vmax);
        let r = turn_towards(&r_cur, &yawed(&r_ref, self.yaw), 1.0);
        [p[0], p[1], p[2], r[0], r[1], r[2], gripper]
    }

    fn hold(
        &self,
        ee: Point3<f64>,
        r_cur: Matrix3<f64>,
        r_ref: Matrix3<f64>,
        gripper: f64,
    ) -> Action {
        let mut a = self.action(ee, ee, 1.0, r_cur, r_ref, gripper);
        a[..3].fill(0.0);
        a
    }
}

impl Default for ScriptedExpert {
    fn default() -> Self {
        Self::new(ExpertConfig::default())
    }
}

impl Policy for ScriptedExpert {
    /// The expert needs the simulator: without it there is nothing to act on.
    fn act(&mut self, _obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        Err(PolicyError::MissingInput {
            policy: "ScriptedExpert",
            what: "privileged simulator state (Policy::act_privileged with a sim-libero Env)"
                .into(),
        })
    }

    /// One action from the simulator's true state (`world` must be a sim-libero [`Env`]).
    fn act_privileged(
        &mut self,
        _obs: &Observation<'_>,
        world: &dyn Privileged,
    ) -> Result<PolicyOutput, PolicyError> {
        let env =
            world
                .as_any()
                .downcast_ref::<Env>()
                .ok_or_else(|| PolicyError::MissingInput {
                    policy: "ScriptedExpert",
                    what: "a sim-libero Env as the privileged world".into(),
                })?;
        let a = self
            .step(env, &env.observation())
            .map_err(|e| e.into_policy_error("ScriptedExpert"))?;
        Ok(PolicyOutput {
            actions: vec![a],
            hidden: Vec::new(),
        })
    }

    fn reset(&mut self) {
        *self = Self::new(self.config.clone());
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use mujoco_rs::prelude::*;
    use probeact_sim_libero::{DataPaths, EnvConfig, Suite};

    /// Seen on libero_10 task 3 (init 3, 2026-12-21, with a variant of the approach not kept): the bowl
    /// slipped from the fingers over the open drawer and fell into it, which the expert took for a failed
    /// grasp; it picked the bowl out of the drawer again, ran out of attempts and never pushed the drawer
    /// shut. A drop that leaves the object where it was going now counts as done. Here the bowl is put into
    /// the drawer's region while the expert recovers from a drop: it must go on to the next skill.
    #[test]
    fn regression_a_drop_that_lands_on_target_counts_as_done() {
        let mut env = Env::new(
            &DataPaths::from_env(),
            Suite::Ten,
            "KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet_and_close_it",
            EnvConfig::default(),
        )
        .unwrap();
        env.reset(0, crate::episode::episode_seed(7, env.task.index, 0))
            .unwrap();
        let skills = scene::skills_for(&env, &env.goal_atoms()).unwrap();
        let (pick, atom) = skills
            .iter()
            .enumerate()
            .find_map(|(i, s)| match s {
                Skill::PickPlace { atom, .. } => Some((i, *atom)),
                _ => None,
            })
            .unwrap();
        assert!(!env.atoms()[atom]);
        // The bowl's origin into the (closed) drawer's region: `In` holds on position alone.
        let site = scene::site(&env, "white_cabinet_1_bottom_region").unwrap();
        let m = env.model();
        let j = m
            .name_to_id(MjtObjBase::mjOBJ_JOINT, "akita_black_bowl_1_joint0")
            .unwrap();
        let adr = usize::try_from(m.jnt_qposadr()[j]).unwrap();
        let d = env.data();
        let mut row = vec![d.time()];
        row.extend_from_slice(d.qpos());
        row.extend_from_slice(d.qvel());
        for k in 0..3 {
            row[1 + adr + k] = site.pos[k];
        }
        env.set_state(&row).unwrap();
        assert!(env.atoms()[atom]);
        let mut expert = ScriptedExpert {
            skills: Some(skills.clone()),
            current: pick,
            phase: Phase::Recover,
            phase_steps: ExpertConfig::default().phase_timeout + 1,
            ..Default::default()
        };
        expert.step(&env, &env.observation()).unwrap();
        assert_eq!(expert.skill_index(), pick + 1);
        assert_eq!(expert.phase(), Phase::Plan);
        // Out of attempts, the same.
        let mut expert = ScriptedExpert {
            skills: Some(skills),
            current: pick,
            phase: Phase::Done,
            ..Default::default()
        };
        expert.step(&env, &env.observation()).unwrap();
        assert_eq!(expert.skill_index(), pick + 1);
    }
}
