//! One worker of `collect-probe-data` and one episode under the benchmark's protocol.

use super::plan::Job;
use super::ProbeEpisode;
use crate::benchmark::truth::Interests;
use crate::error::EvalError;
use crate::policy::bc::BcPolicy;
use crate::policy::{Observation, Policy};
use probeact_probe::{DatasetWriter, HiddenState};
use probeact_sim_libero::perturb::Perturbation;
use probeact_sim_libero::suite::{NUM_WAIT_ACTIONS, WAIT_ACTION};
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Suite};

/// One worker: its environment (kept across nominal episodes of one task), policy and shard.
pub(super) struct Worker {
    pub(super) env: Option<Env>,
    pub(super) policy: BcPolicy,
    pub(super) writer: DatasetWriter,
    pub(super) shard: String,
}

/// Runs one episode under the benchmark's protocol, one frame per policy query.
pub(super) fn episode(w: &mut Worker, job: &Job, ctx: &Ctx<'_>) -> Result<ProbeEpisode, EvalError> {
    let fresh = !matches!(job.perturbation, Perturbation::None)
        || w.env.as_ref().is_none_or(|e| e.task.index != job.task);
    if fresh {
        w.env = None; // one scene in memory at a time
        let mut e = Env::with_perturbation(
            ctx.paths,
            ctx.suite,
            &job.task.to_string(),
            EnvConfig::default(),
            &job.perturbation,
        )?;
        e.enable_cameras(ctx.cams.clone())?;
        w.env = Some(e);
    }
    let env = w.env.as_mut().ok_or(EvalError::Config {
        field: "task".into(),
        reason: "no environment".into(),
    })?;
    let max_steps = ctx.max_steps.unwrap_or_else(|| ctx.suite.max_steps());
    w.policy.reset();
    let mut last = env.reset(job.init, job.seed)?;
    for _ in 0..NUM_WAIT_ACTIONS {
        last = env.step(&WAIT_ACTION)?;
    }
    let interests = Interests::of(env);
    let names = interests.names();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let instruction = env.instruction().to_string();
    let (mut steps, mut success) = (0usize, false);
    while steps < max_steps {
        let out = {
            let obs = Observation::from_env(env, &last.observation).unprivileged();
            w.policy.act(&obs, &instruction)?
        };
        let positions = interests.positions(env, &last.observation)?;
        let hidden: Vec<&HiddenState> = out.hidden.iter().collect();
        let step = u32::try_from(steps).unwrap_or(u32::MAX);
        w.writer
            .write_hidden(job.id, step, &positions, Some(&names), &hidden)?;
        let a = out.actions.first().ok_or(EvalError::Shape {
            what: "policy output".into(),
            expected: "at least one action".into(),
            got: "0".into(),
        })?;
        last = env.step(a)?;
        steps += 1;
        if last.success {
            success = true;
            break;
        }
    }
    w.writer.flush()?;
    Ok(ProbeEpisode {
        id: job.id,
        task: job.task,
        init: job.init,
        seed: job.seed,
        category: job.perturbation.category(),
        level: job.level,
        shard: w.shard.clone(),
        steps,
        success,
    })
}

/// What every worker shares.
pub(super) struct Ctx<'a> {
    pub(super) paths: &'a DataPaths,
    pub(super) suite: Suite,
    pub(super) cams: CameraConfig,
    pub(super) max_steps: Option<usize>,
}
