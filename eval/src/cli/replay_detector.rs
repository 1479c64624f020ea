//! `probeact replay-detector`: the empty-grasp tests' precision and recall on the traces of a passive chain
//! (`eval --arms baseline --trace DIR`), under the recorded config and others, with the trace's perception
//! and with true positions. For choosing the state machine's parameters on a tuning split without rerunning
//! it (see [`crate::benchmark::replay`]).

use std::path::{Path, PathBuf};

use clap::Args;

use crate::benchmark::jsonl;
use crate::benchmark::record::{Arm, EpisodeRecord};
use crate::benchmark::replay::{self, ReplayPerception};
use crate::benchmark::trace::Trace;
use crate::benchmark::ResultsHeader;
use crate::error::EvalError;
use crate::intervention::InterventionConfig;
use crate::report::chain::{confusion, kind, truth, Confusion, Truth};
use crate::report::table::{opt, pct};
use crate::report::Table;

/// Options of `replay-detector`.
#[derive(Debug, Clone, Args)]
pub struct ReplayDetectorArgs {
    /// The results file of the run that wrote the traces (its header holds the recorded config).
    #[arg(long)]
    pub results: PathBuf,
    /// The run's `--trace` directory.
    #[arg(long)]
    pub traces: PathBuf,
    /// Intervention configs to replay besides the recorded one (TOML, as `eval --config`); a row each.
    #[arg(long, num_args = 1..)]
    pub config: Vec<PathBuf>,
    /// Perceptions to replay each config with.
    #[arg(long, value_enum, num_args = 1.., value_delimiter = ',', default_value = "trace,truth")]
    pub perception: Vec<ReplayPerception>,
    /// Also write the table as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One row: a config and a perception over every replayed episode.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRow {
    /// The config's name (`recorded`, or the file's stem).
    pub config: String,
    /// The perception replayed.
    pub perception: ReplayPerception,
    /// All empty-grasp reports.
    pub any: Confusion,
    /// Hard empty grasps.
    pub hard: Confusion,
    /// Soft empty grasps.
    pub soft: Confusion,
    /// Attempts.
    pub attempts: usize,
    /// Truly empty attempts whose fingers never closed to ε_limit: what only the soft test can catch.
    pub soft_positives: usize,
    /// Of those, the ones reported as a soft empty grasp.
    pub soft_caught: usize,
}

/// What `replay-detector` found.
#[derive(Debug, Clone)]
pub struct ReplayReport {
    /// Episodes replayed (baseline-arm records with a trace).
    pub episodes: usize,
    /// One row per config × perception, the recorded config first.
    pub rows: Vec<ReplayRow>,
    /// The table printed.
    pub table: Table,
}

fn recorded_config(
    path: &Path,
    header: Option<&ResultsHeader>,
) -> Result<InterventionConfig, EvalError> {
    let h = header.ok_or_else(|| EvalError::Format {
        path: path.to_path_buf(),
        reason: "no results header, so no recorded intervention config to replay".into(),
    })?;
    serde_json::from_value(h.fingerprint.intervention.clone()).map_err(|e| EvalError::Format {
        path: path.to_path_buf(),
        reason: format!("the header's intervention config: {e}"),
    })
}

