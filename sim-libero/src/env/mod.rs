//! The LIBERO environment: reset from an init state, step with 7-D actions, observations and success.

mod ids;
mod liberoplus;
mod obs;
mod perturbed;
mod state;

pub use liberoplus::{noise_of, Instruction, INIT_ROW};
pub use obs::{mat2quat, quat2axisangle, EnvConfig, Observation, StepResult};

use ids::{burners, hide_sites, Burner, Ids};
use obs::ObsTimer;

use crate::bddl::Problem;
use crate::compose::robot::{GRIPPER_INIT_QPOS, INIT_QPOS};
use crate::compose::Scene;
use crate::controller::{gripper_step, ArmState, Jac, Osc, M7, V7};
use crate::error::{Result, SimError};
use crate::init_states::InitStates;
use crate::paths::DataPaths;
use crate::placement::{fixture_poses, Pose};
use crate::predicates::{CompiledAtom, PredicateIndex};
use crate::suite::{find_task, Suite, Task};
use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Vector3};

use std::collections::BTreeMap;

/// Physics sub-steps per action (20 Hz control, 2 ms physics).
pub const SUBSTEPS: usize = 25;

/// A LIBERO task running on MuJoCo.
pub struct Env {
    /// The task.
    pub task: Task,
    /// Its BDDL problem.
    pub problem: Problem,
    /// The composed scene.
    pub scene: Scene,
    /// The init states.
    pub init_states: InitStates,
    config: EnvConfig,
    base_model: MjModel,
    pub(crate) data: MjData<Box<MjModel>>,
    ids: Ids,
    goal: Vec<CompiledAtom>,
    pred_index: PredicateIndex,
    osc: Osc,
    stale: Option<ArmState>,
    gripper: [f64; 2],
    steps: usize,
    fixture_override: BTreeMap<String, Pose>,
    fixtures: BTreeMap<String, Pose>,
    timer: ObsTimer,
    proprio: [f64; 8],
    cameras: Option<crate::render::Cameras>,
    /// The images of the latest policy observation, once drawn.
    images: Option<crate::render::Images>,
    /// The sensor-noise frame index of the latest policy observation while it is synced but not drawn yet.
    pending: Option<u64>,
    timing: EnvTiming,
    burners: Vec<Burner>,
    /// qpos / qvel widths the init states fill (the whole model unless a distractor was added).
    init_nq: usize,
    init_nv: usize,
    /// Policy observations sampled since the reset (the sensor-noise frame index).
    frame: u64,
    /// The perturbation and its precomputed ids (None: nominal, and every hook below is skipped).
    applied: Option<Box<perturbed::Applied>>,
    /// The arm joints robosuite's reset writes before the init state (`init_qpos`).
    reset_arm: [f64; 7],
    /// The LIBERO-plus variant run by its own rules ([`Env::liberoplus`]).
    liberoplus: Option<Box<liberoplus::LiberoPlusRun>>,
}

/// Where an env's time went, seconds, summed since it was made.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnvTiming {
    /// Physics and control in [`Env::step`] (scene syncs excluded).
    pub physics_s: f64,
    /// Copying states into the camera scenes (every policy observation, with cameras).
    pub sync_s: f64,
    /// Drawing and reading back images ([`Env::render_images`]).
    pub render_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Observations drawn.
    pub renders: u64,
}

fn id(model: &MjModel, kind: MjtObjBase, name: &str, what: &'static str) -> Result<usize> {
    model
        .name_to_id(kind, name)
        .ok_or_else(|| SimError::UnknownName {
            kind: what,
            name: name.to_string(),
        })
}

fn idx(v: i32) -> usize {
    usize::try_from(v).unwrap_or(0)
}

impl Env {
    /// Loads task `task` (index or name) of `suite`: the nominal scene ([`Env::with_perturbation`] for others).
    pub fn new(paths: &DataPaths, suite: Suite, task: &str, config: EnvConfig) -> Result<Self> {
        let task = find_task(paths, suite, task)?;
        let problem = Problem::from_file(&task.bddl_path)?;
        let scene = Scene::compose(paths, &problem).map_err(|e| e.in_bddl(&task.bddl_path))?;
        Self::from_parts(task, problem, scene, &[], config)
    }

    /// The environment of a composed `scene`; `extra` are instances appended after the BDDL ones (the
    /// distractor), whose joints the init states do not cover.
    pub(crate) fn from_parts(
        task: Task,
        problem: Problem,
        scene: Scene,
        extra: &[crate::compose::SceneInstance],
        config: EnvConfig,
    ) -> Result<Self> {
        let init_states = InitStates::load(&task.init_path)?;
        Self::from_parts_with(task, problem, scene, extra, config, init_states)
    }

