//! Table 1 (success per perturbation category, paired), Table 4 (steps by pair outcome) and the list of
//! episodes ProbeAct broke.

use std::collections::BTreeMap;

use super::pairing::{Pair, Paired};
use super::stats::{mcnemar_exact, mean, wilson};
use super::table::{opt, pct, Table};
use crate::benchmark::{Arm, EpisodeRecord};

/// The total row's name.
pub const TOTAL: &str = "total";
/// With LIBERO-plus substitutes present: the total over LIBERO-plus's own episodes (and any that are not
/// LIBERO-plus variants).
pub const TOTAL_OWN: &str = "total, LIBERO-plus's own episodes";
/// With LIBERO-plus substitutes present: the total over the substitutes.
pub const TOTAL_SUBSTITUTES: &str = "total, substitutes";

/// Paired success counts of one category (or the total).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CategoryCounts {
    /// Category name, or `total`.
    pub category: String,
    /// Pairs.
    pub n: usize,
    /// Baseline successes among them.
    pub baseline: usize,
    /// ProbeAct successes among them.
    pub probeact: usize,
    /// Rescued (b).
    pub rescued: usize,
    /// Broken (c).
    pub broken: usize,
}

impl CategoryCounts {
    fn of(category: &str, pairs: &[&Pair<'_>]) -> Self {
        Self {
            category: category.to_string(),
            n: pairs.len(),
            baseline: pairs.iter().filter(|p| p.baseline.success).count(),
            probeact: pairs.iter().filter(|p| p.probeact.success).count(),
            rescued: pairs.iter().filter(|p| p.rescued()).count(),
            broken: pairs.iter().filter(|p| p.broken()).count(),
        }
    }
}

/// Per-category counts in category-name order, the total last.
#[must_use]
pub fn category_counts(paired: &Paired<'_>) -> Vec<CategoryCounts> {
    let mut by_cat: BTreeMap<&str, Vec<&Pair<'_>>> = BTreeMap::new();
    for p in &paired.pairs {
        by_cat.entry(p.category()).or_default().push(p);
    }
    // Categories whose every episode was excluded still get a row (n = 0), so the exclusion shows.
    for c in paired.excluded.keys() {
        by_cat.entry(c.as_str()).or_default();
    }
    let mut out: Vec<CategoryCounts> = by_cat
        .iter()
        .map(|(c, v)| CategoryCounts::of(c, v))
        .collect();
    out.extend(totals(&paired.pairs.iter().collect::<Vec<_>>()));
    out
}

/// The total row; with LIBERO-plus substitutes among the pairs, two: LIBERO-plus's own episodes (with any
/// episode that is not a LIBERO-plus variant) and the substitutes, never one sum of both.
fn totals(pairs: &[&Pair<'_>]) -> Vec<CategoryCounts> {
    let (subs, own): (Vec<&Pair<'_>>, Vec<&Pair<'_>>) = pairs.iter().partition(|p| p.substitute());
    if subs.is_empty() {
        vec![CategoryCounts::of(TOTAL, &own)]
    } else {
        vec![
            CategoryCounts::of(TOTAL_OWN, &own),
            CategoryCounts::of(TOTAL_SUBSTITUTES, &subs),
        ]
    }
}

/// Per-level counts (`level 1`, `level 2`, ...; levels from the manifest), the total last.
#[must_use]
pub fn level_counts(paired: &Paired<'_>) -> Vec<CategoryCounts> {
    let mut by_level: BTreeMap<u8, Vec<&Pair<'_>>> = BTreeMap::new();
    for p in paired.pairs.iter().filter(|p| !p.substitute()) {
        by_level.entry(p.baseline.level).or_default().push(p);
    }
    let mut out: Vec<CategoryCounts> = by_level
        .iter()
        .map(|(l, v)| CategoryCounts::of(&format!("level {l}"), v))
        .collect();
    out.extend(totals(&paired.pairs.iter().collect::<Vec<_>>()));
    out
}

/// Success per perturbation level (paired), as Table 1 without the exclusions.
#[must_use]
pub fn level_table(counts: &[CategoryCounts]) -> Table {
    let mut t = Table::new(
        "levels",
        "Success per perturbation level, baseline vs ProbeAct (paired)",
        &[
            "level",
            "n",
            "baseline % [95% CI]",
            "probeact % [95% CI]",
            "Δ pp",
            "rescued",
            "broken",
            "McNemar p",
        ],
    );
    for c in counts {
        let diff = (c.n > 0).then(|| 100.0 * (c.probeact as f64 - c.baseline as f64) / c.n as f64);
        t.row(vec![
            c.category.clone(),
            c.n.to_string(),
            rate_ci(c.baseline, c.n),
            rate_ci(c.probeact, c.n),
            opt(diff, 1),
            c.rescued.to_string(),
            c.broken.to_string(),
            format!("{:.4}", mcnemar_exact(c.rescued, c.broken)),
        ]);
    }
    t.note(
        "Levels as the manifest records them (1 = mildest). Same pairs, intervals \
            and test as Table 1.",
    );
    t.note("LIBERO-plus substitutes (`exact: false`) are left out of the level rows; they are in their own total.");
    t
}

pub(crate) fn rate_ci(k: usize, n: usize) -> String {
    match wilson(k, n) {
        Some((l, h)) => format!("{} [{}, {}]", pct(k as f64 / n as f64), pct(l), pct(h)),
        None => "–".into(),
    }
}

/// Table 1.
#[must_use]
pub fn table1(paired: &Paired<'_>, counts: &[CategoryCounts]) -> Table {
    let mut t = Table::new(
        "table1",
        "Table 1: success per perturbation category, baseline vs ProbeAct (paired)",
        &[
            "category",
            "n",
            "baseline % [95% CI]",
            "probeact % [95% CI]",
            "Δ pp",
            "rescued",
            "broken",
            "McNemar p",
            "errored (baseline/probeact)",
            "unpaired",
        ],
    );
    for c in counts {
        let total = |subs: bool| {
            paired
                .excluded
                .iter()
                .filter(|(row, _)| paired.substitute_rows.contains(*row) == subs)
                .fold((0, 0, 0), |a, (_, e)| {
                    (
                        a.0 + e.errored_baseline,
                        a.1 + e.errored_probeact,
                        a.2 + e.unpaired,
                    )
                })
        };
        let ex = if c.category == TOTAL || c.category == TOTAL_OWN {
            total(false)
        } else if c.category == TOTAL_SUBSTITUTES {
            total(true)
        } else {
            paired.excluded.get(&c.category).map_or((0, 0, 0), |e| {
                (e.errored_baseline, e.errored_probeact, e.unpaired)
            })
        };
        let diff = (c.n > 0).then(|| 100.0 * (c.probeact as f64 - c.baseline as f64) / c.n as f64);
        t.row(vec![
            c.category.clone(),
            c.n.to_string(),
            rate_ci(c.baseline, c.n),
            rate_ci(c.probeact, c.n),
            opt(diff, 1),
            c.rescued.to_string(),
            c.broken.to_string(),
            format!("{:.4}", mcnemar_exact(c.rescued, c.broken)),
            format!("{}/{}", ex.0, ex.1),
            ex.2.to_string(),
        ]);
    }
    t.note("n: episodes with both arms present and neither errored; both rates are over these same n episodes.");
    t.note("95 % Wilson score intervals; Δ = ProbeAct − baseline in percentage points on the paired episodes.");
    t.note("rescued = baseline fail → ProbeAct success (b); broken = baseline success → ProbeAct fail (c); \
            exact two-sided McNemar p on b and c.");
    t.note("errored episodes are neither successes nor failures and are left out of every rate.");
    t
}

/// Success of each arm on its own, per category: every finished record, paired or not (a baseline-only run,
/// such as LIBERO-plus's baseline slice, has no pairs), LIBERO-plus substitutes in rows and a total of their
/// own, and which renderers drew the episodes.
#[must_use]
pub fn arm_table(paired: &Paired<'_>) -> Table {
    use super::pairing::row;
    arm_table_by(
        paired,
        (
            "arms",
            "Success per arm on its own (every finished episode)",
            "category",
        ),
        |r| Some(row(r).to_string()),
    )
}

/// [`arm_table`] per perturbation level (`level 1`, …; from the manifest) instead of per category, over
/// LIBERO-plus's own episodes only (a substitute's level is our draw's, not LIBERO-plus's), with the same
/// two totals. For a baseline-only run the paired level table has no rows; this one does.
#[must_use]
pub fn arm_level_table(paired: &Paired<'_>) -> Table {
    use super::pairing::substitute;
    let mut t = arm_table_by(
        paired,
        (
            "arm_levels",
            "Success per arm on its own, per perturbation level",
            "level",
        ),
        |r| (!substitute(r)).then(|| format!("level {}", r.level)),
    );
    t.note("Levels as the manifest records them (1 = mildest); substitutes (`exact: false`) only in their total.");
    t
}

/// The rows of an arm table: one per `key` (records whose key is `None` only in the totals), then the total,
/// or LIBERO-plus's own and the substitutes' totals apart.
fn arm_table_by(
    paired: &Paired<'_>,
    (id, title, first): (&'static str, &'static str, &str),
    key: impl Fn(&EpisodeRecord) -> Option<String>,
) -> Table {
    use super::pairing::substitute;
    let arms: Vec<Arm> = paired.finished.keys().copied().collect();
    let mut cols = vec![first.to_string()];
    for a in &arms {
        cols.push(format!("{} n", a.name()));
        cols.push(format!("{} % [95% CI]", a.name()));
    }
    cols.push("renderers".into());
    let cols: Vec<&str> = cols.iter().map(String::as_str).collect();
    let mut t = Table::new(id, title, &cols);
    let all: Vec<&EpisodeRecord> = paired.finished.values().flatten().copied().collect();
    let mut rows: BTreeMap<String, Vec<&EpisodeRecord>> = BTreeMap::new();
    for r in &all {
        if let Some(k) = key(r) {
            rows.entry(k).or_default().push(r);
        }
    }
    let (subs, own): (Vec<&EpisodeRecord>, Vec<&EpisodeRecord>) =
        all.iter().partition(|r| substitute(r));
    let mut groups: Vec<(String, Vec<&EpisodeRecord>)> = rows.into_iter().collect();
    if subs.is_empty() {
        groups.push((TOTAL.into(), own));
    } else {
        groups.push((TOTAL_OWN.into(), own));
        groups.push((TOTAL_SUBSTITUTES.into(), subs));
    }
    for (name, recs) in groups {
        let mut cells = vec![name];
        for a in &arms {
            let of: Vec<_> = recs.iter().filter(|r| r.arm == *a).collect();
            let k = of.iter().filter(|r| r.success).count();
            cells.push(of.len().to_string());
            cells.push(rate_ci(k, of.len()));
        }
        let mut by_renderer: BTreeMap<&str, usize> = BTreeMap::new();
        for r in &recs {
            *by_renderer
                .entry(r.renderer.as_deref().unwrap_or("none"))
                .or_default() += 1;
        }
        cells.push(
            by_renderer
                .iter()
                .map(|(k, n)| format!("{k}: {n}"))
                .collect::<Vec<_>>()
                .join("; "),
        );
        t.row(cells);
    }
    t.note("Not paired: each arm's rate is over its own finished (non-errored) episodes; Table 1 compares the arms.");
    t.note("95 % Wilson score intervals. Renderers: episode-arms per renderer (the machine that drew them).");
    t
}

/// Table 4: mean steps of both arms on both-succeed, rescued, broken and both-fail pairs.
#[must_use]
pub fn table4(paired: &Paired<'_>) -> Table {
    let mut t = Table::new(
        "table4",
        "Table 4: mean control steps by paired outcome",
        &["outcome", "n", "baseline steps", "probeact steps"],
    );
    type Sel = fn(&Pair<'_>) -> bool;
    let groups: [(&str, Sel); 4] = [
        ("both succeed", |p| p.baseline.success && p.probeact.success),
        ("rescued", |p| p.rescued()),
        ("broken", |p| p.broken()),
        ("both fail", |p| !p.baseline.success && !p.probeact.success),
    ];
    for (name, sel) in groups {
        let g: Vec<&Pair<'_>> = paired.pairs.iter().filter(|p| sel(p)).collect();
        let steps =
            |f: fn(&Pair<'_>) -> usize| mean(&g.iter().map(|p| f(p) as f64).collect::<Vec<_>>());
        t.row(vec![
            name.into(),
            g.len().to_string(),
            opt(steps(|p| p.baseline.steps), 1),
            opt(steps(|p| p.probeact.steps), 1),
        ]);
    }
    t.note("A failed episode runs to the suite's step limit, so steps on failures mostly measure that limit.");
    t
}

/// The episodes ProbeAct broke (baseline success, ProbeAct failure), each with the link of the chain its
/// failure is attributed to (`link`, see [`super::attribution`]).
#[must_use]
pub fn broken_table(paired: &Paired<'_>, link: impl Fn(&EpisodeRecord) -> &'static str) -> Table {
    let mut t = Table::new(
        "broken",
        "Episodes ProbeAct broke (baseline success, ProbeAct failure)",
        &[
            "id",
            "suite",
            "task",
            "category",
            "level",
            "seed",
            "attributed to",
        ],
    );
    for p in paired.pairs.iter().filter(|p| p.broken()) {
        let r = p.probeact;
        t.row(vec![
            r.id.to_string(),
            r.suite.clone(),
            r.task.clone(),
            r.category.clone(),
            r.level.to_string(),
            r.seed.to_string(),
            link(r).into(),
        ]);
    }
    t
}
