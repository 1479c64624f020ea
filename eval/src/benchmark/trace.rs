//! Per-step traces: one JSON line per control step of one episode and arm (what the chain saw, decided and
//! sent, beside the simulator's truth), for reading an episode step by step. `probeact eval --trace DIR`
//! writes `DIR/ep<id>-<arm>.jsonl`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::record::Arm;
use super::truth::Interests;
use crate::error::EvalError;
use crate::intervention::StepRecord;
use probeact_loop::StepView;
use probeact_sim_libero::Env;

/// One trace line.
#[derive(Debug, Clone, Serialize)]
pub struct TraceLine<'a> {
    /// Control step.
    pub step: usize,
    /// End-effector position the chain saw, metres.
    pub ee: [f64; 3],
    /// Gripper width the chain saw, metres.
    pub q: f64,
    /// The policy's action.
    pub proposed: &'a [f64],
    /// The action sent.
    pub sent: &'a [f64],
    /// True positions of the objects of interest (pick objects, then place targets), metres.
    pub truth: Vec<[f64; 3]>,
    /// The chain's record.
    pub record: &'a StepRecord,
    /// The end effector's true height after the step, metres: what the grasp-attempt scorer
    /// ([`AttemptScorer`](super::truth::AttemptScorer)) reads, so that a replay scores attempts as the run did.
    pub after_ee_z: f64,
    /// The current subtask's true pick object's height after the step, metres (`None` past the last pick):
    /// the scorer's other input.
    pub after_pick_z: Option<f64>,
}

/// Collects an episode's trace in memory and writes it whole at the end (a trace is small: ~1 KB a step).
#[derive(Debug, Default)]
pub struct Trace {
    lines: Vec<String>,
    error: Option<String>,
    interests: Option<Interests>,
}

impl Trace {
    /// Adds a step; `env` is the environment after the step (as the episode's observer receives it).
    pub fn push(&mut self, env: &Env, v: &StepView<'_>) {
        let Some(record) = v.record else {
            return;
        };
        let after = env.observation();
        let interests = self.interests.get_or_insert_with(|| Interests::of(env));
        let line = TraceLine {
            step: v.step,
            ee: v.ee.into(),
            q: v.gripper_width,
            proposed: v.proposed,
            sent: v.sent,
            truth: v.truth.iter().map(|p| [p.x, p.y, p.z]).collect(),
            record,
            after_ee_z: after.eef_pos[2],
            after_pick_z: interests.pick(&after, v.subtask).map(|p| p.z),
        };
        match serde_json::to_string(&line) {
            Ok(s) => self.lines.push(s),
            Err(e) => {
                self.error
                    .get_or_insert_with(|| format!("step {}: {e}", v.step));
            }
        }
    }

    /// The file of episode `id`, arm `arm` under `dir`.
    pub fn path(dir: &Path, id: usize, arm: Arm) -> PathBuf {
        let arm = match arm {
            Arm::Baseline => "baseline",
            Arm::Probeact => "probeact",
        };
        dir.join(format!("ep{id:05}-{arm}.jsonl"))
    }

    /// Writes the lines to `path` (through a temporary file, so a trace is whole or absent).
    ///
    /// # Errors
    /// [`EvalError::Io`] naming the file, or [`EvalError::Format`] if a step could not be serialised.
    pub fn write(&self, path: &Path) -> Result<(), EvalError> {
        if let Some(reason) = &self.error {
            return Err(EvalError::Format {
                path: path.to_path_buf(),
                reason: reason.clone(),
            });
        }
        let mut f = crate::output::AtomicFile::create(path)?;
        for l in &self.lines {
            f.write_all(l.as_bytes())?;
            f.write_all(b"\n")?;
        }
        f.commit()
    }
}
