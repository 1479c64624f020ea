//! `probeact merge`: joins the results files of `eval --shard i/N` runs into one, rejecting duplicates and
//! reporting every (episode, arm) of the manifest that no shard produced.

use std::collections::BTreeSet;
use std::path::PathBuf;

use clap::Args;
use probeact_sim_libero::perturb::Manifest;

use super::eval_cmd::{arms, jobs};
use super::report::merge;
use crate::benchmark::{Arm, EpisodeRecord, Results};
use crate::error::EvalError;

/// Options of `merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// The shards' results files.
    #[arg(long, required = true, num_args = 1..)]
    pub results: Vec<PathBuf>,
    /// The manifest they ran (to report missing episodes).
    #[arg(long)]
    pub manifest: PathBuf,
    /// Arms that should be present.
    #[arg(long, default_value = "baseline,probeact", value_delimiter = ',')]
    pub arms: Vec<String>,
    /// The merged file (must not exist yet).
    #[arg(long)]
    pub out: PathBuf,
    /// Succeed even when episodes are missing (they are still listed).
    #[arg(long)]
    pub allow_missing: bool,
}

/// What the merge found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Records written.
    pub records: usize,
    /// (manifest id, arm) without a record.
    pub missing: Vec<(usize, Arm)>,
}

/// Runs the command.
pub fn run(args: &MergeArgs) -> Result<MergeSummary, EvalError> {
    let manifest = Manifest::read_json(&args.manifest)?;
    let arms = arms(&args.arms)?;
    let mut all: Vec<EpisodeRecord> = merge(&args.results)?;
    let ids: BTreeSet<usize> = manifest.episodes.iter().map(|e| e.id).collect();
    if let Some(r) = all.iter().find(|r| !ids.contains(&r.id)) {
        return Err(EvalError::Format {
            path: args.manifest.clone(),
            reason: format!(
                "a result has episode id {} which this manifest does not list",
                r.id
            ),
        });
    }
    let have: BTreeSet<(usize, Arm)> = all.iter().map(EpisodeRecord::key).collect();
    let missing: Vec<(usize, Arm)> = jobs(&manifest, &arms, None, None, &have)
        .into_iter()
        .map(|(e, a)| (e.id, a))
        .collect();
    if args.out.exists() {
        return Err(EvalError::Config {
            field: "--out".into(),
            reason: format!("{} exists; merge writes a new file", args.out.display()),
        });
    }
    all.sort_by_key(EpisodeRecord::key);
    let (mut out, _) = Results::open::<EpisodeRecord>(&args.out)?;
    for r in &all {
        out.append(r)?;
    }
    println!(
        "merged {} records from {} files into {}; {} missing",
        all.len(),
        args.results.len(),
        args.out.display(),
        missing.len()
    );
    for (id, arm) in missing.iter().take(20) {
        println!("  missing: episode {id} arm {}", arm.name());
    }
    if !missing.is_empty() && !args.allow_missing {
        return Err(EvalError::Config {
            field: "results".into(),
            reason: format!(
                "{} (episode, arm) pairs of the manifest have no record (rerun their shards, or pass --allow-missing)",
                missing.len()
            ),
        });
    }
    Ok(MergeSummary {
        records: all.len(),
        missing,
    })
}
