//! One benchmark episode of one arm: OpenVLA-OFT's protocol ([`crate::episode`]) with the chain beside the
//! policy, scored from the simulator. It never returns an error: an episode that cannot finish is a record
//! with `error` set (so a run goes on and `report` counts it apart), holding what was measured until then.

use std::time::Instant;

use nalgebra::Point3;
use probeact_cbf::SafetyFilter;
use probeact_fsm::{Detector, Event};
use probeact_probe::Probe;
use probeact_sim_libero::suite::{NUM_WAIT_ACTIONS, WAIT_ACTION};
use probeact_sim_libero::Env;
use probeact_tracker::Tracker;
use serde::{Deserialize, Serialize};

use super::record::{Arm, EpisodeRecord, FirstClose, PerceptionSource, ID_SWITCH_RADIUS};
use super::truth::{AttemptScorer, Interests};
use crate::error::EvalError;
use crate::intervention::{CommandKind, Intervention, Perception, StepInput, StepRecord};
use crate::policy::{Action, Observation, Policy};

/// How the episodes run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Policy actions at most; `None` takes the suite's limit.
    pub max_steps: Option<usize>,
    /// Actions of each chunk executed before the policy is asked again; `None` = the whole chunk
    /// (OpenVLA-OFT's LIBERO client). The state machine wants a probe frame every control step, and a
    /// hidden state exists once per query, so the default is **1** (query every step, execute the first
    /// action), in *both* arms so the pairing holds.
    pub actions_per_query: Option<usize>,
    /// The hidden-state layer the probe reads (index into `PolicyOutput::hidden`).
    pub probe_layer: usize,
    /// Where the chain's positions come from.
    pub perception: PerceptionSource,
    /// Give the chain the true pick object for the ρ_clear flush (the paper's flush rule; default true).
    pub privileged_flush_target: bool,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            max_steps: None,
            actions_per_query: Some(1),
            probe_layer: 0,
            perception: PerceptionSource::Probe,
            privileged_flush_target: true,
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

/// One control step as an observer of [`run_arm_observed`] sees it, after the action was sent.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    /// Control step index (0-based, settling no-ops excluded).
    pub step: usize,
    /// The observation the policy and the chain acted on.
    pub before: &'a probeact_sim_libero::Observation,
    /// The policy's proposed action.
    pub proposed: &'a Action,
    /// The action sent to the simulator (the proposed one in the baseline arm).
    pub sent: &'a Action,
    /// The chain's record of the step.
    pub record: &'a StepRecord,
    /// True positions of the objects of interest in `before`, metres (order of [`Interests::names`]).
    pub truth: &'a [[f64; 3]],
}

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
    observer: &mut dyn FnMut(&mut Env, StepView<'_>),
) -> EpisodeRecord
where
    P: Probe,
    T: Tracker,
    D: Detector,
    F: SafetyFilter,
{
    let t0 = Instant::now();
    let instruction = env.instruction().to_string();
    let subtasks = probeact_taskparse::parse(&instruction)
        .map(|p| p.pick_place_pairs().len())
        .unwrap_or(0);
    let mut rec = EpisodeRecord {
        task_index: env.task.index,
        instruction: instruction.clone(),
        subtasks,
        ..EpisodeRecord::empty(
            spec,
            arm,
            env.task.suite.name(),
            &env.task.name,
            config.perception,
        )
    };
    let mut scorer = AttemptScorer::default();
    if let Err(e) = episode_body(
        env,
        policy,
        chain,
        arm,
        config,
        &instruction,
        &mut rec,
        &mut scorer,
        observer,
    ) {
        rec.error = Some(e.to_string());
        rec.success = false;
    }
    rec.attempts = scorer.into_attempts(rec.steps);
    rec.wall_s = t0.elapsed().as_secs_f64();
    rec
}

