//! [`Intervention`]: the ProbeAct chain of one control step, generic over the four method traits
//! ([`Probe`], [`Tracker`], [`Detector`], [`SafetyFilter`]) and free of any simulator type, so it drops into a
//! real robot's control loop as it is.
//!
//! Per control step ([`Intervention::step`]): the policy's proposed action, this step's perception (a hidden
//! state to probe, the caller's own detections, or nothing new) and the robot's kinematics go in; out comes the
//! action to execute and a [`StepRecord`] of what happened. The order is DESIGN.md's data flow:
//!
//! probe → tracker → state machine (only tracks seen this frame) → escalation (`record_failure` on a failure
//! event, the §3.5 protocol on Placed, `on_ee` for ρ_clear) → gate → filter → the translational action,
//! scaled into the [−1, 1] box as a whole (one factor keeps the CBF condition; per-component clipping could
//! undo the correction). Rotation and gripper are never touched.
//!
//! Perception comes once per policy *query*: the hidden state exists once per forward pass, and the chunk's
//! remaining actions run on kinematics alone (the state machine then sees no objects, which it treats as "not
//! seen", never as "stationary").
//!
//! Guarantees, each tested: with nothing fired (no failure recorded) the executed action equals the policy's
//! bit for bit; a filter error sends zero translation (the cbf crate's rule: never the unfiltered action); a
//! probe error counts as a frame without detections and is recorded.

pub mod config;

use nalgebra::{Point3, Vector3};
use probeact_cbf::{ClosedForm, Command, Escalation, QpFilter, Response, SafetyFilter, Zone};
use probeact_fsm::{Detector, Event, KinematicFsm, KinematicObs, ObjectObs, Phase};
use probeact_probe::{HiddenState, Probe};
use probeact_tracker::{HungarianTracker, Tracker};
use serde::{Deserialize, Serialize};

pub use config::{FilterKind, Gate, InterventionConfig, LoopConfig};

use crate::episode::Chain;
use crate::error::LoopError;
use crate::policy::Action;

/// What the chain perceives this step.
#[derive(Debug, Clone, Copy)]
pub enum Perception<'a> {
    /// A hidden state of this step's forward pass: the probe turns it into detections.
    Hidden(&'a HiddenState),
    /// Detections from elsewhere (metres, any order), bypassing the probe: e.g. a simulator oracle used to
    /// separate probe error from the rest of the chain. Always say so where results are reported.
    Detections(&'a [Point3<f64>]),
    /// No new frame (a step inside an action chunk).
    None,
}

/// One control step's input.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// End-effector position, metres, world frame.
    pub ee: Point3<f64>,
    /// Gripper width, metres.
    pub gripper_width: f64,
    /// The policy's proposed action (LIBERO convention).
    pub action: &'a Action,
    /// This step's perception.
    pub perception: Perception<'a>,
    /// The current subtask's placement target, metres, when known.
    pub place_target: Option<Point3<f64>>,
    /// The current subtask's true grasp target, metres, for the ρ_clear flush (§3.4). In simulation the
    /// caller may take it from the simulator (as the paper's flush rule reads); `None` disables the flush.
    pub true_target: Option<Point3<f64>>,
}

/// What the escalation chose this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandKind {
    /// The policy's translation, untouched.
    Passthrough,
    /// Through the CBF filter (possibly unchanged, if already safe).
    Filtered,
    /// A push-back step overriding the policy.
    PushBack,
    /// The filter failed: zero translation sent.
    Stopped,
}

/// The record of one control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Detections of this step's perception (empty when none), metres.
    pub detections: Vec<[f64; 3]>,
    /// The probe's confidence of each detection, in the same order; empty when the detections are the
    /// caller's own (the oracle). Not serialised: traces and the Python package's records keep their format.
    #[serde(skip)]
    pub confidences: Vec<f64>,
    /// Live tracks after this step.
    pub tracks: Vec<TrackRecord>,
    /// The state machine's phase after this step.
    pub phase: Phase,
    /// The state machine's grasp target after this step.
    pub target: Option<u64>,
    /// The state machine's event this step.
    pub event: Option<Event>,
    /// Whether the escalation answered a failure with a zone (`Some(true)`) or a push-back (`Some(false)`).
    pub zone_added: Option<bool>,
    /// Whether ρ_clear flushed zones or failure memory.
    pub flushed: bool,
    /// The gate's verdict.
    pub gate_on: bool,
    /// Zones in force when the filter ran.
    pub zones: Vec<Zone>,
    /// What was sent.
    pub command: CommandKind,
    /// ‖a_executed − a_policy‖ over the translation, action units.
    pub correction: f64,
    /// The subtask index after this step (advanced on Placed).
    pub subtask: usize,
    /// A probe, escalation or filter error this step (the step still produced a safe action).
    pub error: Option<StepFault>,
}

