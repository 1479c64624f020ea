//! One benchmark episode of one arm: the one episode loop (`probeact_loop::run_episode`) over a
//! [`LiberoEnv`], the chain beside the policy, scored from the simulator by an observer ([`Scoring`]). It
//! never returns an error: an episode that cannot finish is a record with `error` set (so a run goes on and
//! `report` counts it apart), holding what was measured until then.

use std::time::Instant;

use nalgebra::Point3;
use probeact_cbf::SafetyFilter;
use probeact_fsm::{Detector, Event};
use probeact_loop::{BoxError, ChainRun, Observer, StepView, TrackRecord};
use probeact_probe::Probe;
use probeact_sim_libero::suite::NUM_WAIT_ACTIONS;
use probeact_sim_libero::Env;
use probeact_tracker::Tracker;
use serde::{Deserialize, Serialize};

use super::record::{Arm, EpisodeRecord, FirstClose, PerceptionSource, ID_SWITCH_RADIUS};
use super::record::{EpisodeTiming, ProtocolRecord};
use super::truth::AttemptScorer;
use crate::intervention::{CommandKind, Intervention};
use crate::libero::LiberoEnv;
use crate::policy::Policy;

/// How the episodes run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Policy actions at most; `None` takes the suite's limit.
    pub max_steps: Option<usize>,
    /// Actions of each chunk executed before the policy is asked again; `None` (the default) = the whole
    /// chunk, as BcPolicy was measured and OpenVLA-OFT's LIBERO client runs; the probe reads each query's
    /// hidden state and the state machine and filter act on every control step. `Some(n)` is an ablation,
    /// applied to *both* arms so the pairing holds.
    pub actions_per_query: Option<usize>,
    /// The hidden-state layer the probe reads (index into `PolicyOutput::hidden`).
    pub probe_layer: usize,
    /// Where the chain's positions come from.
    pub perception: PerceptionSource,
    /// Give the chain the true pick object for the ρ_clear flush (the paper's flush rule; default true).
    pub privileged_flush_target: bool,
    /// With oracle perception: Gaussian noise on the true positions, σ per axis in metres
    /// ([`probeact_loop::OracleNoise`], seeded by the episode's seed; default none).
    pub oracle_noise_m: Option<f64>,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            max_steps: None,
            actions_per_query: None,
            probe_layer: 0,
            perception: PerceptionSource::Probe,
            privileged_flush_target: true,
            oracle_noise_m: None,
        }
    }
}

/// What identifies the episode in its record.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSpec {
    /// Manifest id.
    pub id: usize,
    /// Init-state row.
    pub init: usize,
    /// Seed.
    pub seed: u64,
    /// Category name.
    pub category: String,
    /// Level.
    pub level: u8,
    /// Split name.
    pub split: String,
}

/// What a benchmark observer sees after every control step: the simulator (already stepped) and the loop's
/// view of the step.
pub type StepObserver<'o> = dyn FnMut(&mut Env, &StepView<'_>) + 'o;

/// Runs `spec` on `env` (already built with the episode's perturbation) for `arm`. The chain runs in both
/// arms; only in [`Arm::Probeact`] is its action executed.
pub fn run_arm<P, T, D, F>(
    env: &mut Env,
    policy: &mut dyn Policy,
    chain: &mut Intervention<P, T, D, F>,
    spec: &EpisodeSpec,
    arm: Arm,
    config: &RunConfig,
) -> EpisodeRecord
where
    P: Probe,
    T: Tracker,
    D: Detector,
    F: SafetyFilter,
{
    run_arm_observed(env, policy, chain, spec, arm, config, &mut |_, _| {})
}

