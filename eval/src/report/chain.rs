//! The tables about the chain rather than the outcome: Table 3 (probe vs action endpoint at the first
//! close), detections against simulator ground truth, intervention size and overhead.

use probeact_fsm::Event;

use super::stats::{mean, median};
use super::table::{opt, pct, Table};
use crate::benchmark::{record::GraspAttempt, Arm, EpisodeRecord};

/// Table 3 on the baseline arm: the policy untouched, so its first close is the policy's own.
#[must_use]
pub fn table3(baseline: &[&EpisodeRecord]) -> Table {
    let mut t = Table::new(
        "table3",
        "Table 3: probe error vs action-endpoint error at the first gripper close (baseline arm)",
        &[
            "episodes",
            "n",
            "no close",
            "probe n",
            "probe mean cm",
            "probe median cm",
            "endpoint mean cm",
            "endpoint median cm",
        ],
    );
    type Sel = fn(&EpisodeRecord) -> bool;
    let groups: [(&str, Sel); 3] = [
        ("all", |_| true),
        ("success", |r| r.success),
        ("failure", |r| !r.success),
    ];
    for (name, sel) in groups {
        let rs: Vec<&EpisodeRecord> = baseline.iter().copied().filter(|r| sel(r)).collect();
        let closes: Vec<_> = rs.iter().filter_map(|r| r.first_close).collect();
        let probe: Vec<f64> = closes
            .iter()
            .filter_map(|c| c.probe_error)
            .map(|e| 100.0 * e)
            .collect();
        let end: Vec<f64> = closes.iter().map(|c| 100.0 * c.endpoint_error).collect();
        t.row(vec![
            name.into(),
            closes.len().to_string(),
            (rs.len() - closes.len()).to_string(),
            probe.len().to_string(),
            opt(mean(&probe), 1),
            opt(median(&probe), 1),
            opt(mean(&end), 1),
            opt(median(&end), 1),
        ]);
    }
    t.note("Baseline arm (policy untouched; the chain runs passively beside it), non-errored episodes.");
    t.note("n: episodes with a first close; probe n: those with a probe detection by then (probe columns rest on it).");
    t.note("Errors are distances to the true pick object: nearest probe detection, and the end effector where the policy closed.");
    t
}

/// What the simulator says an attempt was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Truth {
    /// A lift was tried and the object stayed (`ee_lifted && !lifted`).
    Empty,
    /// The object came along (`lifted`).
    Grasp,
    /// No lift tried and nothing lifted: no evidence either way.
    Undetermined,
}

/// The simulator's verdict on an attempt.
#[must_use]
pub fn truth(a: &GraspAttempt) -> Truth {
    if a.lifted {
        Truth::Grasp
    } else if a.ee_lifted {
        Truth::Empty
    } else {
        Truth::Undetermined
    }
}

/// Which detector reported the empty grasp of an attempt: the first empty-grasp event in [step, end)
/// (`hard`, `soft`, or `unmatched` when there is none).
#[must_use]
pub fn kind(r: &EpisodeRecord, a: &GraspAttempt) -> &'static str {
    let ev = r.events.iter().find(|(s, e)| {
        (a.step..a.end).contains(s)
            && matches!(
                e,
                Event::HardEmptyGrasp { .. } | Event::SoftEmptyGrasp { .. }
            )
    });
    match ev {
        Some((_, Event::HardEmptyGrasp { .. })) => "hard",
        Some((_, Event::SoftEmptyGrasp { .. })) => "soft",
        _ => "unmatched",
    }
}

/// Confusion counts of empty-grasp detection.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Confusion {
    /// Truth empty, detected.
    pub tp: usize,
    /// Truth empty, not detected.
    pub fn_: usize,
    /// Truth grasp, detected (a false fire).
    pub fp: usize,
    /// Truth grasp, not detected.
    pub tn: usize,
    /// Undetermined attempts, and how many of them were reported empty.
    pub undetermined: (usize, usize),
    /// Detection delays of the true positives, steps.
    pub delays: Vec<f64>,
}

