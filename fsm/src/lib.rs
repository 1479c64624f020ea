//! # probeact-fsm: the object-agnostic kinematic state machine (ProbeAct paper §3.3)
//!
//! Detects physical execution failures from relative robot–object kinematics only: gripper width `q`,
//! end-effector position `e`, and tracked object positions from the probe. No object names, no
//! task-specific thresholds; every number is an embodiment tolerance of the Panda in LIBERO ([`FsmConfig`]).
//!
//! ```
//! use nalgebra::Point3;
//! use probeact_fsm::{Detector, KinematicFsm, KinematicObs, ObjectObs, Phase};
//!
//! let mut fsm = KinematicFsm::default();
//! let bowl = [ObjectObs { id: 7, position: Point3::new(0.0, 0.0, 0.90) }];
//! let obs = KinematicObs {
//!     ee: Point3::new(0.0, 0.0, 0.95), // 5 cm above the bowl: inside rho_enter = 0.10 m
//!     gripper_width: 0.08,
//!     objects: &bowl,
//!     place_target: None,
//! };
//! assert_eq!(fsm.observe(&obs), None);
//! assert_eq!((fsm.phase(), fsm.target()), (Phase::Grasping, Some(7)));
//! ```
//!
//! ## Contents
//! - [`Detector`]: the narrow trait (`observe`, `phase`, `reset`).
//! - [`KinematicObs`], [`ObjectObs`]: what it reads; [`Phase`], [`Event`], [`DropCause`]: what it reports.
//! - [`KinematicFsm`]: the paper's machine; [`FsmConfig`]: its thresholds with units and LIBERO defaults.
//! - [`FsmError`]: the crate's one error type.
//! - [`synth`]: synthetic pick-and-place trajectories (the scenes of the tests and the benchmark).
//!
//! ## Transitions (paper §3.3, with this crate's choices marked *)
//! - **Pre-grasp → Grasping** when `‖e − p_obj‖ ≤ ρ_enter` for the nearest eligible object (not blacklisted,
//!   not near a placed object, not the just-failed target until the end-effector backed away by ρ_exit*).
//!   Records the target id, `p_enter` and `z_enter`. *Until the fingers close, the target follows the
//!   end-effector to a neighbour that is nearer by `retarget_margin`.
//! - **Closing entry** (*, off by default: [`FsmConfig::close_enter_radius`]): the fingers begin to close
//!   with no eligible object within ρ_enter but one within `close_enter_radius` → Grasping on it, left only
//!   beyond the entry distance plus the ρ_exit − ρ_enter hysteresis. A grasp closed on empty air beside a
//!   memorised spot farther than ρ_enter from the object is otherwise never judged. With
//!   [`FsmConfig::rearm_on_reopen`], a failed target is re-armed as soon as the fingers reopen, so a repeat
//!   at the same spot is reported too (the escalation needs it to make a zone). The chain issue's positive
//!   control measured both (`results/positive-control-2026-12-20/`).
//! - **Closure** (*): the fingers count as closing once `q` is `close_delta` below the widest width seen
//!   since entering; that frame's end-effector position is the *grasp point*. The lift is measured from the
//!   lowest end-effector height since closure (the paper's `z_enter` is taken at entry, up to ρ_enter above
//!   the object, and a lift would have to climb back past it) and the object's rise from its mean height
//!   before closure. An end-effector that hovers and leaves with open fingers is no grasp attempt and
//!   raises nothing; leaving ρ_exit without a verdict returns silently to Pre-grasp.
//! - **Hard empty grasp**: `q ≤ ε_limit` after closure → [`Event::HardEmptyGrasp`], back to Pre-grasp.
//! - **Soft empty grasp**: over a full window of post-closure frames, `Δz_e > τ_lift` while
//!   `Δz_obj ≤ τ_noise`, both over the window and over its newer half* (an object slipping in the fingers
//!   rises late: the whole-window mean alone reported real LIBERO rim grasps as empty) →
//!   [`Event::SoftEmptyGrasp`], back to Pre-grasp. With
//!   [`FsmConfig::soft_requires_unsettled_grip`] (off by default) only while the gripper width still spreads
//!   by more than `q_stable_tol` over the window's newer half: with a probe whose height estimate lags a
//!   lifted object, a settled grip reported as soft empty was nearly always holding it (the chain issue's
//!   tuning split, `results/detector-tuning-2026-12-21/`).
//! - **Grasp confirmed**: over the same window, `q > ε_limit` and stable (spread ≤ `q_stable_tol`*),
//!   `Δz_e > τ_lift` and `Δz_obj > τ_track` → [`Event::GraspConfirmed`], Transporting. All Δz are window
//!   means, so object and end-effector lag alike during a lift.
//! - **Mid-transport drop**: in Transporting, `q ≤ ε_limit` while the end-effector moved more than
//!   `tau_move` across the window → [`Event::Drop`] with [`DropCause::GripperCollapse`], back to Pre-grasp.
//! - **Placed** only when, on one frame: (a) `q > q_hold + ε_release`; (b) `‖e_t − p‖ > ‖e_{t−1} − p‖ +
//!   tau_retreat`*, with `p` the object's mean over the newer half of the window; (c) the object is at
//!   rest (the means of the window's halves within `stable_tol`*) and, when the caller gives a placement target, within `place_tol` of it horizontally* →
//!   [`Event::Placed`], id and resting place blacklisted, back to Pre-grasp.
//! - **Premature release** (*): the gripper opened and the object came to rest off the known target, away
//!   from the hand → [`Event::Drop`] with [`DropCause::ReleasedOffTarget`]; never Placed. Without a known
//!   target a release cannot be told from a placement, and counts as Placed.
//!
//! After every failure the machine re-enters Pre-grasp, where the CBF filter acts (§3.4); each failure
//! carries `at`, the zone centre the escalation should use ([`Event`] says which point and why).
//!
//! ## Bad input
//! [`Detector::observe`] cannot return an error: a frame with a non-finite end-effector or gripper width is
//! skipped (counted in [`KinematicFsm::skipped_frames`]), a non-finite object is ignored
//! ([`KinematicFsm::skipped_objects`]) and a non-finite placement target counts as unknown.
//! [`KinematicFsm::try_observe`] returns [`FsmError::NonFiniteObservation`] instead.
//!
//! ## Tests
//! `tests/scenarios.rs` drives the machine with synthetic trajectories from a small generator
//! ([`synth`]): a clean pick-and-place (GraspConfirmed then Placed, nothing else; also by the bowl's
//! 3.3 mm rim), hard and soft empty grasps, a mid-transport drop, a premature release, each clean and under
//! the design noise; noise alone near objects triggers nothing. `tests/properties.rs`: no event while the end-effector stays farther than
//! ρ_enter from every object, whatever the gripper does (with the defaults, closing entry off).
//!
//! The generator is a public module of the crate, not a file that the tests and the benchmark each include
//! by path: integration tests and benches link only the library, so code they share lives in it. Of the
//! ways to do that on stable Rust it is the plain one: no `synth` cargo feature (which the crate would have
//! to turn on for its own tests through a dev-dependency on itself) and no `#[doc(hidden)]` test kit; the
//! module is small, dependency-free beyond `nalgebra`, and documented like the rest of the API.
//!
//! ## Noise headroom (measured)
//! The nine scenes of `tests/scenarios.rs` (pick-and-place with and without a target, by the rim, hard
//! empty grasp, soft empty grasp at two lift speeds, drop, premature release, and hover–close–hold–open)
//! under the design noise scaled by m (σ: objects 5 mm·m, end-effector 0.5 mm·m, gripper width 0.1 mm·m),
//! 1000 seeds each, 2026-12-13: for m = 1, 1.5 and 2 every seed of every scene gave exactly the expected
//! events (the default tests check m = 1 on 200 seeds). At m = 3 (15 mm probe jitter) the grasp verdict is
//! the first to go: 1.1 % of real grasps read as soft empty grasps, 0.7 % of soft empty grasps as confirmed,
//! and 1.0 % of clean placements as releases off target (the 0.05 m tolerance meets two 15 mm-noisy
//! positions). Raising `window` buys margin at the price of latency.
//! These figures predate the newer-half condition of the soft-empty test (see above), which can only make
//! soft-empty reports rarer; the default tests still check every scene at m = 1.
//!
//! ## Speed
//! `cargo bench -p probeact-fsm --bench step -- --warm-up-time 1 --measurement-time 3` (criterion; one
//! `observe` from a state in the middle of each phase of a pick-and-place with 8 tracked objects).
//! Intel(R) Xeon(R) Processor, 2 cores shared with other builds (load average 5–6), 2026-12-13; the
//! range of criterion's medians over three runs:
//!
//! | phase of the frame | time per step |
//! |---|---|
//! | PreGrasp (nearest of 8 objects) | 84–139 ns |
//! | Grasping | 64–109 ns |
//! | Transporting | 47–82 ns |
//!
//! All well under the 1 µs target: the window is a fixed ring of `window` frames and a step allocates
//! nothing.

