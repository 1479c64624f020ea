//! `report`: the paper's tables and what it lacks, from the benchmark's JSONL records (EXPERIMENT.md).
//!
//! | module | what |
//! |---|---|
//! | [`stats`] | Wilson intervals, exact McNemar, mean and median |
//! | [`pairing`] | checking records and pairing the arms by manifest id |
//! | [`success`] | Table 1 (success per category), Table 4 (steps), the episodes ProbeAct broke |
//! | [`chain`] | Table 3 (probe vs endpoint), detections against ground truth, intervention size, overhead |
//! | [`attribution`] | the link of the chain every ProbeAct failure is attributed to |
//! | [`oracle`] | the third arm (ProbeAct with oracle perception, a second run) and the counterfactual |
//! | [`table`] | [`Table`]: one set of cells as Markdown and CSV |
//! | [`plot`], [`font`] | the PNG success plot |
//! | [`svg`], [`html`] | `report.html`: the same tables, SVG plots (plotters), links to the videos |
//!
//! [`report`] writes `report.md`, `report.html`, one CSV per table, `success.png`, and (given) Table 5 from
//! `train-probe --sweep` copied verbatim, and returns the Markdown.

pub mod attribution;
pub mod chain;
pub mod font;
pub mod html;
pub mod oracle;
pub mod pairing;
pub mod plot;
pub mod stats;
pub mod success;
pub mod svg;
pub mod table;

#[cfg(test)]
mod html_tests;
#[cfg(test)]
mod oracle_tests;
#[cfg(test)]
mod prop_tests;
#[cfg(test)]
mod tests;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

pub use attribution::AttributionConfig;
pub use table::Table;

use crate::benchmark::{Arm, EpisodeRecord};
use crate::error::EvalError;

/// Options of [`report_with`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReportOptions {
    /// Thresholds of the attribution rules.
    pub attribution: AttributionConfig,
    /// Table 5's CSV as written by `train-probe --sweep`, included verbatim.
    pub table5: Option<PathBuf>,
    /// Markdown placed after the header (e.g. which episodes ran on which renderer).
    pub notes: String,
    /// The folder of `eval --videos` (default: `videos/` in the output folder, if there): `report.html` links
    /// the videos of rescued and broken episodes.
    pub videos: Option<PathBuf>,
    /// Records of the oracle arm: a second run of the same episodes with `--oracle` (empty: none). Set beside
    /// the method's pairs in two more tables ([`oracle`]), never merged into them.
    pub oracle: Vec<EpisodeRecord>,
}

/// What [`report`] produced.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportSummary {
    /// The Markdown report (also written as `report.md`).
    pub markdown: String,
    /// Every file written, `report.md` last.
    pub files: Vec<PathBuf>,
    /// Paired episodes the paired statistics rest on.
    pub paired: usize,
}

/// [`report_with`] on default options.
///
/// # Errors
/// As [`report_with`].
pub fn report(records: &[EpisodeRecord], out_dir: &Path) -> Result<ReportSummary, EvalError> {
    report_with(records, out_dir, &ReportOptions::default())
}

fn write(path: PathBuf, text: &str, files: &mut Vec<PathBuf>) -> Result<(), EvalError> {
    crate::output::write_atomic(&path, text.as_bytes())?;
    files.push(path);
    Ok(())
}

/// The header: what the records are, so a reader knows what the numbers rest on.
fn header(records: &[EpisodeRecord], paired: usize) -> String {
    let set = |f: fn(&EpisodeRecord) -> String| {
        records
            .iter()
            .map(f)
            .collect::<BTreeSet<_>>()
            .into_iter()
            .collect::<Vec<_>>()
            .join(", ")
    };
    let ids: BTreeSet<usize> = records.iter().map(|r| r.id).collect();
    let seeds = records.iter().map(|r| r.seed);
    let (lo, hi) = (seeds.clone().min().unwrap_or(0), seeds.max().unwrap_or(0));
    format!(
        "# ProbeAct benchmark report\n\n\
         - records: {} ({} manifest episodes, {} paired: both arms, neither errored)\n\
         - suites: {}\n- splits: {}\n- perception: {}\n- episode seeds: {lo}..={hi}\n\
         - protocol: {}\n- step limit: {}\n\n",
        records.len(),
        ids.len(),
        paired,
        set(|r| r.suite.clone()),
        set(|r| r.split.clone()),
        set(|r| format!("{:?}", r.perception).to_lowercase()),
        set(|r| match r.protocol {
            Some(p) => match p.actions_per_query {
                None => "the policy's whole chunk per query".into(),
                Some(n) => format!("{n} action(s) per query (ablation)"),
            },
            None =>
                "unrecorded (records before protocols were recorded: 1 action per query)".into(),
        }),
        set(|r| match r.protocol {
            Some(p) if p.max_steps == probeact_sim_libero::perturb::PAPER_MAX_STEPS => {
                format!("{} (the paper's LIBERO-plus timeout)", p.max_steps)
            }
            Some(p) => format!("{} policy actions", p.max_steps),
            None => "unrecorded (the suite's OpenVLA-OFT limit)".into(),
        }),
    )
}

