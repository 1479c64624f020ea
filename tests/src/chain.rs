//! The real ProbeAct chain, [`probeact_loop::Intervention`], in a closed loop with the stand-in world and
//! policy: [`ProbeAct`] (the chain with the components these tests use), [`run`] (the loop) and its per-step
//! log.
//!
//! One step is [`Intervention::step`], unchanged: detections → tracker → state machine (only tracks seen this
//! frame) → escalation (`record_failure` on a failure event, the §3.5 protocol on Placed, `on_ee` with the
//! true target) → [`Gate`] → filter → the translational action, scaled into the [−1, 1] box as a whole when
//! the filter or a push-back chose it (a passthrough is the policy's own, bit for bit). The stand-in probe
//! ([`crate::world::Probe`]) reports positions, so they reach the chain as [`Perception::Detections`] and the
//! chain's own probe ([`FixedProbe`]) is never asked. The stand-in's gripper maps to LIBERO's last action
//! component (+1 close, −1 open), rotation is zero.
//!
//! What the tests read that [`StepRecord`] does not hold: which detection each seen track was matched to
//! (the world object behind a track id, even on the Placed step whose tracker reset empties the record's
//! tracks), kept by [`SeenTracker`], a pass-through wrapper of the tracker.

use nalgebra::{Point3, Vector3};
use probeact_cbf::{Escalation, SafetyFilter};
use probeact_fsm::{Event, KinematicFsm};
use probeact_loop::intervention::{CommandKind, Perception, StepFault, StepInput, StepRecord};
use probeact_loop::Intervention;
use probeact_probe::FixedProbe;
use probeact_tracker::{HungarianTracker, Track, Tracker};

/// When the filter may act: the loop crate's own gate (re-exported for the tests' convenience).
pub use probeact_loop::intervention::Gate;

use crate::policy::{PhantomPolicy, Subtask};
use crate::world::{Action, Probe, World};

/// The chain these tests drive: no probe of its own (detections come in directly), the Hungarian tracker
/// behind [`SeenTracker`], the kinematic state machine and any CBF filter.
pub type ProbeAct<F> = Intervention<FixedProbe, SeenTracker<HungarianTracker>, KinematicFsm, F>;

/// [`ProbeAct`] with every method crate's default configuration (tracker, state machine, escalation).
pub fn probeact<F: SafetyFilter>(filter: F, gate: Gate) -> ProbeAct<F> {
    with_tracker(HungarianTracker::default(), filter, gate)
}

/// [`ProbeAct`] with this tracker and the other crates' defaults.
pub fn with_tracker<F: SafetyFilter>(
    tracker: HungarianTracker,
    filter: F,
    gate: Gate,
) -> ProbeAct<F> {
    Intervention::new(
        FixedProbe::default(),
        SeenTracker::new(tracker),
        KinematicFsm::default(),
        Escalation::default(),
        filter,
        gate,
        1, // `run` resets the chain to the scene's subtask count
    )
}

/// A tracker that passes every call through to `inner` and keeps, from the last
/// [`update`](Tracker::update), the (track id, detection index) of every track seen in that frame. A
/// [`reset`](Tracker::reset) forgets the tracks but not that list: the chain resets the tracker on Placed
/// after the update of the same step, and the log still wants that frame's matches.
#[derive(Debug, Clone)]
pub struct SeenTracker<T> {
    /// The tracker itself.
    pub inner: T,
    seen: Vec<(u64, usize)>,
}

impl<T> SeenTracker<T> {
    /// Wraps `inner`.
    pub fn new(inner: T) -> Self {
        Self {
            inner,
            seen: Vec::new(),
        }
    }

    /// (track id, detection index) of every track matched in the last update, sorted by id.
    pub fn seen(&self) -> &[(u64, usize)] {
        &self.seen
    }
}

impl<T: Tracker> Tracker for SeenTracker<T> {
    fn update(&mut self, detections: &[Point3<f64>]) -> &[Track] {
        let tracks = self.inner.update(detections);
        self.seen.clear();
        self.seen.extend(
            tracks
                .iter()
                .filter(|t| t.is_seen())
                .filter_map(|t| Some((t.id, t.detection?))),
        );
        tracks
    }

    fn tracks(&self) -> &[Track] {
        self.inner.tracks()
    }

    fn clear_tracks(&mut self) {
        self.inner.clear_tracks();
    }

    fn reset(&mut self) {
        self.inner.reset();
    }
}

/// The stand-in action as LIBERO's 7-D one: translation, zero rotation, gripper +1 close / −1 open.
pub fn to_libero(a: &Action) -> probeact_loop::Action {
    let (t, gripper) = (a.translation, if a.close { 1.0 } else { -1.0 });
    [t.x, t.y, t.z, 0.0, 0.0, 0.0, gripper]
}

/// A stand-in task: the world, the policy's subtasks, the probe's seed.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The initial world.
    pub world: World,
    /// The pick-and-place subtasks, in order.
    pub subtasks: Vec<Subtask>,
    /// Seed of the probe's noise and dropouts.
    pub seed: u64,
}