/// One live track in a [`StepRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackRecord {
    /// The track's identity.
    pub id: u64,
    /// Its position, metres.
    pub position: [f64; 3],
    /// Whether a detection was matched to it this frame.
    pub seen: bool,
}

/// The stage of the chain where a step's error arose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultStage {
    /// The probe could not read the hidden state: the frame counts as one without detections.
    Probe,
    /// The escalation could not record a failure.
    Escalation,
    /// The ρ_clear flush could not run.
    Flush,
    /// The filter failed: zero translation was sent.
    Filter,
}

/// An error inside one chain step, with where it arose.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepFault {
    /// Where.
    pub stage: FaultStage,
    /// The component's message.
    pub message: String,
}

impl StepFault {
    fn new(stage: FaultStage, e: impl std::fmt::Display) -> Self {
        Self {
            stage,
            message: e.to_string(),
        }
    }
}

impl std::fmt::Display for StepFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let stage = match self.stage {
            FaultStage::Probe => "probe",
            FaultStage::Escalation => "escalation",
            FaultStage::Flush => "flush",
            FaultStage::Filter => "filter",
        };
        write!(f, "{stage}: {}", self.message)?;
        if self.stage == FaultStage::Filter {
            write!(f, "; zero translation sent")?;
        }
        Ok(())
    }
}

/// The chain, generic over its four components.
#[derive(Debug)]
pub struct Intervention<P, T, D, F> {
    /// Hidden state → detections (§3.1).
    pub probe: P,
    /// Detections → identities (§3.2).
    pub tracker: T,
    /// Kinematics → events (§3.3).
    pub detector: D,
    /// Failure memory, push-back and zones (§3.4).
    pub escalation: Escalation,
    /// The CBF filter.
    pub filter: F,
    gate: Gate,
    subtasks: usize,
    subtask: usize,
    blacklist: Vec<u64>,
    objects: Vec<ObjectObs>,
    fired: bool,
}

/// The default chain: any probe, the Hungarian tracker, the kinematic state machine and a boxed filter.
pub type DefaultIntervention<P> =
    Intervention<P, HungarianTracker, KinematicFsm, Box<dyn SafetyFilter>>;

/// The default chain built from a config.
///
/// # Errors
/// [`LoopError::Config`] when a component rejects its parameters.
pub fn from_config<P: Probe>(
    probe: P,
    config: &InterventionConfig,
    subtasks: usize,
) -> Result<DefaultIntervention<P>, LoopError> {
    config.validate()?;
    let cfg = |what: &str, e: String| LoopError::Config {
        field: what.into(),
        reason: e,
    };
    let filter: Box<dyn SafetyFilter> = match config.intervention.filter {
        FilterKind::ClosedForm => Box::new(
            ClosedForm::new(config.cbf.gamma).map_err(|e| cfg("cbf.gamma", e.to_string()))?,
        ),
        FilterKind::Qp => {
            Box::new(QpFilter::new(config.cbf.gamma).map_err(|e| cfg("cbf.gamma", e.to_string()))?)
        }
    };
    Ok(Intervention::new(
        probe,
        HungarianTracker::new(config.tracker).map_err(|e| cfg("tracker", e.to_string()))?,
        KinematicFsm::new(config.fsm).map_err(|e| cfg("fsm", e.to_string()))?,
        Escalation::new(config.cbf).map_err(|e| cfg("cbf", e.to_string()))?,
        filter,
        config.intervention.gate,
        subtasks,
    ))
}

impl<P: Probe, T: Tracker, D: Detector, F: SafetyFilter> Intervention<P, T, D, F> {
    /// A chain for an episode of `subtasks` pick-and-place pairs (from `taskparse`; at least 1 is assumed).
    pub fn new(
        probe: P,
        tracker: T,
        detector: D,
        escalation: Escalation,
        filter: F,
        gate: Gate,
        subtasks: usize,
    ) -> Self {
        Self {
            probe,
            tracker,
            detector,
            escalation,
            filter,
            gate,
            subtasks: subtasks.max(1),
            subtask: 0,
            blacklist: Vec::new(),
            objects: Vec::new(),
            fired: false,
        }
    }

    /// A new episode: every component back to its initial state, `subtasks` pairs ahead.
    pub fn reset(&mut self, subtasks: usize) {
        self.tracker.reset();
        self.detector.reset();
        self.detector.set_blacklist(&[]);
        // A fresh escalation (no failures, zones or running push-back); its config was validated when the
        // current one was built, so rebuilding cannot fail.
        if let Ok(fresh) = Escalation::new(*self.escalation.config()) {
            self.escalation = fresh;
        }
        self.subtasks = subtasks.max(1);
        self.subtask = 0;
        self.blacklist.clear();
        self.objects.clear();
        self.fired = false;
    }

    /// The current subtask index (0-based; equals the number of Placed events so far).
    pub fn subtask(&self) -> usize {
        self.subtask
    }

    /// Whether any failure was recorded this episode (before that, every action passed through untouched).
    pub fn fired(&self) -> bool {
        self.fired
    }

