//! One control step as the video and the rerun recording show it, read once from the episode loop's
//! [`StepView`]: the chain's record, the simulator's true objects, the end effector, and the action before
//! and after the filter. Also the one place a shot of the scene is taken ([`shoot`]), with the episode's
//! sensor noise on the agentview image as the policy's own camera gets it.

use probeact_sim_libero::{Cameras, Env, Images};

use super::overlay::Marks;
use crate::benchmark::StepView;
use crate::error::EvalError;
use crate::intervention::StepRecord;

/// What one step shows.
#[derive(Debug, Clone)]
pub struct Shown<'a> {
    /// Control step index.
    pub step: usize,
    /// The chain's record of the step.
    pub record: &'a StepRecord,
    /// True positions of the objects of interest before the action, metres (simulator; never seen by the
    /// chain).
    pub truth: Vec<[f64; 3]>,
    /// The end effector the chain saw, metres.
    pub ee: [f64; 3],
    /// The policy's translation command (action units; the first three of its action).
    pub proposed: [f64; 3],
    /// The translation sent after the filter (the proposed one in the baseline arm, where the chain only
    /// watches).
    pub sent: [f64; 3],
}

impl<'a> Shown<'a> {
    /// The step of `v`; `None` when no chain ran (nothing to show but the image).
    #[must_use]
    pub fn of(v: &StepView<'a>) -> Option<Self> {
        let record = v.record?;
        let xyz = |a: &[f64; 7]| [a[0], a[1], a[2]];
        Some(Self {
            step: v.step,
            record,
            truth: v.truth.iter().map(|p| [p.x, p.y, p.z]).collect(),
            ee: v.ee.into(),
            proposed: xyz(v.proposed),
            sent: xyz(v.sent),
        })
    }

    /// The marks the video draws for this step.
    #[must_use]
    pub fn marks(&self) -> Marks<'_> {
        Marks {
            record: self.record,
            truth: &self.truth,
            ee: Some(self.ee),
        }
    }
}

/// Renders `cameras` on `env`'s current state; the agentview image gets the episode's sensor noise (frame
/// index `frame`, counting this observer's shots), the hand camera none (LIBERO-plus corrupts agentview only).
///
/// # Errors
/// Rendering and the noise model's errors.
pub fn shoot(env: &mut Env, cameras: &mut Cameras, frame: u64) -> Result<Images, EvalError> {
    let mut shot = env.render(cameras)?;
    shot.agentview = env.perturbation().agentview_image(shot.agentview, frame)?;
    Ok(shot)
}
