//! The one episode loop: an [`Environment`] (a simulator or a robot), a [`Policy`], optionally the ProbeAct
//! chain beside it ([`Chain`], which [`crate::Intervention`] is), and [`Observer`]s that record what happened.
//! Every command that runs episodes (benchmark arms, demonstrations, probe data, nominal evaluations, videos)
//! runs them through [`run_episode`].
//!
//! Protocol (OpenVLA-OFT's `run_libero_eval.py`): the caller has reset the environment; the loop sends
//! [`EpisodeConfig::wait_actions`] settling no-ops, then asks the policy for a chunk, executes
//! [`EpisodeConfig::actions_per_query`] of its actions (the whole chunk by default) and asks again, until the
//! environment reports success (checked after every action) or [`EpisodeConfig::max_steps`] actions have run.
//!
//! The chain acts on every control step: it perceives once per query (the hidden state exists once per forward
//! pass; the chunk's other steps run on kinematics alone) and, when [`ChainRun::execute`] is set, its action
//! is the one sent; otherwise it runs in the shadow of the policy (the baseline arm of a paired benchmark,
//! whose detections are still scored).

use std::time::Instant;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

#[cfg(test)]
use crate::error::PolicyError;
use crate::error::{BoxError, LoopError};
use crate::intervention::{Perception, StepInput, StepRecord};
use crate::policy::{Action, Observation, Policy, PolicyOutput, Privileged, WAIT_ACTION};

/// What the loop drives: a simulator or a robot. The caller resets it before [`run_episode`].
pub trait Environment {
    /// What a failed reset, step or observation reports.
    type Error: std::error::Error + Send + Sync + 'static;

    /// What the policy and the chain see now: images, proprioception, kinematics, the instruction. The loop
    /// sets [`Observation::step`] itself. Between control steps the loop reads only the kinematics; the images
    /// it hands the policy are the ones [`prepare_observation`](Environment::prepare_observation) readied.
    fn observe(&self) -> Observation<'_>;

    /// Called before each policy query, so that an environment whose cameras render only what is looked at
    /// (a simulator on software GL) draws the current images now; [`observe`](Environment::observe) then
    /// carries them. The default does nothing (a robot's cameras deliver images anyway).
    ///
    /// # Errors
    /// The environment's own (a failed render).
    fn prepare_observation(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Executes one action; `Ok(true)` when the task is accomplished after it.
    ///
    /// # Errors
    /// The environment's own (an action it cannot execute, a lost connection, a simulator fault).
    fn step(&mut self, action: &Action) -> Result<bool, Self::Error>;

    /// The world's privileged state, in simulation only (a robot has none; the default).
    fn privileged(&self) -> Option<&dyn Privileged> {
        None
    }
}

/// Where the chain's object positions come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PerceptionSource {
    /// The probe reads the policy's hidden state (the method as the paper runs it). Default.
    #[default]
    Probe,
    /// The simulator's true positions of the task's objects ([`Privileged::object_positions`]): isolates the
    /// chain from probe error. Always reported as such.
    Oracle,
}

/// How an episode runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeConfig {
    /// Settling no-ops before the policy starts (default 10, OpenVLA-OFT's `num_steps_wait`).
    pub wait_actions: usize,
    /// Control steps (policy actions) at most.
    pub max_steps: usize,
    /// Actions of each chunk executed before the policy is asked again; `None` = the whole chunk (default).
    pub actions_per_query: Option<usize>,
    /// The hidden-state layer the probe reads (index into [`PolicyOutput::hidden`]).
    pub probe_layer: usize,
    /// Where the chain's positions come from.
    pub perception: PerceptionSource,
    /// Offer the environment's privileged state to the policy ([`Policy::act_privileged`]; only scripted
    /// experts read it). Default true.
    pub privileged_policy: bool,
    /// Give the chain the true pick object for the ρ_clear flush (the paper's flush rule; default true).
    pub privileged_flush_target: bool,
    /// With [`PerceptionSource::Oracle`]: corrupt the true positions by Gaussian noise (default none). Models
    /// a probe's error while keeping everything else of the oracle arm.
    pub oracle_noise: Option<OracleNoise>,
}

/// Noise on the oracle's positions: every query, each object's position gets an independent isotropic
/// Gaussian error, σ per axis (so the error's norm has median ≈ 1.54σ and mean ≈ 1.60σ, a Maxwell
/// distribution), from a generator seeded per episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OracleNoise {
    /// σ per axis, metres.
    pub sigma_m: f64,
    /// The episode's seed of the draw (the same in every arm of a paired episode).
    pub seed: u64,
}

