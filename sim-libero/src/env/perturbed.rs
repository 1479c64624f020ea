//! [`Env::with_perturbation`]: a LIBERO-plus perturbation applied to the live scene.
//!
//! Where each part acts:
//! - compose time: background textures swapped in the MJCF; the distractor appended as the last body (its free
//!   joint after every init-state column, see [`crate::perturb::scene`]);
//! - construction (written into the compiled model, so every reset's fresh model carries them): the `agentview`
//!   camera pose ([`crate::perturb::camera_pose`]) and every light's colour, intensity, direction and shadows;
//! - every reset, after the init state's qpos/qvel are loaded: robot joints, region shift, distractor placement,
//!   then `mj_forward`;
//! - every policy observation: sensor noise on the `agentview` image of [`Env::images`] (the wrist image and
//!   [`Env::render`] stay clean), seeded by the noise seed and the frame index since the reset.
//!
//! Robot init: the arm starts at `q = q_default + 0.1·k·u/‖u‖` with zero joint velocity, and the controller's
//! goal and its first-sub-step cache are taken at `q`, so the first action moves from `q`. The OSC's null-space
//! posture `q0` stays the DEFAULT `init_qpos` (robosuite creates the controller at reset, before the init
//! state): the arm is pulled toward the default posture in the null space, as in LIBERO-plus, where the
//! perturbed joints act only through that target and the stale cache.
//!
//! Region shift: LIBERO-plus regenerates init states from shifted regions; we cannot, so every object and
//! fixture placed in a workspace region moves rigidly by that region's shift (objects on or in another instance
//! follow it; see [`crate::perturb::layout::instance_shifts`]). LIBERO's init regions are packed (a bowl
//! "between the plate and the ramekin"), so independent shifts can push one object into another: every instance
//! involved in a new interpenetration (contact distance below −[`PENETRATION`] for a geom pair that was not that
//! deep in the nominal state) steps down to 1/2, 1/4, then 0 of its shift, round by round, while the others keep
//! theirs (LIBERO-plus's regenerated init states avoid collisions by resampling; this is our substitute). What
//! the levels give after this is measured in the crate README. The 10 no-op actions
//! of the protocol settle the shifted objects, as they settle the nominal init states (which are not at rest).

use super::Env;
use crate::bddl::Problem;
use crate::compose::robot::INIT_QPOS;
use crate::compose::{Scene, SceneInstance};
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use crate::perturb::layout::instance_shifts;
use crate::perturb::place::{place, Placement};
use crate::perturb::scene::{add_distractor, parse_scene, swap_background};
use crate::perturb::{CameraPose, LayoutPerturb, LightPerturb, Perturbation};
use crate::suite::{find_task, Suite};
use mujoco_rs::prelude::*;
use std::collections::BTreeMap;

/// Contact distance (m) below which two geoms count as interpenetrating.
pub const PENETRATION: f64 = 1e-4;

const NOMINAL: &Perturbation = &Perturbation::None;

/// The perturbation and what applying it at reset needs.
pub(crate) struct Applied {
    pub(crate) perturbation: Perturbation,
    robot_qpos: Option<[f64; 7]>,
    shift: Option<Shift>,
    distractor: Option<(Placement, u64)>,
}

/// The instances a region shift moves.
struct Shift {
    items: Vec<ShiftItem>,
}

struct ShiftItem {
    target: Target,
    /// Root body (a worldbody child), to find the instance of a contact's geoms.
    body: usize,
    shift: [f64; 2],
}

enum Target {
    /// A movable object: qpos address of its free joint.
    Object(usize),
    /// A fixture: its name (its pose is in the model).
    Fixture(String),
}

impl Env {
    /// Loads task `task` of `suite` with the perturbation `p` applied (see the module docs for what changes
    /// where); `Perturbation::None` gives the same scene as [`Env::new`]. Errors on out-of-range values, an
    /// unknown texture or object asset.
    pub fn with_perturbation(
        paths: &DataPaths,
        suite: Suite,
        task: &str,
        config: super::EnvConfig,
        p: &Perturbation,
    ) -> Result<Self> {
        p.validate()?;
        let task = find_task(paths, suite, task)?;
        let problem = Problem::from_file(&task.bddl_path)?;
        let mut scene = Scene::compose(paths, &problem).map_err(|e| e.in_bddl(&task.bddl_path))?;
        let mut extra = Vec::new();
        match p {
            Perturbation::Background(b) => {
                let mut root = parse_scene(&scene)?;
                swap_background(&mut root, paths, problem.class, b)?;
                scene.xml = root.to_xml();
            }
            Perturbation::Layout(LayoutPerturb::Distractor { object, .. }) => {
                let mut root = parse_scene(&scene)?;
                extra.push(add_distractor(&mut root, paths, &scene, object)?);
                scene.xml = root.to_xml();
            }
            _ => {}
        }
        let mut env = Self::from_parts(task, problem, scene, &extra, config)?;
        let applied = Applied::new(&mut env, p, extra.first())?;
        env.applied = Some(Box::new(applied));
        Ok(env)
    }

