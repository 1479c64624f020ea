//! `probeact report`: the tables, CSVs and plot of [`crate::report`] from one or more results files of
//! `probeact eval`, merged.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::benchmark::combine::{combine, renderer_section, Combined};
use crate::benchmark::header::RENDERER_FIELD;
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
    /// The third arm: results files of the same run with `--oracle` in place of the probe (same manifest,
    /// policy, chain and protocol; `--arms probeact` suffices). Set beside the method's pairs in two tables
    /// (three arms, counterfactual attribution), never merged into them.
    #[arg(long, num_args = 1..)]
    pub oracle_results: Vec<PathBuf>,
}

/// The fingerprint fields in which the oracle arm's run may differ from the method's.
const ORACLE_MAY_DIFFER: &[&str] = &["perception", "probe_sha256", "probe_layer", "arms"];

/// Reads the oracle arm's files and checks they are the method's run with oracle perception.
///
/// # Errors
/// As [`merge`]; [`EvalError::Format`] naming the first oracle file when either run has no results header,
/// or when the fingerprints differ in anything but the perception, the probe and the arms (and, with
/// `--mixed-renderers`, the renderer).
pub fn oracle_records(
    method: &Combined,
    paths: &[PathBuf],
    mixed_renderers: bool,
) -> Result<Vec<EpisodeRecord>, EvalError> {
    let Some(first) = paths.first() else {
        return Ok(Vec::new());
    };
    let oracle = merge(paths, mixed_renderers)?;
    let refuse = |reason: String| EvalError::Format {
        path: first.clone(),
        reason,
    };
    let (Some(ours), Some(theirs)) = (&method.header, &oracle.header) else {
        return Err(refuse(
            "the method's run or the oracle run has no results header, so nothing shows they are the same run"
                .into(),
        ));
    };
    let mut allowed = ORACLE_MAY_DIFFER.to_vec();
    if mixed_renderers {
        allowed.push(RENDERER_FIELD);
    }
    let fields = theirs.fingerprint.diff(&ours.fingerprint, &allowed);
    if !fields.is_empty() {
        return Err(refuse(format!(
            "is not the method's run with oracle perception ({})",
            fields.join("; ")
        )));
    }
    Ok(oracle.records)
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
    let method = merge(&args.results, args.mixed_renderers)?;
    let oracle = oracle_records(&method, &args.oracle_results, args.mixed_renderers)?;
    let records = method.records;
    let options = ReportOptions {
        table5: args.table5.clone(),
        notes: renderer_section(&records).unwrap_or_default(),
        videos: args.videos.clone(),
        oracle,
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
        jsonl_with(rs, sample_fingerprint())
    }

    /// [`jsonl`] with the given fingerprint.
    fn jsonl_with(rs: &[EpisodeRecord], fingerprint: crate::benchmark::Fingerprint) -> String {
        let h = ResultsHeader {
            probeact_results: RESULTS_FORMAT,
            manifest: "m.json".into(),
            fingerprint,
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
            oracle_results: Vec::new(),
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

    #[test]
    fn the_oracle_arm_must_be_the_method_run_with_oracle_perception() {
        let dir = std::env::temp_dir().join(format!("probeact-cli-oracle-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut method_fp = sample_fingerprint();
        method_fp.perception = PerceptionSource::Probe;
        method_fp.probe_sha256 = Some("p".into());
        method_fp.probe_layer = Some(6);
        method_fp.arms = vec![Arm::Baseline, Arm::Probeact];
        // Baseline 0/4, probe arm 1/4 (id 0), oracle arm 3/4 (ids 0-2).
        let method: Vec<_> = (0..4)
            .flat_map(|i| {
                [
                    synthetic(i, Arm::Baseline, false),
                    synthetic(i, Arm::Probeact, i == 0),
                ]
            })
            .collect();
        let oracle: Vec<_> = (0..4)
            .map(|i| EpisodeRecord {
                perception: PerceptionSource::Oracle,
                ..synthetic(i, Arm::Probeact, i < 3)
            })
            .collect();
        let mut oracle_fp = sample_fingerprint();
        oracle_fp.arms = vec![Arm::Probeact];
        let (m, o, x) = (
            dir.join("m.jsonl"),
            dir.join("o.jsonl"),
            dir.join("x.jsonl"),
        );
        std::fs::write(&m, jsonl_with(&method, method_fp.clone())).unwrap();
        std::fs::write(&o, jsonl_with(&oracle, oracle_fp.clone())).unwrap();
        let args = ReportArgs {
            results: vec![m.clone()],
            out: dir.join("out"),
            table5: None,
            mixed_renderers: false,
            videos: None,
            oracle_results: vec![o.clone()],
        };
        let md = run(&args).unwrap();
        assert!(
            md.contains("| total | 4 | 0.0 [0.0, 49.0] | 25.0 [4.6, 69.9] | 75.0 [30.1, 95.4] | 2 | 0 | 0.5000 |"),
            "{md}"
        );
        // Another chain is another run: refused, naming the file and the field.
        oracle_fp.intervention = serde_json::json!({"fsm": {"rho_enter": 0.2}, "r_safe": 0.05});
        std::fs::write(&x, jsonl_with(&oracle, oracle_fp)).unwrap();
        let e = run(&ReportArgs {
            oracle_results: vec![x],
            ..args
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("x.jsonl") && e.contains("intervention.fsm.rho_enter: 0.2 → 0.1"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