/// Confusion counts over every attempt of `records`, optionally only detections of one `kind`
/// (then FN and TN are not split by kind and stay 0).
#[must_use]
pub fn confusion(records: &[&EpisodeRecord], only: Option<&str>) -> Confusion {
    let mut c = Confusion::default();
    for r in records {
        for a in &r.attempts {
            let det = a.detected_empty && only.is_none_or(|k| kind(r, a) == k);
            match (truth(a), det) {
                (Truth::Empty, true) => {
                    c.tp += 1;
                    c.delays.extend(a.detect_delay.map(|d| d as f64));
                }
                (Truth::Empty, false) => c.fn_ += usize::from(only.is_none()),
                (Truth::Grasp, true) => c.fp += 1,
                (Truth::Grasp, false) => c.tn += usize::from(only.is_none()),
                (Truth::Undetermined, d) => {
                    c.undetermined.0 += usize::from(only.is_none() || d);
                    c.undetermined.1 += usize::from(d);
                }
            }
        }
    }
    c
}

/// The detection table: per arm, all empty-grasp reports and those of each detector.
#[must_use]
pub fn detection_table(arms: &[(Arm, &[&EpisodeRecord])]) -> Table {
    let mut t = Table::new(
        "detection",
        "Empty-grasp detection against simulator ground truth (per grasp attempt)",
        &[
            "arm",
            "detector",
            "attempts",
            "TP",
            "FN",
            "FP",
            "TN",
            "recall %",
            "precision %",
            "undetermined (reported)",
            "delay mean",
            "delay median",
        ],
    );
    for (arm, recs) in arms {
        let attempts: usize = recs.iter().map(|r| r.attempts.len()).sum();
        for only in [None, Some("hard"), Some("soft"), Some("unmatched")] {
            let c = confusion(recs, only);
            if only.is_some() && c.tp + c.fp + c.undetermined.1 == 0 {
                continue;
            }
            let split = only.is_none();
            let ratio = |a: usize, b: usize| {
                if b > 0 {
                    pct(a as f64 / b as f64)
                } else {
                    "–".into()
                }
            };
            t.row(vec![
                arm.name().into(),
                only.unwrap_or("any").into(),
                if split {
                    attempts.to_string()
                } else {
                    "–".into()
                },
                c.tp.to_string(),
                if split {
                    c.fn_.to_string()
                } else {
                    "–".into()
                },
                c.fp.to_string(),
                if split {
                    c.tn.to_string()
                } else {
                    "–".into()
                },
                if split {
                    ratio(c.tp, c.tp + c.fn_)
                } else {
                    "–".into()
                },
                ratio(c.tp, c.tp + c.fp),
                format!("{} ({})", c.undetermined.0, c.undetermined.1),
                opt(mean(&c.delays), 1),
                opt(median(&c.delays), 1),
            ]);
        }
    }
    t.note("Truth per attempt (close → next open): empty = the end effector rose ≥ 3 cm and the object did not; \
            grasp = the object rose ≥ 3 cm; undetermined = neither (no lift tried), outside TP/FN/FP/TN.");
    t.note("Positive = the state machine reported an empty grasp in the attempt. Delay: control steps from the \
            close to the report, over TP. Per-detector rows split TP/FP by the first empty-grasp event in the \
            attempt (unmatched: flagged without such an event).");
    t.note("Baseline arm: the chain runs passively (no feedback on the actions); ProbeAct arm: with feedback.");
    t
}

/// Intervention size per arm (in the baseline arm what the chain would have done; nothing is executed).
#[must_use]
pub fn intervention_table(arms: &[(Arm, &[&EpisodeRecord])]) -> Table {
    let mut t = Table::new(
        "intervention",
        "Intervention size",
        &[
            "arm",
            "episodes",
            "episodes changed",
            "changed steps",
            "push-back steps",
            "stopped steps",
            "zones",
            "step errors",
            "mean correction",
            "max correction",
        ],
    );
    for (arm, recs) in arms {
        let sum = |f: fn(&EpisodeRecord) -> usize| recs.iter().map(|r| f(r)).sum::<usize>();
        let changed = sum(|r| r.intervention.changed_steps);
        let corr: f64 = recs.iter().map(|r| r.intervention.correction_sum).sum();
        let max = recs
            .iter()
            .map(|r| r.intervention.correction_max)
            .fold(0.0, f64::max);
        t.row(vec![
            arm.name().into(),
            recs.len().to_string(),
            recs.iter()
                .filter(|r| r.intervention.changed_steps > 0)
                .count()
                .to_string(),
            changed.to_string(),
            sum(|r| r.intervention.push_back_steps).to_string(),
            sum(|r| r.intervention.stopped_steps).to_string(),
            sum(|r| r.zones.len()).to_string(),
            sum(|r| r.intervention.step_errors).to_string(),
            opt((changed > 0).then(|| corr / changed as f64), 4),
            format!("{max:.4}"),
        ]);
    }
    t.note("Corrections are ‖a_executed − a_policy‖ on the translation, in action units; the mean is over changed steps.");
    t.note("Baseline arm: what the passive chain would have changed; the executed actions are the policy's.");
    t
}

