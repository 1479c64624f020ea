//! Per-step traces: one JSON line per control step of one episode and arm (what the chain saw, decided and
//! sent, beside the simulator's truth), for reading an episode step by step. `probeact eval --trace DIR`
//! writes `DIR/ep<id>-<arm>.jsonl`.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::record::Arm;
use crate::error::EvalError;
use crate::intervention::StepRecord;
use probeact_loop::StepView;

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
}

/// Collects an episode's trace in memory and writes it whole at the end (a trace is small: ~1 KB a step).
#[derive(Debug, Default)]
pub struct Trace {
    lines: Vec<String>,
    error: Option<String>,
}

impl Trace {
    /// Adds a step.
    pub fn push(&mut self, v: &StepView<'_>) {
        let Some(record) = v.record else {
            return;
        };
        let line = TraceLine {
            step: v.step,
            ee: v.ee.into(),
            q: v.gripper_width,
            proposed: v.proposed,
            sent: v.sent,
            truth: v.truth.iter().map(|p| [p.x, p.y, p.z]).collect(),
            record,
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
