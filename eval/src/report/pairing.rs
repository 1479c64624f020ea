//! Checking records and pairing the two arms by manifest episode id.
//!
//! An episode enters the paired statistics only if both arms exist and neither errored; the rest are
//! counted (errored per arm, unpaired) so every table can say what it rests on.

use std::collections::{BTreeMap, BTreeSet};

use crate::benchmark::{Arm, EpisodeRecord};
use crate::error::EvalError;

/// Both arms of one manifest episode, neither errored.
#[derive(Debug, Clone, Copy)]
pub struct Pair<'a> {
    /// The baseline arm.
    pub baseline: &'a EpisodeRecord,
    /// The ProbeAct arm.
    pub probeact: &'a EpisodeRecord,
}

impl Pair<'_> {
    /// Perturbation category (the same in both arms, checked).
    #[must_use]
    pub fn category(&self) -> &str {
        row(self.baseline)
    }

    /// A LIBERO-plus variant run with a rule-drawn substitute (`exact: false`), not LIBERO-plus's own episode.
    #[must_use]
    pub fn substitute(&self) -> bool {
        substitute(self.baseline)
    }

    /// Baseline failed, ProbeAct succeeded (McNemar's b).
    #[must_use]
    pub fn rescued(&self) -> bool {
        !self.baseline.success && self.probeact.success
    }

    /// Baseline succeeded, ProbeAct failed (McNemar's c).
    #[must_use]
    pub fn broken(&self) -> bool {
        self.baseline.success && !self.probeact.success
    }
}

/// The table row a record is counted in: its category, or for a LIBERO-plus variant that is not LIBERO-plus's
/// own episode (a rule-drawn substitute) a row of its own, never mixed into LIBERO-plus's numbers.
#[must_use]
pub fn row(r: &EpisodeRecord) -> &str {
    match &r.liberoplus {
        Some(l) if !l.exact => &l.row,
        _ => &r.category,
    }
}

/// Whether `r` is a LIBERO-plus variant run with a rule-drawn substitute (`exact: false`).
#[must_use]
pub fn substitute(r: &EpisodeRecord) -> bool {
    r.liberoplus.as_ref().is_some_and(|l| !l.exact)
}

/// Counts of what did not enter the pairs, per category.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Excluded {
    /// Baseline records with `error` set.
    pub errored_baseline: usize,
    /// ProbeAct records with `error` set.
    pub errored_probeact: usize,
    /// Ids with only one arm present (an interrupted run).
    pub unpaired: usize,
}

/// The records, checked and paired.
#[derive(Debug)]
pub struct Paired<'a> {
    /// Pairs in id order.
    pub pairs: Vec<Pair<'a>>,
    /// Exclusions per category.
    pub excluded: BTreeMap<String, Excluded>,
    /// Every non-errored record of each arm (paired or not), for the per-arm chain tables.
    pub finished: BTreeMap<Arm, Vec<&'a EpisodeRecord>>,
    /// The rows ([`row`]) of LIBERO-plus substitutes, counted apart from LIBERO-plus's own episodes.
    pub substitute_rows: BTreeSet<String>,
}

fn config(reason: String) -> EvalError {
    EvalError::Config {
        field: "records".into(),
        reason,
    }
}

/// Every finite-valued field the tables use must be finite; names the record and the field otherwise.
fn check_finite(r: &EpisodeRecord) -> Result<(), EvalError> {
    let mut values: Vec<(&str, f64)> = vec![
        ("chain_us", r.chain_us),
        ("policy_us", r.policy_us),
        ("intervention.correction_sum", r.intervention.correction_sum),
        ("intervention.correction_max", r.intervention.correction_max),
    ];
    if let Some(fc) = &r.first_close {
        values.push(("first_close.endpoint_error", fc.endpoint_error));
        if let Some(p) = fc.probe_error {
            values.push(("first_close.probe_error", p));
        }
    }
    values.extend(r.zones.iter().filter_map(|z| Some(("zones[].1", z.1?))));
    match values.iter().find(|(_, v)| !v.is_finite()) {
        Some((what, _)) => Err(EvalError::NonFinite {
            what: format!("record (id {}, {}) {what}", r.id, r.arm.name()),
            index: 0,
        }),
        None => Ok(()),
    }
}

