//! The crate's one error type, [`EvalError`]: the simulator's, libtorch's and the files' errors, and the
//! robot-neutral layer's [`LoopError`] (policies, the OpenVLA-OFT client, the loop) inside [`EvalError::Loop`].
//! A policy implemented here returns a [`LoopError`]; [`EvalError::into_policy_error`] makes one from this
//! crate's errors, boxing what the loop's type does not name.

use std::path::PathBuf;

use probeact_loop::LoopError;

/// Everything that can go wrong in `probeact-eval`: each variant says what and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The simulator refused something (a task, an init state, an action).
    #[error("simulator: {0}")]
    Sim(#[from] probeact_sim_libero::SimError),
    /// The robot-neutral layer: a policy, the policy server, the episode loop, the intervention config.
    #[error(transparent)]
    Loop(#[from] LoopError),
    /// A hidden state could not be built.
    #[error("hidden state: {0}")]
    Hidden(#[from] probeact_probe::ProbeError),
    /// The policy needs an input the observation does not carry (images, privileged simulator state).
    #[error("{policy} needs {what}, which the observation does not carry")]
    MissingInput {
        /// The policy.
        policy: &'static str,
        /// The missing input.
        what: &'static str,
    },
    /// The task cannot be done by this policy (e.g. a goal predicate the scripted expert has no skill for).
    #[error("{policy} cannot do {what}")]
    Unsupported {
        /// The policy.
        policy: &'static str,
        /// What it was asked to do.
        what: String,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which value.
        what: String,
        /// Flat index of the first offending element.
        index: usize,
    },
    /// An input has the wrong shape or length.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    Shape {
        /// Which input.
        what: String,
        /// The required shape.
        expected: String,
        /// The shape found.
        got: String,
    },
    /// A configuration value is out of range.
    #[error("invalid config `{field}`: {reason}")]
    Config {
        /// The field.
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A URDF file cannot be read or used.
    #[error("URDF {path}: {message}")]
    Urdf {
        /// The file (or `<string>`).
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// libtorch failed (through `tch`), e.g. in the behaviour-cloned policy's forward pass or training.
    #[error("libtorch error in {context}: {source}")]
    Torch {
        /// What was being done.
        context: String,
        /// The underlying error.
        #[source]
        source: tch::TchError,
    },
    /// A file (policy weights, checkpoint, demonstration dataset) is malformed, truncated or of another version.
    #[error("malformed file {path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where in the file when known.
        reason: String,
    },
    /// An I/O error on a file.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

/// The crate's result type.
pub type Result<T, E = EvalError> = std::result::Result<T, E>;

impl EvalError {
    /// This error as a policy's: a [`LoopError`] stays itself, anything else is boxed as `policy`'s backend
    /// error (its message kept whole).
    pub fn into_policy_error(self, policy: &'static str) -> LoopError {
        match self {
            EvalError::Loop(e) => e,
            other => LoopError::Backend {
                policy,
                source: Box::new(other),
            },
        }
    }
}

/// `Err(NonFinite)` naming the first non-finite value of `values`.
pub(crate) fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    probeact_loop::check_finite(what, values).map_err(EvalError::from)
}