/// Failure-repeat distances per arm: for every failure report after an episode's first, the distance to the
/// nearest earlier failure report of the same episode (the escalation's test: a repeat is a failure within
/// `repeat_radius` of one it remembers). The data the "same region" radius is chosen on.
#[must_use]
pub fn repeat_table(arms: &[(Arm, &[&EpisodeRecord])]) -> Table {
    let mut t = Table::new(
        "repeats",
        "Failure repeats: distance to the nearest earlier failure of the episode",
        &[
            "arm",
            "episodes",
            "episodes ≥ 2 failures",
            "later failures",
            "median cm",
            "p10 cm",
            "p90 cm",
            "max cm",
            "≤ 3 cm",
            "≤ 5 cm",
            "≤ 10 cm",
        ],
    );
    for (arm, recs) in arms {
        let mut d_cm = Vec::new();
        let mut multi = 0;
        for r in recs.iter() {
            let spots: Vec<_> = r
                .events
                .iter()
                .filter_map(|(_, e)| e.failure_location())
                .collect();
            if spots.len() >= 2 {
                multi += 1;
            }
            for (i, p) in spots.iter().enumerate().skip(1) {
                let nearest = spots[..i]
                    .iter()
                    .map(|q| (p - q).norm())
                    .fold(f64::INFINITY, f64::min);
                d_cm.push(100.0 * nearest);
            }
        }
        d_cm.sort_by(f64::total_cmp);
        let q = |f: f64| {
            (!d_cm.is_empty()).then(|| d_cm[((d_cm.len() - 1) as f64 * f).round() as usize])
        };
        let within = |cm: f64| {
            let n = d_cm.iter().filter(|d| **d <= cm).count();
            if d_cm.is_empty() {
                "–".to_string()
            } else {
                format!("{n} ({} %)", pct(n as f64 / d_cm.len() as f64))
            }
        };
        t.row(vec![
            arm.name().into(),
            recs.len().to_string(),
            multi.to_string(),
            d_cm.len().to_string(),
            opt(median(&d_cm), 1),
            opt(q(0.1), 1),
            opt(q(0.9), 1),
            opt(d_cm.last().copied(), 1),
            within(3.0),
            within(5.0),
            within(10.0),
        ]);
    }
    t.note("Failures: hard and soft empty grasps at their grasp points, drops where they happened (the points the escalation uses).");
    t.note("Every earlier failure of the episode counts, also one a ρ_clear flush has since forgotten. The run's repeat radius and r_safe are in its fingerprint (first line of the records).");
    t.note("Baseline arm: the passive chain's reports on the policy's own attempts; ProbeAct arm: attempts already bent by zones.");
    t
}

/// Chain overhead per control step against the policy's own time, per arm.
#[must_use]
pub fn overhead_table(arms: &[(Arm, &[&EpisodeRecord])]) -> Table {
    let mut t = Table::new(
        "overhead",
        "Overhead: the chain per control step vs the policy",
        &[
            "arm",
            "steps",
            "queries",
            "chain µs/step",
            "policy µs/query",
            "policy µs/step",
            "chain/query %",
            "chain/step %",
        ],
    );
    for (arm, recs) in arms {
        let steps: usize = recs.iter().map(|r| r.steps).sum();
        let queries: usize = recs.iter().map(|r| r.queries).sum();
        let chain: f64 = recs.iter().map(|r| r.chain_us * r.steps as f64).sum();
        let policy: f64 = recs.iter().map(|r| r.policy_us * r.queries as f64).sum();
        let per = |x: f64, n: usize| (n > 0).then(|| x / n as f64);
        let (c, pq, ps) = (per(chain, steps), per(policy, queries), per(policy, steps));
        let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if b > 0.0 => pct(a / b),
            _ => "–".into(),
        };
        t.row(vec![
            arm.name().into(),
            steps.to_string(),
            queries.to_string(),
            opt(c, 1),
            opt(pq, 1),
            opt(ps, 1),
            ratio(c, pq),
            ratio(c, ps),
        ]);
    }
    t.note("Means weighted by steps (chain) and queries (policy) over non-errored episodes; policy µs/step \
            spreads each query over the actions it returned (action chunking).");
    t
}

