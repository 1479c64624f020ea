//! [`EpisodeRecord`]: one line of a benchmark's JSONL, everything `report` needs and the seed to redo it.

use probeact_fsm::Event;
use serde::{Deserialize, Serialize};

/// Which arm of the paired comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Arm {
    /// The policy untouched. The chain still runs beside it, passively, so its detections can be scored
    /// against the simulator on episodes it did not influence; what is executed is the policy's action.
    Baseline,
    /// The policy wrapped in ProbeAct.
    Probeact,
}

impl Arm {
    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Arm::Baseline => "baseline",
            Arm::Probeact => "probeact",
        }
    }
}

pub use probeact_loop::PerceptionSource;

/// The state at the first gripper close (Table 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FirstClose {
    /// Control step of the first close command.
    pub step: usize,
    /// ‖probe detection nearest the pick object − its true position‖ at the last frame, metres (`None`
    /// without detections).
    pub probe_error: Option<f64>,
    /// ‖end effector − true pick object‖ where the policy closed, metres: the action endpoint's error.
    pub endpoint_error: f64,
}

/// One grasp attempt as the simulator saw it: from a close command until the next open command (or the
/// episode's end), scored from true object heights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspAttempt {
    /// Control step of the close command.
    pub step: usize,
    /// The attempt's end (exclusive).
    pub end: usize,
    /// The pick object rose ≥ 3 cm above its height at the close (it came along).
    pub lifted: bool,
    /// The end effector rose ≥ 3 cm during the attempt (so a lift was tried; without it, "not lifted"
    /// is no evidence of an empty grasp).
    pub ee_lifted: bool,
    /// The state machine reported an empty grasp in [step, end).
    pub detected_empty: bool,
    /// The state machine confirmed a grasp in [step, end).
    pub detected_grasp: bool,
    /// Control steps from the close command to the empty-grasp report.
    pub detect_delay: Option<usize>,
}

/// Intervention sizes over the episode.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct InterventionStats {
    /// Steps whose executed translation differed from the policy's.
    pub changed_steps: usize,
    /// Push-back steps.
    pub push_back_steps: usize,
    /// Steps through the filter (changed or not).
    pub filtered_steps: usize,
    /// Steps stopped by a filter error.
    pub stopped_steps: usize,
    /// Zones created.
    pub zones_added: usize,
    /// Sum and maximum of ‖a_executed − a_policy‖ (translation, action units).
    pub correction_sum: f64,
    /// Largest correction.
    pub correction_max: f64,
    /// Steps whose chain step reported a probe/filter error.
    pub step_errors: usize,
}

/// The episode protocol a record ran under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProtocolRecord {
    /// Actions executed per policy query (`None`: the policy's whole chunk, the default).
    pub actions_per_query: Option<usize>,
    /// The step limit the episode ran under (the manifest's, the flag's, or the suite's).
    pub max_steps: usize,
}

/// Where an episode-arm's wall time went, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EpisodeTiming {
    /// Building the scene (compiling the perturbed MJCF, the cameras' GL contexts), before `wall_s`.
    pub build_s: f64,
    /// Physics and control in the simulator's steps.
    pub physics_s: f64,
    /// Images drawn and read back (the observations the policy read).
    pub render_s: f64,
    /// Camera scenes synced (every policy observation, read or not).
    #[serde(default)]
    pub sync_s: f64,
    /// Observations drawn (with lazy rendering, one per policy query and video frame).
    pub renders: u64,
    /// The policy's queries.
    pub policy_s: f64,
    /// The ProbeAct chain's steps.
    pub chain_s: f64,
    /// Writing the episode's trace, after `wall_s`.
    pub io_s: f64,
    /// The rest of `wall_s`: the reset, scoring against the simulator, the loop itself.
    pub other_s: f64,
}