    /// The perturbation this environment applies ([`Perturbation::None`] for [`Env::new`]).
    pub fn perturbation(&self) -> &Perturbation {
        self.applied.as_ref().map_or(NOMINAL, |a| &a.perturbation)
    }

    /// The instruction the policy is given: a LIBERO-plus variant's ([`Env::liberoplus`]); the paraphrase
    /// under a language perturbation; else the BDDL's.
    pub fn instruction(&self) -> &str {
        if let Some(l) = &self.liberoplus {
            return &l.instruction;
        }
        self.perturbation().instruction(&self.problem.language)
    }

    /// The reset-time parts (no-op when nominal).
    pub(super) fn apply_after_init(&mut self) -> Result<()> {
        let Some(a) = self.applied.take() else {
            return Ok(());
        };
        let r = self.apply_parts(&a);
        self.applied = Some(a);
        r
    }

    fn apply_parts(&mut self, a: &Applied) -> Result<()> {
        if let Some(q) = a.robot_qpos {
            for (i, qi) in q.iter().enumerate() {
                self.data.qpos_mut()[self.ids.arm_qpos[i]] = *qi;
                self.data.qvel_mut()[self.ids.arm_dof[i]] = 0.0;
            }
            self.data.forward();
            let st = self.arm_state();
            self.osc.goal_pos = st.ee_pos;
            self.osc.goal_ori = st.ee_ori;
            self.stale = self.config.stale_first_substep.then_some(st);
        }
        if let Some(s) = &a.shift {
            self.shift_layout(s)?;
        }
        if let Some((p, seed)) = &a.distractor {
            place(&mut self.data, p, *seed)?;
        }
        Ok(())
    }

    /// Moves every shifted instance; instances that then interpenetrate something new step down to 1/2, 1/4,
    /// then 0 of their shift, round by round, until nothing new interpenetrates (all at 0 is the nominal state).
    fn shift_layout(&mut self, s: &Shift) -> Result<()> {
        let nominal = penetrations(&self.data);
        let model = self.data.model().clone();
        let qpos = self.data.qpos().to_vec();
        let fixtures = self.fixtures.clone();
        let roots: Vec<usize> = model.body_rootid().iter().map(|b| super::idx(*b)).collect();
        let geom_root = |g: i32| roots[super::idx(model.geom_bodyid()[super::idx(g)])];
        let mut notch = vec![0usize; s.items.len()];
        const SCALES: [f64; 4] = [1.0, 0.5, 0.25, 0.0];
        loop {
            let mut m = model.clone();
            self.fixtures = fixtures.clone();
            let mut q = qpos.clone();
            for (item, n) in s.items.iter().zip(&notch) {
                let [dx, dy] = item.shift.map(|v| v * SCALES[*n]);
                match &item.target {
                    Target::Object(adr) => {
                        q[*adr] += dx;
                        q[adr + 1] += dy;
                    }
                    Target::Fixture(name) => {
                        let pos = &mut m.body_pos_mut()[item.body];
                        pos[0] += dx;
                        pos[1] += dy;
                        if let Some(p) = self.fixtures.get_mut(name) {
                            p.pos = m.body_pos()[item.body];
                        }
                    }
                }
            }
            self.data
                .try_swap_model(Box::new(m))
                .map_err(|e| SimError::Mujoco {
                    message: format!("{e}"),
                })?;
            self.data.qpos_mut().copy_from_slice(&q);
            self.data.forward();
            let mut involved = vec![false; s.items.len()];
            for ((a, b), d) in penetrations(&self.data) {
                if nominal.get(&(a, b)).is_some_and(|d0| d >= d0 - PENETRATION) {
                    continue;
                }
                for (k, item) in s.items.iter().enumerate() {
                    involved[k] |= item.body == geom_root(a) || item.body == geom_root(b);
                }
            }
            let mut stepped = false;
            for (n, inv) in notch.iter_mut().zip(involved) {
                if inv && *n + 1 < SCALES.len() {
                    *n += 1;
                    stepped = true;
                }
            }
            if !stepped {
                return Ok(());
            }
        }
    }
}

/// Interpenetrating contacts: geom pair → distance (m, < −[`PENETRATION`]).
fn penetrations<M: mujoco_rs::wrappers::mj_model::traits::ModelType>(
    d: &MjData<M>,
) -> BTreeMap<(i32, i32), f64> {
    let mut out = BTreeMap::new();
    for c in d.contact().iter().filter(|c| c.dist < -PENETRATION) {
        let pair = (c.geom[0].min(c.geom[1]), c.geom[0].max(c.geom[1]));
        let e = out.entry(pair).or_insert(c.dist);
        *e = f64::min(*e, c.dist);
    }
    out
}

