//! The crate's one error type. [`PolicyError`] (what [`crate::Policy::act`] returns) is this same enum, so a
//! policy failure and an episode failure travel through one `?`.

use std::path::PathBuf;

/// Everything that can go wrong in `probeact-eval`: each variant says what and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The simulator refused something (a task, an init state, an action).
    #[error("simulator: {0}")]
    Sim(#[from] probeact_sim_libero::SimError),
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

/// What a [`crate::Policy`] returns on failure: the crate's one error enum.
pub type PolicyError = EvalError;

/// The crate's result type.
pub type Result<T, E = EvalError> = std::result::Result<T, E>;

/// `; earlier: a | b` for [`EvalError::Unavailable`]'s message, or nothing.
fn earlier_faults(earlier: &[String]) -> String {
    if earlier.is_empty() {
        String::new()
    } else {
        format!("; earlier: {}", earlier.join(" | "))
    }
}

/// `Err(NonFinite)` naming the first non-finite value of `values`.
pub(crate) fn check_finite(what: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EvalError::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}
