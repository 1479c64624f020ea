//! `probeact expert-eval`: the scripted expert's success rate per task, on worker threads, with a progress bar.

use super::nominal::{run_nominal_all, NominalRun};
use super::Range;
use crate::episode::{EpisodeConfig, EpisodeOutcome};
use crate::error::EvalError;
use crate::policy::expert::{ExpertConfig, ExpertFault, ScriptedExpert};
use clap::Args;
use nalgebra::Vector3;
use probeact_sim_libero::Suite;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Options of `expert-eval`.
#[derive(Debug, Args)]
pub struct ExpertEvalArgs {
    /// Suite: libero_spatial, libero_object, libero_goal, libero_10, libero_90.
    #[arg(long)]
    pub suite: String,
    /// Task indices: `a..b` (end excluded), `a..=b`, or a comma list.
    #[arg(long, default_value = "0..10")]
    pub tasks: Range,
    /// Init-state indices, same syntax (the protocol uses 0..50).
    #[arg(long, default_value = "0..50")]
    pub inits: Range,
    /// Worker threads (each simulates its own episodes).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Base seed of the fixture placement (OpenVLA-OFT's protocol seed is 7).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Policy actions per episode (default: the suite's limit).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Shift every grasp point by `x,y,z` metres (a deliberate fault).
    #[arg(long, value_parser = parse_vec3)]
    pub grasp_offset: Option<Vector3<f64>>,
    /// Let go of the object once this fraction of the carry is done (a deliberate fault).
    #[arg(long)]
    pub premature_release: Option<f64>,
    /// Expert options as JSON (`ExpertConfig`; fields left out keep their defaults).
    #[arg(long)]
    pub expert_config: Option<PathBuf>,
    /// Write one JSON record per episode to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_vec3(s: &str) -> Result<Vector3<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("{x:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vector3::new(*x, *y, *z)),
        _ => Err(format!("expected three finite numbers x,y,z, got {s:?}")),
    }
}

/// Runs the evaluation and prints the table; returns the outcomes.
pub fn run(args: &ExpertEvalArgs) -> Result<Vec<EpisodeOutcome>, EvalError> {
    let suite = Suite::from_name(&args.suite)?;
    let fault = match (args.grasp_offset, args.premature_release) {
        (Some(_), Some(_)) => {
            return Err(EvalError::Config {
                field: "fault".into(),
                reason: "give --grasp-offset or --premature-release, not both".into(),
            })
        }
        (Some(v), None) => Some(ExpertFault::GraspOffset(v)),
        (None, Some(at)) if (0.0..=1.0).contains(&at) => Some(ExpertFault::PrematureRelease { at }),
        (None, Some(at)) => {
            return Err(EvalError::Config {
                field: "premature_release".into(),
                reason: format!("{at} is not in [0, 1]"),
            })
        }
        (None, None) => None,
    };
    let base = match &args.expert_config {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| EvalError::Io {
                path: p.clone(),
                source,
            })?;
            serde_json::from_str::<ExpertConfig>(&text).map_err(|e| EvalError::Config {
                field: "expert_config".into(),
                reason: format!("{}: {e}", p.display()),
            })?
        }
        None => ExpertConfig::default(),
    };
    let expert = ExpertConfig {
        fault: fault.or(base.fault.clone()),
        ..base
    };
    let episodes: Vec<(usize, usize)> = args
        .tasks
        .values()
        .iter()
        .flat_map(|t| args.inits.values().into_iter().map(move |i| (*t, i)))
        .collect();
    let all = run_nominal_all(
        &NominalRun {
            suite,
            episodes,
            jobs: args.jobs,
            seed: args.seed,
            config: EpisodeConfig {
                max_steps: args.max_steps,
                ..EpisodeConfig::default()
            },
            cameras: None,
            out: args.out.clone(),
            quiet: args.quiet,
            stop_on_error: false,
        },
        || Ok(ScriptedExpert::new(expert.clone())),
    )?;
    let errors: Vec<(usize, usize, String)> = all
        .errors
        .iter()
        .map(|(t, i, e)| (*t, *i, e.to_string()))
        .collect();
    print!("{}", table_with_errors(suite, &all.outcomes, &errors));
    match all.errors.into_iter().next() {
        Some((_, _, e)) => Err(e),
        None => Ok(all.outcomes),
    }
}

