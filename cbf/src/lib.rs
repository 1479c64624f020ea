//! # probeact-cbf: the hierarchical Control Barrier Function filter (ProbeAct §3.4)
//!
//! Repeated failures at one place (a VLA's "memory trap") become spherical keep-out zones, and the
//! policy's translational action is corrected minimally so the end effector stays out of them.
//!
//! | item | what | paper |
//! |---|---|---|
//! | [`Zone`] | a ball around a failure point; h(x) = ‖x − c‖² − r², ∇h = 2(x − c) | §3.4 |
//! | [`SafetyFilter`] | the trait: `filter(x, u, zones) -> Result<u_f>` | |
//! | [`cbf_project`] | Eq. 2, the closed-form minimal correction for one zone | Eq. 2 |
//! | [`ClosedForm`] | Eq. 2 as a filter (one sequential pass for several zones) | Eq. 2 |
//! | [`QpFilter`] | the CBF-QP over every zone, solved with Clarabel | §3.4 |
//! | [`Escalation`] | push-back first, zone on a repeat; flush rules; pre-grasp gate | §3.4 |
//! | [`Response`], [`Command`] | what a failure triggered; what one step sends | |
//! | [`CbfConfig`] | γ, r_safe, repeat radius, ρ_clear, push-back; defaults for LIBERO's Panda | |
//! | [`constraint_residual`], [`SAFETY_TOLERANCE`] | how "safe to 1e-9 relative" is measured | |
//! | [`CbfError`] | the one error type | |
//!
//! How `eval` drives it, once per control step (`pre_grasp` from the state machine's phase):
//! `escalation.on_ee(&ee, true_target)?`, then
//! `escalation.apply(&mut filter, &ee, &u_vla, pre_grasp)?.translation()` as the translational
//! action; on a failure event `escalation.record_failure(at)?`; on Placed `escalation.on_placed()`.
//!
//! ## Units and the per-step CBF condition
//!
//! `x` is the end-effector position in metres (world frame, z up). `u` is the translational part
//! of the policy's action in the action's own units, a velocity-like delta: LIBERO's OSC turns one
//! unit into 0.05 m of commanded displacement per 20 Hz step ([`CbfConfig::action_scale`]), in the
//! same world frame (robosuite's OSC sets goal = site position + 0.05·dpos). The
//! filters enforce the continuous-time condition ∇h(x)ᵀu ≥ −γ h(x) once per control step, with γ in
//! action units per metre. For this quadratic barrier a step x⁺ = x + s·u gives exactly
//! h(x⁺) = h + s∇hᵀu + s²‖u‖² ≥ (1 − γs) h, so the zones stay forward invariant step by step
//! whenever γ·s ≤ 1 ([`CbfConfig::validate`] checks it), as far as the arm realises the commanded
//! displacement.
//!
//! Caveats a caller should know. (1) The filtered action can leave the [−1, 1] box the
//! environment clips to; clipping per component can undo the correction, but scaling the whole
//! vector down by one factor keeps the condition whenever x is outside every zone. (2) Like every
//! CBF-QP, an action aimed exactly at a zone's centre is reduced to a stop at the boundary with
//! nothing tangential left; the filter deflects only what has a sideways component. (3) x exactly
//! at a zone's centre is an error ([`CbfError::ZeroGradient`]), which is why a new zone comes with
//! a push-back out of it ([`Escalation`]).
//!
//! ## Example
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use probeact_cbf::{ClosedForm, SafetyFilter, Zone};
//!
//! let zone = Zone::new(Point3::new(0.0, 0.0, 0.0), 0.05)?;
//! let mut filter = ClosedForm::new(10.0)?;
//! // 10 cm from the centre, driving straight in at full speed: slowed to the allowed rate.
//! let u = filter.filter(&Point3::new(0.1, 0.0, 0.0), &Vector3::new(-1.0, 0.0, 0.0), &[zone])?;
//! assert!((u.x + 0.375).abs() < 1e-12);
//! # Ok::<(), probeact_cbf::CbfError>(())
//! ```
//!
//! `cargo run -p probeact-cbf --example deflect` prints a trajectory deflected around zones.
//!
//! ## Performance
//!
//! Criterion, `cargo bench -p probeact-cbf -- --warm-up-time 1 --measurement-time 3`, on this
//! project's 2-core "Intel(R) Xeon(R) Processor" VM, 2026-12-13. The scene (`benches/filter.rs`):
//! x descends at one action unit onto a ring of 5 cm zones that its action violates, so every
//! timed QP call goes through Clarabel (7–8 interior-point iterations) and the polish;
//! `qp/4/identity` is the same 4 zones with an action that already satisfies them (the common
//! case in an episode: no solver call).
//!
//! | path | median, quietest run (load avg 2.9) | range over 8 runs (load avg 2–7) | target |
//! |---|---|---|---|
//! | `ClosedForm`, 1 zone | 12.5 ns | 12.5–26 ns | ≤ 20 ns |
//! | `QpFilter`, 1 zone | 12.0 µs | 12–25 µs | |
//! | `QpFilter`, 4 zones | 17.5 µs | 17.5–35 µs | ≤ 30 µs |
//! | `QpFilter`, 8 zones | 21.8 µs | 22–46 µs | |
//! | `QpFilter`, 4 zones, identity | 25 ns | 23–49 ns | |
//!
//! Both targets hold on the quiet runs. The machine was shared with four other builds, which
//! inflated wall-clock medians by up to 2× (the high ends of the ranges); rerun on an idle machine
//! before quoting the upper figures. At 20 Hz a step has 50 ms, so even 46 µs is < 0.1 % of it.

mod config;
mod error;
mod escalation;
mod filter;
mod qp;
mod zone;

/// Clarabel's solver status, as carried by [`CbfError::Solver`] and [`CbfError::Infeasible`].
pub use clarabel::solver::SolverStatus;
pub use config::CbfConfig;
pub use error::CbfError;
pub use escalation::{Command, Escalation, Response};
pub use filter::{cbf_project, ClosedForm, SafetyFilter};
pub use qp::QpFilter;
pub use zone::{constraint_residual, Zone, SAFETY_TOLERANCE};

/// The README's example, compiled and run as a doctest (`cargo test --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
