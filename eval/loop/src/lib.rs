//! # probeact-loop: the ProbeAct loop a robot stack takes alone
//!
//! The robot-neutral layer of ProbeAct-rs: what a policy sees and returns, the OpenVLA-OFT client, the
//! ProbeAct chain of one control step, and the one episode loop that drives an environment with them. It
//! depends on the method crates (`cbf`, `tracker`, `fsm`, `taskparse`), `probe` without libtorch
//! (`HiddenState`, the `Probe` trait) and an HTTP client, and on no simulator, tensor library, image encoder
//! or command-line parser (`.ci/run` checks its `cargo tree`).
//!
//! | module | what |
//! |---|---|
//! | [`policy`] | the [`Policy`] trait, its [`Observation`] (named camera images, proprioception, the instruction, the step), [`PolicyOutput`], and the separate [`Privileged`] channel for simulator state |
//! | [`remote`] | [`RemoteVla`]: the OpenVLA-OFT deploy-server client (json_numpy, retries, faults) |
//! | [`intervention`] | [`Intervention`]: the ProbeAct chain per control step, generic over `Probe`, `Tracker`, `Detector`, `SafetyFilter`; its TOML config |
//! | [`episode`] | [`run_episode`]: the one episode loop over any [`Environment`], with [`Observer`]s |
//! | [`error`] | [`LoopError`] (= [`PolicyError`]) |
//!
//! `examples/made_up_robot.rs` (in `eval/examples/`) wraps a policy on a made-up robot in `Intervention`.

pub mod episode;
pub mod error;
pub mod intervention;
pub mod policy;
pub mod remote;

pub use episode::{
    plan_subtasks, run_episode, subtasks_of, Chain, ChainRun, Environment, Episode, EpisodeConfig,
    Observer, OracleNoise, PerceptionSource, StepView,
};
pub use error::{check_finite, BoxError, LoopError, PolicyError};
pub use intervention::{
    from_config, CommandKind, DefaultIntervention, FaultStage, Intervention, InterventionConfig,
    Perception, StepFault, StepInput, StepRecord, TrackRecord,
};
pub use policy::{
    cameras, Action, CameraImage, ConstantPolicy, Observation, Policy, PolicyOutput, Privileged,
    WAIT_ACTION,
};
pub use remote::{RemoteVla, RemoteVlaConfig};

/// The README's example, compiled and run as a doctest (`cargo test --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
