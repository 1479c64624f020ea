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
        /// What was found.
        got: Found,
    },
    /// A worker thread of [`run_pool`](crate::benchmark::run_pool) could not build its state (its
    /// environment, policy or output file), so it ran no jobs.
    #[error("worker {index} could not start: {source}")]
    Worker {
        /// The worker, counted from 0 in the order the pool started them.
        index: usize,
        /// Why its setup failed.
        #[source]
        source: Box<EvalError>,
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
    /// A weight or probe file's bytes do not match the sha256 recorded for it (beside it, in
    /// `FILE.manifest.json`): the file was changed or damaged after it was made.
    #[error("checksum mismatch: {path} has sha256 {found}, but {manifest} records {expected}")]
    Checksum {
        /// The checked file.
        path: PathBuf,
        /// The manifest that records its checksum.
        manifest: PathBuf,
        /// The recorded sha256.
        expected: String,
        /// The file's sha256.
        found: String,
    },
    /// An existing results file belongs to another run: its header's fingerprint differs in `fields`.
    #[error("{path} holds results of another run ({}); nothing was changed: use another --out, or rerun with the options that made it", .fields.join("; "))]
    OtherRun {
        /// The results file.
        path: PathBuf,
        /// Each differing field, `name: theirs → ours`.
        fields: Vec<String>,
    },
    /// A run finished, every record written, but some episodes errored (exit code
    /// [`EXIT_EPISODES_ERRORED`](crate::cli::EXIT_EPISODES_ERRORED)).
    #[error("{errored} of {total} episodes errored (their records are in {path}; rerunning the same command retries them):\n{summary}")]
    EpisodesErrored {
        /// The results file.
        path: PathBuf,
        /// Errored records written by this run.
        errored: usize,
        /// Records written by this run.
        total: usize,
        /// The errors grouped by cause, one line per cause with its count.
        summary: String,
    },
    /// The run was stopped by a signal after writing every record completed so far (exit code 128 + signal).
    #[error("interrupted by {}: {hint}", crate::interrupt::signal_name(*.signal))]
    Interrupted {
        /// The signal number (SIGINT 2, SIGTERM 15).
        signal: i32,
        /// How to resume.
        hint: String,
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
    /// A rerun recording (`--rerun`) could not be written.
    #[error("rerun recording {path}: {reason}")]
    Recording {
        /// The file.
        path: PathBuf,
        /// The recording stream's error.
        reason: String,
    },
}

/// What [`EvalError::Shape`] found where it expected something else.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Found {
    /// Nothing: the input is absent (a weight or optimiser moment not in the file).
    Missing,
    /// A count of whatever `expected` counts (values, bytes, frames).
    Count(usize),
    /// A tensor's dimensions.
    Dims(Vec<i64>),
    /// Several tensors' dimensions, in the order `expected` names them.
    DimsEach(Vec<Vec<i64>>),
    /// An image's size in pixels, with the bytes it carries when those are what is wrong.
    Image {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// Bytes of pixel data, when checked.
        bytes: Option<usize>,
    },
    /// A tokenizer's embedding rows and words per instruction.
    Tokenizer {
        /// Embedding table rows.
        rows: usize,
        /// Words per instruction.
        words: usize,
    },
}

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Found::Missing => f.write_str("nothing"),
            Found::Count(n) => write!(f, "{n}"),
            Found::Dims(d) => write!(f, "{d:?}"),
            Found::DimsEach(ds) => {
                for (i, d) in ds.iter().enumerate() {
                    if i > 0 {
                        f.write_str(" and ")?;
                    }
                    write!(f, "{d:?}")?;
                }
                Ok(())
            }
            Found::Image {
                width,
                height,
                bytes,
            } => {
                write!(f, "{width}×{height}")?;
                match bytes {
                    Some(b) => write!(f, " with {b} bytes"),
                    None => Ok(()),
                }
            }
            Found::Tokenizer { rows, words } => write!(f, "{rows} rows and {words} words"),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = EvalError> = std::result::Result<T, E>;

impl EvalError {
    /// This error as a policy's: a [`LoopError`] stays itself, anything else is boxed as `policy`'s backend
    /// error (its message kept whole).
    pub fn into_policy_error(self, policy: &'static str) -> LoopError {
        match self {
            EvalError::Loop(e) => e,
            EvalError::NonFinite { what, index } => LoopError::NonFinite { what, index },
            EvalError::MissingInput { policy, what } => LoopError::MissingInput {
                policy,
                what: what.to_string(),
            },
            EvalError::Unsupported { policy, what } => LoopError::Unsupported { policy, what },
            EvalError::Config { field, reason } => LoopError::Config { field, reason },
            EvalError::Hidden(e) => LoopError::Hidden(e),
            other => LoopError::Backend {
                policy,
                source: Box::new(other),
            },
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shape_error_says_what_it_found() {
        let shape = |got| {
            EvalError::Shape {
                what: "w".into(),
                expected: "e".into(),
                got,
            }
            .to_string()
        };
        assert_eq!(
            shape(Found::Missing),
            "shape mismatch in w: expected e, got nothing"
        );
        assert_eq!(
            shape(Found::Count(3)),
            "shape mismatch in w: expected e, got 3"
        );
        assert_eq!(
            shape(Found::Dims(vec![2, 3])),
            "shape mismatch in w: expected e, got [2, 3]"
        );
        assert_eq!(
            shape(Found::DimsEach(vec![vec![1, 16], vec![1, 8]])),
            "shape mismatch in w: expected e, got [1, 16] and [1, 8]"
        );
        let image = |bytes| Found::Image {
            width: 4,
            height: 2,
            bytes,
        };
        assert_eq!(image(None).to_string(), "4×2");
        assert_eq!(image(Some(20)).to_string(), "4×2 with 20 bytes");
        assert_eq!(
            Found::Tokenizer { rows: 9, words: 4 }.to_string(),
            "9 rows and 4 words"
        );
    }

    #[test]
    fn a_worker_error_names_the_worker_and_keeps_the_cause() {
        let e = EvalError::Worker {
            index: 2,
            source: Box::new(EvalError::Unsupported {
                policy: "P",
                what: "x".into(),
            }),
        };
        assert_eq!(e.to_string(), "worker 2 could not start: P cannot do x");
        let cause = std::error::Error::source(&e).map(ToString::to_string);
        assert_eq!(cause.as_deref(), Some("P cannot do x"));
    }
}