mod config;
mod error;
mod event;
mod grasping;
mod machine;
mod obs;
mod transport;
mod window;

pub mod synth;

pub use config::FsmConfig;
pub use error::FsmError;
pub use event::{DropCause, Event, Phase};
pub use machine::{Entry, KinematicFsm};
pub use obs::{KinematicObs, ObjectObs};

/// Turns one control step's kinematics into at most one event (paper §3.3).
pub trait Detector {
    /// Reads one frame; returns the event it completes, if any.
    fn observe(&mut self, obs: &KinematicObs<'_>) -> Option<Event>;
    /// The current phase.
    fn phase(&self) -> Phase;
    /// Back to Pre-grasp with nothing remembered (a new episode).
    fn reset(&mut self);
    /// The tracker id of the current grasp target, if any.
    fn target(&self) -> Option<u64>;
    /// Replaces the caller-set blacklist: these tracker ids are never grasp targets (§3.5 (a)).
    fn set_blacklist(&mut self, ids: &[u64]);
}

impl<T: Detector + ?Sized> Detector for Box<T> {
    fn observe(&mut self, obs: &KinematicObs<'_>) -> Option<Event> {
        (**self).observe(obs)
    }

    fn phase(&self) -> Phase {
        (**self).phase()
    }

    fn reset(&mut self) {
        (**self).reset();
    }

    fn target(&self) -> Option<u64> {
        (**self).target()
    }

    fn set_blacklist(&mut self, ids: &[u64]) {
        (**self).set_blacklist(ids);
    }
}

/// The README's example, compiled and run as a doctest (`cargo test --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
