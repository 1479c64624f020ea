//! One LIBERO episode of a policy alone, under OpenVLA-OFT's protocol (`run_libero_eval.py`): reset to an init
//! state, [`NUM_WAIT_ACTIONS`] no-op actions while the objects settle, then the policy, whose chunk is executed
//! in full before it is asked again, until the goal holds (checked after every policy action) or `max_steps`
//! policy actions have run. The loop itself is `probeact_loop::run_episode` over a [`LiberoEnv`]; this is
//! its binding for the nominal commands (`bc-eval`, `expert-eval`, `collect-demos`).

use crate::error::EvalError;
use crate::libero::LiberoEnv;
use crate::policy::{Policy, PolicyOutput};
use probeact_loop::{BoxError, Observer, StepView};
use probeact_sim_libero::suite::NUM_WAIT_ACTIONS;
use probeact_sim_libero::{Env, StepResult, Suite};
use serde::{Deserialize, Serialize};

/// Episode options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EpisodeConfig {
    /// No-op actions before the policy starts (default 10, OpenVLA-OFT's `num_steps_wait`).
    pub wait_actions: usize,
    /// Policy actions at most; `None` takes the suite's limit (spatial 220, object 280, goal 300, libero_10
    /// 520, libero_90 400).
    pub max_steps: Option<usize>,
    /// Hide the simulator from the policy (default false; a deployed policy must not need it).
    pub unprivileged: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            wait_actions: NUM_WAIT_ACTIONS,
            max_steps: None,
            unprivileged: false,
        }
    }
}

/// What one episode did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// Suite name.
    pub suite: String,
    /// Task index.
    pub task: usize,
    /// Init-state index.
    pub init: usize,
    /// Seed of the fixture placement.
    pub seed: u64,
    /// The goal held after some policy action.
    pub success: bool,
    /// Policy actions executed.
    pub steps: usize,
    /// Policy queries made.
    pub queries: usize,
}

/// The fixture-placement seed of an episode: distinct per (task, init) and reproducible from `base`.
pub fn episode_seed(base: u64, task: usize, init: usize) -> u64 {
    base.wrapping_mul(1_000_003)
        .wrapping_add((task as u64) << 16)
        .wrapping_add(init as u64)
}

/// Runs one episode of `env`'s task from init state `init`; `on_step` sees every policy action's result with
/// the output it came from.
///
/// # Errors
/// The simulator's or the policy's, naming what failed.
pub fn run_episode(
    env: &mut Env,
    policy: &mut dyn Policy,
    init: usize,
    seed: u64,
    config: &EpisodeConfig,
    on_step: impl FnMut(&StepResult, &PolicyOutput),
) -> Result<EpisodeOutcome, EvalError> {
    let suite: Suite = env.task.suite;
    let task = env.task.index;
    let loop_config = probeact_loop::EpisodeConfig {
        wait_actions: config.wait_actions,
        max_steps: config.max_steps.unwrap_or_else(|| suite.max_steps()),
        actions_per_query: None,
        privileged_policy: !config.unprivileged,
        ..probeact_loop::EpisodeConfig::default()
    };
    let mut world = LiberoEnv::reset(env, init, seed)?;
    let mut observer = EachStep(on_step);
    let ep = probeact_loop::run_episode(&mut world, policy, None, &loop_config, &mut observer)
        .into_result()?;
    Ok(EpisodeOutcome {
        suite: suite.name().to_string(),
        task,
        init,
        seed,
        success: ep.success,
        steps: ep.steps,
        queries: ep.queries,
    })
}

/// A closure over each step's simulator result, as an [`Observer`].
struct EachStep<F>(F);

impl<F: FnMut(&StepResult, &PolicyOutput)> Observer<LiberoEnv<'_>> for EachStep<F> {
    fn on_step(&mut self, env: &mut LiberoEnv<'_>, view: &StepView<'_>) -> Result<(), BoxError> {
        (self.0)(env.last(), view.output);
        Ok(())
    }
}
