//! What the expert reads from the simulator: instances by name with their poses and collision shapes, region
//! sites, and the skills the goal atoms ask for.

use super::clear;
use super::fixture::{Articulation, JointGoal};
use super::geometry::Shape;
use super::order;
use crate::error::EvalError;
use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector2};
use probeact_sim_libero::{Atom, Env};

/// Where a picked object goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlaceTarget {
    /// `On(a, b)` with `b` an object or fixture: `a`'s origin over `b`'s, resting on it.
    OnInstance(String),
    /// `On(a, site)`: over the site, on its parent's surface.
    OnSite(String),
    /// `In(a, site)`: inside the site's box (a container's region).
    InSite(String),
}

/// One step of a task.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Skill {
    /// Pick `object` and place it at `target`.
    PickPlace {
        /// The BDDL instance picked.
        object: String,
        /// Where it goes.
        target: PlaceTarget,
        /// Index of the goal atom it achieves.
        atom: usize,
    },
    /// Drive a fixture joint past LIBERO's threshold (open or close a drawer, turn a knob).
    Articulate(Articulation),
    /// Slide `object` along its support into region `site` without lifting it (a `Push` step of the plan).
    Push {
        /// The BDDL instance pushed.
        object: String,
        /// The region site it must end up in.
        site: String,
        /// Index of the goal atom it achieves.
        atom: usize,
    },
    /// Put `object` into region `site` sideways, through the one open side of the fixture around it (a region
    /// with a roof over it: the microwave's heating region, [`super::insert`]).
    Insert {
        /// The BDDL instance put in.
        object: String,
        /// The region site inside the fixture.
        site: String,
        /// Index of the goal atom it achieves.
        atom: usize,
    },
    /// Slide `object` out from under where `drawer` will be once open, before it is opened (a later step
    /// picks it, and the open drawer would overhang it; [`super::clear`]).
    Clear {
        /// The BDDL instance pushed.
        object: String,
        /// The opening that follows.
        drawer: Articulation,
    },
}

fn unsupported(a: &Atom) -> EvalError {
    EvalError::Unsupported {
        policy: "ScriptedExpert",
        what: format!("goal atom {a}"),
    }
}

/// The fixture joints an argument of an articulation atom stands for, with the category that holds the
/// thresholds: a region site's joints (a drawer's), or an instance's own joints less its free joint.
pub(super) fn fixture_joints(env: &Env, arg: &str) -> Option<(Vec<String>, String)> {
    if let Some(s) = env.scene.site(arg) {
        return Some((s.joints.clone(), s.parent_category.clone()?));
    }
    let i = env.scene.instance(arg)?;
    let joints = i
        .joints
        .iter()
        .filter(|j| !j.ends_with("_joint0"))
        .cloned()
        .collect();
    Some((joints, i.category.clone()))
}

/// Whether the place `place` (a region site or an instance) is `fixture` or belongs to it.
fn belongs(env: &Env, place: &str, fixture: &str) -> bool {
    place == fixture
        || env
            .scene
            .site(place)
            .and_then(|s| s.parent.as_deref())
            .is_some_and(|p| p == fixture)
        || env
            .scene
            .site(fixture)
            .zip(env.scene.site(place))
            .is_some_and(|(f, p)| !f.joints.is_empty() && f.joints == p.joints)
}

/// The skills for a task's goal atoms, in the order of the instruction's plan ([`order::atom_order`]; the
/// BDDL order where the instruction does not parse). `On(a, region)` that the plan reads as a push is a
/// [`Skill::Push`]; `In(a, site)` with a site that moves with a closed drawer is preceded by opening the drawer; `Close`/`TurnOff` (every joint must pass) gives one skill per
/// joint, `Open`/`TurnOn` (any joint) one for the first. A drawer's first opening is preceded by a
/// [`Skill::Clear`] for each object a later step picks that stands in its way ([`clear_before_opening`]).
pub fn skills_for(env: &Env, goal: &[Atom]) -> Result<Vec<Skill>, EvalError> {
    let skills = planned_skills(env, goal)?;
    clear_before_opening(env, skills)
}

