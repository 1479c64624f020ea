//! Model ids the environment needs, and the post-compile model edits robosuite makes (site visibility).

use super::{id, idx};
use crate::compose::Scene;
use crate::error::Result;
use mujoco_rs::prelude::*;

pub(crate) struct Ids {
    pub(crate) grip_site: usize,
    pub(crate) hand_body: usize,
    pub(crate) arm_qpos: [usize; 7],
    pub(crate) arm_dof: [usize; 7],
    pub(crate) finger_qpos: [usize; 2],
    pub(crate) arm_act: [usize; 7],
    pub(crate) finger_act: [usize; 2],
    pub(crate) arm_limits: [[f64; 2]; 7],
    pub(crate) finger_ranges: [[f64; 2]; 2],
    pub(crate) fixture_bodies: Vec<(String, usize)>,
    pub(crate) instance_bodies: Vec<(String, usize)>,
}

/// A stove whose burner site LIBERO shows while the stove is on (`set_visualization`).
pub(crate) struct Burner {
    pub(crate) site: usize,
    pub(crate) knob_qpos: Vec<usize>,
}

impl Ids {
    pub(crate) fn new(m: &MjModel, scene: &Scene) -> Result<Self> {
        let (act_t, body_t, joint_t, site_t) = (
            MjtObjBase::mjOBJ_ACTUATOR,
            MjtObjBase::mjOBJ_BODY,
            MjtObjBase::mjOBJ_JOINT,
            MjtObjBase::mjOBJ_SITE,
        );
        let joint = |n: &str| id(m, joint_t, n, "joint");
        let mut arm_qpos = [0; 7];
        let mut arm_dof = [0; 7];
        let mut arm_act = [0; 7];
        let mut arm_limits = [[0.0; 2]; 7];
        for i in 0..7 {
            let j = joint(&format!("robot0_joint{}", i + 1))?;
            arm_qpos[i] = idx(m.jnt_qposadr()[j]);
            arm_dof[i] = idx(m.jnt_dofadr()[j]);
            arm_act[i] = id(m, act_t, &format!("robot0_torq_j{}", i + 1), "actuator")?;
            arm_limits[i] = m.actuator_ctrlrange()[arm_act[i]];
        }
        let mut finger_qpos = [0; 2];
        let mut finger_act = [0; 2];
        let mut finger_ranges = [[0.0; 2]; 2];
        for i in 0..2 {
            finger_qpos[i] =
                idx(m.jnt_qposadr()[joint(&format!("gripper0_finger_joint{}", i + 1))?]);
            finger_act[i] = id(
                m,
                act_t,
                &format!("gripper0_gripper_finger_joint{}", i + 1),
                "actuator",
            )?;
            finger_ranges[i] = m.actuator_ctrlrange()[finger_act[i]];
        }
        let body = |n: &str| id(m, body_t, n, "body");
        Ok(Self {
            grip_site: id(m, site_t, "gripper0_grip_site", "site")?,
            hand_body: body("robot0_right_hand")?,
            arm_qpos,
            arm_dof,
            finger_qpos,
            arm_act,
            finger_act,
            arm_limits,
            finger_ranges,
            fixture_bodies: scene
                .fixtures
                .iter()
                .map(|f| Ok((f.name.clone(), body(&f.root_body)?)))
                .collect::<Result<_>>()?,
            instance_bodies: scene
                .objects
                .iter()
                .chain(&scene.fixtures)
                .map(|f| Ok((f.name.clone(), body(&f.root_body)?)))
                .collect::<Result<_>>()?,
        })
    }
}

pub(crate) fn burners(m: &MjModel, scene: &Scene) -> Result<Vec<Burner>> {
    let mut out = Vec::new();
    for f in scene
        .objects
        .iter()
        .chain(&scene.fixtures)
        .filter(|f| matches!(f.category.as_str(), "flat_stove" | "yellow_stove"))
    {
        let site = id(
            m,
            MjtObjBase::mjOBJ_SITE,
            &format!("{}_burner", f.name),
            "site",
        )?;
        let knob_qpos = f
            .joints
            .iter()
            .filter(|j| !j.ends_with("_joint0"))
            .map(|j| {
                Ok(idx(
                    m.jnt_qposadr()[id(m, MjtObjBase::mjOBJ_JOINT, j, "joint")?]
                ))
            })
            .collect::<Result<_>>()?;
        out.push(Burner { site, knob_qpos });
    }
    Ok(out)
}

/// robosuite's `visualize(all False)` at reset: negates every positive site alpha of the gripper and of the
/// objects and fixtures (arena sites are untouched).
/// `extra` are instances outside the BDDL (the distractor), treated like objects.
pub(crate) fn hide_sites(
    model: &mut MjModel,
    scene: &Scene,
    extra: &[crate::compose::SceneInstance],
) -> Result<()> {
    let mut roots = vec![id(model, MjtObjBase::mjOBJ_BODY, "robot0_base", "body")?];
    for i in scene.objects.iter().chain(&scene.fixtures).chain(extra) {
        roots.push(id(model, MjtObjBase::mjOBJ_BODY, &i.root_body, "body")?);
    }
    let site_body: Vec<usize> = model.site_bodyid().iter().map(|b| idx(*b)).collect();
    let body_root: Vec<usize> = model.body_rootid().iter().map(|b| idx(*b)).collect();
    for (s, b) in site_body.iter().enumerate() {
        if roots.contains(&body_root[*b]) {
            let rgba = &mut model.site_rgba_mut()[s];
            if rgba[3] > 0.0 {
                rgba[3] = -rgba[3];
            }
        }
    }
    Ok(())
}