/// Whether two records are of one episode: the manifest's fields always (suite, init, level, seed,
/// category); the task index only when both ran (a record of an episode that could not start does not know
/// it).
#[must_use]
pub fn same_episode(a: &EpisodeRecord, b: &EpisodeRecord) -> bool {
    let ran = a.error.is_none() && b.error.is_none();
    a.suite == b.suite
        && (a.init, a.level, a.seed) == (b.init, b.level, b.seed)
        && a.category == b.category
        && (!ran || a.task_index == b.task_index)
}

/// Checks the records and pairs them.
///
/// # Errors
/// [`EvalError::Config`] naming the key for a duplicate (id, arm), for two arms of one id that disagree on
/// the episode (task, init, category, level, seed: not the same episode, so not a pair), or for records
/// of more than one perception source (an oracle run is never merged into the method's numbers);
/// [`EvalError::NonFinite`] naming the record and field.
pub fn pair(records: &[EpisodeRecord]) -> Result<Paired<'_>, EvalError> {
    let mut by_key: BTreeMap<(usize, Arm), &EpisodeRecord> = BTreeMap::new();
    for r in records {
        check_finite(r)?;
        if by_key.insert(r.key(), r).is_some() {
            return Err(config(format!(
                "duplicate record for (id {}, arm {})",
                r.id,
                r.arm.name()
            )));
        }
    }
    let sources: BTreeSet<String> = records
        .iter()
        .map(|r| format!("{:?}", r.perception))
        .collect();
    if sources.len() > 1 {
        return Err(config(format!(
            "records of several perception sources {sources:?}: report each run on its own"
        )));
    }
    let ids: BTreeSet<usize> = records.iter().map(|r| r.id).collect();
    let mut out = Paired {
        pairs: Vec::new(),
        excluded: BTreeMap::new(),
        finished: BTreeMap::new(),
        substitute_rows: records
            .iter()
            .filter(|r| substitute(r))
            .map(|r| row(r).to_string())
            .collect(),
    };
    for r in records.iter().filter(|r| r.error.is_none()) {
        out.finished.entry(r.arm).or_default().push(r);
    }
    for v in out.finished.values_mut() {
        v.sort_by_key(|r| r.id);
    }
    for id in ids {
        let b = by_key.get(&(id, Arm::Baseline)).copied();
        let p = by_key.get(&(id, Arm::Probeact)).copied();
        let Some(any) = b.or(p) else { continue };
        let ex = out.excluded.entry(row(any).to_string()).or_default();
        match (b, p) {
            (Some(b), Some(p)) => {
                if !same_episode(b, p) {
                    return Err(config(format!(
                        "id {id}: the arms are different episodes (baseline {} task {} init {} {} L{} \
                         seed {}, probeact {} task {} init {} {} L{} seed {}); were two manifests merged?",
                        b.suite, b.task_index, b.init, b.category, b.level, b.seed, p.suite,
                        p.task_index, p.init, p.category, p.level, p.seed
                    )));
                }
                ex.errored_baseline += usize::from(b.error.is_some());
                ex.errored_probeact += usize::from(p.error.is_some());
                if b.error.is_none() && p.error.is_none() {
                    out.pairs.push(Pair {
                        baseline: b,
                        probeact: p,
                    });
                }
            }
            (Some(r), None) | (None, Some(r)) => {
                ex.unpaired += 1;
                match r.arm {
                    Arm::Baseline => ex.errored_baseline += usize::from(r.error.is_some()),
                    Arm::Probeact => ex.errored_probeact += usize::from(r.error.is_some()),
                }
            }
            (None, None) => {}
        }
    }
    Ok(out)
}