/// Before the first opening of each drawer, a [`Skill::Clear`] for every object a later skill picks that
/// the open drawer would be in the way of now ([`clear::cleared`]: near its footprint, and no grasp with
/// room with the drawer open).
fn clear_before_opening(env: &Env, skills: Vec<Skill>) -> Result<Vec<Skill>, EvalError> {
    let mut out = Vec::with_capacity(skills.len());
    let mut opened: Vec<String> = Vec::new();
    for (i, s) in skills.iter().enumerate() {
        if let Skill::Articulate(a) = s {
            if a.goal == JointGoal::Open && !opened.contains(&a.joint) {
                opened.push(a.joint.clone());
                // Before the first reset the model has no fixture joints yet: nothing to clear (the opening
                // itself reports a joint that is really missing).
                if let Ok(Some(open)) = clear::open_boxes(env, a) {
                    let mut picked: Vec<&String> = Vec::new();
                    for later in &skills[i + 1..] {
                        if let Skill::PickPlace { object, .. } = later {
                            if !picked.contains(&object) {
                                picked.push(object);
                            }
                        }
                    }
                    let c0 = clear::closing_axis_now(env);
                    let cfg = super::grasp::GraspConfig::default();
                    for object in picked {
                        if clear::in_the_way(&instance(env, object)?, &open)
                            && !clear::cleared(env, a, object, c0, &cfg)?
                        {
                            out.push(Skill::Clear {
                                object: object.clone(),
                                drawer: a.clone(),
                            });
                        }
                    }
                }
            }
        }
        out.push(s.clone());
    }
    Ok(out)
}

/// The skills of the goal atoms in the plan's order, before any clearing.
fn planned_skills(env: &Env, goal: &[Atom]) -> Result<Vec<Skill>, EvalError> {
    let plan = probeact_taskparse::parse(&env.problem.language).ok();
    let order = order::atom_order(plan.as_ref(), goal, |p, f| belongs(env, p, f));
    let pushed = order::pushed_atoms(plan.as_ref(), goal);
    let mut skills = Vec::new();
    for k in order {
        let Some(a) = goal.get(k) else { continue };
        if let Some(g) = JointGoal::from_predicate(&a.predicate) {
            let [arg] = a.args.as_slice() else {
                return Err(unsupported(a));
            };
            let (joints, category) = fixture_joints(env, arg).ok_or_else(|| unsupported(a))?;
            if joints.is_empty() || g.threshold(&category).is_none() {
                return Err(unsupported(a));
            }
            let n = if g.any() { 1 } else { joints.len() };
            skills.extend(joints.into_iter().take(n).map(|joint| {
                Skill::Articulate(Articulation {
                    joint,
                    category: category.clone(),
                    goal: g,
                })
            }));
            continue;
        }
        let [object, place] = a.args.as_slice() else {
            return Err(unsupported(a));
        };
        let target = match a.predicate.as_str() {
            "on" if env.scene.instance(place).is_some() => PlaceTarget::OnInstance(place.clone()),
            "on" if env.scene.site(place).is_some() => PlaceTarget::OnSite(place.clone()),
            "in" if env.scene.site(place).is_some() => PlaceTarget::InSite(place.clone()),
            _ => return Err(unsupported(a)),
        };
        if !env.problem.is_object(object) {
            return Err(unsupported(a));
        }
        if let (true, PlaceTarget::OnSite(site)) = (pushed.get(k) == Some(&true), &target) {
            skills.push(Skill::Push {
                object: object.clone(),
                site: site.clone(),
                atom: k,
            });
            continue;
        }
        if let PlaceTarget::InSite(site) = &target {
            // A region with a roof over it that moves with no joint is gone into from the side.
            let fixed = env.scene.site(site).is_some_and(|s| s.joints.is_empty());
            if fixed && super::insert::region_enclosure(env, site)?.is_some() {
                skills.push(Skill::Insert {
                    object: object.clone(),
                    site: site.clone(),
                    atom: k,
                });
                continue;
            }
            // A drawer's region is inside the cabinet until the drawer is open.
            if let Some((joints, category)) = fixture_joints(env, site) {
                if let (Some(joint), true) = (
                    joints.into_iter().next(),
                    JointGoal::Open.threshold(&category).is_some(),
                ) {
                    skills.push(Skill::Articulate(Articulation {
                        joint,
                        category,
                        goal: JointGoal::Open,
                    }));
                }
            }
        }
        skills.push(Skill::PickPlace {
            object: object.clone(),
            target,
            atom: k,
        });
    }
    Ok(skills)
}

