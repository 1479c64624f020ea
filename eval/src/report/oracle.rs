//! The third arm (chain issue): ProbeAct with oracle perception on the same episodes as the method's run.
//!
//! The oracle arm comes from a second results file: the same manifest, policy, chain and protocol, with
//! `--oracle` in place of the probe (`probeact report --oracle-results`). It is never merged into the method's
//! numbers; it is set beside them, episode by episode, so that a failure of the probe arm can be attributed by
//! counterfactual: where the oracle arm succeeds on the same episode, the probe's error cost it (perception);
//! where the oracle arm fails too, the rest of the chain or the policy did.

use std::collections::BTreeMap;

use super::pairing::{row, same_episode, Pair, Paired};
use super::stats::mcnemar_exact;
use super::success::{rate_ci, TOTAL, TOTAL_OWN, TOTAL_SUBSTITUTES};
use super::table::Table;
use crate::benchmark::{Arm, EpisodeRecord, PerceptionSource};
use crate::error::EvalError;

/// One episode with all three arms finished.
#[derive(Debug, Clone, Copy)]
pub struct Triple<'a> {
    /// The method's pair (baseline, ProbeAct with the probe).
    pub pair: &'a Pair<'a>,
    /// ProbeAct with oracle perception.
    pub oracle: &'a EpisodeRecord,
}

/// The method's pairs set beside the oracle arm.
#[derive(Debug, Clone, Default)]
pub struct ThreeArms<'a> {
    /// Episodes with all three arms finished, in id order.
    pub triples: Vec<Triple<'a>>,
    /// The method's pairs with no finished oracle record (not run, or errored there).
    pub without_oracle: usize,
    /// Baseline records in the oracle file compared with the method file's baseline of the same episode.
    pub baselines_compared: usize,
    /// Of those, how many had another outcome (the same policy on the same episode: 0 unless a run is not
    /// reproducible).
    pub baselines_differ: usize,
}

fn config(reason: String) -> EvalError {
    EvalError::Config {
        field: "oracle records".into(),
        reason,
    }
}

/// Matches the oracle run's records to the method's pairs by manifest id.
///
/// # Errors
/// [`EvalError::Config`] when an oracle record is not of oracle perception, the method's records are, a
/// (id, arm) is found twice among the oracle records, or an oracle record's episode differs from the method's
/// of the same id (two manifests).
pub fn match_oracle<'a>(
    paired: &'a Paired<'a>,
    oracle: &'a [EpisodeRecord],
) -> Result<ThreeArms<'a>, EvalError> {
    if let Some(p) = paired.pairs.first() {
        if p.probeact.perception == PerceptionSource::Oracle {
            return Err(config(
                "the method's records are of oracle perception already; give the probe run as --results"
                    .into(),
            ));
        }
    }
    let mut by_key: BTreeMap<(usize, Arm), &EpisodeRecord> = BTreeMap::new();
    for r in oracle {
        if r.perception != PerceptionSource::Oracle {
            return Err(config(format!(
                "record (id {}, {}) is of {:?} perception, not the oracle",
                r.id,
                r.arm.name(),
                r.perception
            )));
        }
        if by_key.insert(r.key(), r).is_some() {
            return Err(config(format!(
                "duplicate record for (id {}, arm {})",
                r.id,
                r.arm.name()
            )));
        }
    }
    let mut out = ThreeArms::default();
    for pair in &paired.pairs {
        let id = pair.probeact.id;
        if let Some(b) = by_key.get(&(id, Arm::Baseline)) {
            check_same(pair.baseline, b)?;
            if b.error.is_none() {
                out.baselines_compared += 1;
                out.baselines_differ += usize::from(b.success != pair.baseline.success);
            }
        }
        match by_key.get(&(id, Arm::Probeact)) {
            Some(o) => {
                check_same(pair.probeact, o)?;
                if o.error.is_none() {
                    out.triples.push(Triple { pair, oracle: o });
                } else {
                    out.without_oracle += 1;
                }
            }
            None => out.without_oracle += 1,
        }
    }
    Ok(out)
}