    /// [`Env::from_parts`] with the init states given (LIBERO-plus's own files).
    pub(crate) fn from_parts_with(
        task: Task,
        problem: Problem,
        scene: Scene,
        extra: &[crate::compose::SceneInstance],
        config: EnvConfig,
        init_states: InitStates,
    ) -> Result<Self> {
        let mut base_model = MjModel::from_xml_string(&scene.xml).map_err(|e| {
            SimError::Mujoco {
                message: format!("{e}"),
            }
            .in_bddl(&task.bddl_path)
        })?;
        // Free joints only: 7 qpos and 6 dofs each.
        let (nq, nv) = (base_model.ffi().nq as usize, base_model.ffi().nv as usize);
        let init_nq = nq.saturating_sub(7 * extra.len());
        let init_nv = nv.saturating_sub(6 * extra.len());
        init_states.check_width(init_nq, init_nv)?;
        hide_sites(&mut base_model, &scene, extra)?;
        let ids = Ids::new(&base_model, &scene)?;
        let goal = problem
            .goal
            .iter()
            .map(|a| CompiledAtom::new(a, &scene, &base_model))
            .collect::<Result<Vec<_>>>()
            .map_err(|e| e.in_bddl(&task.bddl_path))?;
        let pred_index = PredicateIndex::new(&base_model, &scene)?;
        let burners = burners(&base_model, &scene)?;
        let model = Box::new(base_model.clone());
        let data = MjData::try_new(model).map_err(|e| SimError::Mujoco {
            message: format!("{e}"),
        })?;
        let zero = ArmState {
            ee_pos: Vector3::zeros(),
            ee_ori: Matrix3::identity(),
            ee_vel: Vector3::zeros(),
            ee_angvel: Vector3::zeros(),
            q: V7::zeros(),
            qd: V7::zeros(),
            jp: Jac::zeros(),
            jr: Jac::zeros(),
            mass: M7::identity(),
        };
        Ok(Self {
            task,
            problem,
            scene,
            init_states,
            config,
            base_model,
            data,
            ids,
            goal,
            pred_index,
            osc: Osc::new(&zero),
            stale: None,
            gripper: [0.0; 2],
            steps: 0,
            fixture_override: BTreeMap::new(),
            fixtures: BTreeMap::new(),
            timer: ObsTimer {
                t: 0.0,
                sampled: false,
            },
            proprio: [0.0; 8],
            cameras: None,
            images: None,
            pending: None,
            timing: EnvTiming::default(),
            burners,
            init_nq,
            init_nv,
            frame: 0,
            applied: None,
            reset_arm: INIT_QPOS,
            liberoplus: None,
        })
    }

    /// Fixes fixture poses for the following resets (keyed by instance or root body name); the others are still
    /// sampled.
    pub fn set_fixture_poses(&mut self, poses: BTreeMap<String, Pose>) -> Result<()> {
        for k in poses.keys() {
            if !self
                .scene
                .fixtures
                .iter()
                .any(|f| &f.name == k || &f.root_body == k)
            {
                return Err(SimError::UnknownName {
                    kind: "fixture",
                    name: k.clone(),
                });
            }
            if poses[k]
                .pos
                .iter()
                .chain(&poses[k].quat)
                .any(|v| !v.is_finite())
            {
                return Err(SimError::Config {
                    field: "fixtures",
                    message: format!("{k}: non-finite pose"),
                });
            }
        }
        self.fixture_override = poses;
        Ok(())
    }

    /// The fixture poses of the current episode.
    pub fn fixture_poses(&self) -> &BTreeMap<String, Pose> {
        &self.fixtures
    }

    /// Starts an episode from init state `init_index`; `seed` drives the fixture placement.
    pub fn reset(&mut self, init_index: usize, seed: u64) -> Result<StepResult> {
        let row = self.init_states.row(init_index)?.to_vec();
        // Hard reset: a fresh model with the episode's fixture poses (written after compiling, as robosuite).
        self.fixtures = fixture_poses(&self.problem, &self.scene, seed, &self.fixture_override);
        let mut model = self.base_model.clone();
        for (name, body) in &self.ids.fixture_bodies {
            if let Some(p) = self.fixtures.get(name) {
                model.body_pos_mut()[*body] = p.pos;
                model.body_quat_mut()[*body] = p.quat;
            }
        }
        self.data
            .try_swap_model(Box::new(model))
            .map_err(|e| SimError::Mujoco {
                message: format!("{e}"),
            })?;
        self.data.reset();
        // Robot reset: arm at init_qpos, controller created there (its cache is what the first sub-step uses).
        for (i, a) in self.ids.arm_qpos.iter().enumerate() {
            self.data.qpos_mut()[*a] = self.reset_arm[i];
        }
        self.data.forward();
        let reset_state = self.arm_state();
        self.osc = Osc::new(&reset_state);
        for (i, a) in self.ids.finger_qpos.iter().enumerate() {
            self.data.qpos_mut()[*a] = GRIPPER_INIT_QPOS[i];
        }
        self.gripper = [0.0; 2];
        // set_init_state: time, qpos, qvel, then forward.
        let (nq, nv) = (self.init_nq, self.init_nv);
        self.data.set_time(row[0]);
        self.data.qpos_mut()[..nq].copy_from_slice(&row[1..1 + nq]);
        self.data.qvel_mut()[..nv].copy_from_slice(&row[1 + nq..1 + nq + nv]);
        self.data.forward();
        self.stale = self.config.stale_first_substep.then_some(reset_state);
        self.steps = 0;
        self.frame = 0;
        self.apply_after_init()?;
        // robosuite: observables reset, then forced updates at reset and in set_init_state (each advances the timer).
        self.timer = ObsTimer {
            t: 0.0,
            sampled: false,
        };
        self.timer.update(true);
        self.post_process();
        self.timer.update(true);
        self.sample_policy_obs()?;
        Ok(self.result())
    }