    /// One control step: the action to execute and its record.
    pub fn step(&mut self, input: &StepInput<'_>) -> (Action, StepRecord) {
        let mut error = None;
        let (detections, confidences): (Vec<Point3<f64>>, Vec<f64>) = match input.perception {
            Perception::Hidden(h) => match self.probe.predict(h) {
                Ok(d) => d.iter().map(|d| (d.position, d.confidence)).unzip(),
                Err(e) => {
                    error = Some(StepFault::new(FaultStage::Probe, e));
                    (Vec::new(), Vec::new())
                }
            },
            Perception::Detections(d) => (d.to_vec(), Vec::new()),
            Perception::None => (Vec::new(), Vec::new()),
        };
        let new_frame = !matches!(input.perception, Perception::None);
        self.objects.clear();
        if new_frame {
            for t in self.tracker.update(&detections) {
                if t.is_seen() {
                    self.objects.push(ObjectObs {
                        id: t.id,
                        position: t.position,
                    });
                }
            }
        }
        let event = self.detector.observe(&KinematicObs {
            ee: input.ee,
            gripper_width: input.gripper_width,
            objects: &self.objects,
            place_target: input.place_target,
        });
        let mut zone_added = None;
        if let Some(at) = event.and_then(|e| e.failure_location()) {
            self.fired = true;
            match self.escalation.record_failure(at) {
                Ok(r) => zone_added = Some(matches!(r, Response::ZoneAdded(_))),
                Err(e) => error = Some(StepFault::new(FaultStage::Escalation, e)),
            }
        }
        if let Some(Event::Placed { target_id, .. }) = event {
            // §3.5: blacklist the placed object, reset the tracker, clear every zone, next subtask.
            self.blacklist.push(target_id);
            self.detector.set_blacklist(&self.blacklist);
            self.tracker.clear_tracks();
            self.escalation.on_placed();
            self.subtask = (self.subtask + 1).min(self.subtasks);
        }
        let flushed = match self.escalation.on_ee(&input.ee, input.true_target) {
            Ok(f) => f,
            Err(e) => {
                error.get_or_insert_with(|| StepFault::new(FaultStage::Flush, e));
                false
            }
        };
        let phase = self.detector.phase();
        let closing = input.action[6] > 0.0;
        let gate_on = match self.gate {
            Gate::Phase => phase == Phase::PreGrasp,
            Gate::UntilClose => phase == Phase::PreGrasp || (phase == Phase::Grasping && !closing),
        };
        let zones = self.escalation.zones().to_vec();
        let u = Vector3::new(input.action[0], input.action[1], input.action[2]);
        let (translation, command) =
            match self
                .escalation
                .apply(&mut self.filter, &input.ee, &u, gate_on)
            {
                // The policy's translation itself, bit for bit and unscaled (the simulator clips it).
                Ok(Command::Passthrough(_)) => (u, CommandKind::Passthrough),
                Ok(c) => (into_box(c.translation()), kind(&c)),
                Err(e) => {
                    error = Some(StepFault::new(FaultStage::Filter, e));
                    (Vector3::zeros(), CommandKind::Stopped)
                }
            };
        let mut executed = *input.action;
        executed[..3].copy_from_slice(translation.as_slice());
        let record = StepRecord {
            detections: detections.iter().map(|p| [p.x, p.y, p.z]).collect(),
            confidences,
            tracks: self
                .tracker
                .tracks()
                .iter()
                .map(|t| TrackRecord {
                    id: t.id,
                    position: [t.position.x, t.position.y, t.position.z],
                    seen: t.is_seen(),
                })
                .collect(),
            phase,
            target: self.detector.target(),
            event,
            zone_added,
            flushed,
            gate_on,
            zones,
            command,
            correction: (translation - u).norm(),
            subtask: self.subtask,
            error,
        };
        (executed, record)
    }
}

impl<P: Probe, T: Tracker, D: Detector, F: SafetyFilter> Chain for Intervention<P, T, D, F> {
    fn reset(&mut self, subtasks: usize) {
        Intervention::reset(self, subtasks);
    }

    fn subtask(&self) -> usize {
        Intervention::subtask(self)
    }

    fn step(&mut self, input: &StepInput<'_>) -> (Action, StepRecord) {
        Intervention::step(self, input)
    }
}

fn kind(c: &Command) -> CommandKind {
    match c {
        Command::Passthrough(_) => CommandKind::Passthrough,
        Command::Filtered(_) => CommandKind::Filtered,
        Command::PushBack(_) => CommandKind::PushBack,
    }
}

/// `u` scaled by one factor so every component lies in [−1, 1]; `u` itself (bit for bit) when it does.
pub fn into_box(u: Vector3<f64>) -> Vector3<f64> {
    let m = u.amax();
    if m > 1.0 {
        u / m
    } else {
        u
    }
}

#[cfg(test)]
mod tests;
