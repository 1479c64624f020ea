//! # probeact-sim-libero
//!
//! LIBERO's tasks on MuJoCo 3.17.0 from Rust, faithful to robosuite 1.4.0 + LIBERO (`shared/LIBERO_NOTES.md`,
//! `shared/LIBERO_COMPOSITION.md`): the same compiled model, controller, predicates and camera images. Parity
//! with the Python stack is measured by `tests/parity.rs`, `tests/predicates.rs` and `tests/render.rs` against
//! goldens from `tools/make_goldens.py`; figures in the crate README.
//!
//! Task files and the world:
//! - [`suite`]: suites and tasks in LIBERO's benchmark order ([`Task`], [`find_task`]), protocol constants.
//! - [`bddl`]: BDDL problem files ([`Problem`]); [`sexpr`] is the tokenizer with source positions.
//! - [`init_states`]: the `.npz` init states ([`InitStates`]).
//! - [`catalog`]: BDDL categories → LIBERO object classes and their articulation thresholds.
//! - [`compose`]: BDDL → MJCF exactly as robosuite composes it ([`Scene`]); [`xml`] is its element tree.
//! - [`paths`]: where the installed data live ([`DataPaths`]).
//!
//! Running it:
//! - [`env`](mod@env): [`Env`] — reset from an init state, [`Env::step`] with 7-D actions → [`StepResult`];
//!   [`Env::with_perturbation`] applies one of LIBERO-plus's perturbations to the live scene.
//! - [`liberoplus`]: LIBERO-plus's own 10,030 variants from its files ([`liberoplus::Variant`]): names parsed
//!   into category, level and parameters, their BDDL and init-state files (torch pickles read in Rust).
//! - [`perturb`]: the seven perturbation categories as data ([`perturb::Perturbation`]) and the benchmark
//!   manifest ([`perturb::Manifest`]).
//! - [`controller`]: robosuite's OSC_POSE and the Panda gripper.
//! - [`predicates`]: On / In / Open / Close / TurnOn / TurnOff.
//! - [`placement`]: seeded fixture placement ([`Pose`]).
//! - [`render`]: offscreen EGL cameras ([`Cameras`], [`CameraConfig`]).
//!
//! Errors: [`SimError`].

pub mod bddl;
pub mod catalog;
pub mod compose;
pub mod controller;
pub mod env;
pub mod error;
pub mod init_states;
pub mod liberoplus;
pub mod paths;
pub mod perturb;
pub mod placement;
pub mod predicates;
pub mod render;
pub mod sexpr;
pub mod suite;
pub mod xml;

pub use bddl::{Atom, Instance, Problem, ProblemClass, Region};
pub use compose::Scene;
pub use env::{Env, EnvConfig, EnvTiming, Observation, StepResult};
pub use error::{Result, SimError};
pub use init_states::InitStates;
pub use paths::DataPaths;
pub use placement::Pose;
pub use render::{CameraConfig, Cameras, Images, Orientation, Preset, RgbImage};
pub use suite::{find_task, suite_tasks, Suite, Task};