/// `points` with an independent draw of `normal` added to every coordinate.
fn corrupt(
    points: Vec<Point3<f64>>,
    rng: &mut rand_chacha::ChaCha8Rng,
    normal: &rand_distr::Normal<f64>,
) -> Vec<Point3<f64>> {
    use rand_distr::Distribution;
    points
        .into_iter()
        .map(|p| p + nalgebra::Vector3::from_fn(|_, _| normal.sample(rng)))
        .collect()
}

impl OracleNoise {
    /// The per-axis σ whose error norm has median `median_m` (the Maxwell median is 1.5382 σ).
    pub fn sigma_for_median(median_m: f64) -> f64 {
        median_m / 1.538_2
    }
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            wait_actions: 10,
            max_steps: 220,
            actions_per_query: None,
            probe_layer: 0,
            perception: PerceptionSource::Probe,
            privileged_policy: true,
            privileged_flush_target: true,
            oracle_noise: None,
        }
    }
}

/// The ProbeAct chain as the loop drives it; [`crate::Intervention`] implements it for any components.
pub trait Chain {
    /// A new episode of `subtasks` pick-and-place pairs.
    fn reset(&mut self, subtasks: usize);
    /// The current subtask (0-based).
    fn subtask(&self) -> usize;
    /// One control step: the action to execute and its record.
    fn step(&mut self, input: &StepInput<'_>) -> (Action, StepRecord);
}

/// The chain of one episode and whether its action is the one sent.
pub struct ChainRun<'c> {
    /// The chain.
    pub chain: &'c mut dyn Chain,
    /// Send the chain's action (ProbeAct) rather than the policy's (the chain runs in the shadow).
    pub execute: bool,
}

/// One control step as an [`Observer`] sees it, after the action was sent.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    /// Control step index (0-based, settling no-ops excluded).
    pub step: usize,
    /// Index of the query whose chunk this action came from (0-based).
    pub query: usize,
    /// Position of the action in its chunk.
    pub in_chunk: usize,
    /// End-effector position before the action, metres.
    pub ee: Point3<f64>,
    /// Gripper width before the action, metres.
    pub gripper_width: f64,
    /// The policy's proposed action.
    pub proposed: &'a Action,
    /// The action sent (the proposed one unless the chain executes).
    pub sent: &'a Action,
    /// The chain's record of the step, when a chain runs.
    pub record: Option<&'a StepRecord>,
    /// The query's whole output (its chunk, its hidden states).
    pub output: &'a PolicyOutput,
    /// The chain's subtask when the step began.
    pub subtask: usize,
    /// Privileged, when a chain runs: the true position of that subtask's pick object before the action.
    pub pick: Option<Point3<f64>>,
    /// Privileged, when a chain runs: true positions of the objects of interest before the action (empty
    /// without a chain or privileged state, or when the world could not locate one).
    pub truth: &'a [Point3<f64>],
    /// The environment reported success after the action.
    pub success: bool,
}

/// Watches an episode: traces, datasets, video frames, benchmark records. An observer cannot change the
/// episode; an error from it stops the episode ([`LoopError::Observer`]).
pub trait Observer<E: ?Sized> {
    /// After each query, before its actions run, with the observation the policy saw.
    ///
    /// # Errors
    /// Whatever the observer's own output reports.
    fn on_query(
        &mut self,
        env: &E,
        obs: &Observation<'_>,
        out: &PolicyOutput,
    ) -> Result<(), BoxError> {
        let _ = (env, obs, out);
        Ok(())
    }

    /// After each control step, with the environment already stepped.
    ///
    /// # Errors
    /// Whatever the observer's own output reports.
    fn on_step(&mut self, env: &mut E, view: &StepView<'_>) -> Result<(), BoxError> {
        let _ = (env, view);
        Ok(())
    }
}

/// No observer.
impl<E: ?Sized> Observer<E> for () {}

/// What an episode did. On an error the counts hold what ran before it.
#[derive(Debug)]
pub struct Episode {
    /// The environment reported success after some action.
    pub success: bool,
    /// Control steps executed (settling no-ops excluded).
    pub steps: usize,
    /// Policy queries made.
    pub queries: usize,
    /// Mean wall time of a policy query, µs.
    pub policy_us: f64,
    /// Mean wall time of a chain step, µs (0 without a chain).
    pub chain_us: f64,
    /// Subtasks the chain was reset to.
    pub subtasks: usize,
    /// Why the instruction's plan fell back to one subtask ([`plan_subtasks`]), if it did.
    pub plan_fallback: Option<String>,
    /// Why the episode stopped early, if it did.
    pub error: Option<LoopError>,
}

