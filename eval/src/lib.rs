//! # probeact-eval
//!
//! Policies, kinematics and the episode runner of ProbeAct-rs, and the `probeact` command.
//!
//! | module | what |
//! |---|---|
//! | [`policy`] | the [`Policy`] trait, its [`Observation`] bundle and [`PolicyOutput`] |
//! | [`policy::expert`] | [`ScriptedExpert`]: privileged pick-and-place, with deliberate faults |
//! | [`policy::remote`] | [`RemoteVla`]: the OpenVLA-OFT deploy-server client (json_numpy) |
//! | [`policy::bc`] | the behaviour-cloned built-in policy |
//! | [`kinematics`] | [`UrdfKinematics`]: end effector and gripper width from joint states |
//! | [`episode`] | one episode under OpenVLA-OFT's protocol |
//! | [`intervention`] | the ProbeAct chain per control step, generic over `Probe`, `Tracker`, `Detector`, `SafetyFilter` |
//! | [`benchmark`] | the paired benchmark: episodes × arms, workers, resumable JSONL |
//! | [`report`] | the paper's tables, CSVs and PNG plot from benchmark records |
//! | [`cli`] | the `probeact` subcommands |
//! | [`error`] | [`EvalError`] (= [`PolicyError`]) |
//!
//! ## Measured figures
//!
//! The scripted expert's nominal success per suite and task (2026-12-13, all 50 init states: libero_spatial
//! 93.8 %, libero_object 100 %), reproducible with `probeact expert-eval`, are in `eval/README.md` with the
//! machine, the MuJoCo version and the per-task table.

pub mod benchmark;
pub mod cli;
pub mod episode;
pub mod error;
pub mod kinematics;
pub mod libero;
pub mod policy;
pub mod report;

/// The ProbeAct chain, from `probeact-loop`.
pub use probeact_loop::intervention;

pub use episode::{run_episode, EpisodeConfig, EpisodeOutcome};
pub use error::EvalError;
pub use libero::LiberoEnv;
pub use probeact_loop::{LoopError, PolicyError};
pub use kinematics::UrdfKinematics;
pub use policy::expert::{ExpertConfig, ExpertFault, ScriptedExpert};
pub use policy::remote::{RemoteVla, RemoteVlaConfig};
pub use policy::{Action, Observation, Policy, PolicyOutput};
