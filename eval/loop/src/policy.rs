//! The [`Policy`] trait, what it sees ([`Observation`]), what it returns ([`PolicyOutput`]), and the separate
//! channel for privileged simulator state ([`Privileged`]).
//!
//! A policy sees what a robot sees: camera images by name, proprioception, the instruction and the step.
//! Nothing here is a simulator type, so the same policy runs in simulation and on a robot. A scripted expert
//! that reads the simulator's true state gets it through [`Policy::act_privileged`], which only a loop that
//! owns a simulator calls (and only when the episode allows it); every other policy ignores that channel.

use std::any::Any;

use nalgebra::Point3;
use probeact_probe::HiddenState;

use crate::error::{LoopError, PolicyError};

/// LIBERO's action: `[dx, dy, dz, dax, day, daz, g]`, a delta position and a delta axis-angle (each in
/// [-1, 1], scaled by the controller to 0.05 m and 0.5 rad) and the gripper (−1 open, +1 close).
pub type Action = [f64; 7];

/// The "hold still, gripper open" action (LIBERO's settling no-op).
pub const WAIT_ACTION: Action = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

/// Camera names as LIBERO (robosuite) calls them; a robot stack may use any names its policy expects.
pub mod cameras {
    /// The third-person camera (OpenVLA-OFT's `full_image`).
    pub const AGENTVIEW: &str = "agentview";
    /// The wrist camera (OpenVLA-OFT's `wrist_image`).
    pub const EYE_IN_HAND: &str = "robot0_eye_in_hand";
}

/// One camera's image, borrowed: RGB8, row-major, `height × width × 3` bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CameraImage<'a> {
    /// The camera's name ([`cameras`]).
    pub name: &'a str,
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `height * width * 3` bytes.
    pub rgb: &'a [u8],
}

impl CameraImage<'_> {
    /// Checks that the buffer holds `height × width × 3` bytes.
    ///
    /// # Errors
    /// [`LoopError::Shape`] naming the camera.
    pub fn check(&self) -> Result<(), LoopError> {
        let expected = self.width * self.height * 3;
        if self.rgb.len() == expected {
            Ok(())
        } else {
            Err(LoopError::Shape {
                what: format!("camera image `{}`", self.name),
                expected: format!("{}×{}×3 = {expected} bytes", self.height, self.width),
                got: self.rgb.len(),
            })
        }
    }
}

/// What a policy sees at one query.
#[derive(Debug, Clone)]
pub struct Observation<'a> {
    /// Camera images by name (empty when the environment renders none).
    pub images: Vec<CameraImage<'a>>,
    /// The robot's proprioception as the policy was trained on it (LIBERO / OpenVLA-OFT: 8 values, the grip
    /// site's position, the hand's axis-angle, the two finger joints).
    pub proprio: &'a [f64],
    /// End-effector position, metres, world frame (the chain's kinematics).
    pub ee: Point3<f64>,
    /// Gripper opening, metres.
    pub gripper_width: f64,
    /// The task's instruction.
    pub instruction: &'a str,
    /// Control steps executed so far this episode (settling no-ops excluded).
    pub step: usize,
}

impl<'a> Observation<'a> {
    /// The image of camera `name`, if the observation carries it.
    pub fn image(&self, name: &str) -> Option<&CameraImage<'a>> {
        self.images.iter().find(|i| i.name == name)
    }

    /// The image of camera `name`, checked, or an error naming `policy` and the camera.
    ///
    /// # Errors
    /// [`LoopError::MissingInput`] when absent, [`LoopError::Shape`] when its buffer has the wrong length.
    pub fn require_image(
        &self,
        policy: &'static str,
        name: &str,
    ) -> Result<&CameraImage<'a>, LoopError> {
        let img = self.image(name).ok_or_else(|| LoopError::MissingInput {
            policy,
            what: format!("the camera image `{name}`"),
        })?;
        img.check()?;
        Ok(img)
    }
}

/// One forward pass of a policy.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PolicyOutput {
    /// The action chunk, executed in order (OpenVLA-OFT: 8 actions per query). Never empty when returned by
    /// [`Policy::act`].
    pub actions: Vec<Action>,
    /// Hidden states of the same forward pass, one per exposed layer (empty when the policy has none).
    pub hidden: Vec<HiddenState>,
}

/// Privileged state of a simulated world: what the chain and the policy must not see on a robot, offered
/// by a simulator for scripted experts, the oracle's detections and ground-truth scoring.
pub trait Privileged {
    /// Objects the task picks, in goal order (a subtask each).
    fn pick_count(&self) -> usize;

    /// True position of subtask `subtask`'s pick object now, metres.
    fn pick_position(&self, subtask: usize) -> Option<Point3<f64>>;

    /// True positions of every object of interest (what a probe is trained to find; the oracle's
    /// detections), metres.
    ///
    /// # Errors
    /// When the world cannot locate one of them.
    fn object_positions(&self) -> Result<Vec<Point3<f64>>, LoopError>;

    /// The world itself, for a simulator's own expert to downcast.
    fn as_any(&self) -> &dyn Any;
}

/// A visuomotor policy: observation in, a chunk of actions (and hidden states) out.
pub trait Policy: Send {
    /// Computes the next action chunk from what a robot would see.
    ///
    /// # Errors
    /// The policy's own failures (a missing camera, a server fault, a backend error).
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError>;

    /// Computes the next chunk with the world's privileged state at hand. Only scripted experts read it;
    /// the default ignores `world` and calls [`act`](Self::act).
    ///
    /// # Errors
    /// As [`act`](Self::act).
    fn act_privileged(
        &mut self,
        obs: &Observation<'_>,
        world: &dyn Privileged,
    ) -> Result<PolicyOutput, PolicyError> {
        let _ = world;
        self.act(obs)
    }

    /// Forgets per-episode state; called before every episode.
    fn reset(&mut self) {}
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        (**self).act(obs)
    }

    fn act_privileged(
        &mut self,
        obs: &Observation<'_>,
        world: &dyn Privileged,
    ) -> Result<PolicyOutput, PolicyError> {
        (**self).act_privileged(obs, world)
    }

    fn reset(&mut self) {
        (**self).reset()
    }
}

/// A policy that repeats one chunk: for tests of the episode loop and as the no-op baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantPolicy {
    /// The chunk returned by every call.
    pub chunk: Vec<Action>,
}

impl Policy for ConstantPolicy {
    fn act(&mut self, _obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        if self.chunk.is_empty() {
            return Err(PolicyError::Shape {
                what: "ConstantPolicy.chunk".into(),
                expected: "at least one action".into(),
                got: 0,
            });
        }
        Ok(PolicyOutput {
            actions: self.chunk.clone(),
            hidden: Vec::new(),
        })
    }
}
