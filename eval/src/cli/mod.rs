//! The `probeact` command line.

pub mod bc_eval;
pub mod collect_demos;
pub mod compare;
pub mod demo;
pub mod eval_cmd;
pub mod expert_eval;
pub mod manifest;
pub mod merge;
pub mod merge_demos;
pub mod nominal;
pub mod probe_data;
pub mod replay_detector;
pub mod report;
pub mod train_policy;
pub mod train_probe;
pub mod video;

use clap::{Parser, Subcommand};

/// Exit status of a run that finished and wrote every record, but in which some episode errored.
pub const EXIT_EPISODES_ERRORED: u8 = 3;

/// The exit status for an error: [`EXIT_EPISODES_ERRORED`] (3) when a run finished with errored episodes,
/// 128 + the signal (130 SIGINT, 143 SIGTERM) when a signal stopped it, 1 for any other error. Usage errors
/// exit 2 (clap's).
pub fn exit_code(e: &crate::EvalError) -> u8 {
    match e {
        crate::EvalError::EpisodesErrored { .. } => EXIT_EPISODES_ERRORED,
        crate::EvalError::Interrupted { signal, .. } => crate::interrupt::exit_code(*signal),
        _ => 1,
    }
}

const EXIT_STATUS: &str = "Exit status: 0 success; 1 error (nothing of the failed step written); 2 usage; \
3 a run finished with errored episodes (every record written; rerun to retry them); 130/143 stopped by \
SIGINT/SIGTERM after the record in flight (rerun to resume).";

/// ProbeAct-rs: training-free failure recovery for VLA policies.
#[derive(Debug, Parser)]
#[command(name = "probeact", version, about, after_help = EXIT_STATUS)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Success rate of the scripted expert per task (nominal scenes, OpenVLA-OFT's episode protocol).
    ExpertEval(expert_eval::ExpertEvalArgs),
    /// Scripted-expert demonstrations (nominal scenes, both cameras) into a dataset for `train-policy`.
    CollectDemos(collect_demos::CollectDemosArgs),
    /// Joins demonstration datasets (e.g. one per collecting process) into one.
    MergeDemos(merge_demos::MergeDemosArgs),
    /// Behaviour cloning of the built-in policy (BcPolicy) on a demonstration dataset.
    TrainPolicy(train_policy::TrainPolicyArgs),
    /// Nominal success rate of a trained BcPolicy per task.
    BcEval(bc_eval::BcEvalArgs),
    /// Policy rollouts writing (pooled hidden states, object-of-interest positions) frames for the probe.
    CollectProbeData(probe_data::CollectProbeDataArgs),
    /// Trains the probe on one (layer, pooling) channel, or every channel with --sweep (Table 5).
    TrainProbe(train_probe::TrainProbeArgs),
    /// A benchmark manifest × {baseline, ProbeAct}: per-episode JSONL, resumable, shardable.
    Eval(eval_cmd::EvalArgs),
    /// The README's main job: a small baseline-vs-ProbeAct comparison on the shipped weights, with tables.
    Demo(demo::DemoArgs),
    /// Markdown/CSV tables and plots from results files (Tables 1, 3, 4, detections, attribution).
    Report(report::ReportArgs),
    /// The empty-grasp tests' precision and recall replayed on a passive chain's traces under other configs.
    ReplayDetector(replay_detector::ReplayDetectorArgs),
    /// Joins sharded results files, rejecting duplicates and listing missing episodes.
    Merge(merge::MergeArgs),
    /// Two runs of the same episodes and arm (two machines or renderers), outcome for outcome.
    Compare(compare::CompareArgs),
    /// Writes a deterministic benchmark manifest (JSON).
    Manifest(manifest::ManifestArgs),
    /// One episode as an animated GIF of agentview with tracks, zones, phase and events drawn in.
    Video(video::VideoArgs),
    /// Prints the intervention config (`--defaults`: every key with its default and unit).
    Config(ConfigArgs),
}

/// Options of `config`.
#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    /// Print the defaults (TOML, every key annotated with its unit).
    #[arg(long)]
    pub defaults: bool,
    /// Check this config file and print it with the defaults filled in.
    #[arg(long, conflicts_with = "defaults")]
    pub check: Option<std::path::PathBuf>,
}

fn config_cmd(args: &ConfigArgs) -> Result<(), crate::EvalError> {
    let c = match &args.check {
        Some(p) => crate::intervention::InterventionConfig::load(p)?,
        None => crate::intervention::InterventionConfig::default(),
    };
    print!("{}", c.to_annotated_toml()?);
    Ok(())
}

/// The progress bar every command shows, counting `unit`s (hidden with `--quiet`).
pub fn progress(n: usize, unit: &str, quiet: bool) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(n as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {unit} {{elapsed_precise}} (eta {{eta}}) {{msg}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// A count of at least 1 (for `--actions-per-query`, where 0 would mean nothing).
///
/// # Errors
/// Not a number, or 0.
pub fn at_least_one(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{s:?}: {e}")),
    }
}

/// A set of indices from `a..b` (end excluded), `a..=b`, `n`, or a comma list of those.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Range(Vec<usize>);

impl Range {
    /// The indices, in the order given.
    pub fn values(&self) -> Vec<usize> {
        self.0.clone()
    }
}

impl std::str::FromStr for Range {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let num = |x: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|e| format!("{x:?} in {s:?}: {e}"))
        };
        let mut out = Vec::new();
        for part in s.split(',').filter(|p| !p.trim().is_empty()) {
            if let Some((a, b)) = part.split_once("..=") {
                out.extend(num(a)?..=num(b)?);
            } else if let Some((a, b)) = part.split_once("..") {
                out.extend(num(a)?..num(b)?);
            } else {
                out.push(num(part)?);
            }
        }
        if out.is_empty() {
            return Err(format!("{s:?} names no index"));
        }
        Ok(Range(out))
    }
}

/// Runs the command line.
pub fn main() -> Result<(), crate::EvalError> {
    let cli = Cli::parse();
    match cli.command {
        Command::ExpertEval(args) => expert_eval::run(&args).map(|_| ()),
        Command::CollectDemos(args) => collect_demos::run(&args).map(|_| ()),
        Command::MergeDemos(args) => merge_demos::run(&args).map(|_| ()),
        Command::TrainPolicy(args) => train_policy::run(&args),
        Command::BcEval(args) => bc_eval::run(&args).map(|_| ()),
        Command::CollectProbeData(args) => probe_data::run(&args).map(|_| ()),
        Command::TrainProbe(args) => train_probe::run(&args).map(|_| ()),
        Command::Eval(args) => eval_cmd::run(&args).map(|_| ()),
        Command::Config(args) => config_cmd(&args),
        Command::Demo(args) => demo::run(&args).map(|_| ()),
        Command::Report(args) => report::run(&args).map(|_| ()),
        Command::ReplayDetector(args) => replay_detector::run(&args).map(|_| ()),
        Command::Merge(args) => merge::run(&args).map(|_| ()),
        Command::Compare(args) => compare::run(&args).map(|_| ()),
        Command::Manifest(args) => manifest::run(&args).map(|_| ()),
        Command::Video(args) => video::run(&args).map(|_| ()),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!("0..3".parse::<Range>().unwrap().values(), vec![0, 1, 2]);
        assert_eq!("2..=3,7".parse::<Range>().unwrap().values(), vec![2, 3, 7]);
        assert!("".parse::<Range>().is_err());
        assert!("a..3".parse::<Range>().is_err());
        assert!("3..3".parse::<Range>().is_err());
    }
}
