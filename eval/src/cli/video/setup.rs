//! What `video` runs: the episode (flags, perturbation JSON or a manifest entry) and the policy.

use probeact_sim_libero::perturb::{Manifest, Perturbation};
use probeact_sim_libero::Suite;

use super::VideoArgs;
use crate::benchmark::EpisodeSpec;
use crate::cli::eval_cmd::category_name;
use crate::error::EvalError;

/// The episode to show.
#[derive(Debug)]
pub(super) struct Target {
    pub(super) suite: Suite,
    pub(super) task: String,
    pub(super) spec: EpisodeSpec,
    pub(super) perturbation: Perturbation,
}

pub(super) fn cfg(field: &str, reason: impl Into<String>) -> EvalError {
    EvalError::Config {
        field: field.into(),
        reason: reason.into(),
    }
}

/// The episode: a manifest's `--episode`, or the flags (the seed is set once the task index is known).
pub(super) fn target(args: &VideoArgs) -> Result<Target, EvalError> {
    if let (Some(m), Some(id)) = (&args.manifest, args.episode) {
        let manifest = Manifest::read_json(m)?;
        let ep = manifest
            .episodes
            .iter()
            .find(|e| e.id == id)
            .ok_or_else(|| {
                cfg(
                    "--episode",
                    format!(
                        "{} has no episode {id} ({} episodes)",
                        m.display(),
                        manifest.episodes.len()
                    ),
                )
            })?;
        if let Some(lp) = &ep.liberoplus {
            return Err(cfg(
                "--episode",
                format!(
                    "episode {id} is LIBERO-plus variant {}; LIBERO-plus's own variants do not run yet (issue 18)",
                    lp.variant
                ),
            ));
        }
        return Ok(Target {
            suite: ep.suite,
            task: ep.task.clone(),
            spec: EpisodeSpec {
                id,
                init: ep.init_state,
                seed: ep.seed,
                category: category_name(ep.category),
                level: ep.level,
                split: manifest.config.split.clone(),
            },
            perturbation: ep.perturbation.clone(),
        });
    }
    let perturbation = match &args.perturbation {
        None => Perturbation::None,
        Some(s) => {
            let (text, from) = match s.strip_prefix('@') {
                Some(file) => (
                    std::fs::read_to_string(file).map_err(|source| EvalError::Io {
                        path: file.into(),
                        source,
                    })?,
                    file.to_string(),
                ),
                None => (s.clone(), "--perturbation".into()),
            };
            serde_json::from_str(&text).map_err(|e| EvalError::Format {
                path: from.into(),
                reason: format!("perturbation JSON ({{\"category\": \"camera\", ...}}): {e}"),
            })?
        }
    };
    Ok(Target {
        suite: Suite::from_name(&args.suite)?,
        task: args.task.clone(),
        spec: EpisodeSpec {
            id: 0,
            init: args.init,
            seed: 0, // filled in once the task's index is known
            category: category_name(perturbation.category()),
            level: 1,
            split: "video".into(),
        },
        perturbation,
    })
}
