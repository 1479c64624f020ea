//! `probeact report`: the tables, CSVs and plot of [`crate::report`] from one or more results files of
//! `probeact eval`, merged.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::benchmark::{Arm, EpisodeRecord};
use crate::error::EvalError;
use crate::report::{report_with, ReportOptions};

/// Options of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Results files (JSONL of `probeact eval`), merged; a (manifest id, arm) found twice is an error.
    #[arg(long, required = true, num_args = 1..)]
    pub results: Vec<PathBuf>,
    /// Directory for report.md, the CSVs and the plot (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Table 5's CSV from `train-probe --sweep`, included verbatim.
    #[arg(long)]
    pub table5: Option<PathBuf>,
}

/// Reads one results file, one record per non-empty line. Unlike the writer's resumable open, it never
/// creates or repairs the file: a report reads, it does not write into its inputs.
///
/// # Errors
/// [`EvalError::Io`] naming the file; [`EvalError::Format`] naming the file and line.
pub fn read_results(path: &Path) -> Result<Vec<EpisodeRecord>, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out = Vec::new();
    let last = text.lines().count();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let torn = i + 1 == last && !text.ends_with('\n');
        out.push(serde_json::from_str(line).map_err(|e| EvalError::Format {
            path: path.to_path_buf(),
            reason: if torn {
                format!("line {}: {e} (a torn last line: rerun the same `probeact eval` to repair and finish it)", i + 1)
            } else {
                format!("line {}: {e}", i + 1)
            },
        })?);
    }
    Ok(out)
}

/// Reads and merges `paths`.
///
/// # Errors
/// As [`read_results`]; [`EvalError::Format`] naming both files and the key of a duplicate (id, arm).
pub fn merge(paths: &[PathBuf]) -> Result<Vec<EpisodeRecord>, EvalError> {
    let mut seen: BTreeMap<(usize, Arm), &Path> = BTreeMap::new();
    let mut all = Vec::new();
    for path in paths {
        for r in read_results(path)? {
            if let Some(first) = seen.insert(r.key(), path) {
                return Err(EvalError::Format {
                    path: path.clone(),
                    reason: format!(
                        "duplicate record (id {}, arm {}), already in {}",
                        r.id,
                        r.arm.name(),
                        first.display()
                    ),
                });
            }
            all.push(r);
        }
    }
    Ok(all)
}

/// Runs `report`: writes the files, prints the Markdown and returns it.
///
/// # Errors
/// As [`merge`] and [`report_with`].
pub fn run(args: &ReportArgs) -> Result<String, EvalError> {
    let records = merge(&args.results)?;
    let options = ReportOptions {
        table5: args.table5.clone(),
        ..ReportOptions::default()
    };
    let summary = report_with(&records, &args.out, &options)?;
    println!("{}", summary.markdown);
    eprintln!(
        "report: {} records, {} paired episodes; wrote {} files to {}",
        records.len(),
        summary.paired,
        summary.files.len(),
        args.out.display()
    );
    Ok(summary.markdown)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::benchmark::{EpisodeSpec, PerceptionSource};

    fn synthetic(id: usize, arm: Arm, success: bool) -> EpisodeRecord {
        let spec = EpisodeSpec {
            id,
            init: id,
            seed: id as u64,
            category: "camera".into(),
            level: 2,
            split: "synthetic".into(),
        };
        EpisodeRecord {
            task_index: 0,
            success,
            steps: 10,
            queries: 1,
            instruction: "i".into(),
            subtasks: 1,
            wall_s: 0.1,
            chain_us: 1.0,
            policy_us: 100.0,
            ..EpisodeRecord::empty(&spec, arm, "libero_object", "t", PerceptionSource::Probe)
        }
    }

    fn jsonl(rs: &[EpisodeRecord]) -> String {
        rs.iter()
            .map(|r| serde_json::to_string(r).unwrap() + "\n")
            .collect()
    }

    #[test]
    fn synthetic_files_merge_and_report_and_duplicates_name_their_key() {
        let dir = std::env::temp_dir().join(format!("probeact-cli-report-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.jsonl"), dir.join("b.jsonl"));
        // Baseline 0/5, ProbeAct 5/5 across two files: b = 5, c = 0, McNemar p = 0.0625.
        let base: Vec<_> = (0..5).map(|i| synthetic(i, Arm::Baseline, false)).collect();
        let pa: Vec<_> = (0..5).map(|i| synthetic(i, Arm::Probeact, true)).collect();
        std::fs::write(&a, jsonl(&base)).unwrap();
        std::fs::write(&b, jsonl(&pa) + "\n").unwrap();
        let args = ReportArgs {
            results: vec![a.clone(), b.clone()],
            out: dir.join("out"),
            table5: None,
        };
        let md = run(&args).unwrap();
        assert!(
            md.contains(
                "| total | 5 | 0.0 [0.0, 43.4] | 100.0 [56.6, 100.0] | 100.0 | 5 | 0 | 0.0625 |"
            ),
            "{md}"
        );
        assert!(dir.join("out/success.png").exists());
        let dup = ReportArgs {
            results: vec![a.clone(), a.clone()],
            ..args
        };
        let e = run(&dup).unwrap_err().to_string();
        assert!(e.contains("duplicate record (id 0, arm baseline)"), "{e}");
        // A malformed line is named; a missing file is an I/O error, and is not created.
        std::fs::write(&b, jsonl(&pa) + "{\"id\": 3").unwrap();
        let e = merge(&[b]).unwrap_err().to_string();
        assert!(e.contains("line 6") && e.contains("torn"), "{e}");
        let missing = dir.join("missing.jsonl");
        assert!(
            matches!(
                merge(std::slice::from_ref(&missing)),
                Err(EvalError::Io { .. })
            ) && !missing.exists()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
