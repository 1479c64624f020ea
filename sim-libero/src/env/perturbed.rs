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
//! follow it; see [`crate::perturb::layout::instance_shifts`]). If that makes two geoms interpenetrate (contact
//! distance below −[`PENETRATION`] where the nominal state had no such contact), the shifts are halved, then
//! quartered, then dropped; what the levels give after this is measured in the crate README. The 10 no-op actions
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

struct Shift {
    /// qpos address of each shifted object's free joint, and its shift.
    objects: Vec<(usize, [f64; 2])>,
    /// Each shifted fixture: name, root body, shift.
    fixtures: Vec<(String, usize, [f64; 2])>,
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
        let mut scene = Scene::compose(paths, &problem)?;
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

    /// The instruction the policy is given: the paraphrase under a language perturbation, else the BDDL's.
    pub fn instruction(&self) -> &str {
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
            for i in 0..7 {
                self.data.qpos_mut()[self.ids.arm_qpos[i]] = q[i];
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

    fn shift_layout(&mut self, s: &Shift) -> Result<()> {
        let nominal = penetrations(&self.data);
        let model = self.data.model().clone();
        let qpos = self.data.qpos().to_vec();
        let fixtures = self.fixtures.clone();
        for scale in [1.0, 0.5, 0.25, 0.0] {
            let mut m = model.clone();
            self.fixtures = fixtures.clone();
            for (name, body, [dx, dy]) in &s.fixtures {
                let pos = &mut m.body_pos_mut()[*body];
                pos[0] += scale * dx;
                pos[1] += scale * dy;
                if let Some(p) = self.fixtures.get_mut(name) {
                    p.pos = m.body_pos()[*body];
                }
            }
            self.data
                .try_swap_model(Box::new(m))
                .map_err(|e| SimError::Mujoco {
                    message: format!("{e}"),
                })?;
            self.data.qpos_mut().copy_from_slice(&qpos);
            for (adr, [dx, dy]) in &s.objects {
                self.data.qpos_mut()[*adr] += scale * dx;
                self.data.qpos_mut()[adr + 1] += scale * dy;
            }
            self.data.forward();
            let now = penetrations(&self.data);
            let new = now.iter().any(|(pair, d)| {
                nominal
                    .get(pair)
                    .is_none_or(|d0| *d < d0 - PENETRATION)
            });
            if !new {
                break;
            }
        }
        Ok(())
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
                message: format!("light {i} is not a worldbody light; its direction would be body-relative"),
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
    let mut objects = Vec::new();
    for o in &env.scene.objects {
        let (Some(d), Some(j)) = (shifts.get(&o.name), o.joints.iter().find(|j| j.ends_with("_joint0"))) else {
            continue;
        };
        let jid = super::id(m, MjtObjBase::mjOBJ_JOINT, j, "joint")?;
        if m.jnt_type()[jid] == MjtJoint::mjJNT_FREE {
            objects.push((super::idx(m.jnt_qposadr()[jid]), *d));
        }
    }
    let fixtures = env
        .ids
        .fixture_bodies
        .iter()
        .filter_map(|(n, b)| shifts.get(n).map(|d| (n.clone(), *b, *d)))
        .collect();
    Ok(Shift { objects, fixtures })
}

fn placement(env: &Env, inst: &SceneInstance) -> Result<Placement> {
    let m = &env.base_model;
    let body = super::id(m, MjtObjBase::mjOBJ_BODY, &inst.root_body, "body")?;
    let joint = super::id(m, MjtObjBase::mjOBJ_JOINT, &format!("{}_joint0", inst.name), "joint")?;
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
    let mut area = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for r in env.problem.regions.iter().filter(|r| r.target == ws) {
        for [x0, y0, x1, y1] in &r.ranges {
            area = [area[0].min(x0 + off[0]), area[1].min(y0 + off[1]), area[2].max(x1 + off[0]), area[3].max(y1 + off[1])];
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
