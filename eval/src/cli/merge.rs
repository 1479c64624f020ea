//! `probeact merge`: joins the results files of `eval --shard i/N` runs into one, rejecting duplicates and
//! reporting every (episode, arm) of the manifest that no shard produced.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use clap::Args;
use probeact_sim_libero::perturb::{Episode, Manifest};

use super::eval_cmd::{arms, check_records, jobs};
use crate::benchmark::combine::{combine_allowing, MANIFEST_FIELD};
use crate::benchmark::header::ARMS_FIELD;
use crate::benchmark::{Arm, EpisodeRecord, ResultsHeader};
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
    /// The files ran on *parts* of `--manifest`: manifests of some of its episodes, each kept whole with its
    /// id (a sample split by what one device call carries, say). Each file's own manifest, at the path its
    /// header names (relative to the current directory), must hash to the sha256 its fingerprint records,
    /// have `--manifest`'s config and hold only episodes equal to `--manifest`'s of the same id; the rest of
    /// the fingerprints must agree. The merged file is a run of `--manifest`.
    #[arg(long)]
    pub parts: bool,
    /// The files are runs of *separate arms* of one experiment: a baseline run and a ProbeAct run of the
    /// same manifest, each with its own `--arms` (say, one device call each). Their fingerprints may differ
    /// in `arms` only (besides what `--mixed-renderers` and `--parts` allow); every record's arm must be one
    /// its own file's header lists, no (episode, arm) may be in two files, and the merged header lists every
    /// arm. The pairs are then as paired as those of one run: same manifest (episodes, seeds), policy, chain
    /// and protocol.
    #[arg(long)]
    pub separate_arms: bool,
}

/// What the merge found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Records written.
    pub records: usize,
    /// (manifest id, arm) without a record.
    pub missing: Vec<(usize, Arm)>,
}

/// `merge --parts`: the manifest `header` names is a part of `whole` (at `whole_path`): the file its
/// fingerprint hashed, with `whole`'s config, and every episode equal to `whole`'s of the same id.
fn check_part(
    results: &Path,
    header: &ResultsHeader,
    whole: &Manifest,
    whole_path: &Path,
) -> Result<(), EvalError> {
    let part_path = PathBuf::from(&header.manifest);
    let refuse = |reason: String| EvalError::Format {
        path: results.to_path_buf(),
        reason,
    };
    let sha = crate::checksum::sha256_file(&part_path).map_err(|e| {
        refuse(format!(
            "ran on the manifest {}, which cannot be read here ({e}); --parts checks each part against {}",
            part_path.display(),
            whole_path.display()
        ))
    })?;
    if sha != header.fingerprint.manifest_sha256 {
        return Err(refuse(format!(
            "ran on a manifest with sha256 {}, but {} (the path its header names) now has sha256 {sha}",
            header.fingerprint.manifest_sha256,
            part_path.display()
        )));
    }
    let part = Manifest::read_json(&part_path)?;
    if part.config != whole.config {
        return Err(refuse(format!(
            "ran on {}, whose config differs from {}'s: it is not a part of that manifest",
            part_path.display(),
            whole_path.display()
        )));
    }
    let by_id: HashMap<usize, &Episode> = whole.episodes.iter().map(|e| (e.id, e)).collect();
    for e in &part.episodes {
        match by_id.get(&e.id) {
            Some(w) if *w == e => {}
            Some(_) => {
                return Err(refuse(format!(
                    "ran on {}, whose episode {} differs from {}'s episode of that id",
                    part_path.display(),
                    e.id,
                    whole_path.display()
                )))
            }
            None => {
                return Err(refuse(format!(
                    "ran on {}, which holds episode {}, an id {} does not list",
                    part_path.display(),
                    e.id,
                    whole_path.display()
                )))
            }
        }
    }
    Ok(())
}

/// `merge --separate-arms`: every arm of the files' headers (in [`Arm`]'s order), each record's arm one of
/// its own file's.
fn separate_arms(
    paths: &[PathBuf],
    headers: &[Option<ResultsHeader>],
    records: &[EpisodeRecord],
    origin: &[usize],
) -> Result<Vec<Arm>, EvalError> {
    let mut all = BTreeSet::new();
    for h in headers.iter().flatten() {
        all.extend(h.fingerprint.arms.iter().copied());
    }
    for (r, &o) in records.iter().zip(origin) {
        let listed = headers[o]
            .as_ref()
            .is_some_and(|h| h.fingerprint.arms.contains(&r.arm));
        if !listed {
            return Err(EvalError::Format {
                path: paths[o].clone(),
                reason: format!(
                    "holds a record of arm {} (episode {}), an arm its header does not list",
                    r.arm.name(),
                    r.id
                ),
            });
        }
    }
    Ok(all.into_iter().collect())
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
    let mut allowed = Vec::new();
    if args.parts {
        allowed.push(MANIFEST_FIELD);
    }
    if args.separate_arms {
        allowed.push(ARMS_FIELD);
    }
    let combined = combine_allowing(&args.results, args.mixed_renderers, &allowed)?;
    let Some(mut header) = combined.header else {
        return Err(EvalError::Format {
            path: args.results[0].clone(),
            reason: "has no results header (written before headers existed): merge cannot check that the \
                     files are one run of this manifest"
                .into(),
        });
    };
    if args.parts {
        for (path, h) in args.results.iter().zip(&combined.headers) {
            // Header-less files were refused above (alone) or by combine (beside others).
            if let Some(h) = h {
                check_part(path, h, &manifest, &args.manifest)?;
            }
        }
        header.manifest = args.manifest.display().to_string();
        header
            .fingerprint
            .manifest_sha256
            .clone_from(&manifest_sha256);
    } else if header.fingerprint.manifest_sha256 != manifest_sha256 {
        return Err(EvalError::Format {
            path: args.results[0].clone(),
            reason: format!(
                "was run on a manifest with sha256 {}, but {} has sha256 {manifest_sha256}",
                header.fingerprint.manifest_sha256,
                args.manifest.display()
            ),
        });
    } else {
        // The same file (its sha256 checked) at the path given here: the shards' headers name where it was
        // on the machine that ran them (a device's unpacked bundle, say), which a later `merge --parts`
        // of this file must be able to open.
        header.manifest = args.manifest.display().to_string();
    }
    if args.separate_arms {
        header.fingerprint.arms = separate_arms(
            &args.results,
            &combined.headers,
            &combined.records,
            &combined.origin,
        )?;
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
