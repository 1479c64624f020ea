//! The policies: the [`Policy`] trait and its types come from `probeact-loop` (re-exported here), with the
//! OpenVLA-OFT client [`remote::RemoteVla`]; this crate adds the two that need the simulator or libtorch:
//! [`expert::ScriptedExpert`] (privileged pick-and-place, reading the simulator through
//! [`Privileged`]) and [`bc::BcPolicy`] (the behaviour-cloned built-in policy). [`build`] makes any of the
//! three from the command line's flags, for every command that runs one.

pub mod bc;
pub mod build;
pub mod expert;

pub use probeact_loop::policy::{
    cameras, Action, CameraImage, ConstantPolicy, Observation, Policy, PolicyOutput, Privileged,
};
pub use probeact_loop::remote;
pub use probeact_loop::PolicyError;
