//! Test-only helpers: a BDDL s-expression reader, the name matcher and the plan-versus-goal check.

// Each test crate uses part of these helpers.
#![allow(dead_code)]

pub mod agreement;
pub mod names;
pub mod sexpr;