    /// Applies one 7-D action `[dx, dy, dz, dax, day, daz, g]` (arm part clipped to [-1, 1]; g: +1 close).
    pub fn step(&mut self, action: &[f64]) -> Result<StepResult> {
        if action.len() != 7 {
            return Err(SimError::Action {
                index: action.len(),
                message: format!("expected 7 components, got {}", action.len()),
            });
        }
        if let Some(i) = action.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Action {
                index: i,
                message: "not finite".into(),
            });
        }
        let arm = [
            action[0], action[1], action[2], action[3], action[4], action[5],
        ];
        let t0 = std::time::Instant::now();
        let sync_before = self.timing.sync_s;
        for sub in 0..SUBSTEPS {
            // robosuite runs mj_forward, the controller, then mj_step (which repeats the forward with the new
            // controls). mj_step1 / mj_step2 compute the same stages once each, in the same order, so the state
            // is the same and a full forward pass per sub-step is saved.
            self.data.step1();
            let state = match (sub, self.stale.take()) {
                (0, Some(stale)) => stale,
                _ => self.arm_state(),
            };
            if sub == 0 {
                self.osc.set_goal(&arm, &state);
            }
            let bias = V7::from_fn(|i, _| self.data.qfrc_bias()[self.ids.arm_dof[i]]);
            let tau = self.osc.torques(&state, &bias);
            let fingers = gripper_step(&mut self.gripper, action[6], self.ids.finger_ranges);
            let ctrl = self.data.ctrl_mut();
            for i in 0..7 {
                let [lo, hi] = self.ids.arm_limits[i];
                ctrl[self.ids.arm_act[i]] = tau[i].clamp(lo, hi);
            }
            ctrl[self.ids.finger_act[0]] = fingers[0];
            ctrl[self.ids.finger_act[1]] = fingers[1];
            self.data.step2();
            if self.config.robosuite_obs_timing && self.timer.update(false) {
                self.sample_policy_obs()?;
            }
        }
        if !self.config.robosuite_obs_timing {
            self.sample_policy_obs()?;
        }
        self.post_process();
        self.steps += 1;
        // Physics is the step's time less the scene syncs it made.
        self.timing.physics_s += t0.elapsed().as_secs_f64() - (self.timing.sync_s - sync_before);
        self.timing.steps += 1;
        Ok(self.result())
    }

    /// Turns on the two policy cameras. Each policy observation then copies the state into their scenes
    /// (cheap); the images are drawn only when read, by [`Env::render_images`] (see there).
    pub fn enable_cameras(&mut self, config: crate::render::CameraConfig) -> Result<()> {
        self.cameras = Some(crate::render::Cameras::new(self.data.model(), config)?);
        self.sample_policy_obs()
    }

    /// The camera images of the latest policy observation if they have been drawn ([`Env::render_images`]);
    /// `None` without cameras, or while the latest observation is not drawn yet.
    pub fn images(&self) -> Option<&crate::render::Images> {
        self.images.as_ref().filter(|_| self.pending.is_none())
    }

    /// The camera images of the latest policy observation, drawn now if they were not yet (`None` without
    /// cameras). Drawing only what is read (a policy query, a video frame) instead of every step is where a
    /// chunked episode saves most of its time on software GL; the image is byte-identical to one drawn at the
    /// step itself, because the scenes were synced then. Under a sensor-noise perturbation the `agentview`
    /// image is the corrupted one, its frame index the number of observations sampled since the reset before
    /// this one (drawn or not), as when every observation was drawn; the wrist image never is.
    pub fn render_images(&mut self) -> Result<Option<&crate::render::Images>> {
        if let (Some(frame), Some(c)) = (self.pending, self.cameras.as_mut()) {
            let t = std::time::Instant::now();
            let mut images = c.draw()?;
            if let Some(a) = &self.applied {
                images.agentview = a.perturbation.agentview_image(images.agentview, frame)?;
            }
            let orientation = c.config().orientation;
            images.agentview = self.liberoplus_noise(images.agentview, frame, orientation)?;
            self.images = Some(images);
            self.pending = None;
            self.timing.render_s += t.elapsed().as_secs_f64();
            self.timing.renders += 1;
        }
        Ok(self.images.as_ref())
    }

    /// Time spent since the env was made (physics, scene syncs, drawing), for overhead tables.
    pub fn timing(&self) -> EnvTiming {
        self.timing
    }

    /// LIBERO's `_post_process` + `set_visualization`: a stove's burner site alpha becomes `1 − alpha` when its
    /// visibility (stove on: knob ≥ 0.5) disagrees with the sign of the alpha. Editing the model means swapping in
    /// an edited copy; it happens only when a stove switches.
    fn post_process(&mut self) {
        let mut edits = Vec::new();
        for b in &self.burners {
            let on = b
                .knob_qpos
                .iter()
                .any(|j| crate::catalog::Threshold::AtLeast(0.5).holds(self.data.qpos()[*j]));
            let alpha = self.data.model().site_rgba()[b.site][3];
            if (alpha <= 0.0 && on) || (alpha > 0.0 && !on) {
                edits.push((b.site, 1.0 - alpha));
            }
        }
        if edits.is_empty() {
            return;
        }
        let mut m = self.data.model().clone();
        for (site, alpha) in edits {
            m.site_rgba_mut()[site][3] = alpha;
        }
        // Same layout by construction, so the swap cannot be refused.
        let _ = self.data.try_swap_model(Box::new(m));
    }

    fn sample_policy_obs(&mut self) -> Result<()> {
        let d = &self.data;
        let p = d.site_xpos()[self.ids.grip_site];
        let aa = quat2axisangle(d.xquat()[self.ids.hand_body]);
        let f = self.ids.finger_qpos.map(|a| d.qpos()[a]);
        self.proprio = [p[0], p[1], p[2], aa[0], aa[1], aa[2], f[0], f[1]];
        if let Some(c) = self.cameras.as_mut() {
            let t = std::time::Instant::now();
            c.sync(&mut self.data)?;
            self.timing.sync_s += t.elapsed().as_secs_f64();
            self.pending = Some(self.frame);
            self.images = None;
            self.frame += 1;
        }
        Ok(())
    }

    /// Truth of each goal atom now.
    pub fn atoms(&self) -> Vec<bool> {
        self.goal
            .iter()
            .map(|a| a.eval(&self.data, &self.pred_index))
            .collect()
    }

    /// The goal atoms.
    pub fn goal_atoms(&self) -> Vec<crate::bddl::Atom> {
        self.goal.iter().map(|a| a.atom.clone()).collect()
    }

    /// The compiled model of the current episode.
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// The simulation data (read-only).
    pub fn data(&self) -> &MjData<Box<MjModel>> {
        &self.data
    }

    /// Renders agentview and the hand camera of the current state with `cameras` (made for this env's model):
    /// the scene as it is (camera, lights, textures, layout perturbed), without sensor noise.
    pub fn render(
        &mut self,
        cameras: &mut crate::render::Cameras,
    ) -> Result<crate::render::Images> {
        cameras.render(&mut self.data)
    }

    /// Creates cameras for this env's model.
    pub fn cameras(&self, config: crate::render::CameraConfig) -> Result<crate::render::Cameras> {
        crate::render::Cameras::new(self.data.model(), config)
    }

    /// Loads a flattened state `[time, qpos, qvel]` and recomputes kinematics and contacts (no controller
    /// quirk is armed: this is for inspecting states, e.g. predicate checks).
    pub fn set_state(&mut self, row: &[f64]) -> Result<()> {
        let (nq, nv) = (self.data.qpos().len(), self.data.qvel().len());
        if row.len() != 1 + nq + nv {
            return Err(SimError::InitStateWidth {
                origin: "set_state".into(),
                found: row.len(),
                expected: 1 + nq + nv,
                nq,
                nv,
            });
        }
        if let Some(i) = row.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Config {
                field: "state",
                message: format!("value {i} is not finite"),
            });
        }
        self.data.set_time(row[0]);
        self.data.qpos_mut().copy_from_slice(&row[1..1 + nq]);
        self.data.qvel_mut().copy_from_slice(&row[1 + nq..]);
        self.data.forward();
        self.stale = None;
        Ok(())
    }

    fn result(&self) -> StepResult {
        let atoms = self.atoms();
        StepResult {
            observation: self.observation(),
            success: atoms.iter().all(|a| *a),
            atoms,
            step: self.steps,
        }
    }
}
