//! The paired benchmark: a manifest's episodes × {baseline, ProbeAct}, run on parallel workers, written as
//! resumable JSONL, scored from simulator ground truth.
//!
//! | module | what |
//! |---|---|
//! | [`record`] | [`EpisodeRecord`], one JSONL line |
//! | [`episode`] | [`run_arm`]: one episode of one arm |
//! | [`truth`] | objects of interest and grasp-attempt scoring from the simulator |
//! | [`pool`] | [`run_pool`]: worker threads with their own environment and policy |
//! | [`combine`] | several results files read as one run (`merge`, `report`) |
//! | [`header`] | [`ResultsHeader`] and [`Fingerprint`]: which run a results file holds |
//! | [`jsonl`] | [`Results`]: append-only, crash-repairing results file that resumes only its own run |
//! | [`machine`] | which CPU ran a record ([`machine::this_machine`]) |
//! | [`liberoplus`] | LIBERO-plus's own variants: their environment and record ([`liberoplus::LiberoPlusRuns`]) |
//! | [`trace`] | [`trace::Trace`]: per-step JSONL of one episode (`eval --trace`) |
//! | [`replay`] | a passive chain's trace replayed through the detector under another config |

pub mod combine;
pub mod episode;
pub mod header;
pub mod jsonl;
pub mod liberoplus;
pub mod machine;
pub mod pool;
pub mod record;
pub mod replay;
pub mod trace;
pub mod truth;

pub use episode::{run_arm, run_arm_observed, EpisodeSpec, RunConfig, StepObserver};
pub use header::{Fingerprint, ResultsHeader};
pub use jsonl::Results;
pub use pool::run_pool;
pub use probeact_loop::StepView;
pub use record::{Arm, EpisodeRecord, PerceptionSource};