/// [`run_arm`], calling `observer` after every control step with the environment (already stepped) and
/// the step's [`StepView`]: for traces and videos. The observer cannot change the episode.
pub fn run_arm_observed<P, T, D, F>(
    env: &mut Env,
    policy: &mut dyn Policy,
    chain: &mut Intervention<P, T, D, F>,
    spec: &EpisodeSpec,
    arm: Arm,
    config: &RunConfig,
    observer: &mut StepObserver<'_>,
) -> EpisodeRecord
where
    P: Probe,
    T: Tracker,
    D: Detector,
    F: SafetyFilter,
{
    let t0 = Instant::now();
    let instruction = env.instruction().to_string();
    let (subtasks, plan_fallback) = super::record::plan_subtasks(&instruction);
    let mut rec = EpisodeRecord {
        task_index: env.task.index,
        instruction,
        subtasks,
        plan_fallback,
        ..EpisodeRecord::empty(
            spec,
            arm,
            env.task.suite.name(),
            &env.task.name,
            config.perception,
        )
    };
    let max_steps = config
        .max_steps
        .unwrap_or_else(|| env.task.suite.max_steps());
    rec.protocol = Some(ProtocolRecord {
        actions_per_query: config.actions_per_query,
        max_steps,
    });
    rec.oracle_noise_m = config
        .oracle_noise_m
        .filter(|_| config.perception == PerceptionSource::Oracle);
    rec.privileged_flush_target = Some(config.privileged_flush_target);
    let timing0 = env.timing();
    let loop_config = probeact_loop::EpisodeConfig {
        wait_actions: NUM_WAIT_ACTIONS,
        max_steps,
        actions_per_query: config.actions_per_query,
        probe_layer: config.probe_layer,
        perception: config.perception,
        privileged_policy: true,
        privileged_flush_target: config.privileged_flush_target,
        oracle_noise: config
            .oracle_noise_m
            .filter(|_| config.perception == PerceptionSource::Oracle)
            .map(|sigma_m| probeact_loop::OracleNoise {
                sigma_m,
                // The same draw in both arms of the pair, another in every episode.
                seed: probeact_sim_libero::perturb::rng::splitmix64(spec.seed ^ 0x6f72_6163_6c65),
            }),
    };
    let mut scoring = Scoring {
        rec: &mut rec,
        scorer: AttemptScorer::default(),
        probe_err_sum: 0.0,
        probe_err_n: 0,
        pick_track: None,
        pick_subtask: 0,
        observer,
    };
    match LiberoEnv::reset(env, spec.init, spec.seed) {
        Ok(mut world) => {
            let chain = ChainRun {
                chain,
                execute: arm == Arm::Probeact,
            };
            let ep = probeact_loop::run_episode(
                &mut world,
                policy,
                Some(chain),
                &loop_config,
                &mut scoring,
            );
            let Scoring {
                scorer,
                probe_err_sum,
                probe_err_n,
                ..
            } = scoring;
            rec.steps = ep.steps;
            rec.queries = ep.queries;
            rec.success = ep.success;
            rec.chain_us = ep.chain_us;
            rec.policy_us = ep.policy_us;
            rec.probe_error_mean = (probe_err_n > 0).then(|| probe_err_sum / probe_err_n as f64);
            match ep.error {
                Some(e) => rec.error = Some(crate::EvalError::from(e).to_string()),
                None => rec.final_eef = Some(world.last().observation.eef_pos),
            }
            rec.attempts = scorer.into_attempts(rec.steps);
        }
        Err(e) => {
            drop(scoring);
            rec.error = Some(crate::EvalError::from(e).to_string());
        }
    }
    rec.wall_s = t0.elapsed().as_secs_f64();
    let t = env.timing();
    let (policy_s, chain_s) = (
        rec.policy_us * rec.queries as f64 * 1e-6,
        rec.chain_us * rec.steps as f64 * 1e-6,
    );
    let (physics_s, render_s, sync_s) = (
        t.physics_s - timing0.physics_s,
        t.render_s - timing0.render_s,
        t.sync_s - timing0.sync_s,
    );
    rec.timing = Some(EpisodeTiming {
        build_s: 0.0,
        physics_s,
        render_s,
        sync_s,
        renders: t.renders - timing0.renders,
        policy_s,
        chain_s,
        io_s: 0.0,
        other_s: (rec.wall_s - physics_s - render_s - sync_s - policy_s - chain_s).max(0.0),
    });
    rec
}