impl Episode {
    /// `Ok(self)` when no error stopped the episode.
    ///
    /// # Errors
    /// The error that stopped it.
    pub fn into_result(mut self) -> Result<Self, LoopError> {
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(self),
        }
    }
}

/// The number of (pick, place) subtasks in `instruction`, and the parse error when it had to fall back.
///
/// A parsed plan counts its pick-place pairs (none for `open the drawer`). An instruction the parser cannot
/// read falls back to one subtask, the whole instruction, with the error's text, so a failed parse is never
/// silently an episode with nothing to do.
pub fn plan_subtasks(instruction: &str) -> (usize, Option<String>) {
    match probeact_taskparse::parse(instruction) {
        Ok(plan) => (plan.pick_place_pairs().len(), None),
        Err(e) => (1, Some(e.to_string())),
    }
}

/// Subtasks of an instruction for the chain: [`plan_subtasks`]'s count (one for an instruction the parser
/// cannot read), at least the privileged world's pick count when one is known.
pub fn subtasks_of(instruction: &str, privileged: Option<&dyn Privileged>) -> usize {
    plan_subtasks(instruction)
        .0
        .max(privileged.map_or(0, |p| p.pick_count()))
}

/// Runs one episode of `env` (already reset) with `policy`, the chain if given, and `observer`.
pub fn run_episode<E: Environment>(
    env: &mut E,
    policy: &mut dyn Policy,
    mut chain: Option<ChainRun<'_>>,
    config: &EpisodeConfig,
    observer: &mut dyn Observer<E>,
) -> Episode {
    let mut ep = Episode {
        success: false,
        steps: 0,
        queries: 0,
        policy_us: 0.0,
        chain_us: 0.0,
        subtasks: 0,
        plan_fallback: None,
        error: None,
    };
    let mut timing = Timing::default();
    if let Err(e) = body(
        env,
        policy,
        &mut chain,
        config,
        observer,
        &mut ep,
        &mut timing,
    ) {
        ep.error = Some(e);
        ep.success = false;
    }
    ep.policy_us = timing.policy_ns as f64 / 1e3 / ep.queries.max(1) as f64;
    ep.chain_us = timing.chain_ns as f64 / 1e3 / timing.chain_steps.max(1) as f64;
    ep
}

/// The hidden state the probe reads: the one recorded as layer `layer` (a policy may return only the layers
/// asked for, as BcPolicy does, or one, as an OpenVLA-OFT server does), else, when no state records its layer,
/// the `layer`-th.
fn probe_input(out: &PolicyOutput, layer: usize) -> Option<&probeact_probe::HiddenState> {
    let want = u32::try_from(layer).ok();
    match out
        .hidden
        .iter()
        .find(|h| h.layer().is_some() && h.layer() == want)
    {
        Some(h) => Some(h),
        None if out.hidden.iter().all(|h| h.layer().is_none()) => out.hidden.get(layer),
        None => None,
    }
}

#[derive(Default)]
struct Timing {
    policy_ns: u128,
    chain_ns: u128,
    chain_steps: u64,
}

