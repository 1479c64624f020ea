//! [`InterventionConfig`]: every component's parameters in one file (TOML), and `probeact config --defaults`.

use probeact_cbf::CbfConfig;
use probeact_fsm::FsmConfig;
use probeact_tracker::TrackerConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::LoopError;

/// When the CBF filter may act (the `phase_is_pre_grasp` argument of `Escalation::apply`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gate {
    /// The paper's rule read literally (§3.4): only while the state machine is in Pre-grasp.
    Phase,
    /// Pre-grasp, or Grasping while the policy still commands the gripper open: the filter stops where
    /// physical interaction begins (the fingers closing). The state machine enters Grasping as soon as a
    /// target is within ρ_enter = 0.10 m, which covers most of a 5 cm zone around a phantom-grasp point a
    /// few cm from the object, so the literal gate never lets the filter act where the zone is
    /// (`tests/tests/phantom_grasp.rs` measures both). Default.
    UntilClose,
}

/// The CBF filter implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// Eq. 2 in closed form, zones applied in sequence (`probeact_cbf::ClosedForm`). Default.
    ClosedForm,
    /// The joint QP over all zones (`probeact_cbf::QpFilter`, Clarabel).
    Qp,
}

/// The intervention's own parameters (the chain around the four components).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoopConfig {
    /// When the filter may act. Default `until_close` (see [`Gate`]).
    pub gate: Gate,
    /// Which filter solves the CBF condition. Default `closed_form`.
    pub filter: FilterKind,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            gate: Gate::UntilClose,
            filter: FilterKind::ClosedForm,
        }
    }
}

/// One file for every component: `[intervention]`, `[tracker]`, `[fsm]`, `[cbf]`. Missing keys take the
/// defaults; unknown keys and out-of-range values are errors naming the file and the key.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InterventionConfig {
    /// The loop itself.
    pub intervention: LoopConfig,
    /// Identity tracking (§3.2). A probe frame here is one *policy query*, not one control step: the
    /// hidden state exists once per forward pass, and a chunk of 8 actions runs between two of them. So the
    /// default gate is wider than the tracker crate's per-step 0.12 m: **0.25 m**, what a carried object
    /// covers in a chunk at half speed (8 × 0.5 × 0.05 m = 0.2 m) plus probe jitter.
    pub tracker: TrackerConfig,
    /// Failure and placement detection (§3.3).
    pub fsm: FsmConfig,
    /// Push-back, zones, flushes and the CBF rate (§3.4).
    pub cbf: CbfConfig,
}

impl Default for InterventionConfig {
    fn default() -> Self {
        Self {
            intervention: LoopConfig::default(),
            tracker: TrackerConfig {
                gate: 0.25,
                ..TrackerConfig::default()
            },
            fsm: FsmConfig::default(),
            cbf: CbfConfig::default(),
        }
    }
}

impl InterventionConfig {
    /// Checks every component's ranges.
    ///
    /// # Errors
    /// [`LoopError::Config`] naming the section and the component's complaint.
    pub fn validate(&self) -> Result<(), LoopError> {
        let bad = |field: &str, reason: String| LoopError::Config {
            field: field.into(),
            reason,
        };
        self.tracker
            .validate()
            .map_err(|e| bad("tracker", e.to_string()))?;
        self.fsm.validate().map_err(|e| bad("fsm", e.to_string()))?;
        self.cbf.validate().map_err(|e| bad("cbf", e.to_string()))?;
        Ok(())
    }