fn check_same(ours: &EpisodeRecord, theirs: &EpisodeRecord) -> Result<(), EvalError> {
    if same_episode(ours, theirs) {
        Ok(())
    } else {
        Err(config(format!(
            "id {}: the oracle record is another episode (method {} task {} init {} {} seed {}, oracle {} task {} \
             init {} {} seed {}); were two manifests used?",
            ours.id,
            ours.suite,
            ours.task_index,
            ours.init,
            ours.category,
            ours.seed,
            theirs.suite,
            theirs.task_index,
            theirs.init,
            theirs.category,
            theirs.seed
        )))
    }
}

/// Three-arm success counts of one row.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ThreeCounts {
    /// Episodes.
    pub n: usize,
    /// Baseline successes.
    pub baseline: usize,
    /// ProbeAct (probe) successes.
    pub probe: usize,
    /// ProbeAct (oracle) successes.
    pub oracle: usize,
    /// Probe arm failed, oracle arm succeeded (McNemar's b, oracle vs probe).
    pub oracle_only: usize,
    /// Probe arm succeeded, oracle arm failed (McNemar's c).
    pub probe_only: usize,
}

impl ThreeCounts {
    fn of(ts: &[&Triple<'_>]) -> Self {
        let count = |f: &dyn Fn(&Triple<'_>) -> bool| ts.iter().filter(|t| f(t)).count();
        let (p, o) = (
            |t: &Triple<'_>| t.pair.probeact.success,
            |t: &Triple<'_>| t.oracle.success,
        );
        Self {
            n: ts.len(),
            baseline: count(&|t| t.pair.baseline.success),
            probe: count(&p),
            oracle: count(&o),
            oracle_only: count(&|t| !p(t) && o(t)),
            probe_only: count(&|t| p(t) && !o(t)),
        }
    }
}

/// Per-row counts (categories, LIBERO-plus substitutes in rows of their own), the total(s) last.
#[must_use]
pub fn three_counts(three: &ThreeArms<'_>) -> Vec<(String, ThreeCounts)> {
    let mut by_row: BTreeMap<&str, Vec<&Triple<'_>>> = BTreeMap::new();
    for t in &three.triples {
        by_row.entry(row(t.pair.baseline)).or_default().push(t);
    }
    let mut out: Vec<(String, ThreeCounts)> = by_row
        .iter()
        .map(|(r, ts)| ((*r).to_string(), ThreeCounts::of(ts)))
        .collect();
    let (subs, own): (Vec<&Triple<'_>>, Vec<&Triple<'_>>) =
        three.triples.iter().partition(|t| t.pair.substitute());
    if subs.is_empty() {
        out.push((TOTAL.into(), ThreeCounts::of(&own)));
    } else {
        out.push((TOTAL_OWN.into(), ThreeCounts::of(&own)));
        out.push((TOTAL_SUBSTITUTES.into(), ThreeCounts::of(&subs)));
    }
    out
}

/// Success of the three arms per category, and the probe arm against the oracle arm (exact McNemar).
#[must_use]
pub fn three_arm_table(three: &ThreeArms<'_>) -> Table {
    let mut t = Table::new(
        "three_arms",
        "Three arms on the same episodes: baseline, ProbeAct with the probe, ProbeAct with oracle perception",
        &[
            "category",
            "n",
            "baseline % [95% CI]",
            "probeact (probe) % [95% CI]",
            "probeact (oracle) % [95% CI]",
            "oracle only",
            "probe only",
            "McNemar p (probe vs oracle)",
        ],
    );
    for (name, c) in three_counts(three) {
        t.row(vec![
            name,
            c.n.to_string(),
            rate_ci(c.baseline, c.n),
            rate_ci(c.probe, c.n),
            rate_ci(c.oracle, c.n),
            c.oracle_only.to_string(),
            c.probe_only.to_string(),
            format!("{:.4}", mcnemar_exact(c.oracle_only, c.probe_only)),
        ]);
    }
    t.note(
        "Episodes where all three arms finished. The oracle arm is a second run (`--oracle`: the simulator's true \
         object positions in place of the probe; not the method), on the same manifest, policy, chain and protocol. \
         Oracle only: the probe arm failed where the oracle arm succeeded; probe only: the reverse.",
    );
    t.note(format!(
        "{} of the method's pairs have no finished oracle record and are left out. {}",
        three.without_oracle,
        if three.baselines_compared == 0 {
            "The oracle file holds no baseline arm to compare.".to_string()
        } else {
            format!(
                "The oracle file's baseline arm had another outcome than the method file's in {} of {} episodes \
                 (the same policy untouched: 0 unless runs are not reproducible).",
                three.baselines_differ, three.baselines_compared
            )
        }
    ));
    t
}

fn mark(success: bool) -> &'static str {
    if success {
        "success"
    } else {
        "failure"
    }
}

/// What an outcome pattern (baseline, probe arm, oracle arm) says.
fn reading(baseline: bool, probe: bool, oracle: bool) -> &'static str {
    match (baseline, probe, oracle) {
        (false, false, true) => "a rescue the probe's error cost: perception",
        (false, true, true) => "rescued with either perception",
        (false, true, false) => "rescued with the probe only",
        (false, false, false) => "not rescued, even with true positions: the chain or the policy",
        (true, false, true) => "broken with the probe only: perception",
        (true, false, false) => "broken even with true positions: the chain",
        (true, true, false) => "broken by the oracle arm only",
        (true, true, true) => "a success in every arm",
    }
}

