//! `probeact bc-eval`: nominal success rate of a trained [`BcPolicy`] per task, OpenVLA-OFT's episode protocol,
//! the policy seeing only the cameras, the proprio state and the instruction. By default on init states `0..25`,
//! the ones no demonstration was drawn around ([`EVAL_INITS`]).

use super::nominal::{run_nominal, NominalRun};
use super::Range;
use crate::episode::{EpisodeConfig, EpisodeOutcome};
use crate::error::EvalError;
use crate::policy::bc::demo_init::EVAL_INITS;
use crate::policy::bc::BcPolicy;
use clap::Args;
use probeact_sim_libero::{CameraConfig, Preset, Suite};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Options of `bc-eval`.
#[derive(Debug, Args)]
pub struct BcEvalArgs {
    /// Weight file.
    #[arg(long)]
    pub weights: PathBuf,
    /// Suite.
    #[arg(long)]
    pub suite: String,
    /// Task indices.
    #[arg(long, default_value = "0..10")]
    pub tasks: Range,
    /// Init-state indices (default: the held-out 0..25).
    #[arg(long)]
    pub inits: Option<Range>,
    /// Base seed of the fixture placement (OpenVLA-OFT's protocol seed is 7).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Render without multisampling (use what the demonstrations used).
    #[arg(long)]
    pub fast_render: bool,
    /// Worker threads, each with its own environment and copy of the policy (libtorch runs one thread each).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Policy actions per episode (default: the suite's limit).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Write one JSON record per episode here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the evaluation, prints the table, returns the outcomes.
pub fn run(args: &BcEvalArgs) -> Result<Vec<EpisodeOutcome>, EvalError> {
    let suite = Suite::from_name(&args.suite)?;
    let inits = args
        .inits
        .as_ref()
        .map_or_else(|| EVAL_INITS.collect(), Range::values);
    // Init-major order, so that a run cut short has covered every task about equally.
    let tasks = args.tasks.values();
    let episodes: Vec<(usize, usize)> = inits
        .iter()
        .flat_map(|&i| tasks.iter().map(move |&t| (t, i)))
        .collect();
    crate::checksum::verify_or_warn(&args.weights, "weight file")?;
    let (probe, _) = BcPolicy::load(&args.weights, tch::Device::Cpu)?;
    let size = probe.config().image_size as u32;
    drop(probe);
    tch::set_num_threads(1);
    let cameras = CameraConfig {
        size,
        preset: if args.fast_render {
            Preset::Fast
        } else {
            Preset::Robosuite
        },
        ..CameraConfig::default()
    };
    let outcomes = run_nominal(
        &NominalRun {
            suite,
            episodes,
            jobs: args.jobs,
            seed: args.seed,
            config: EpisodeConfig {
                max_steps: args.max_steps,
                unprivileged: true,
                ..EpisodeConfig::default()
            },
            cameras: Some(cameras),
            out: args.out.clone(),
            quiet: args.quiet,
            stop_on_error: true,
        },
        || {
            let (mut policy, _) = BcPolicy::load(&args.weights, tch::Device::Cpu)?;
            // The table needs no hidden states; skipping their copies saves time.
            policy.set_hidden_layers(Vec::new())?;
            Ok(policy)
        },
    )?;
    print!("{}", table(suite, &args.weights, &outcomes));
    Ok(outcomes)
}

/// The per-task success table.
pub fn table(suite: Suite, weights: &std::path::Path, outcomes: &[EpisodeOutcome]) -> String {
    let mut per: BTreeMap<usize, (usize, usize, usize)> = BTreeMap::new();
    for o in outcomes {
        let e = per.entry(o.task).or_default();
        e.0 += usize::from(o.success);
        e.1 += 1;
        e.2 += o.steps;
    }
    let mut s = format!(
        "{suite}: BcPolicy {}\n task  success  episodes  mean steps\n",
        weights.display()
    );
    for (t, (ok, n, steps)) in &per {
        s += &format!(
            " {t:>4}  {:>6.1}%  {n:>8}  {:>10.1}\n",
            100.0 * *ok as f64 / *n as f64,
            *steps as f64 / *n as f64
        );
    }
    let ok: usize = per.values().map(|v| v.0).sum();
    let n: usize = per.values().map(|v| v.1).sum();
    if n > 0 {
        s += &format!(" all   {:>6.1}%  {n:>8}\n", 100.0 * ok as f64 / n as f64);
    }
    s
}