/// One episode of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Manifest episode id.
    pub id: usize,
    /// Arm.
    pub arm: Arm,
    /// Suite name.
    pub suite: String,
    /// Task name.
    pub task: String,
    /// Task index in its suite.
    pub task_index: usize,
    /// Init-state row.
    pub init: usize,
    /// Perturbation category name.
    pub category: String,
    /// Level.
    pub level: u8,
    /// Episode seed.
    pub seed: u64,
    /// The split the manifest belongs to.
    pub split: String,
    /// Perception source of the chain.
    pub perception: PerceptionSource,
    /// The goal held after some action. Always false when `error` is set.
    pub success: bool,
    /// Control steps executed.
    pub steps: usize,
    /// Policy queries.
    pub queries: usize,
    /// Why the episode could not finish (policy, simulator); such an episode is neither a success nor a
    /// failure and `report` counts it separately.
    pub error: Option<String>,
    /// The instruction the policy got.
    pub instruction: String,
    /// (pick, place) subtasks from the instruction ([`plan_subtasks`]); subtasks the chain completed are
    /// `placed` (Placed events).
    pub subtasks: usize,
    /// Why `probeact_taskparse` could not plan the instruction, when it could not: then `subtasks` is the
    /// fallback of one (absent: the plan was parsed, or a record written before this field, whose `subtasks`
    /// was 0 for a failed parse).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_fallback: Option<String>,
    /// Placed events.
    pub placed: usize,
    /// Every state-machine event with its step.
    pub events: Vec<(usize, Event)>,
    /// Table 3 at the first close.
    pub first_close: Option<FirstClose>,
    /// Mean probe error over the frames with detections (nearest detection to the pick object), metres.
    pub probe_error_mean: Option<f64>,
    /// Grasp attempts scored from the simulator.
    pub attempts: Vec<GraspAttempt>,
    /// Centres of every zone created, and each one's distance to the true pick object then, metres.
    pub zones: Vec<([f64; 3], Option<f64>)>,
    /// Tracker identity switches on the pick object: steps where the seen track nearest the true pick object
    /// (within [`ID_SWITCH_RADIUS`]) had another id than the last such track (0 in records written before
    /// this field existed).
    #[serde(default)]
    pub id_switches: usize,
    /// How much the chain changed.
    pub intervention: InterventionStats,
    /// End-effector position after the last step, metres: a fingerprint of the whole trajectory (two runs
    /// that executed one different action end elsewhere), used by the determinism and identity tests.
    pub final_eef: Option<[f64; 3]>,
    /// Wall time of the episode, seconds.
    pub wall_s: f64,
    /// Mean wall time of the chain's step, microseconds (overhead; the policy's own is `policy_us`).
    pub chain_us: f64,
    /// Mean wall time of one policy query, microseconds.
    pub policy_us: f64,
    /// Where the images were rendered (the header's `renderer`, e.g. `egl/nvidia/Robosuite`; `none` without
    /// cameras), so a run split over machines says which episodes ran where (absent in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub renderer: Option<String>,
    /// The machine that ran it ([`super::machine::this_machine`]: the CPU model and its logical cores, e.g.
    /// `AMD EPYC, 2 cores`), so a run split over machines says which ran where; BcPolicy's actions were
    /// seen to differ between two CPUs on the same episodes (absent in records written before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub machine: Option<String>,
    /// The protocol it ran under (absent in records written before it was recorded: one query per step at
    /// the suite's limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub protocol: Option<ProtocolRecord>,
    /// Oracle perception only: σ per axis, metres, of the Gaussian noise on the true positions (absent:
    /// none, or a record written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub oracle_noise_m: Option<f64>,
    /// Whether the ρ_clear flush was given the simulator's true pick object (the paper's §3.4; absent in
    /// records written before it was recorded, which all had it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub privileged_flush_target: Option<bool>,
    /// Where its time went (absent in older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<EpisodeTiming>,
    /// The LIBERO-plus variant it ran (absent in runs of rule-drawn manifests and older records).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub liberoplus: Option<LiberoPlusRecord>,
}

pub use probeact_loop::plan_subtasks;

/// How a LIBERO-plus variant ran (issue 18).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiberoPlusRecord {
    /// The variant's name in LIBERO-plus's task map.
    pub variant: String,
    /// Whether this was LIBERO-plus's own episode (every asset installed, nothing drawn differently).
    pub exact: bool,
    /// Whether a rule-drawn substitute stood in for assets no registry ships.
    pub substitute: bool,
    /// Why it is not exact.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<String>,
    /// Which instruction the policy got.
    pub instruction: probeact_sim_libero::env::Instruction,
    /// The row `report` counts it in: the category for exact episodes, `category · substitute` or
    /// `category · own draws` otherwise, so they never mix into LIBERO-plus's numbers.
    pub row: String,
}