/// Writes the report into `out_dir` (created if missing) and returns it.
///
/// # Errors
/// [`EvalError::Config`] for no records, a duplicate (id, arm), arms of one id that are different episodes,
/// mixed perception sources, bad attribution thresholds, or oracle records [`oracle::match_oracle`] refuses; [`EvalError::NonFinite`] naming a record's
/// field; [`EvalError::Io`] on writing (or reading Table 5).
pub fn report_with(
    records: &[EpisodeRecord],
    out_dir: &Path,
    options: &ReportOptions,
) -> Result<ReportSummary, EvalError> {
    if records.is_empty() {
        return Err(EvalError::Config {
            field: "records".into(),
            reason: "no episode records to report on".into(),
        });
    }
    options.attribution.validate()?;
    let paired = pairing::pair(records)?;
    let none: Vec<&EpisodeRecord> = Vec::new();
    let arm = |a: Arm| paired.finished.get(&a).unwrap_or(&none).as_slice();
    let arms = [
        (Arm::Baseline, arm(Arm::Baseline)),
        (Arm::Probeact, arm(Arm::Probeact)),
    ];
    let counts = success::category_counts(&paired);
    let levels = success::level_counts(&paired);
    let (attr, attr_eps) = attribution::attribution_tables(&paired, &options.attribution);
    let three = if options.oracle.is_empty() {
        None
    } else {
        Some(oracle::match_oracle(&paired, &options.oracle)?)
    };
    let mut tables = vec![
        success::table1(&paired, &counts),
        success::arm_table(&paired),
        success::level_table(&levels),
        success::arm_level_table(&paired),
        chain::table3(arm(Arm::Baseline)),
        success::table4(&paired),
        chain::detection_table(&arms),
        chain::intervention_table(&arms),
        chain::repeat_table(&arms),
        success::broken_table(&paired, |r| attribution::attribute(r, &options.attribution)),
        attr,
        chain::overhead_table(&arms),
        chain::time_table(&arms),
    ];
    if let Some(three) = &three {
        tables.push(oracle::three_arm_table(three));
        tables.push(oracle::counterfactual_table(three));
    }
    std::fs::create_dir_all(out_dir).map_err(|source| EvalError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let mut files = Vec::new();
    let mut md = header(records, paired.pairs.len());
    md.push_str(&options.notes);
    for (i, t) in tables.iter().enumerate() {
        md.push_str(&t.to_markdown());
        if i == 0 {
            md.push_str("\n![success per category](success.png)\n");
        }
        md.push('\n');
        write(
            out_dir.join(format!("{}.csv", t.name)),
            &t.to_csv(),
            &mut files,
        )?;
    }
    md.push_str(&format!(
        "Per-failure attribution: `{}.csv`.\n\n",
        attr_eps.name
    ));
    write(
        out_dir.join(format!("{}.csv", attr_eps.name)),
        &attr_eps.to_csv(),
        &mut files,
    )?;
    if let Some(src) = &options.table5 {
        let text = std::fs::read_to_string(src).map_err(|source| EvalError::Io {
            path: src.clone(),
            source,
        })?;
        md.push_str(&format!(
            "### Table 5: probe R² by layer × pooling (from `{}`, verbatim)\n\n```csv\n{}{}```\n\n",
            src.display(),
            text,
            if text.ends_with('\n') { "" } else { "\n" }
        ));
        write(out_dir.join("table5.csv"), &text, &mut files)?;
    }
    let png = out_dir.join("success.png");
    plot::write_png(&plot::success_plot(&counts), &png)?;
    files.push(png);
    let videos_dir = options
        .videos
        .clone()
        .or_else(|| Some(out_dir.join("videos")).filter(|d| d.is_dir()));
    let changed = paired
        .pairs
        .iter()
        .filter(|p| p.rescued() || p.broken())
        .map(|p| {
            let r = p.probeact;
            html::Changed {
                id: r.id,
                outcome: if p.rescued() { "rescued" } else { "broken" },
                what: format!(
                    "{} {} init {}, {} level {}",
                    r.suite, r.task, r.init, r.category, r.level
                ),
                videos: videos_dir
                    .as_deref()
                    .map(|d| html::videos_of(d, r.id, out_dir))
                    .unwrap_or_default(),
            }
        })
        .collect();
    let attribution_rows: Vec<(String, usize, usize)> = tables
        .iter()
        .find(|t| t.name == "attribution")
        .map(|t| {
            t.rows
                .iter()
                .map(|r| {
                    let n = |i: usize| r.get(i).and_then(|c| c.parse().ok()).unwrap_or(0);
                    (r[0].clone(), n(1), n(3))
                })
                .collect()
        })
        .unwrap_or_default();
    let page = html::Page {
        header: &header(records, paired.pairs.len()),
        notes: &options.notes,
        tables: &tables,
        plots: vec![
            (
                "table1",
                svg::rate_plot("Success per category, 95 % Wilson CI", &counts)?,
            ),
            (
                "levels",
                svg::rate_plot("Success per perturbation level, 95 % Wilson CI", &levels)?,
            ),
            ("attribution", svg::attribution_plot(&attribution_rows)?),
        ],
        changed,
        videos_dir,
        table5: match &options.table5 {
            Some(src) => Some((
                src.display().to_string(),
                std::fs::read_to_string(src).map_err(|source| EvalError::Io {
                    path: src.clone(),
                    source,
                })?,
            )),
            None => None,
        },
    };
    write(out_dir.join("report.html"), &html::page(&page), &mut files)?;
    write(out_dir.join("report.md"), &md, &mut files)?;
    Ok(ReportSummary {
        markdown: md,
        files,
        paired: paired.pairs.len(),
    })
}