/// Runs `replay-detector`.
///
/// # Errors
/// A results file or trace that cannot be read (naming it); a trace whose replay under the recorded config
/// does not reproduce its record ([`replay::check_exact`]); a config that does not load; no baseline-arm
/// record with a trace.
pub fn run(args: &ReplayDetectorArgs) -> Result<ReplayReport, EvalError> {
    let file = jsonl::read::<EpisodeRecord>(&args.results)?;
    let recorded = recorded_config(&args.results, file.header.as_ref())?;
    let mut episodes = Vec::new();
    for r in file.records.into_iter().filter(|r| r.arm == Arm::Baseline) {
        if r.error.is_some() {
            continue;
        }
        let path = Trace::path(&args.traces, r.id, Arm::Baseline);
        if !path.exists() {
            continue;
        }
        let t = replay::read_trace(&path)?;
        replay::check_exact(&path, &t, &r, &recorded)?;
        episodes.push((r, t));
    }
    if episodes.is_empty() {
        return Err(EvalError::Format {
            path: args.traces.clone(),
            reason: format!(
                "no trace of a finished baseline-arm record of {} (ep<id>-baseline.jsonl)",
                args.results.display()
            ),
        });
    }
    let mut configs = vec![("recorded".to_string(), recorded)];
    for p in &args.config {
        let name = p.file_stem().map_or_else(
            || p.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        );
        configs.push((name, InterventionConfig::load(p)?));
    }
    let mut rows = Vec::new();
    for (name, config) in &configs {
        for &perception in &args.perception {
            let mut replayed = Vec::with_capacity(episodes.len());
            let (mut soft_positives, mut soft_caught) = (0, 0);
            for (r, t) in &episodes {
                let out = replay::replay(t, r.subtasks, config, perception)?;
                let mut r = r.clone();
                r.events = out.events;
                r.attempts = out.attempts;
                for a in &r.attempts {
                    let q_min = t
                        .iter()
                        .filter(|s| (a.step..a.end).contains(&s.step))
                        .map(|s| s.q)
                        .fold(f64::INFINITY, f64::min);
                    if truth(a) == Truth::Empty && q_min > config.fsm.eps_limit {
                        soft_positives += 1;
                        soft_caught += usize::from(kind(&r, a) == "soft");
                    }
                }
                replayed.push(r);
            }
            let refs: Vec<&EpisodeRecord> = replayed.iter().collect();
            rows.push(ReplayRow {
                config: name.clone(),
                perception,
                any: confusion(&refs, None),
                hard: confusion(&refs, Some("hard")),
                soft: confusion(&refs, Some("soft")),
                attempts: refs.iter().map(|r| r.attempts.len()).sum(),
                soft_positives,
                soft_caught,
            });
        }
    }
    let table = table(&rows, episodes.len());
    print!("{}", table.to_markdown());
    if let Some(out) = &args.out {
        let mut f = crate::output::AtomicFile::create(out)?;
        f.write_all(table.to_csv().as_bytes())?;
        f.commit()?;
    }
    Ok(ReplayReport {
        episodes: episodes.len(),
        rows,
        table,
    })
}

fn ratio(a: usize, b: usize) -> String {
    if b > 0 {
        pct(a as f64 / b as f64)
    } else {
        "–".into()
    }
}

fn table(rows: &[ReplayRow], episodes: usize) -> Table {
    let mut t = Table::new(
        "replay_detector",
        format!("Empty-grasp detection replayed on {episodes} passive-chain traces"),
        &[
            "config",
            "perception",
            "attempts",
            "TP",
            "FN",
            "FP",
            "TN",
            "recall %",
            "precision %",
            "hard TP/FP",
            "hard precision %",
            "soft TP/FP",
            "soft precision %",
            "soft-only empties",
            "soft recall %",
            "undetermined (reported)",
            "delay median",
        ],
    );
    for r in rows {
        let c = &r.any;
        let perception = match r.perception {
            ReplayPerception::Trace => "trace",
            ReplayPerception::Truth => "truth",
        };
        t.row(vec![
            r.config.clone(),
            perception.into(),
            r.attempts.to_string(),
            c.tp.to_string(),
            c.fn_.to_string(),
            c.fp.to_string(),
            c.tn.to_string(),
            ratio(c.tp, c.tp + c.fn_),
            ratio(c.tp, c.tp + c.fp),
            format!("{}/{}", r.hard.tp, r.hard.fp),
            ratio(r.hard.tp, r.hard.tp + r.hard.fp),
            format!("{}/{}", r.soft.tp, r.soft.fp),
            ratio(r.soft.tp, r.soft.tp + r.soft.fp),
            r.soft_positives.to_string(),
            ratio(r.soft_caught, r.soft_positives),
            format!("{} ({})", c.undetermined.0, c.undetermined.1),
            opt(crate::report::stats::median(&c.delays), 1),
        ]);
    }
    t.note(
        "Each row replays the state machine (and tracker) over the same recorded steps of the baseline arm: the \
         policy ran untouched, so the steps are those of every config. `recorded` is the run's own config \
         (checked to reproduce every record's events and attempts); `trace` perception is what the chain got \
         at each query, `truth` the objects' true positions at the same queries.",
    );
    t.note(
        "Truth per attempt as in the report's detection table: empty = the end effector rose ≥ 3 cm and the \
         object did not; grasp = the object rose ≥ 3 cm. Soft-only empties: truly empty attempts whose fingers \
         never closed to ε_limit (no hard test can catch them); soft recall is over those.",
    );
    t
}
