//! Replaying a passive chain's per-step trace (`eval --trace`) through the tracker and the state machine
//! under another config: what the detector would have reported on the same steps, scored against the same
//! simulator truth, without running the simulator or the policy again.
//!
//! This is exact only for a chain that did not act: in the baseline arm the policy's actions went to the
//! simulator untouched, so every step of the trace happened whatever the chain's config. (A ProbeAct arm's
//! trace shows steps its own chain changed; another config would have changed them otherwise.)
//!
//! Two perceptions can be replayed: the trace's own detections (what the probe, or the oracle, gave the chain
//! at each query) and the simulator's true positions of the objects of interest at the same queries (an
//! oracle replay: the same steps, perfect perception), which separates the detector's rules from the probe's
//! error. [`check_exact`] replays the recorded config and compares with the record: a replay that cannot
//! reproduce its own run is refused.

use std::path::Path;

use nalgebra::Point3;
use probeact_fsm::Event;
use serde::Deserialize;

use super::record::{EpisodeRecord, GraspAttempt};
use super::truth::AttemptScorer;
use crate::error::EvalError;
use crate::intervention::{
    from_config, FaultStage, InterventionConfig, Perception, StepInput, StepRecord,
};
use probeact_probe::FixedProbe;

/// One line of a trace, as [`super::trace::TraceLine`] writes it.
#[derive(Debug, Clone, Deserialize)]
pub struct TraceStep {
    /// Control step.
    pub step: usize,
    /// End-effector position the chain saw, metres.
    pub ee: [f64; 3],
    /// Gripper width the chain saw, metres.
    pub q: f64,
    /// The policy's action.
    pub proposed: Vec<f64>,
    /// The action sent.
    pub sent: Vec<f64>,
    /// True positions of the objects of interest, metres.
    pub truth: Vec<[f64; 3]>,
    /// The chain's record.
    pub record: StepRecord,
    /// The end effector's true height after the step (absent in traces written before 2026-12-21).
    #[serde(default)]
    pub after_ee_z: Option<f64>,
    /// The pick object's true height after the step.
    #[serde(default)]
    pub after_pick_z: Option<f64>,
}

impl TraceStep {
    /// Whether the chain got a new frame of perception this step (a policy query), as opposed to a step
    /// inside an action chunk: it then had detections, or a probe error in their place.
    pub fn is_frame(&self) -> bool {
        !self.record.detections.is_empty()
            || self
                .record
                .error
                .as_ref()
                .is_some_and(|e| e.stage == FaultStage::Probe)
    }
}

/// Reads a trace file.
///
/// # Errors
/// [`EvalError::Io`] naming the file; [`EvalError::Format`] naming the file and line for a line that is not a
/// trace step, or one written before traces recorded the scorer's inputs (`after_ee_z`).
pub fn read_trace(path: &Path) -> Result<Vec<TraceStep>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let s: TraceStep = serde_json::from_str(line).map_err(|e| EvalError::Format {
            path: path.to_path_buf(),
            reason: format!("line {}: {e}", i + 1),
        })?;
        if s.after_ee_z.is_none() {
            return Err(EvalError::Format {
                path: path.to_path_buf(),
                reason: format!(
                    "line {}: no `after_ee_z` (a trace written before traces recorded the scorer's inputs); \
                     rerun `probeact eval --trace` to replay it",
                    i + 1
                ),
            });
        }
        if s.proposed.len() < 7 || s.sent.len() < 7 {
            return Err(EvalError::Format {
                path: path.to_path_buf(),
                reason: format!("line {}: an action with fewer than 7 values", i + 1),
            });
        }
        out.push(s);
    }
    Ok(out)
}

/// What the chain's perception is in a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ReplayPerception {
    /// The detections the trace's chain got (the probe's, or the oracle's in an oracle run).
    Trace,
    /// The simulator's true positions of the objects of interest, at the same queries.
    Truth,
}

/// A replayed episode: the state machine's events and the attempts scored with them.
#[derive(Debug, Clone, PartialEq)]
pub struct Replayed {
    /// (step, event), as [`EpisodeRecord::events`].
    pub events: Vec<(usize, Event)>,
    /// Grasp attempts, as [`EpisodeRecord::attempts`].
    pub attempts: Vec<GraspAttempt>,
}

/// Replays `trace` (one episode of `subtasks` pick-and-place pairs) under `config`.
///
/// # Errors
/// [`EvalError::Loop`] when `config` is rejected.
pub fn replay(
    trace: &[TraceStep],
    subtasks: usize,
    config: &InterventionConfig,
    perception: ReplayPerception,
) -> Result<Replayed, EvalError> {
    let mut chain = from_config(FixedProbe::default(), config, subtasks)?;
    chain.reset(subtasks);
    let mut scorer = AttemptScorer::default();
    let mut events = Vec::new();
    let mut detections: Vec<Point3<f64>> = Vec::new();
    let mut action = [0.0; 7];
    for s in trace {
        detections.clear();
        let frame = s.is_frame();
        if frame {
            match perception {
                ReplayPerception::Trace => {
                    detections.extend(s.record.detections.iter().map(|p| Point3::from(*p)));
                }
                ReplayPerception::Truth => {
                    detections.extend(s.truth.iter().map(|p| Point3::from(*p)));
                }
            }
        }
        action.copy_from_slice(&s.proposed[..7]);
        let (_, record) = chain.step(&StepInput {
            ee: Point3::from(s.ee),
            gripper_width: s.q,
            action: &action,
            perception: if frame {
                Perception::Detections(&detections)
            } else {
                Perception::None
            },
            place_target: None,
            // The flush changes zones, never the state machine's events: not needed for detection.
            true_target: None,
        });
        if let Some(e) = record.event {
            events.push((s.step, e));
        }
        scorer.step(
            s.step,
            s.sent[6] > 0.0,
            s.after_pick_z,
            s.after_ee_z.unwrap_or(s.ee[2]),
            record.event.as_ref(),
        );
    }
    let end = trace.last().map_or(0, |s| s.step + 1);
    Ok(Replayed {
        events,
        attempts: scorer.into_attempts(end),
    })
}

/// Replays `trace` under the config it was recorded with (`recorded`) and the record's perception, and
/// checks the result against `record`: the same events at the same steps and the same attempts.
///
/// # Errors
/// [`EvalError::Format`] naming `path` and the first difference, when the replay does not reproduce the run
/// (a trace of another run, a ProbeAct arm, or a change in the chain since it was written).
pub fn check_exact(
    path: &Path,
    trace: &[TraceStep],
    record: &EpisodeRecord,
    recorded: &InterventionConfig,
) -> Result<(), EvalError> {
    let r = replay(trace, record.subtasks, recorded, ReplayPerception::Trace)?;
    let differ = |what: String| EvalError::Format {
        path: path.to_path_buf(),
        reason: format!(
            "replaying the recorded config does not reproduce episode {} ({:?}): {what}",
            record.id, record.arm
        ),
    };
    if r.events != record.events {
        let i = r
            .events
            .iter()
            .zip(&record.events)
            .position(|(a, b)| a != b)
            .unwrap_or(r.events.len().min(record.events.len()));
        return Err(differ(format!(
            "event {i}: replayed {:?}, recorded {:?}",
            r.events.get(i),
            record.events.get(i)
        )));
    }
    if r.attempts != record.attempts {
        return Err(differ(format!(
            "{} replayed attempts against {} recorded",
            r.attempts.len(),
            record.attempts.len()
        )));
    }
    Ok(())
}