/// The per-task success table.
pub fn table(suite: Suite, outcomes: &[EpisodeOutcome]) -> String {
    table_with_errors(suite, outcomes, &[])
}

/// The per-task success table, where an episode that ended in an error (`(task, init, why)`) counts as a
/// failure of its task (mean steps are over the finished episodes) and is listed with the reason.
pub fn table_with_errors(
    suite: Suite,
    outcomes: &[EpisodeOutcome],
    errors: &[(usize, usize, String)],
) -> String {
    // (successes, episodes, steps of the finished ones, finished ones)
    let mut per: BTreeMap<usize, (usize, usize, usize, usize)> = BTreeMap::new();
    for o in outcomes {
        let e = per.entry(o.task).or_default();
        e.0 += usize::from(o.success);
        e.1 += 1;
        e.2 += o.steps;
        e.3 += 1;
    }
    for (t, _, _) in errors {
        per.entry(*t).or_default().1 += 1;
    }
    let mut s = format!("{suite}: scripted expert\n task  success  episodes  mean steps\n");
    for (t, (ok, n, steps, finished)) in &per {
        s += &format!(
            " {t:>4}  {:>6.1}%  {:>8}  {:>10.1}\n",
            100.0 * *ok as f64 / *n as f64,
            n,
            *steps as f64 / (*finished).max(1) as f64
        );
    }
    let ok: usize = per.values().map(|v| v.0).sum();
    let n: usize = per.values().map(|v| v.1).sum();
    if n > 0 {
        s += &format!(" all   {:>6.1}%  {n:>8}\n", 100.0 * ok as f64 / n as f64);
    }
    let mut failed: Vec<(usize, usize)> = outcomes
        .iter()
        .filter(|o| !o.success)
        .map(|o| (o.task, o.init))
        .chain(errors.iter().map(|(t, i, _)| (*t, *i)))
        .collect();
    failed.sort();
    if !failed.is_empty() {
        let f: Vec<String> = failed.iter().map(|(t, i)| format!("{t}/{i}")).collect();
        s += &format!(" failed (task/init): {}\n", f.join(" "));
    }
    for (t, i, why) in errors {
        s += &format!(" error {t}/{i}: {why}\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(task: usize, init: usize, success: bool, steps: usize) -> EpisodeOutcome {
        EpisodeOutcome {
            suite: "libero_goal".into(),
            task,
            init,
            seed: 0,
            success,
            steps,
            queries: steps,
        }
    }

    #[test]
    fn an_episode_that_errs_is_a_listed_failure() {
        let outcomes = [outcome(0, 0, true, 100), outcome(0, 1, false, 300)];
        let errors = [(0, 2, "cannot grasp plate_1".to_string())];
        let t = table_with_errors(Suite::Goal, &outcomes, &errors);
        // 1 of 3 episodes, mean steps over the two that finished.
        assert!(t.contains("    0    33.3%         3       200.0"), "{t}");
        assert!(t.contains(" all     33.3%         3"), "{t}");
        assert!(t.contains("failed (task/init): 0/1 0/2"), "{t}");
        assert!(t.contains("error 0/2: cannot grasp plate_1"), "{t}");
        // No errors: the plain table.
        assert_eq!(
            table(Suite::Goal, &outcomes),
            table_with_errors(Suite::Goal, &outcomes, &[])
        );
        // Only errors: a task with no finished episode still gets a row.
        let t = table_with_errors(Suite::Goal, &[], &errors);
        assert!(t.contains("    0     0.0%         1         0.0"), "{t}");
    }
}