/// One step of a closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct StepLog {
    /// End effector before the step, metres.
    pub ee: Point3<f64>,
    /// End effector after the step, metres.
    pub ee_after: Point3<f64>,
    /// Gripper width before the step, metres.
    pub width: f64,
    /// The policy's action.
    pub policy: Action,
    /// The translation actually sent (the chain's executed action, or the policy's without a chain).
    pub sent: Vector3<f64>,
    /// The chain's subtask pointer after this step (advanced on Placed).
    pub subtask: usize,
    /// The chain's record of the step, when it ran.
    pub chain: Option<StepRecord>,
    /// (track id, world object index) for every track seen this frame.
    pub seen_objects: Vec<(u64, usize)>,
    /// World object positions after the step.
    pub objects_after: Vec<Point3<f64>>,
}

/// A closed-loop run.
#[derive(Debug, Clone)]
pub struct Episode {
    /// Every step, in order.
    pub steps: Vec<StepLog>,
    /// The world at the end.
    pub world: World,
    /// The policy at the end.
    pub policy: PhantomPolicy,
}

impl Episode {
    /// Every event the chain reported, with its step index.
    pub fn events(&self) -> Vec<(usize, Event)> {
        self.steps
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.chain.as_ref()?.event.map(|e| (i, e)))
            .collect()
    }

    /// Every escalation response to a failure, with its step index: `true` when it added a zone (a repeat),
    /// `false` when it only started a push-back ([`StepRecord::zone_added`]).
    pub fn responses(&self) -> Vec<(usize, bool)> {
        self.steps
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.chain.as_ref()?.zone_added.map(|z| (i, z)))
            .collect()
    }

    /// Consecutive push-back steps from step `from` on (0 when step `from` is not one).
    pub fn push_back_run(&self, from: usize) -> usize {
        self.steps
            .iter()
            .skip(from)
            .take_while(|s| {
                s.chain
                    .as_ref()
                    .is_some_and(|c| c.command == CommandKind::PushBack)
            })
            .count()
    }

    /// The end-effector and gripper-width trajectory, for bitwise comparison.
    pub fn trajectory(&self) -> Vec<(Point3<f64>, f64)> {
        self.steps.iter().map(|s| (s.ee, s.width)).collect()
    }
}

/// Runs the scene for at most `budget` steps (or until the policy is done), with the chain when given
/// (first reset to the scene's subtask count), otherwise with the policy's actions sent untouched.
///
/// # Errors
/// The first [`StepFault`] the chain recorded (the chain itself carries on with a safe action; these tests
/// want none at all). The run stops there.
pub fn run<F: SafetyFilter>(
    scene: &Scene,
    mut chain: Option<&mut ProbeAct<F>>,
    budget: usize,
) -> Result<Episode, StepFault> {
    let mut world = scene.world.clone();
    let mut policy = PhantomPolicy::new(&world, scene.subtasks.clone());
    let mut probe = Probe::new(scene.seed);
    let mut detections = Vec::new();
    let mut points = Vec::new();
    if let Some(c) = chain.as_deref_mut() {
        c.reset(scene.subtasks.len());
    }
    let mut steps = Vec::with_capacity(budget);
    while steps.len() < budget && !policy.is_done() {
        let action = policy.act(&world);
        probe.detect(&world, &mut detections);
        let (sent, close, subtask, record, seen_objects) = match chain.as_deref_mut() {
            None => (action.translation, action.close, 0, None, Vec::new()),
            Some(c) => {
                points.clear();
                points.extend(detections.iter().map(|d| d.1));
                let task = scene.subtasks.get(c.subtask());
                let proposed = to_libero(&action);
                let (executed, record) = c.step(&StepInput {
                    ee: world.ee,
                    gripper_width: world.width,
                    action: &proposed,
                    perception: Perception::Detections(&points),
                    place_target: task.map(|t| t.place),
                    true_target: task
                        .and_then(|t| world.objects.get(t.object))
                        .map(|o| o.position),
                });
                if let Some(e) = record.error {
                    return Err(e);
                }
                let seen = c
                    .tracker
                    .seen()
                    .iter()
                    .map(|&(id, d)| (id, detections[d].0))
                    .collect();
                let sent = Vector3::new(executed[0], executed[1], executed[2]);
                (sent, executed[6] > 0.0, c.subtask(), Some(record), seen)
            }
        };
        let (ee, width) = (world.ee, world.width);
        world.step(&Action {
            translation: sent,
            close,
        });
        steps.push(StepLog {
            ee,
            ee_after: world.ee,
            width,
            policy: action,
            sent,
            subtask,
            chain: record,
            seen_objects,
            objects_after: world.objects.iter().map(|o| o.position).collect(),
        });
    }
    Ok(Episode {
        steps,
        world,
        policy,
    })
}
