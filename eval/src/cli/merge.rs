//! `probeact merge`: joins the results files of `eval --shard i/N` runs into one, rejecting duplicates and
//! reporting every (episode, arm) of the manifest that no shard produced.

use std::collections::BTreeSet;
use std::path::PathBuf;

use clap::Args;
use probeact_sim_libero::perturb::Manifest;

use super::eval_cmd::{arms, check_records, jobs};
use super::report::merge;
use crate::benchmark::{Arm, EpisodeRecord};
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
    /// Combine files whose fingerprints differ only in the renderer (a run split over a GPU and a CPU
    /// machine); each record keeps its own renderer and the report says which episodes ran where.
    #[arg(long)]
    pub mixed_renderers: bool,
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
///
/// # Errors
/// Inputs of different runs or of another manifest, a duplicate, or (without `--allow-missing`) missing
/// episodes; in every error case nothing is written.
pub fn run(args: &MergeArgs) -> Result<MergeSummary, EvalError> {
    let manifest = Manifest::read_json(&args.manifest)?;
    let manifest_sha256 = crate::checksum::sha256_file(&args.manifest)?;
    let arms = arms(&args.arms)?;
    if args.out.exists() {
        return Err(EvalError::Config {
            field: "--out".into(),
            reason: format!("{} exists; merge writes a new file", args.out.display()),
        });
    }
    let combined = merge(&args.results, args.mixed_renderers)?;
    let Some(header) = combined.header else {
        return Err(EvalError::Format {
            path: args.results[0].clone(),
            reason: "has no results header (written before headers existed): merge cannot check that the \
                     files are one run of this manifest"
                .into(),
        });
    };
    if header.fingerprint.manifest_sha256 != manifest_sha256 {
        return Err(EvalError::Format {
            path: args.results[0].clone(),
            reason: format!(
                "was run on a manifest with sha256 {}, but {} has sha256 {manifest_sha256}",
                header.fingerprint.manifest_sha256,
                args.manifest.display()
            ),
        });
    }
    for (i, p) in args.results.iter().enumerate() {
        let mine: Vec<EpisodeRecord> = combined
            .records
            .iter()
            .zip(&combined.origin)
            .filter(|(_, &o)| o == i)
            .map(|(r, _)| r.clone())
            .collect();
        check_records(&mine, &manifest, p)?;
    }
    let mut all = combined.records;
    let have: BTreeSet<(usize, Arm)> = all.iter().map(EpisodeRecord::key).collect();
    let missing: Vec<(usize, Arm)> = jobs(&manifest, &arms, None, None, &have)
        .into_iter()
        .map(|(e, a)| (e.id, a))
        .collect();
    for (id, arm) in missing.iter().take(20) {
        println!("  missing: episode {id} arm {}", arm.name());
    }
    if !missing.is_empty() && !args.allow_missing {
        return Err(EvalError::Config {
            field: "results".into(),
            reason: format!(
                "{} (episode, arm) pairs of the manifest have no record (rerun their shards, or pass --allow-missing); nothing was written",
                missing.len()
            ),
        });
    }
    all.sort_by_key(EpisodeRecord::key);
    let mut text = serde_json::to_string(&header).map_err(|e| EvalError::Format {
        path: args.out.clone(),
        reason: format!("cannot serialise the header: {e}"),
    })?;
    text.push('\n');
    for r in &all {
        text += &serde_json::to_string(r).map_err(|e| EvalError::Format {
            path: args.out.clone(),
            reason: format!("cannot serialise a record: {e}"),
        })?;
        text.push('\n');
    }
    crate::output::write_atomic(&args.out, text.as_bytes())?;
    println!(
        "merged {} records from {} files into {}; {} missing{}",
        all.len(),
        args.results.len(),
        args.out.display(),
        missing.len(),
        if header.renderers.is_empty() {
            String::new()
        } else {
            format!("; renderers: {}", header.renderers.join(", "))
        }
    );
    Ok(MergeSummary {
        records: all.len(),
        missing,
    })
}
