//! The insert skill, for `In(a, region)` where the region lies inside a fixture with a roof over it (the
//! microwave's heating region, [`enclosure`]): the object cannot be lowered in from above, so it goes in
//! sideways through the open side.
//!
//! The hand is pitched 90° (fingers horizontal, pointing into the opening, closing across) and takes the part of
//! the object nearest it ([`plan::side_grasp`]: the mug's handle); it comes down onto that grasp from above,
//! closes, lifts the object to [`plan::SLIDE_GAP`] above the enclosure's floor, carries it level to the point
//! in front of the opening and slides it in along the opening's axis to where the closed door leaves room
//! behind it ([`plan::insert_path`]), lowers it, lets go, backs out the way it came and rises over the fixture.
//! The carry and the slide are closed-loop on the object's origin, as the pick-and-place's carry is. A grasp
//! that does not lift the object, a drop, or an atom that does not hold afterwards starts over.

pub mod plan;

use super::config::Phase;
use super::control::{angle_between, move_towards, turn_towards, yawed};
use super::fixture::enclosure::{self, Enclosure};
use super::fixture::{joint, line_yaw, tilted};
use super::scene;
use super::world::{hand_box, outline};
use super::ScriptedExpert;
use crate::error::EvalError;
use crate::policy::Action;
use nalgebra::{Matrix3, Point3, Vector2, Vector3};
use plan::{insert_path, side_grasp, Held, InsertPath};
use probeact_sim_libero::Env;

/// Least height of the hand's lower edge over the object's bottom at the grasp, metres (the table under it).
pub const HAND_LIFT: f64 = 0.008;
/// Height of the pitched hand's lower edge over the object's top before it comes down, metres.
pub const ABOVE_TOP: f64 = 0.02;
/// How near a point the hand only passes through is near enough, metres.
pub const PASS_TOL: f64 = 0.012;

/// The expert's plan for one insertion.
#[derive(Debug, Clone)]
pub(super) struct InsertHold {
    /// Grasp point in the object's frame.
    local: Vector3<f64>,
    /// The pitched hand's orientation.
    orient: Matrix3<f64>,
    path: InsertPath,
    /// Height the hand comes down from and rises back to over the fixture (grip site).
    clear_z: f64,
    /// Grip site above the object's bottom, set when the fingers closed.
    hang: Option<f64>,
    /// Stage within a phase: the insert's slide (0) and descent (1); the retreat's back-out (0) and rise (1).
    stage: u8,
}

/// The enclosure a region site `site` lies in, with the parent fixture's static boxes and every box of it as it
/// stands, if the site's parent has a roof over it ([`enclosure::enclosure`]).
pub(super) fn region_enclosure(
    env: &Env,
    site: &str,
) -> Result<Option<(Enclosure, Vec<super::geometry::Obb>)>, EvalError> {
    let s = scene::site(env, site)?;
    let Some(parent) = s.parent.as_deref() else {
        return Ok(None);
    };
    let Some(inst) = env.scene.instance(parent) else {
        return Ok(None);
    };
    let Some(root) = enclosure::body_id(env, &inst.root_body) else {
        return Ok(None);
    };
    let (joints, category) = scene::fixture_joints(env, parent).unwrap_or_default();
    let mut moving = Vec::new();
    let mut closed = Vec::new();
    for name in &joints {
        let j = joint(env, name)?;
        moving.push(j.body);
        let shut = super::fixture::JointGoal::Close
            .threshold(&category)
            .map(|t| super::fixture::aim(t, 0.0, j.range));
        let boxes = super::fixture::body_boxes(env, j.body);
        match shut {
            Some(q) if j.hinge => closed.extend(enclosure::turned(&boxes, &j, q)),
            _ => closed.extend(boxes),
        }
    }
    let fixed = enclosure::fixed_boxes(env, root, &moving);
    let axes = [
        s.rot.column(0).xy().into_owned(),
        s.rot.column(1).xy().into_owned(),
    ];
    let all = scene::instance(env, parent)?.shape.boxes;
    Ok(enclosure::enclosure(&fixed, &closed, s.pos, axes).map(|e| (e, all)))
}