fn body<E: Environment>(
    env: &mut E,
    policy: &mut dyn Policy,
    chain: &mut Option<ChainRun<'_>>,
    config: &EpisodeConfig,
    observer: &mut dyn Observer<E>,
    ep: &mut Episode,
    timing: &mut Timing,
) -> Result<(), LoopError> {
    policy.reset();
    for _ in 0..config.wait_actions {
        env.step(&WAIT_ACTION).map_err(LoopError::env)?;
    }
    let instruction = env.observe().instruction.to_string();
    ep.plan_fallback = plan_subtasks(&instruction).1;
    ep.subtasks = subtasks_of(&instruction, env.privileged());
    if let Some(c) = chain.as_mut() {
        c.chain.reset(ep.subtasks);
    }
    let mut noise = match config.oracle_noise {
        Some(n) if !(n.sigma_m.is_finite() && n.sigma_m >= 0.0) => {
            return Err(LoopError::Config {
                field: "oracle_noise.sigma_m".into(),
                reason: format!("must be finite and >= 0, got {}", n.sigma_m),
            })
        }
        Some(n) if n.sigma_m > 0.0 => Some((
            <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(n.seed),
            rand_distr::Normal::new(0.0, n.sigma_m).map_err(|e| LoopError::Config {
                field: "oracle_noise.sigma_m".into(),
                reason: e.to_string(),
            })?,
        )),
        _ => None,
    };
    while ep.steps < config.max_steps {
        // Readying the images (a lazy renderer draws them now) is the environment's time, not the policy's.
        env.prepare_observation().map_err(LoopError::env)?;
        let t = Instant::now();
        let (out, oracle) = {
            let mut obs = env.observe();
            obs.step = ep.steps;
            let world = env.privileged().filter(|_| config.privileged_policy);
            let out = match world {
                Some(w) => policy.act_privileged(&obs, w)?,
                None => policy.act(&obs)?,
            };
            timing.policy_ns += t.elapsed().as_nanos();
            let oracle = match (config.perception, chain.is_some()) {
                (PerceptionSource::Oracle, true) => env
                    .privileged()
                    .ok_or_else(|| LoopError::MissingInput {
                        policy: "the oracle perception",
                        what: "privileged world state (a simulator)".into(),
                    })?
                    .object_positions()?,
                _ => Vec::new(),
            };
            let oracle = match noise.as_mut() {
                Some((rng, normal)) => corrupt(oracle, rng, normal),
                None => oracle,
            };
            observer
                .on_query(env, &obs, &out)
                .map_err(LoopError::Observer)?;
            (out, oracle)
        };
        let query = ep.queries;
        ep.queries += 1;
        if out.actions.is_empty() {
            return Err(LoopError::Shape {
                what: "policy output (action chunk)".into(),
                expected: "at least one action".into(),
                got: 0,
            });
        }
        let n = config
            .actions_per_query
            .unwrap_or(out.actions.len())
            .clamp(1, out.actions.len());
        for (k, proposed) in out.actions.iter().take(n).enumerate() {
            let (ee, gripper_width) = {
                let obs = env.observe();
                (obs.ee, obs.gripper_width)
            };
            let subtask = chain.as_ref().map_or(0, |c| c.chain.subtask());
            // Ground truth is for scoring the chain: a policy alone (a nominal evaluation) skips it.
            let (pick, truth) = match env.privileged().filter(|_| chain.is_some()) {
                Some(w) => {
                    let last = w.pick_count().saturating_sub(1);
                    (
                        w.pick_position(subtask.min(last)),
                        w.object_positions().unwrap_or_default(),
                    )
                }
                None => (None, Vec::new()),
            };
            let (sent, record) = match chain.as_mut() {
                Some(c) => {
                    let perception = match (k, config.perception) {
                        (0, PerceptionSource::Probe) => match probe_input(&out, config.probe_layer) {
                            Some(h) => Perception::Hidden(h),
                            None => {
                                return Err(LoopError::Shape {
                                    what: format!(
                                        "policy hidden states (probe layer {})",
                                        config.probe_layer
                                    ),
                                    expected: format!(
                                        "a hidden state recorded as layer {0} (or, none recording its layer, \
                                         more than {0})",
                                        config.probe_layer
                                    ),
                                    got: out.hidden.len(),
                                })
                            }
                        },
                        (0, PerceptionSource::Oracle) => Perception::Detections(&oracle),
                        _ => Perception::None,
                    };
                    let t = Instant::now();
                    let (executed, record) = c.chain.step(&StepInput {
                        ee,
                        gripper_width,
                        action: proposed,
                        perception,
                        place_target: None,
                        true_target: pick.filter(|_| config.privileged_flush_target),
                    });
                    timing.chain_ns += t.elapsed().as_nanos();
                    timing.chain_steps += 1;
                    (if c.execute { executed } else { *proposed }, Some(record))
                }
                None => (*proposed, None),
            };
            let success = env.step(&sent).map_err(LoopError::env)?;
            let view = StepView {
                step: ep.steps,
                query,
                in_chunk: k,
                ee,
                gripper_width,
                proposed,
                sent: &sent,
                record: record.as_ref(),
                output: &out,
                subtask,
                pick,
                truth: &truth,
                success,
            };
            ep.steps += 1;
            observer.on_step(env, &view).map_err(LoopError::Observer)?;
            if success {
                ep.success = true;
                return Ok(());
            }
            if ep.steps >= config.max_steps {
                return Ok(());
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