/// A snapshot of one instance.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceState {
    /// Root-body position (what LIBERO's predicates read), world frame.
    pub pos: Point3<f64>,
    /// Root-body orientation.
    pub rot: UnitQuaternion<f64>,
    /// Collision geometry, world frame.
    pub shape: Shape,
}

impl InstanceState {
    /// Bottom of the collision geometry (or the origin without geometry).
    pub fn bottom(&self) -> f64 {
        self.shape.bounds().map_or(self.pos.z, |(lo, _)| lo.z)
    }

    /// Top of the collision geometry (or the origin without geometry).
    pub fn top(&self) -> f64 {
        self.shape.bounds().map_or(self.pos.z, |(_, hi)| hi.z)
    }

    /// Horizontal position of the origin.
    pub fn xy(&self) -> Vector2<f64> {
        self.pos.xy().coords
    }
}

fn body(env: &Env, name: &str) -> Result<usize, EvalError> {
    env.model()
        .name_to_id(MjtObjBase::mjOBJ_BODY, name)
        .ok_or_else(|| EvalError::Unsupported {
            policy: "ScriptedExpert",
            what: format!("a scene without body {name}"),
        })
}

/// The current state of instance `name`.
pub fn instance(env: &Env, name: &str) -> Result<InstanceState, EvalError> {
    let inst = env
        .scene
        .instance(name)
        .ok_or_else(|| EvalError::Unsupported {
            policy: "ScriptedExpert",
            what: format!("unknown instance {name}"),
        })?;
    let b = body(env, &inst.root_body)?;
    let d = env.data();
    let q = d.xquat()[b];
    Ok(InstanceState {
        pos: Point3::from(d.xpos()[b]),
        rot: UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
        shape: Shape::of_body(env.model(), d, b),
    })
}

/// Every instance but `except`, movable objects and fixtures alike (obstacles).
pub fn others(env: &Env, except: &[&str]) -> Result<Vec<(String, InstanceState)>, EvalError> {
    env.scene
        .objects
        .iter()
        .chain(&env.scene.fixtures)
        .filter(|i| !except.contains(&i.name.as_str()))
        .map(|i| Ok((i.name.clone(), instance(env, &i.name)?)))
        .collect()
}

/// A region site: position, orientation, half sizes, and its parent instance.
#[derive(Debug, Clone, PartialEq)]
pub struct SiteState {
    /// Position, world frame.
    pub pos: Point3<f64>,
    /// Orientation.
    pub rot: Matrix3<f64>,
    /// Half sizes (as LIBERO's predicates use them).
    pub size: [f64; 3],
    /// The instance the site belongs to, if any.
    pub parent: Option<String>,
}

/// The current state of site `name`.
pub fn site(env: &Env, name: &str) -> Result<SiteState, EvalError> {
    let s = env.scene.site(name).ok_or_else(|| EvalError::Unsupported {
        policy: "ScriptedExpert",
        what: format!("unknown site {name}"),
    })?;
    let id = env
        .model()
        .name_to_id(MjtObjBase::mjOBJ_SITE, name)
        .ok_or_else(|| EvalError::Unsupported {
            policy: "ScriptedExpert",
            what: format!("a scene without site {name}"),
        })?;
    let d = env.data();
    let m = d.site_xmat()[id];
    let size = [0, 1, 2].map(|k| s.size.get(k).copied().unwrap_or(0.0).abs());
    Ok(SiteState {
        pos: Point3::from(d.site_xpos()[id]),
        rot: Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]),
        size,
        parent: s.parent.clone(),
    })
}