impl LiberoPlusRecord {
    /// The record of variant `lp` of category `category` run with `instruction`.
    pub fn new(
        lp: &probeact_sim_libero::liberoplus::LiberoPlusEpisode,
        category: &str,
        substitute: bool,
        instruction: probeact_sim_libero::env::Instruction,
    ) -> Self {
        let row = match (lp.exact, substitute) {
            (true, _) => category.to_string(),
            (false, true) => format!("{category} · substitute"),
            (false, false) => format!("{category} · own draws"),
        };
        Self {
            variant: lp.variant.clone(),
            exact: lp.exact,
            substitute,
            missing: lp.missing.clone(),
            instruction,
            row,
        }
    }
}

/// A seen track within this distance of the true pick object is taken to be it, metres (the state machine's
/// default ρ_enter: farther, the chain would not grasp-target it anyway).
pub const ID_SWITCH_RADIUS: f64 = 0.10;

impl EpisodeRecord {
    /// The key that pairs the two arms and detects duplicates: (manifest id, arm).
    pub fn key(&self) -> (usize, Arm) {
        (self.id, self.arm)
    }

    /// A record of `spec` with nothing measured yet (`task_index` unknown: `usize::MAX`).
    pub fn empty(
        spec: &super::EpisodeSpec,
        arm: Arm,
        suite: &str,
        task: &str,
        perception: PerceptionSource,
    ) -> Self {
        Self {
            id: spec.id,
            arm,
            suite: suite.to_string(),
            task: task.to_string(),
            task_index: usize::MAX,
            init: spec.init,
            category: spec.category.clone(),
            level: spec.level,
            seed: spec.seed,
            split: spec.split.clone(),
            perception,
            success: false,
            steps: 0,
            queries: 0,
            error: None,
            instruction: String::new(),
            subtasks: 0,
            plan_fallback: None,
            placed: 0,
            events: Vec::new(),
            first_close: None,
            probe_error_mean: None,
            attempts: Vec::new(),
            zones: Vec::new(),
            id_switches: 0,
            intervention: InterventionStats::default(),
            final_eef: None,
            wall_s: 0.0,
            chain_us: 0.0,
            policy_us: 0.0,
            renderer: None,
            machine: None,
            protocol: None,
            oracle_noise_m: None,
            privileged_flush_target: None,
            timing: None,
            liberoplus: None,
        }
    }

    /// The record of an episode that could not even start (its scene failed to build, say).
    pub fn errored(
        spec: &super::EpisodeSpec,
        arm: Arm,
        suite: &str,
        task: &str,
        perception: PerceptionSource,
        error: String,
    ) -> Self {
        Self {
            error: Some(error),
            ..Self::empty(spec, arm, suite, task, perception)
        }
    }
}

#[cfg(test)]
mod plan_tests {
    use super::*;

    #[test]
    fn a_failed_parse_falls_back_to_one_subtask_and_says_why() {
        let (n, why) =
            plan_subtasks("put both the alphabet soup and the tomato sauce in the basket");
        assert_eq!((n, why), (2, None));
        assert_eq!(
            plan_subtasks("open the top drawer of the cabinet"),
            (0, None)
        );
        let (n, why) = plan_subtasks("");
        assert_eq!(n, 1);
        assert_eq!(why.as_deref(), Some("the instruction has no words"));
    }

    #[test]
    fn plan_fallback_is_optional_in_records() -> Result<(), serde_json::Error> {
        let spec = crate::benchmark::EpisodeSpec {
            id: 0,
            init: 0,
            seed: 0,
            category: "none".into(),
            level: 1,
            split: "test".into(),
        };
        let mut rec = EpisodeRecord::empty(
            &spec,
            Arm::Baseline,
            "libero_spatial",
            "t",
            PerceptionSource::Probe,
        );
        let parsed = serde_json::to_value(&rec)?;
        assert!(
            parsed.get("plan_fallback").is_none(),
            "absent when the plan parsed"
        );
        rec.plan_fallback = Some("the instruction has no words".into());
        let back: EpisodeRecord = serde_json::from_str(&serde_json::to_string(&rec)?)?;
        assert_eq!(back.plan_fallback, rec.plan_fallback);
        // A record written before the field existed still reads.
        let old: EpisodeRecord = serde_json::from_value(parsed)?;
        assert_eq!(old.plan_fallback, None);
        Ok(())
    }
}