#[allow(clippy::too_many_arguments)]
fn episode_body<P, T, D, F>(
    env: &mut Env,
    policy: &mut dyn Policy,
    chain: &mut Intervention<P, T, D, F>,
    arm: Arm,
    config: &RunConfig,
    instruction: &str,
    rec: &mut EpisodeRecord,
    scorer: &mut AttemptScorer,
    observer: &mut dyn FnMut(&mut Env, StepView<'_>),
) -> Result<(), EvalError>
where
    P: Probe,
    T: Tracker,
    D: Detector,
    F: SafetyFilter,
{
    let max_steps = config
        .max_steps
        .unwrap_or_else(|| env.task.suite.max_steps());
    policy.reset();
    let mut last = env.reset(rec.init, rec.seed)?;
    for _ in 0..NUM_WAIT_ACTIONS {
        last = env.step(&WAIT_ACTION)?;
    }
    let interests = Interests::of(env);
    chain.reset(rec.subtasks.max(interests.len()));
    let (mut chain_ns, mut policy_ns, mut chain_steps) = (0u128, 0u128, 0u64);
    let (mut probe_err_sum, mut probe_err_n) = (0.0, 0usize);
    // The pick object's track id so far (reset per subtask: the next pick is another object).
    let mut pick_track: Option<u64> = None;
    let mut pick_subtask = 0usize;
    'episode: while rec.steps < max_steps {
        let t = Instant::now();
        let out = {
            let obs = Observation::from_env(env, &last.observation);
            policy.act(&obs, instruction)?
        };
        policy_ns += t.elapsed().as_nanos();
        rec.queries += 1;
        if out.actions.is_empty() {
            return Err(EvalError::Shape {
                what: "policy output".into(),
                expected: "at least one action".into(),
                got: "0".into(),
            });
        }
        let n = config
            .actions_per_query
            .unwrap_or(out.actions.len())
            .clamp(1, out.actions.len());
        let oracle = match config.perception {
            PerceptionSource::Oracle => interests.positions(env, &last.observation)?,
            PerceptionSource::Probe => Vec::new(),
        };
        for (k, a) in out.actions.iter().take(n).enumerate() {
            let obs = &last.observation;
            let subtask = chain.subtask();
            if subtask != pick_subtask {
                pick_subtask = subtask;
                pick_track = None;
            }
            let pick = interests.pick(obs, subtask.min(interests.len().saturating_sub(1)));
            let perception = match (k, config.perception) {
                (0, PerceptionSource::Probe) => match out.hidden.get(config.probe_layer) {
                    Some(h) => Perception::Hidden(h),
                    None => {
                        return Err(EvalError::Shape {
                            what: "policy hidden states (run.probe_layer)".into(),
                            expected: format!("more than {} layers", config.probe_layer),
                            got: out.hidden.len().to_string(),
                        })
                    }
                },
                (0, PerceptionSource::Oracle) => Perception::Detections(&oracle),
                _ => Perception::None,
            };
            let t = Instant::now();
            let (executed, step) = chain.step(&StepInput {
                ee: Point3::from(obs.eef_pos),
                gripper_width: obs.gripper_width,
                action: a,
                perception,
                place_target: None,
                true_target: if config.privileged_flush_target {
                    pick
                } else {
                    None
                },
            });
            chain_ns += t.elapsed().as_nanos();
            chain_steps += 1;
            if let (Some(p), false) = (pick, step.detections.is_empty()) {
                let e = nearest(&step.detections, &p);
                probe_err_sum += e;
                probe_err_n += 1;
            }
            let close = a[6] > 0.0;
            if close && rec.first_close.is_none() {
                if let Some(p) = pick {
                    rec.first_close = Some(FirstClose {
                        step: rec.steps,
                        probe_error: (probe_err_n > 0).then(|| last_error(chain, &p)).flatten(),
                        endpoint_error: (Point3::from(obs.eef_pos) - p).norm(),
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
                    .filter(|t| t.2)
                    .map(|t| (t.0, (Point3::from(t.1) - p).norm()))
                    .filter(|t| t.1 <= ID_SWITCH_RADIUS)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|t| t.0);
                if let Some(id) = now {
                    if pick_track.is_some_and(|prev| prev != id) {
                        rec.id_switches += 1;
                    }
                    pick_track = Some(id);
                }
            }
            if let Some(ev) = step.event {
                if matches!(ev, Event::Placed { .. }) {
                    rec.placed += 1;
                }
                rec.events.push((rec.steps, ev));
            }
            let sent = match arm {
                Arm::Baseline => *a,
                Arm::Probeact => executed,
            };
            let before = std::mem::replace(&mut last, env.step(&sent)?);
            // Ground truth for the observer only: a missing site leaves it empty rather than failing the run.
            let truth: Vec<[f64; 3]> = interests
                .positions(env, &before.observation)
                .map(|ps| ps.iter().map(|p| [p.x, p.y, p.z]).collect())
                .unwrap_or_default();
            observer(
                env,
                StepView {
                    step: rec.steps,
                    before: &before.observation,
                    proposed: a,
                    sent: &sent,
                    record: &step,
                    truth: &truth,
                },
            );
            let obj_z = interests.pick(&last.observation, subtask).map(|p| p.z);
            scorer.step(
                rec.steps,
                sent[6] > 0.0,
                obj_z,
                last.observation.eef_pos[2],
                step.event.as_ref(),
            );
            rec.steps += 1;
            if last.success {
                rec.success = true;
                break 'episode;
            }
            if rec.steps >= max_steps {
                break 'episode;
            }
        }
    }
    rec.final_eef = Some(last.observation.eef_pos);
    rec.probe_error_mean = (probe_err_n > 0).then(|| probe_err_sum / probe_err_n as f64);
    rec.chain_us = chain_ns as f64 / 1e3 / chain_steps.max(1) as f64;
    rec.policy_us = policy_ns as f64 / 1e3 / rec.queries.max(1) as f64;
    Ok(())
}

/// The distance from `p` to the nearest of `detections`.
fn nearest(detections: &[[f64; 3]], p: &Point3<f64>) -> f64 {
    detections
        .iter()
        .map(|d| (Point3::from(*d) - p).norm())
        .fold(f64::INFINITY, f64::min)
}

/// The distance from `p` to the nearest live track (the chain's latest estimate of every object).
fn last_error<P, T: Tracker, D, F>(
    chain: &Intervention<P, T, D, F>,
    p: &Point3<f64>,
) -> Option<f64> {
    chain
        .tracker
        .tracks()
        .iter()
        .map(|t| (t.position - p).norm())
        .min_by(f64::total_cmp)
}
