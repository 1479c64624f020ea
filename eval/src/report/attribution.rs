//! Attribution of every ProbeAct failure to the link of the chain that broke (EXPERIMENT.md), from the
//! simulator-scored record fields. The rules, first match wins:
//!
//! | link | rule on the ProbeAct record |
//! |---|---|
//! | never closed | `first_close` is `None`: the policy never closed the gripper near a known pick object, so no link of the chain was exercised |
//! | probe wrong | at the first close the nearest probe detection is farther than ρ_enter (default 0.10 m, the state machine's entry radius) from the true pick object, or there was no detection at all |
//! | tracker switched | the tracker changed the identity of the pick object's track at least once (`id_switches`, counted by `run_arm` against the true pick object) |
//! | missed failure | an attempt the simulator calls empty (`ee_lifted && !lifted`) was not reported empty |
//! | false fire | an attempt where the object came along (`lifted`) was reported empty |
//! | no zone | the state machine reported a failure (empty grasp or drop event) but no zone was ever created |
//! | zone misplaced | a zone centre was within r_safe (default 0.05 m) of the true pick object when created: it fences off the target (a zone whose distance is unknown, no pick object then, is not judged) |
//! | policy (not addressed) | none of the above: the chain did what it should; the policy failed for a reason the method does not address |
//!
//! The order follows the chain (perception, tracking, detection, escalation, filter). Records written
//! before `id_switches` existed read 0 switches, so their tracker failures land in a later link.

use serde::{Deserialize, Serialize};

use super::chain::{truth, Truth};
use super::pairing::Paired;
use super::table::{pct, Table};
use crate::benchmark::{Arm, EpisodeRecord};
use crate::error::EvalError;

/// The thresholds of the rules.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AttributionConfig {
    /// Probe error beyond which the probe counts as wrong, metres (default 0.10, the fsm's `rho_enter`).
    pub rho_enter: f64,
    /// A zone closer than this to the true pick object is misplaced, metres (default 0.05).
    pub r_safe: f64,
}

impl Default for AttributionConfig {
    fn default() -> Self {
        Self {
            rho_enter: 0.10,
            r_safe: 0.05,
        }
    }
}

impl AttributionConfig {
    /// Both thresholds must be finite and positive.
    ///
    /// # Errors
    /// [`EvalError::Config`] naming the field.
    pub fn validate(&self) -> Result<(), EvalError> {
        for (field, v) in [("rho_enter", self.rho_enter), ("r_safe", self.r_safe)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(EvalError::Config {
                    field: format!("attribution.{field}"),
                    reason: format!("must be finite and > 0 metres, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// The links, in rule order.
pub const LINKS: [&str; 8] = [
    "never closed",
    "probe wrong",
    "tracker switched",
    "missed failure",
    "false fire",
    "no zone",
    "zone misplaced",
    "policy (not addressed)",
];

/// The link a failed episode is attributed to (one of [`LINKS`]).
#[must_use]
pub fn attribute(r: &EpisodeRecord, cfg: &AttributionConfig) -> &'static str {
    let Some(fc) = r.first_close else {
        return LINKS[0];
    };
    if fc.probe_error.is_none_or(|e| e > cfg.rho_enter) {
        return LINKS[1];
    }
    if r.id_switches > 0 {
        return LINKS[2];
    }
    if r.attempts
        .iter()
        .any(|a| truth(a) == Truth::Empty && !a.detected_empty)
    {
        return LINKS[3];
    }
    if r.attempts
        .iter()
        .any(|a| truth(a) == Truth::Grasp && a.detected_empty)
    {
        return LINKS[4];
    }
    let detected =
        r.events.iter().any(|(_, e)| e.is_failure()) || r.attempts.iter().any(|a| a.detected_empty);
    if detected && r.zones.is_empty() {
        return LINKS[5];
    }
    if r.zones.iter().any(|z| z.1.is_some_and(|d| d < cfg.r_safe)) {
        return LINKS[6];
    }
    LINKS[7]
}

/// The attribution table (counts per link) and the per-episode list (CSV).
#[must_use]
pub fn attribution_tables(paired: &Paired<'_>, cfg: &AttributionConfig) -> (Table, Table) {
    let failures: Vec<&EpisodeRecord> = paired
        .finished
        .get(&Arm::Probeact)
        .map(|v| v.iter().copied().filter(|r| !r.success).collect())
        .unwrap_or_default();
    let broken = |r: &EpisodeRecord| {
        paired
            .pairs
            .iter()
            .any(|p| p.probeact.id == r.id && p.broken())
    };
    let links: Vec<(&EpisodeRecord, &str)> =
        failures.iter().map(|r| (*r, attribute(r, cfg))).collect();
    let mut t = Table::new(
        "attribution",
        "Attribution of every ProbeAct failure to the link that broke",
        &[
            "link",
            "failures",
            "% of failures",
            "of which broken (baseline succeeded)",
        ],
    );
    for link in LINKS {
        let of: Vec<&EpisodeRecord> = links
            .iter()
            .filter(|(_, l)| *l == link)
            .map(|(r, _)| *r)
            .collect();
        let share = if failures.is_empty() {
            "–".into()
        } else {
            pct(of.len() as f64 / failures.len() as f64)
        };
        t.row(vec![
            link.into(),
            of.len().to_string(),
            share,
            of.iter().filter(|r| broken(r)).count().to_string(),
        ]);
    }
    t.note(format!(
        "{} ProbeAct failures (non-errored). Rules in order, first match wins: never closed (no first close); \
         probe wrong (probe error at the first close > ρ_enter = {:.2} m, or no detection); tracker switched \
         (the pick object's track changed identity); missed failure \
         (a truth-empty attempt not reported); false fire (a truth-lifted attempt reported empty); no zone \
         (a failure reported, no zone created); zone misplaced (a zone within r_safe = {:.2} m of the true \
         pick object); else policy (not addressed).",
        failures.len(),
        cfg.rho_enter,
        cfg.r_safe
    ));
    let mut e = Table::new(
        "attribution_episodes",
        "Attribution per ProbeAct failure",
        &["id", "task", "category", "level", "link", "broken"],
    );
    for (r, link) in &links {
        e.row(vec![
            r.id.to_string(),
            r.task.clone(),
            r.category.clone(),
            r.level.to_string(),
            (*link).into(),
            broken(r).to_string(),
        ]);
    }
    (t, e)
}