/// Every outcome pattern of the three arms with its count and reading: the counterfactual attribution of the
/// probe arm's failures (perception where the oracle arm succeeds).
#[must_use]
pub fn counterfactual_table(three: &ThreeArms<'_>) -> Table {
    let mut t = Table::new(
        "counterfactual",
        "Outcome patterns of the three arms (counterfactual attribution)",
        &[
            "baseline",
            "probeact (probe)",
            "probeact (oracle)",
            "episodes",
            "own",
            "substitutes",
            "reading",
        ],
    );
    let mut counts: BTreeMap<(bool, bool, bool), (usize, usize)> = BTreeMap::new();
    for tr in &three.triples {
        let key = (
            tr.pair.baseline.success,
            tr.pair.probeact.success,
            tr.oracle.success,
        );
        let e = counts.entry(key).or_default();
        if tr.pair.substitute() {
            e.1 += 1;
        } else {
            e.0 += 1;
        }
    }
    // Failures of the baseline first (where a rescue is possible), then its successes.
    for b in [false, true] {
        for p in [false, true] {
            for o in [true, false] {
                let (own, subs) = counts.get(&(b, p, o)).copied().unwrap_or_default();
                t.row(vec![
                    mark(b).into(),
                    mark(p).into(),
                    mark(o).into(),
                    (own + subs).to_string(),
                    own.to_string(),
                    subs.to_string(),
                    reading(b, p, o).into(),
                ]);
            }
        }
    }
    let probe_failures: Vec<&Triple<'_>> = three
        .triples
        .iter()
        .filter(|t| !t.pair.probeact.success)
        .collect();
    let perception = probe_failures.iter().filter(|t| t.oracle.success).count();
    t.note(format!(
        "Of the probe arm's {} failures, {} succeed in the oracle arm (perception failures) and {} fail there too \
         (the rest of the chain or the policy). A counterfactual over one run each: an arm's outcome also moves \
         with the chain's own choices, so a pattern counts episodes, not causes proven one by one.",
        probe_failures.len(),
        perception,
        probe_failures.len() - perception
    ));
    t
}
