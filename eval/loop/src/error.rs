//! The crate's one error type, [`LoopError`]. [`PolicyError`] (what [`crate::Policy::act`] returns) is the same
//! enum, so a policy failure and an episode failure travel through one `?`.
//!
//! Layering: nothing here names a simulator's or libtorch's error type. An environment's own error arrives
//! boxed in [`LoopError::Env`], a policy backend's (a tensor library, a simulator an expert reads) in
//! [`LoopError::Backend`]; their messages are kept whole.

use std::path::PathBuf;

/// A boxed error from a layer above this crate (an environment, a policy's backend, an observer).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Everything that can go wrong in the loop, the policies' interface and the OpenVLA-OFT client: each variant
/// says what and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoopError {
    /// The environment (simulator or robot) refused something: a reset, an action, an observation.
    #[error("environment: {0}")]
    Env(#[source] BoxError),
    /// A policy's own machinery failed (a tensor library, a simulator a privileged policy reads).
    #[error("{policy}: {source}")]
    Backend {
        /// The policy.
        policy: &'static str,
        /// The underlying error.
        #[source]
        source: BoxError,
    },
    /// An episode observer (a trace writer, a dataset writer) failed; the episode stops there.
    #[error("observer: {0}")]
    Observer(#[source] BoxError),
    /// A hidden state could not be built.
    #[error("hidden state: {0}")]
    Hidden(#[from] probeact_probe::ProbeError),
    /// The policy needs an input the observation does not carry (a named camera, privileged state).
    #[error("{policy} needs {what}, which the observation does not carry")]
    MissingInput {
        /// The policy.
        policy: &'static str,
        /// The missing input.
        what: String,
    },
    /// The task cannot be done by this policy (e.g. a goal predicate the scripted expert has no skill for).
    #[error("{policy} cannot do {what}")]
    Unsupported {
        /// The policy.
        policy: &'static str,
        /// What it was asked to do.
        what: String,
    },
    /// The policy server could not be reached or answered with an HTTP error.
    #[error("policy server {url}: {message}")]
    Transport {
        /// The endpoint.
        url: String,
        /// What failed (connection refused, timeout, HTTP status, ...).
        message: String,
    },
    /// The policy server stayed unreachable or kept failing transiently (connection refused or reset, timeouts,
    /// HTTP 5xx/408/429) through every attempt the retry budget allows (`RemoteVlaConfig::max_retries`). The
    /// episode that needed the answer is recorded as errored with this message; the run goes on.
    #[error(
        "policy server {url} unavailable: {last} (gave up after {attempts} attempts{})",
        earlier_faults(.earlier)
    )]
    Unavailable {
        /// The endpoint.
        url: String,
        /// Attempts made, the last included (`max_retries + 1`).
        attempts: u32,
        /// What the last attempt ran into.
        last: String,
        /// The distinct faults of the earlier attempts that differ from `last`, in first-seen order (a server
        /// that was refusing, then answered 500, says so).
        earlier: Vec<String>,
    },
    /// The policy server answered the string `"error"` (OpenVLA-OFT's deploy server does so, with HTTP 200, on
    /// any exception while it computes an action).
    #[error("policy server {url} reported an error while computing the action (reply \"error\")")]
    ServerError {
        /// The endpoint.
        url: String,
    },
    /// The reply of a policy server does not follow the protocol.
    #[error("malformed reply from {url} at {field}: {message}")]
    Protocol {
        /// The endpoint.
        url: String,
        /// Where in the reply (a JSON path such as `actions[3]` or `hidden_states.shape`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which value.
        what: String,
        /// Flat index of the first offending element.
        index: usize,
    },
    /// An input has the wrong length (an empty action chunk, too few hidden-state layers, an image buffer).
    #[error("wrong length of {what}: expected {expected}, got {got}")]
    Shape {
        /// Which input.
        what: String,
        /// The required length, in words (`at least one action`, `12 bytes`).
        expected: String,
        /// The length found.
        got: usize,
    },
    /// A configuration value is out of range.
    #[error("invalid config `{field}`: {reason}")]
    Config {
        /// The field, as a dotted path (`tracker.gate`, `timeout_s`).
        field: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A file (a config) is malformed.
    #[error("malformed file {path}: {reason}")]
    Format {
        /// The file (or a name such as `<config>`).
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

/// What a [`crate::Policy`] returns on failure: the crate's one error enum.
pub type PolicyError = LoopError;

/// The crate's result type.
pub type Result<T, E = LoopError> = std::result::Result<T, E>;

impl LoopError {
    /// A policy backend's error, boxed (`map_err(LoopError::backend("BcPolicy"))`).
    pub fn backend<E: Into<BoxError>>(policy: &'static str) -> impl FnOnce(E) -> Self {
        move |e| Self::Backend {
            policy,
            source: e.into(),
        }
    }

    /// An environment's error, boxed.
    pub fn env<E: Into<BoxError>>(e: E) -> Self {
        Self::Env(e.into())
    }
}

/// `; earlier: a | b` for [`LoopError::Unavailable`]'s message, or nothing.
fn earlier_faults(earlier: &[String]) -> String {
    if earlier.is_empty() {
        String::new()
    } else {
        format!("; earlier: {}", earlier.join(" | "))
    }
}

/// `Err(NonFinite)` naming the first non-finite value of `values`.
///
/// # Errors
/// [`LoopError::NonFinite`] with the index of the first NaN or infinity.
pub fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(LoopError::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}
