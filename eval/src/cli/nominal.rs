//! The episode pool shared by `expert-eval` and `bc-eval`: nominal episodes `(task, init)` of one suite on
//! [`run_pool`] workers (each keeps one environment per task and its own policy), a progress bar, and one JSON
//! record per episode written as it finishes.

use std::io::Write;
use std::path::PathBuf;

use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, Suite};

use super::progress;
use crate::benchmark::run_pool;
use crate::episode::{episode_seed, run_episode, EpisodeConfig, EpisodeOutcome};
use crate::error::EvalError;
use crate::policy::Policy;

/// What to run.
#[derive(Debug, Clone)]
pub struct NominalRun {
    /// The suite.
    pub suite: Suite,
    /// `(task, init)` pairs, in the order workers take them.
    pub episodes: Vec<(usize, usize)>,
    /// Worker threads.
    pub jobs: usize,
    /// Base seed of the fixture placement ([`episode_seed`]).
    pub seed: u64,
    /// Episode options.
    pub config: EpisodeConfig,
    /// Cameras to turn on in every environment (`None`: a policy that needs no images).
    pub cameras: Option<CameraConfig>,
    /// Write one JSON record per episode here.
    pub out: Option<PathBuf>,
    /// No progress bar.
    pub quiet: bool,
    /// Stop at the first failed episode (`bc-eval`); otherwise report it and go on (`expert-eval`), returning
    /// the first error after every other episode has run.
    pub stop_on_error: bool,
}

/// Runs every episode; returns the outcomes sorted by (task, init), or the first episode's error.
pub fn run_nominal<P: Policy>(
    run: &NominalRun,
    make_policy: impl Fn() -> Result<P, EvalError> + Sync,
) -> Result<Vec<EpisodeOutcome>, EvalError> {
    let all = run_nominal_all(run, make_policy)?;
    match all.errors.into_iter().next() {
        Some((_, _, e)) => Err(e),
        None => Ok(all.outcomes),
    }
}

/// An episode's `(task, init)` and its error.
type EpisodeError = ((usize, usize), EvalError);

/// What [`run_nominal_all`] ran: the episodes that finished, and those that ended in an error.
#[derive(Debug)]
pub struct NominalResults {
    /// Finished episodes, sorted by (task, init).
    pub outcomes: Vec<EpisodeOutcome>,
    /// `(task, init, error)` of every episode that ended in an error, sorted by (task, init) (always empty
    /// with [`NominalRun::stop_on_error`], which returns the error instead).
    pub errors: Vec<(usize, usize, EvalError)>,
}

/// Runs every episode; an episode's error is kept beside the outcomes (or returned at once with
/// [`NominalRun::stop_on_error`]).
pub fn run_nominal_all<P: Policy>(
    run: &NominalRun,
    make_policy: impl Fn() -> Result<P, EvalError> + Sync,
) -> Result<NominalResults, EvalError> {
    let bar = progress(run.episodes.len(), "episodes", run.quiet);
    let paths = DataPaths::from_env();
    let mut file = match &run.out {
        Some(p) => Some(std::fs::File::create(p).map_err(|source| EvalError::Io {
            path: p.clone(),
            source,
        })?),
        None => None,
    };
    let mut outcomes = Vec::new();
    let mut errors = Vec::new();
    let pooled = run_pool(
        run.episodes.clone(),
        run.jobs,
        || Ok((make_policy()?, None::<Env>)),
        |(policy, env), (task, init)| {
            let at = (task, init);
            if env.as_ref().is_none_or(|e| e.task.index != task) {
                let mut e = Env::new(&paths, run.suite, &task.to_string(), EnvConfig::default())
                    .map_err(|e| Box::new((at, e.into())))?;
                if let Some(c) = &run.cameras {
                    e.enable_cameras(c.clone())
                        .map_err(|e| Box::new((at, e.into())))?;
                }
                *env = Some(e);
            }
            let e = env.as_mut().ok_or_else(|| {
                Box::new((
                    at,
                    EvalError::Config {
                        field: "task".into(),
                        reason: "no environment".into(),
                    },
                ))
            })?;
            run_episode(
                e,
                policy,
                init,
                episode_seed(run.seed, task, init),
                &run.config,
                |_, _| {},
            )
            .map_err(|e| Box::new((at, e)))
        },
        |r: Result<EpisodeOutcome, Box<EpisodeError>>| {
            bar.inc(1);
            let o = match r.map_err(|b| *b) {
                Ok(o) => o,
                Err((_, e)) if run.stop_on_error => return Err(e),
                Err(((task, init), e)) => {
                    bar.suspend(|| eprintln!("episode {task}/{init} failed: {e}"));
                    errors.push((task, init, e));
                    return Ok(());
                }
            };
            if let (Some(f), Some(p)) = (file.as_mut(), &run.out) {
                let line = serde_json::to_string(&o).map_err(|e| EvalError::Format {
                    path: p.clone(),
                    reason: format!("cannot serialise an outcome: {e}"),
                })?;
                writeln!(f, "{line}").map_err(|source| EvalError::Io {
                    path: p.clone(),
                    source,
                })?;
            }
            outcomes.push(o);
            let ok = outcomes.iter().filter(|o| o.success).count();
            bar.set_message(format!("success {ok}/{}", outcomes.len()));
            Ok(())
        },
    );
    bar.finish_and_clear();
    pooled?;
    outcomes.sort_by_key(|o| (o.task, o.init));
    errors.sort_by_key(|(t, i, _)| (*t, *i));
    Ok(NominalResults { outcomes, errors })
}
