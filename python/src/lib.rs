#![doc = include_str!("../README.md")]
//!
//! ## The crate
//!
//! | module | what |
//! |---|---|
//! | [`input`] | checks on caller input: [`InputError`] names the argument (lengths, NaN, ranges) |
//! | [`session`] | [`Session`]: the default `Intervention` with an optional `PortableProbe`; `check` then `step` |
//! | `py` (feature `python`) | the PyO3 module `probeact._probeact`: `Intervention`, `Probe`, `Tracker`, `ClosedForm`, `QpFilter` |
//!
//! The `python` feature is off by default and maturin turns it on (`pyproject.toml`): without it the crate
//! builds no PyO3 and needs no Python, so `cargo test --workspace` tests the Rust half here
//! (`tests/fixture.rs` writes and checks the recorded steps the Python tests replay).

pub mod input;
#[cfg(feature = "python")]
mod py;
pub mod session;

pub use input::InputError;
pub use session::{CheckedPerception, CheckedStep, MaybeProbe, RawStep, Session};