/// The benchmark's observer: turns every step's chain record and the simulator's truth into the episode's
/// record (detections against truth, the first close, interventions, zones, identity switches, events,
/// grasp attempts), then hands the step to the caller's observer.
struct Scoring<'r, 'o, 's> {
    rec: &'r mut EpisodeRecord,
    scorer: AttemptScorer,
    probe_err_sum: f64,
    probe_err_n: usize,
    /// The pick object's track id so far (reset per subtask: the next pick is another object).
    pick_track: Option<u64>,
    pick_subtask: usize,
    observer: &'o mut StepObserver<'s>,
}

impl Observer<LiberoEnv<'_>> for Scoring<'_, '_, '_> {
    fn on_step(&mut self, env: &mut LiberoEnv<'_>, view: &StepView<'_>) -> Result<(), BoxError> {
        let Some(step) = view.record else {
            return Ok(());
        };
        let rec = &mut *self.rec;
        if view.subtask != self.pick_subtask {
            self.pick_subtask = view.subtask;
            self.pick_track = None;
        }
        let pick = view.pick;
        if let (Some(p), false) = (pick, step.detections.is_empty()) {
            self.probe_err_sum += nearest(&step.detections, &p);
            self.probe_err_n += 1;
        }
        if view.proposed[6] > 0.0 && rec.first_close.is_none() {
            if let Some(p) = pick {
                rec.first_close = Some(FirstClose {
                    step: view.step,
                    probe_error: (self.probe_err_n > 0)
                        .then(|| nearest_track(&step.tracks, &p))
                        .flatten(),
                    endpoint_error: (view.ee - p).norm(),
                });
            }
        }
        let stats = &mut rec.intervention;
        if step.error.is_some() {
            stats.step_errors += 1;
        }
        match step.command {
            CommandKind::PushBack => stats.push_back_steps += 1,
            CommandKind::Filtered => stats.filtered_steps += 1,
            CommandKind::Stopped => stats.stopped_steps += 1,
            CommandKind::Passthrough => {}
        }
        // JSON has no NaN: a non-finite correction (a NaN action, stopped) is not summed.
        if step.correction.is_finite() && step.correction > 0.0 {
            stats.changed_steps += 1;
            stats.correction_sum += step.correction;
            stats.correction_max = stats.correction_max.max(step.correction);
        }
        if step.zone_added == Some(true) {
            stats.zones_added += 1;
            if let Some(z) = step.zones.last() {
                let c = [z.center.x, z.center.y, z.center.z];
                let d = pick.map(|p| (z.center - p).norm());
                rec.zones.push((c, d));
            }
        }
        if let Some(p) = pick {
            let now = step
                .tracks
                .iter()
                .filter(|t| t.seen)
                .map(|t| (t.id, (Point3::from(t.position) - p).norm()))
                .filter(|t| t.1 <= ID_SWITCH_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|t| t.0);
            if let Some(id) = now {
                if self.pick_track.is_some_and(|prev| prev != id) {
                    rec.id_switches += 1;
                }
                self.pick_track = Some(id);
            }
        }
        if let Some(ev) = step.event {
            if matches!(ev, Event::Placed { .. }) {
                rec.placed += 1;
            }
            rec.events.push((view.step, ev));
        }
        (self.observer)(env.env_mut(), view);
        let last = &env.last().observation;
        let obj_z = env.interests().pick(last, view.subtask).map(|p| p.z);
        self.scorer.step(
            view.step,
            view.sent[6] > 0.0,
            obj_z,
            last.eef_pos[2],
            step.event.as_ref(),
        );
        rec.steps = view.step + 1;
        Ok(())
    }
}

/// The distance from `p` to the nearest of `detections`.
fn nearest(detections: &[[f64; 3]], p: &Point3<f64>) -> f64 {
    detections
        .iter()
        .map(|d| (Point3::from(*d) - p).norm())
        .fold(f64::INFINITY, f64::min)
}

/// The distance from `p` to the nearest live track (the chain's latest estimate of every object).
fn nearest_track(tracks: &[TrackRecord], p: &Point3<f64>) -> Option<f64> {
    tracks
        .iter()
        .map(|t| (Point3::from(t.position) - p).norm())
        .min_by(f64::total_cmp)
}
