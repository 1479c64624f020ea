//! [`LiberoEnv`]: a sim-libero [`Env`] as the loop's [`Environment`], with its privileged state (the task's
//! objects of interest, the simulator itself for the scripted expert) behind [`Privileged`].

use std::any::Any;

use nalgebra::Point3;
use probeact_loop::{cameras, CameraImage, Environment, LoopError, Observation, Privileged};
use probeact_sim_libero::{Env, Images, RgbImage, SimError, StepResult};

use crate::benchmark::truth::Interests;

/// One episode's view of an [`Env`]: made by [`LiberoEnv::reset`], which resets the simulator.
pub struct LiberoEnv<'e> {
    env: &'e mut Env,
    last: StepResult,
    interests: Interests,
    instruction: String,
}

impl<'e> LiberoEnv<'e> {
    /// Resets `env` to init state `init` with fixture seed `seed` and wraps it.
    ///
    /// # Errors
    /// The simulator's, when the init state or the scene cannot be loaded.
    pub fn reset(env: &'e mut Env, init: usize, seed: u64) -> Result<Self, SimError> {
        let last = env.reset(init, seed)?;
        let interests = Interests::of(env);
        let instruction = env.instruction().to_string();
        Ok(Self {
            env,
            last,
            interests,
            instruction,
        })
    }

    /// The simulator.
    pub fn env(&self) -> &Env {
        self.env
    }

    /// The simulator, mutably (rendering extra views for a video; never the episode's own state).
    pub fn env_mut(&mut self) -> &mut Env {
        self.env
    }

    /// The result of the last action (or of the reset).
    pub fn last(&self) -> &StepResult {
        &self.last
    }

    /// The task's objects of interest.
    pub fn interests(&self) -> &Interests {
        &self.interests
    }
}

/// The loop's observation of a simulator state and its images (when rendered): what a policy sees.
pub fn observation<'a>(
    state: &'a probeact_sim_libero::Observation,
    images: Option<&'a Images>,
    instruction: &'a str,
) -> Observation<'a> {
    let images = match images {
        Some(i) => vec![
            camera(cameras::AGENTVIEW, &i.agentview),
            camera(cameras::EYE_IN_HAND, &i.eye_in_hand),
        ],
        None => Vec::new(),
    };
    Observation {
        images,
        proprio: &state.proprio,
        ee: Point3::from(state.eef_pos),
        gripper_width: state.gripper_width,
        instruction,
        step: 0,
    }
}

fn camera<'a>(name: &'a str, img: &'a RgbImage) -> CameraImage<'a> {
    CameraImage {
        name,
        width: img.width,
        height: img.height,
        rgb: &img.data,
    }
}

impl Environment for LiberoEnv<'_> {
    type Error = SimError;

    fn observe(&self) -> Observation<'_> {
        observation(&self.last.observation, self.env.images(), &self.instruction)
    }

    fn step(&mut self, action: &probeact_loop::Action) -> Result<bool, SimError> {
        self.last = self.env.step(action)?;
        Ok(self.last.success)
    }

    /// Draws the cameras' images of the latest observation (only queries and video frames are drawn).
    fn prepare_observation(&mut self) -> Result<(), SimError> {
        self.env.render_images().map(|_| ())
    }

    fn privileged(&self) -> Option<&dyn Privileged> {
        Some(self)
    }
}

impl Privileged for LiberoEnv<'_> {
    fn pick_count(&self) -> usize {
        self.interests.len()
    }

    fn pick_position(&self, subtask: usize) -> Option<Point3<f64>> {
        self.interests.pick(&self.last.observation, subtask)
    }

    fn object_positions(&self) -> Result<Vec<Point3<f64>>, LoopError> {
        self.interests
            .positions(self.env, &self.last.observation)
            .map_err(LoopError::env)
    }

    /// The [`Env`] (downcast with `as_any().downcast_ref::<Env>()`).
    fn as_any(&self) -> &dyn Any {
        &*self.env
    }
}
