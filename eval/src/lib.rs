//! # probeact-eval
//!
//! Policies, kinematics and the episode runner of ProbeAct-rs, and the `probeact` command.
//!
//! | module | what |
//! |---|---|
//! | [`policy`] | the [`Policy`] trait, its [`Observation`] and [`PolicyOutput`] (from `probeact-loop`, re-exported), and this crate's policies |
//! | [`policy::expert`] | [`ScriptedExpert`]: privileged pick-and-place and fixture skills, with deliberate faults |
//! | [`policy::bc`] | the behaviour-cloned built-in policy |
//! | [`policy::remote`] | [`RemoteVla`]: the OpenVLA-OFT deploy-server client (json_numpy), from `probeact-loop` (re-exported) |
//! | [`policy::build`] | the policy factory: `--policy bc\|expert\|remote` and its options, for every command that runs a policy |
//! | [`libero`] | [`LiberoEnv`]: a sim-libero [`Env`](probeact_sim_libero::Env) as the loop's [`Environment`](probeact_loop::Environment), its privileged state behind [`Privileged`](policy::Privileged) |
//! | [`kinematics`] | [`UrdfKinematics`]: end effector and gripper width from joint states |
//! | [`episode`] | one episode under OpenVLA-OFT's protocol |
//! | [`intervention`] | the ProbeAct chain per control step, generic over `Probe`, `Tracker`, `Detector`, `SafetyFilter`, from `probeact-loop` (re-exported) |
//! | [`benchmark`] | the paired benchmark: episodes × arms, workers, resumable JSONL |
//! | [`report`] | the paper's tables, CSVs and PNG plot from benchmark records |
//! | [`cli`] | the `probeact` subcommands |
//! | [`checksum`] | weight and probe files checked against the sha256 in their `FILE.manifest.json` |
//! | [`output`] | outputs written under a temporary name and renamed when complete |
//! | [`interrupt`] | SIGINT/SIGTERM: finish the record in flight, say how to resume, exit 130/143 |
//! | [`error`] | [`EvalError`], which carries the loop's [`LoopError`] (= [`PolicyError`]) as `EvalError::Loop` |
//!
//! ## Measured figures
//!
//! This crate's measurements are the scripted expert's nominal success per suite and task, the policies'
//! query times and the chain's cost per control step. They depend on the machine and the date, so they are
//! kept with both in `BENCHMARKS.md` at the repository root; the expert's per-task tables are in
//! `eval/README.md`, and `probeact expert-eval` reproduces them.

pub mod benchmark;
pub mod checksum;
pub mod cli;
pub mod episode;
pub mod error;
pub mod interrupt;
pub mod kinematics;
pub mod libero;
pub mod output;
pub mod policy;
pub mod report;

/// The ProbeAct chain, from `probeact-loop`.
pub use probeact_loop::intervention;

pub use episode::{run_episode, EpisodeConfig, EpisodeOutcome};
pub use error::EvalError;
pub use kinematics::UrdfKinematics;
pub use libero::LiberoEnv;
pub use policy::expert::{ExpertConfig, ExpertFault, ScriptedExpert};
pub use policy::remote::{RemoteVla, RemoteVlaConfig};
pub use policy::{Action, Observation, Policy, PolicyOutput};
pub use probeact_loop::{LoopError, PolicyError};