impl ScriptedExpert {
    /// The action of an insert skill: `object` into region `site` for goal atom `atom`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn insert(
        &mut self,
        env: &Env,
        ee: Point3<f64>,
        r_cur: Matrix3<f64>,
        r_ref: Matrix3<f64>,
        settled: bool,
        fingers_still: bool,
        object: &str,
        site: &str,
        atom: usize,
    ) -> Result<Action, EvalError> {
        let cfg = self.config.clone();
        let obj = scene::instance(env, object)?;
        let timed_out = self.phase_steps > cfg.phase_timeout;
        let hold = self.insert_hold.clone();
        let orient = hold
            .as_ref()
            .map_or_else(|| yawed(&r_ref, self.yaw), |h| h.orient);
        let act = |to: Point3<f64>, vmax: f64, g: f64| -> Action {
            let p = move_towards(&ee, &to, vmax);
            let r = turn_towards(&r_cur, &orient, 1.0);
            [p[0], p[1], p[2], r[0], r[1], r[2], g]
        };
        let still = |g: f64| {
            let mut a = act(ee, 1.0, g);
            a[..3].fill(0.0);
            a
        };
        if self.phase == Phase::Done {
            // Out of attempts: an object that landed where it goes still counts.
            if env.atoms().get(atom).copied().unwrap_or(false) {
                self.next_skill();
            }
            return Ok(still(-1.0));
        }
        let Some(h) = hold else {
            if self.phase == Phase::Recover {
                return self.recover_insert(ee, &cfg, &act, timed_out);
            }
            return self.plan_insert(env, r_ref, &obj, object, site, &still);
        };
        let grasp = obj.pos + obj.rot * h.local;
        // The object's bottom relative to the grip site, once held: a drop shows as a growing gap.
        let dropped = h.hang.is_some_and(|hang| ee.z - obj.bottom() > hang + 0.02);
        Ok(match self.phase {
            Phase::Approach => {
                let above = Point3::new(grasp.x, grasp.y, h.clear_z);
                let far = (ee.xy() - above.xy()).norm() > 0.02;
                let wp = if far && ee.z < h.clear_z - 0.02 {
                    Point3::new(ee.x, ee.y, h.clear_z)
                } else {
                    above
                };
                let turned = angle_between(&r_cur, &orient) < cfg.yaw_tol * 2.0;
                let xy_err = (ee.xy() - above.xy()).norm();
                if (turned && (xy_err < cfg.pos_tol || (settled && xy_err < 0.015))) || timed_out {
                    self.goto(Phase::Descend);
                }
                let wp = self.integrated(ee, wp);
                act(wp, 1.0, -1.0)
            }
            Phase::Descend => {
                let err = (ee - grasp).norm();
                if err < cfg.fine_tol
                    || (settled && self.phase_steps > 5 && err < 0.015)
                    || timed_out
                {
                    self.goto(Phase::Close);
                }
                let to = self.integrated(ee, grasp);
                act(to, cfg.slow, -1.0)
            }
            Phase::Close => {
                let at = *self.hold_at.get_or_insert(grasp);
                if (self.phase_steps >= cfg.close_steps && fingers_still)
                    || self.phase_steps >= 2 * cfg.close_steps
                {
                    if let Some(h) = self.insert_hold.as_mut() {
                        h.hang = Some(ee.z - obj.bottom());
                    }
                    self.goto(Phase::Lift);
                }
                let to = self.integrated(ee, at);
                act(to, cfg.slow, 1.0)
            }
            Phase::Lift => {
                let at = *self.hold_at.get_or_insert(ee);
                let hang = h.hang.unwrap_or(0.0);
                let z = (h.path.slide + hang).max(at.z + 0.01);
                if ee.z - at.z > 0.02 && dropped {
                    self.fail_attempt();
                    return Ok(still(-1.0));
                }
                if (ee.z - z).abs() < cfg.pos_tol || timed_out {
                    self.goto(Phase::Carry);
                }
                act(Point3::new(at.x, at.y, z), cfg.slow, 1.0)
            }
            Phase::Carry | Phase::Lower => {
                if dropped {
                    self.fail_attempt();
                    return Ok(still(-1.0));
                }
                let inserting = self.phase == Phase::Lower;
                let (xy, bottom) = match (inserting, h.stage) {
                    (false, _) => (h.path.pre, h.path.slide),
                    (true, 0) => (h.path.at, h.path.slide),
                    _ => (h.path.at, h.path.release),
                };
                let err = xy - obj.xy();
                let dz = bottom - obj.bottom();
                let to = Point3::new(ee.x + err.x, ee.y + err.y, ee.z + dz);
                let there = err.norm() < if inserting { cfg.pos_tol } else { PASS_TOL }
                    && dz.abs() < if h.stage == 1 { 0.004 } else { 0.01 };
                if there || (settled && self.phase_steps > 5 && err.norm() < 0.015) || timed_out {
                    if !inserting {
                        self.goto(Phase::Lower);
                    } else if h.stage == 0 {
                        self.set_insert_stage(1);
                        self.goto(Phase::Lower);
                    } else {
                        self.goto(Phase::Release);
                    }
                }
                let to = self.integrated(ee, to);
                act(to, if inserting { cfg.slow } else { 1.0 }, 1.0)
            }
            Phase::Release => {
                let at = *self.hold_at.get_or_insert(ee);
                if (self.phase_steps >= cfg.open_steps && fingers_still)
                    || self.phase_steps >= 2 * cfg.open_steps
                {
                    self.set_insert_stage(0);
                    self.goto(Phase::Retreat);
                }
                act(at, cfg.slow, -1.0)
            }
            Phase::Retreat => {
                // Back out along the opening's axis with the fingers open, then up over the fixture.
                let back = h.path.pre - h.path.at;
                let to = if h.stage == 0 {
                    let start = *self.hold_at.get_or_insert(ee);
                    start + Vector3::new(back.x, back.y, 0.0)
                } else {
                    Point3::new(ee.x, ee.y, h.clear_z)
                };
                if (ee - to).norm() < PASS_TOL || timed_out {
                    if h.stage == 0 {
                        self.set_insert_stage(1);
                        self.goto(Phase::Retreat);
                    } else if env.atoms().get(atom).copied().unwrap_or(true) {
                        self.insert_hold = None;
                        self.next_skill();
                    } else {
                        self.fail_attempt();
                    }
                }
                act(to, 1.0, -1.0)
            }
            Phase::Recover => return self.recover_insert(ee, &cfg, &act, timed_out),
            _ => {
                self.insert_hold = None;
                self.goto(Phase::Plan);
                still(-1.0)
            }
        })
    }

    fn set_insert_stage(&mut self, stage: u8) {
        if let Some(h) = self.insert_hold.as_mut() {
            h.stage = stage;
        }
    }

    /// Recover: rise before planning again (the hand is open and may be inside the fixture: back out first).
    fn recover_insert(
        &mut self,
        ee: Point3<f64>,
        cfg: &super::ExpertConfig,
        act: &dyn Fn(Point3<f64>, f64, f64) -> Action,
        timed_out: bool,
    ) -> Result<Action, EvalError> {
        self.insert_hold = None;
        let up = *self
            .hold_at
            .get_or_insert(ee + Vector3::z() * cfg.approach_height);
        if ((ee - up).norm() < cfg.pos_tol && self.phase_steps >= cfg.open_steps) || timed_out {
            self.goto(Phase::Plan);
        }
        Ok(act(up, cfg.slow, -1.0))
    }

    /// Plan: the side grasp and the path in; an error naming what is missing when there is none.
    #[allow(clippy::too_many_arguments)]
    fn plan_insert(
        &mut self,
        env: &Env,
        r_ref: Matrix3<f64>,
        obj: &scene::InstanceState,
        object: &str,
        site: &str,
        still: &dyn Fn(f64) -> Action,
    ) -> Result<Action, EvalError> {
        let no = |why: &str| EvalError::Unsupported {
            policy: "ScriptedExpert",
            what: format!("putting {object} into {site}, {why}"),
        };
        let (enc, fixture) = region_enclosure(env, site)?
            .ok_or_else(|| no("which has no roof and one open side"))?;
        let hand = *self.hand.get_or_insert_with(|| hand_box(env));
        let along = -enc.out;
        let g = side_grasp(
            &obj.shape,
            along,
            self.config.grasp.max_whole_width,
            &hand,
            HAND_LIFT,
        )
        .ok_or_else(|| no("as no part of it facing the opening fits between the fingers"))?;
        let outline = outline(obj);
        let held = Held {
            outline: &outline,
            origin: obj.xy(),
            height: obj.top() - obj.bottom(),
            grip: Vector3::new(
                g.point.x - obj.pos.x,
                g.point.y - obj.pos.y,
                g.point.z - obj.bottom(),
            ),
        };
        let path = insert_path(&enc, &held, &hand, &fixture)
            .ok_or_else(|| no("which it does not fit into"))?;
        let c0 = r_ref
            .column(0)
            .xy()
            .try_normalize(1e-6)
            .unwrap_or_else(Vector2::y);
        let across = enc.across().xy();
        self.yaw = line_yaw(c0, across);
        // Fingers from pointing down towards `along`, about the closing axis.
        let orient = tilted(&yawed(&r_ref, self.yaw), -along, plan::PITCH);
        let fixture_top = fixture
            .iter()
            .flat_map(|b| b.corners())
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let clear_z = obj.top().max(fixture_top) + hand.half_across + ABOVE_TOP;
        self.insert_hold = Some(InsertHold {
            local: obj.rot.inverse() * (g.point - obj.pos),
            orient,
            path,
            clear_z,
            hang: None,
            stage: 0,
        });
        self.goto(Phase::Approach);
        Ok(still(-1.0))
    }
}

#[cfg(test)]
mod tests;
