//! One worker of `collect-probe-data` and one episode under the benchmark's protocol.

use super::plan::Job;
use super::ProbeEpisode;
use crate::error::EvalError;
use crate::libero::LiberoEnv;
use crate::policy::{Observation, Policy, PolicyOutput, Privileged};
use probeact_loop::{BoxError, Observer};
use probeact_probe::{DatasetWriter, HiddenState};
use probeact_sim_libero::perturb::Perturbation;
use probeact_sim_libero::suite::NUM_WAIT_ACTIONS;
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Suite};

/// One worker: its environment (kept across nominal episodes of one task), policy and shard.
pub(super) struct Worker {
    pub(super) env: Option<Env>,
    pub(super) policy: Box<dyn Policy>,
    pub(super) writer: DatasetWriter,
    pub(super) shard: String,
}

/// Runs one episode under the benchmark's protocol, one frame per policy query: the one episode loop with
/// the first action of each chunk executed, no chain, and a [`Frames`] observer writing each query's hidden
/// states beside the true positions of the objects of interest in the observation the policy saw.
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
    let config = probeact_loop::EpisodeConfig {
        wait_actions: NUM_WAIT_ACTIONS,
        max_steps: ctx.max_steps.unwrap_or_else(|| ctx.suite.max_steps()),
        actions_per_query: Some(1),
        privileged_policy: false,
        ..probeact_loop::EpisodeConfig::default()
    };
    let mut world = LiberoEnv::reset(env, job.init, job.seed)?;
    let names = world.interests().names();
    let mut frames = Frames {
        writer: &mut w.writer,
        id: job.id,
        names: names.iter().map(String::as_str).collect(),
    };
    let ep = probeact_loop::run_episode(&mut world, w.policy.as_mut(), None, &config, &mut frames)
        .into_result()?;
    w.writer.flush()?;
    Ok(ProbeEpisode {
        id: job.id,
        task: job.task,
        init: job.init,
        seed: job.seed,
        category: job.perturbation.category(),
        level: job.level,
        shard: w.shard.clone(),
        steps: ep.steps,
        success: ep.success,
    })
}

/// Writes one frame per query: the output's hidden states and the truth the policy's observation held.
struct Frames<'w, 'n> {
    writer: &'w mut DatasetWriter,
    id: u64,
    names: Vec<&'n str>,
}

impl Observer<LiberoEnv<'_>> for Frames<'_, '_> {
    fn on_query(
        &mut self,
        env: &LiberoEnv<'_>,
        obs: &Observation<'_>,
        out: &PolicyOutput,
    ) -> Result<(), BoxError> {
        let positions = env.object_positions()?;
        let hidden: Vec<&HiddenState> = out.hidden.iter().collect();
        let step = u32::try_from(obs.step).unwrap_or(u32::MAX);
        self.writer
            .write_hidden(self.id, step, &positions, Some(&self.names), &hidden)?;
        Ok(())
    }
}

/// What every worker shares.
pub(super) struct Ctx<'a> {
    pub(super) paths: &'a DataPaths,
    pub(super) suite: Suite,
    pub(super) cams: CameraConfig,
    pub(super) max_steps: Option<usize>,
}