/// Where an episode-arm's wall time goes (records with timing only), per arm: medians over episode-arms.
///
/// Regression (found in the first demo run with it): the header named 11 columns for rows of 12.
#[must_use]
pub fn time_table(arms: &[(Arm, &[&EpisodeRecord])]) -> Table {
    let mut t = Table::new(
        "time",
        "Where an episode-arm's time goes (median seconds per episode-arm)",
        &[
            "arm",
            "n",
            "total",
            "scene build",
            "physics",
            "scene sync",
            "drawing",
            "draws",
            "policy",
            "chain",
            "I/O",
            "other",
        ],
    );
    type Part = fn(&EpisodeRecord, &crate::benchmark::record::EpisodeTiming) -> f64;
    let parts: [Part; 10] = [
        |r, t| t.build_s + r.wall_s + t.io_s,
        |_, t| t.build_s,
        |_, t| t.physics_s,
        |_, t| t.sync_s,
        |_, t| t.render_s,
        |_, t| t.renders as f64,
        |_, t| t.policy_s,
        |_, t| t.chain_s,
        |_, t| t.io_s,
        |_, t| t.other_s,
    ];
    for (arm, recs) in arms {
        let timed: Vec<(&EpisodeRecord, &crate::benchmark::record::EpisodeTiming)> = recs
            .iter()
            .filter_map(|r| r.timing.as_ref().map(|t| (*r, t)))
            .collect();
        let mut row = vec![arm.name().into(), timed.len().to_string()];
        for (k, part) in parts.iter().enumerate() {
            let v: Vec<f64> = timed.iter().map(|(r, t)| part(r, t)).collect();
            row.push(opt(median(&v), if k == 5 { 0 } else { 2 }));
        }
        t.row(row);
    }
    t.note("total = scene build + the episode (`wall_s`) + writing its trace; scene sync copies the state into \
            the camera scenes at every observation, drawing rasterises the observations the policy reads \
            (`draws` of them). Each column is its own median, so the parts need not sum to the total.");
    t
}

#[cfg(test)]
mod time_tests {
    use super::*;
    use crate::benchmark::record::EpisodeTiming;
    use crate::benchmark::{EpisodeSpec, PerceptionSource};

    /// Regression: the time table's header named 11 columns for rows of 12.
    #[test]
    fn regression_the_time_table_has_a_header_per_cell() {
        let spec = EpisodeSpec {
            id: 0,
            init: 0,
            seed: 0,
            category: "none".into(),
            level: 1,
            split: "t".into(),
        };
        let mut r = EpisodeRecord::empty(
            &spec,
            Arm::Baseline,
            "libero_spatial",
            "t",
            PerceptionSource::Oracle,
        );
        r.wall_s = 3.0;
        r.timing = Some(EpisodeTiming {
            build_s: 1.0,
            physics_s: 0.5,
            render_s: 2.0,
            sync_s: 0.25,
            renders: 4,
            policy_s: 0.2,
            chain_s: 0.01,
            io_s: 0.0,
            other_s: 0.04,
        });
        let t = time_table(&[(Arm::Baseline, &[&r][..])]);
        assert_eq!(t.rows.len(), 1);
        assert_eq!(
            t.rows[0].len(),
            t.headers.len(),
            "{:?} vs {:?}",
            t.headers,
            t.rows[0]
        );
        assert_eq!(t.rows[0][2], "4.00", "total = build + wall + io");
        assert_eq!(t.rows[0][7], "4", "draws");
    }
}