    /// Parses a TOML text (`origin` names it in errors) and validates it.
    ///
    /// # Errors
    /// [`LoopError::Format`] for syntax errors, unknown keys and wrong types (with toml's line and column);
    /// [`LoopError::Config`] for out-of-range values.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, LoopError> {
        let c: Self = toml::from_str(text).map_err(|e| LoopError::Format {
            path: origin.into(),
            reason: e.to_string(),
        })?;
        c.validate().map_err(|e| LoopError::Format {
            path: origin.into(),
            reason: e.to_string(),
        })?;
        Ok(c)
    }

    /// Reads and validates a TOML file.
    ///
    /// # Errors
    /// [`LoopError::Io`] when it cannot be read, else as [`from_toml`](Self::from_toml).
    pub fn load(path: &Path) -> Result<Self, LoopError> {
        let text = std::fs::read_to_string(path).map_err(|source| LoopError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// The configuration as TOML, every key followed by a comment with its unit (`config --defaults`).
    ///
    /// # Errors
    /// [`LoopError::Format`] if serialisation fails (it does not for finite values).
    pub fn to_annotated_toml(&self) -> Result<String, LoopError> {
        let text = toml::to_string(self).map_err(|e| LoopError::Format {
            path: "<config>".into(),
            reason: e.to_string(),
        })?;
        let mut out = String::from(
            "# ProbeAct intervention config (TOML). Missing keys take these defaults; unknown keys are errors.\n\
             # Units: m = metres, steps = control steps (50 ms), frames = probe frames (policy queries),\n\
             # au = action units (OSC: 1 au = 0.05 m per step).\n",
        );
        let mut section = String::new();
        for line in text.lines() {
            if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = s.to_string();
                out.push('\n');
                out.push_str(line);
                out.push('\n');
                continue;
            }
            let Some((key, _)) = line.split_once(" = ") else {
                out.push_str(line);
                out.push('\n');
                continue;
            };
            let unit = unit_of(&section, key.trim()).unwrap_or("?");
            out.push_str(&format!("{line:<40} # {unit}\n"));
        }
        Ok(out)
    }
}

/// The unit of `section.key` (`None`: a key this table does not know; a test keeps the table complete).
pub fn unit_of(section: &str, key: &str) -> Option<&'static str> {
    Some(match (section, key) {
        ("intervention", "gate") => "phase | until_close",
        ("intervention", "filter") => "closed_form | qp",
        ("tracker", "gate") => "m per probe frame",
        ("tracker", "max_misses") => "frames",
        ("tracker", "widen_gate_when_coasting") => "bool",
        ("tracker", "smoothing") => "0..1, weight of the new detection (1 = none)",
        ("fsm", "window") => "frames (control steps)",
        ("fsm", "tau_retreat") => "m per frame",
        (
            "fsm",
            "rho_enter"
            | "rho_exit"
            | "retarget_margin"
            | "eps_limit"
            | "close_delta"
            | "q_stable_tol"
            | "tau_lift"
            | "tau_track"
            | "tau_noise"
            | "tau_move"
            | "eps_release"
            | "place_tol"
            | "stable_tol"
            | "placed_exclusion_radius"
            | "close_enter_radius",
        ) => "m",
        ("fsm", "rearm_on_reopen" | "lift_from_closed" | "soft_requires_unsettled_grip") => "bool",
        ("cbf", "gamma") => "au per m",
        ("cbf", "action_scale") => "m per au per step",
        ("cbf", "push_back_elevation") => "rad",
        ("cbf", "push_back_steps") => "steps",
        ("cbf", "push_back_speed") => "au",
        ("cbf", "r_safe" | "repeat_radius" | "rho_clear") => "m",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn defaults_round_trip_through_the_annotated_toml() {
        let c = InterventionConfig::default();
        let text = c.to_annotated_toml().unwrap();
        assert_eq!(InterventionConfig::from_toml(&text, "defaults").unwrap(), c);
    }

    #[test]
    fn every_key_has_a_unit() {
        let text = InterventionConfig::default().to_annotated_toml().unwrap();
        let unknown: Vec<&str> = text.lines().filter(|l| l.ends_with("# ?")).collect();
        assert!(unknown.is_empty(), "keys without a unit: {unknown:?}");
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_file_and_key() {
        let e = InterventionConfig::from_toml("[cbf]\nr_sfae = 0.1\n", "my.toml").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("my.toml") && s.contains("r_sfae"), "{s}");
        let e = InterventionConfig::from_toml("[cbf]\nr_safe = -1.0\n", "my.toml").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("my.toml") && s.contains("cbf"), "{s}");
        let c = InterventionConfig::from_toml("[intervention]\ngate = \"phase\"\n", "x").unwrap();
        assert_eq!(c.intervention.gate, Gate::Phase);
        assert_eq!(c.cbf, CbfConfig::default());
    }
}