impl Applied {
    /// Precomputes ids and writes the construction-time parts (camera, lights) into `env`'s model.
    fn new(env: &mut Env, p: &Perturbation, distractor: Option<&SceneInstance>) -> Result<Self> {
        let mut applied = Self {
            perturbation: p.clone(),
            robot_qpos: p.robot_qpos(&INIT_QPOS)?,
            shift: None,
            distractor: None,
        };
        match p {
            Perturbation::Camera(_) => {
                let m = &mut env.base_model;
                let cam = super::id(m, MjtObjBase::mjOBJ_CAMERA, "agentview", "camera")?;
                if m.cam_bodyid()[cam] != 0 {
                    return Err(SimError::Compose {
                        message: "agentview is not a worldbody camera".into(),
                    });
                }
                let nominal = CameraPose {
                    pos: m.cam_pos()[cam],
                    quat: m.cam_quat()[cam],
                };
                let moved = p.agentview_pose(&nominal)?;
                m.cam_pos_mut()[cam] = moved.pos;
                m.cam_quat_mut()[cam] = moved.quat;
            }
            Perturbation::Light(l) => apply_light(&mut env.base_model, l)?,
            Perturbation::Layout(LayoutPerturb::RegionShift { level, seed }) => {
                applied.shift = Some(shift_ids(env, *level, *seed)?);
            }
            Perturbation::Layout(LayoutPerturb::Distractor { seed, .. }) => {
                let inst = distractor.ok_or_else(|| SimError::Compose {
                    message: "distractor perturbation without a composed distractor".into(),
                })?;
                applied.distractor = Some((placement(env, inst)?, *seed));
            }
            _ => {}
        }
        env.data
            .try_swap_model(Box::new(env.base_model.clone()))
            .map_err(|e| SimError::Mujoco {
                message: format!("{e}"),
            })?;
        env.data.forward();
        Ok(applied)
    }
}

/// Every light of `m`: diffuse × intensity × colour, specular × intensity, the new direction, shadows.
fn apply_light(m: &mut MjModel, l: &LightPerturb) -> Result<()> {
    for i in 0..m.light_dir().len() {
        if m.light_bodyid()[i] != 0 {
            return Err(SimError::Compose {
                message: format!(
                    "light {i} is not a worldbody light; its direction would be body-relative"
                ),
            });
        }
        let s = l.intensity_scale as f32;
        let dif = m.light_diffuse()[i];
        m.light_diffuse_mut()[i] = std::array::from_fn(|c| dif[c] * s * l.color[c] as f32);
        let spec = m.light_specular()[i];
        m.light_specular_mut()[i] = spec.map(|v| v * s);
        m.light_dir_mut()[i] = l.direction;
        m.light_castshadow_mut()[i] = l.cast_shadow;
    }
    Ok(())
}

fn shift_ids(env: &Env, level: u8, seed: u64) -> Result<Shift> {
    let shifts = instance_shifts(&env.problem, level, seed)?;
    let m = &env.base_model;
    let mut items = Vec::new();
    for o in &env.scene.objects {
        let (Some(d), Some(j)) = (
            shifts.get(&o.name),
            o.joints.iter().find(|j| j.ends_with("_joint0")),
        ) else {
            continue;
        };
        let jid = super::id(m, MjtObjBase::mjOBJ_JOINT, j, "joint")?;
        if m.jnt_type()[jid] == MjtJoint::mjJNT_FREE {
            items.push(ShiftItem {
                target: Target::Object(super::idx(m.jnt_qposadr()[jid])),
                body: super::id(m, MjtObjBase::mjOBJ_BODY, &o.root_body, "body")?,
                shift: *d,
            });
        }
    }
    for (n, b) in &env.ids.fixture_bodies {
        if let Some(d) = shifts.get(n) {
            items.push(ShiftItem {
                target: Target::Fixture(n.clone()),
                body: *b,
                shift: *d,
            });
        }
    }
    Ok(Shift { items })
}

fn placement(env: &Env, inst: &SceneInstance) -> Result<Placement> {
    let m = &env.base_model;
    let body = super::id(m, MjtObjBase::mjOBJ_BODY, &inst.root_body, "body")?;
    let joint = super::id(
        m,
        MjtObjBase::mjOBJ_JOINT,
        &format!("{}_joint0", inst.name),
        "joint",
    )?;
    let nbody = m.body_parentid().len();
    let support = match m.name_to_id(MjtObjBase::mjOBJ_BODY, env.scene.arena.workspace_body) {
        Some(ws) => (0..nbody)
            .filter(|&b| {
                let mut x = b;
                while x != 0 && x != ws {
                    x = super::idx(m.body_parentid()[x]);
                }
                x == ws
            })
            .collect(),
        None => vec![0],
    };
    let ws = env.problem.class.workspace_name();
    let off = env.scene.arena.workspace_offset;
    let mut area = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for r in env.problem.regions.iter().filter(|r| r.target == ws) {
        for [x0, y0, x1, y1] in &r.ranges {
            area = [
                area[0].min(x0 + off[0]),
                area[1].min(y0 + off[1]),
                area[2].max(x1 + off[0]),
                area[3].max(y1 + off[1]),
            ];
        }
    }
    if !area.iter().all(|v| v.is_finite()) {
        return Err(SimError::Compose {
            message: "no workspace region with :ranges to place the distractor near".into(),
        });
    }
    Ok(Placement {
        body,
        qpos: super::idx(m.jnt_qposadr()[joint]),
        dof: super::idx(m.jnt_dofadr()[joint]),
        support,
        area,
    })
}
