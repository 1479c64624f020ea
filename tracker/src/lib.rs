//! # probeact-tracker: inference-time identity tracking (ProbeAct paper §3.2)
//!
//! The probe's multi-head output is permutation invariant: slot `k` at frame `t` need not be slot `k` at
//! frame `t + 1`. This crate restores persistent identities by *online Hungarian matching over the time axis*:
//! each frame's detections are assigned to the live tracks by minimum total Euclidean displacement, a spatial
//! gate bounded by the maximum plausible inter-frame displacement refuses implausible pairs, unmatched
//! detections spawn new tracks, and tracks unmatched for more than `max_misses` frames are dropped.
//!
//! ```
//! use nalgebra::Point3;
//! use probeact_tracker::{HungarianTracker, Tracker};
//!
//! let mut tracker = HungarianTracker::default();
//! let bowl = Point3::new(0.0, 0.0, 0.9);
//! let plate = Point3::new(0.2, 0.1, 0.9);
//! let first: Vec<u64> = tracker.update(&[bowl, plate]).iter().map(|t| t.id).collect();
//! // Next frame: the probe lists them the other way round and the bowl moved 1 cm; ids do not change.
//! let tracks = tracker.update(&[plate, bowl + nalgebra::Vector3::new(0.01, 0.0, 0.0)]);
//! assert_eq!(tracks.iter().map(|t| t.id).collect::<Vec<_>>(), first);
//! assert_eq!(tracks[0].detection, Some(1)); // the bowl's track took detection 1 this frame
//! ```
//!
//! ## Contents
//! - [`Tracker`]: the narrow trait (`update`, `tracks`, `reset`); [`Track`]: id, position, hits, misses.
//! - [`HungarianTracker`]: the paper's tracker; [`TrackerConfig`]: gate, `max_misses`, gate widening,
//!   smoothing, each with its LIBERO default and why.
//! - [`TrackerError`]: the crate's one error type.
//!
//! ## Decisions
//! - **Assignment.** `pathfinding`'s Kuhn–Munkres on integer micrometre costs. Out-of-gate pairs and the
//!   padding that squares a rectangular problem share one finite cost (10⁶ m), never infinity, so the optimum
//!   maximises the number of in-gate matches, then minimises their total displacement.
//! - **Gate.** 0.12 m by default: the OSC's largest per-step travel (0.05·√3 m, a full-speed diagonal) plus 0.03 m of probe jitter (see
//!   [`TrackerConfig::gate`]). While a track coasts, its gate widens to `gate × (misses + 1)`, the farthest its
//!   object can have travelled since it was last seen.
//! - **Ids.** Monotonically increasing `u64` from 0, never reused: [`Tracker::reset`] keeps the counter, so
//!   a blacklist of ids kept across a reset cannot hit a new object. Same-frame spawns are numbered in
//!   coordinate order, so ids never depend on the order of the detection slice.
//! - **Bad detections.** [`Tracker::update`] cannot return an error, so it skips NaN or infinite detections
//!   and counts them ([`HungarianTracker::skipped_detections`]);
//!   [`HungarianTracker::try_update`] returns [`TrackerError::NonFiniteDetection`] instead.
//! - **Coasting tracks** are reported with their last position and `misses > 0`
//!   ([`Track::is_seen`] is false); a consumer reasoning about motion should skip them.
//!
//! ## Guarantees (property tests in `tests/properties.rs`)
//! Ids are stable under small motion and any permutation of the detection order; two objects never swap ids
//! while they stay farther apart than the gate plus their per-frame motion; a detection beyond the gate of
//! every track never takes an existing id; a dropout of up to `max_misses` frames keeps the id; empty input
//! is fine.
//!
//! ## Speed
//! `cargo bench -p probeact-tracker --bench update -- --warm-up-time 1 --measurement-time 3` (criterion; one
//! `update` in steady state with K objects 0.15 m apart, jittered ±5 mm, drifting and shuffled every frame).
//! Intel(R) Xeon(R) Processor, 2 cores shared with other builds (load average 5–6), 2026-12-13; the range
//! of criterion's medians over two runs:
//!
//! | K | time per update |
//! |---|---|
//! | 2 | 0.39–0.43 µs |
//! | 4 | 0.68–0.72 µs |
//! | 8 | 0.94–1.54 µs (target ≤ 5 µs) |
//!
//! The tracker reuses its cost matrix and scratch buffers across frames; what a frame still allocates is
//! inside `pathfinding`'s solver (a few small `Vec`s).

mod assignment;
mod config;
mod error;
mod hungarian;
mod track;

pub use config::{TrackerConfig, MAX_EFFECTIVE_GATE_M};
pub use error::TrackerError;
pub use hungarian::HungarianTracker;
pub use track::{Track, Tracker};

/// The README's example, compiled and run as a doctest (`cargo test --doc`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
