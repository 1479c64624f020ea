//! `probeact compare`: two runs of the same episodes and arm (on two machines, two renderers, two CPUs),
//! set side by side outcome for outcome. `report` pairs the *arms* of one run; this pairs one arm across
//! *runs*, to say whether a run on a GPU machine and one on a CPU machine may be read as one.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;

use super::eval_cmd::arms;
use crate::benchmark::combine::{combine, Combined};
use crate::benchmark::header::{ARMS_FIELD, RENDERER_FIELD};
use crate::benchmark::EpisodeRecord;
use crate::error::EvalError;
use crate::report::stats::{mcnemar_exact, wilson};
use crate::report::table::pct;

/// Options of `compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The first run's results files (one run: shards of it combine, as in `report --mixed-renderers`).
    #[arg(long, required = true, num_args = 1..)]
    pub a: Vec<PathBuf>,
    /// The second run's results files.
    #[arg(long, required = true, num_args = 1..)]
    pub b: Vec<PathBuf>,
    /// The arm compared.
    #[arg(long, default_value = "baseline")]
    pub arm: String,
    /// Compare runs whose fingerprints differ in more than the renderer (another policy or chain, say);
    /// the differences are printed either way.
    #[arg(long)]
    pub any_run: bool,
    /// Also write the Markdown to this file (must not exist yet).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What the comparison found, over the episodes both runs finished without an error.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Comparison {
    /// Episodes in both runs.
    pub paired: usize,
    /// Successes in `a`.
    pub success_a: usize,
    /// Successes in `b`.
    pub success_b: usize,
    /// Succeeded in `a` only.
    pub only_a: usize,
    /// Succeeded in `b` only.
    pub only_b: usize,
    /// Same outcome and the same number of steps (the two runs very likely executed the same actions).
    pub same_steps: usize,
}

impl Comparison {
    fn add(&mut self, a: &EpisodeRecord, b: &EpisodeRecord) {
        self.paired += 1;
        self.success_a += usize::from(a.success);
        self.success_b += usize::from(b.success);
        self.only_a += usize::from(a.success && !b.success);
        self.only_b += usize::from(b.success && !a.success);
        self.same_steps += usize::from(a.success == b.success && a.steps == b.steps);
    }

    fn cells(&self) -> String {
        let rate = |k: usize| match wilson(k, self.paired) {
            Some((l, h)) => format!(
                "{k}/{}, {} [{}, {}]",
                self.paired,
                pct(k as f64 / self.paired as f64),
                pct(l),
                pct(h)
            ),
            None => "–".into(),
        };
        format!(
            "{} | {} | {} | {} | {} | {} | {:.3}",
            self.paired,
            rate(self.success_a),
            rate(self.success_b),
            self.only_a,
            self.only_b,
            self.same_steps,
            mcnemar_exact(self.only_a, self.only_b)
        )
    }
}

fn machines(c: &Combined) -> String {
    let mut by: BTreeMap<String, usize> = BTreeMap::new();
    for r in &c.records {
        let key = format!(
            "{} on {}",
            r.renderer.as_deref().unwrap_or("renderer unrecorded"),
            r.machine.as_deref().unwrap_or("machine unrecorded")
        );
        *by.entry(key).or_default() += 1;
    }
    by.iter()
        .map(|(k, n)| format!("{n} records: {k}"))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Runs the command; returns the Markdown it printed and the totals.
///
/// # Errors
/// As [`combine`]; [`EvalError::Config`] for an unknown arm, runs of different experiments (without
/// `--any-run`), no episode the two share, or an existing `--out`; nothing is written then.
pub fn run(args: &CompareArgs) -> Result<(String, Comparison), EvalError> {
    let arm = match arms(std::slice::from_ref(&args.arm))?.as_slice() {
        [a] => *a,
        _ => {
            return Err(EvalError::Config {
                field: "--arm".into(),
                reason: format!("{:?} is not one arm", args.arm),
            })
        }
    };
    if let Some(out) = args.out.as_ref().filter(|o| o.exists()) {
        return Err(EvalError::Config {
            field: "--out".into(),
            reason: format!("{} exists; compare writes a new file", out.display()),
        });
    }
    let (a, b) = (combine(&args.a, true)?, combine(&args.b, true)?);
    let diff = match (&a.header, &b.header) {
        (Some(x), Some(y)) => x
            .fingerprint
            .diff(&y.fingerprint, &[RENDERER_FIELD, ARMS_FIELD]),
        _ => vec![
            "a file has no results header: nothing shows the runs are of one experiment".into(),
        ],
    };
    if !diff.is_empty() && !args.any_run {
        return Err(EvalError::Config {
            field: "--b".into(),
            reason: format!(
                "is a run of another experiment than --a ({}); pass --any-run to compare anyway",
                diff.join("; ")
            ),
        });
    }
    let index = |c: &Combined| -> BTreeMap<usize, EpisodeRecord> {
        c.records
            .iter()
            .filter(|r| r.arm == arm && r.error.is_none())
            .map(|r| (r.id, r.clone()))
            .collect()
    };
    let (ia, ib) = (index(&a), index(&b));
    let mut total = Comparison::default();
    let mut rows: BTreeMap<String, Comparison> = BTreeMap::new();
    let mut flips: BTreeSet<usize> = BTreeSet::new();
    for (id, ra) in &ia {
        let Some(rb) = ib.get(id) else { continue };
        total.add(ra, rb);
        let row = ra
            .liberoplus
            .as_ref()
            .map_or_else(|| ra.category.clone(), |l| l.row.clone());
        rows.entry(row).or_default().add(ra, rb);
        if ra.success != rb.success {
            flips.insert(*id);
        }
    }
    if total.paired == 0 {
        return Err(EvalError::Config {
            field: "--b".into(),
            reason: format!(
                "shares no finished {} episode with --a ({} and {} finished)",
                arm.name(),
                ia.len(),
                ib.len()
            ),
        });
    }
    let mut md = format!(
        "## {} arm: run a against run b, outcome for outcome\n\n- a: {} ({})\n- b: {} ({})\n- fingerprint \
         differences beyond the renderer and the arms: {}\n\n| row | paired | a success [95 % CI] | b success | a only | b only \
         | same outcome and steps | exact McNemar p |\n|---|---|---|---|---|---|---|---|\n",
        arm.name(),
        args.a.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        machines(&a),
        args.b.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        machines(&b),
        if diff.is_empty() { "none".to_string() } else { diff.join("; ") },
    );
    for (row, c) in &rows {
        let _ = writeln!(md, "| {row} | {} |", c.cells());
    }
    let _ = writeln!(md, "| **all** | {} |", total.cells());
    let _ = writeln!(
        md,
        "\nEpisodes only one run finished: {} in a, {} in b. Outcomes that differ (manifest ids): {}.",
        ia.keys().filter(|k| !ib.contains_key(k)).count(),
        ib.keys().filter(|k| !ia.contains_key(k)).count(),
        if flips.is_empty() {
            "none".to_string()
        } else {
            flips.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
        }
    );
    print!("{md}");
    if let Some(out) = &args.out {
        crate::output::write_atomic(out, md.as_bytes())?;
    }
    Ok((md, total))
}
