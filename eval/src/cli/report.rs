//! `probeact report`: the tables, CSVs and plot of [`crate::report`] from one or more results files of
//! `probeact eval`, merged.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::benchmark::combine::{combine, renderer_section, Combined};
use crate::benchmark::EpisodeRecord;
use crate::error::EvalError;
use crate::report::{report_with, ReportOptions};

/// Options of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Results files (JSONL of `probeact eval`), merged; a (manifest id, arm) found twice is an error.
    #[arg(long, required = true, num_args = 1..)]
    pub results: Vec<PathBuf>,
    /// Directory for report.md, report.html, the CSVs and the plot (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Table 5's CSV from `train-probe --sweep`, included verbatim.
    #[arg(long)]
    pub table5: Option<PathBuf>,
    /// Combine files whose fingerprints differ only in the renderer (a run split over a GPU and a CPU
    /// machine); the report then says which episodes ran where.
    #[arg(long)]
    pub mixed_renderers: bool,
    /// The folder of `eval --videos` (default: `OUT/videos` if it exists): report.html links the videos of the
    /// rescued and broken episodes.
    #[arg(long)]
    pub videos: Option<PathBuf>,
}

/// Reads one results file's records without changing it (a report reads, it does not write into its inputs).
///
/// # Errors
/// As [`jsonl::read`](crate::benchmark::jsonl::read): [`EvalError::Io`] naming the file; [`EvalError::Format`]
/// naming the file and line.
pub fn read_results(path: &Path) -> Result<Vec<EpisodeRecord>, EvalError> {
    Ok(crate::benchmark::jsonl::read(path)?.records)
}

/// Reads `paths` as one run ([`combine`]): their fingerprints must agree.
///
/// # Errors
/// As [`combine`].
pub fn merge(paths: &[PathBuf], mixed_renderers: bool) -> Result<Combined, EvalError> {
    combine(paths, mixed_renderers)
}

/// Runs `report`: writes the files, prints the Markdown and returns it.
///
/// # Errors
/// As [`merge`] and [`report_with`].
pub fn run(args: &ReportArgs) -> Result<String, EvalError> {
    let records = merge(&args.results, args.mixed_renderers)?.records;
    let options = ReportOptions {
        table5: args.table5.clone(),
        notes: renderer_section(&records).unwrap_or_default(),
        videos: args.videos.clone(),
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
    use crate::benchmark::header::{code_version, sample_fingerprint, RESULTS_FORMAT};
    use crate::benchmark::{Arm, EpisodeSpec, PerceptionSource, ResultsHeader};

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

    /// A results file's text: a header, then the records.
    fn jsonl(rs: &[EpisodeRecord]) -> String {
        let h = ResultsHeader {
            probeact_results: RESULTS_FORMAT,
            manifest: "m.json".into(),
            fingerprint: sample_fingerprint(),
            code: code_version(),
            renderers: Vec::new(),
        };
        std::iter::once(serde_json::to_string(&h).unwrap() + "\n")
            .chain(rs.iter().map(|r| serde_json::to_string(r).unwrap() + "\n"))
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
            mixed_renderers: false,
            videos: None,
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
        let e = merge(std::slice::from_ref(&b), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.jsonl") && e.contains("torn"), "{e}");
        // Regression (issue 16): an empty file said "invalid config `records`" without naming it.
        std::fs::write(&b, "").unwrap();
        let e = merge(&[b], false).unwrap_err().to_string();
        assert!(
            e.contains("b.jsonl") && e.contains("no episode records"),
            "{e}"
        );
        // Files of two runs are refused, naming the file and the field.
        let mut other = jsonl(&pa);
        other = other.replacen("\"max_steps\":30", "\"max_steps\":600", 1);
        std::fs::write(dir.join("c.jsonl"), other).unwrap();
        let e = merge(&[a.clone(), dir.join("c.jsonl")], false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.jsonl") && e.contains("protocol.max_steps: 600 → 30"),
            "{e}"
        );
        let missing = dir.join("missing.jsonl");
        assert!(
            matches!(
                merge(std::slice::from_ref(&missing), false),
                Err(EvalError::Io { .. })
            ) && !missing.exists()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
