//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate. Bad input (shapes, NaN, malformed files) is reported here,
/// never by a panic.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProbeError {
    /// A tensor, vector or file had a different shape or length than required.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    Shape {
        /// What was being checked (for example `"pca.components"`).
        what: String,
        /// The required shape, in words or as a list.
        expected: String,
        /// The shape that was found.
        got: String,
    },
    /// A value was NaN or infinite where a finite number is required.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input held the value.
        what: String,
        /// Flat index of the first offending element.
        index: usize,
    },
    /// A configuration value is out of its valid range.
    #[error("invalid config `{field}`: {reason}")]
    Config {
        /// The offending field.
        field: String,
        /// Why the value is rejected.
        reason: String,
    },
    /// A hidden state's token layout does not support the requested pooling.
    #[error("hidden-state layout cannot be pooled as {pooling}: {reason}")]
    Layout {
        /// The pooling that was asked for.
        pooling: String,
        /// What is missing or inconsistent.
        reason: String,
    },
    /// A file (probe or dataset) is malformed, truncated, or of an unsupported version.
    #[error("malformed file {path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong and, where known, at which byte offset or record.
        reason: String,
    },
    /// An I/O error on a file.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An error raised by libtorch (through `tch`). Only the `torch` feature raises it; the variant exists
    /// either way so that matching on it does not depend on which crate turned the feature on.
    #[error("libtorch error in {context}: {source}")]
    Torch {
        /// What the crate was doing.
        context: String,
        /// The underlying error: a `tch::TchError` (`downcast_ref::<tch::TchError>()` recovers it).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// The PCA was asked for more components than the data have independent directions (identical or
    /// collinear rows: every frame the same, or a few distinct instructions' language features).
    #[error(
        "pca: the {rows}×{dim} data have numerical rank {rank}, fewer than n_components {n_components} \
         (ask for at most {rank} components)"
    )]
    Rank {
        /// Rows of the data.
        rows: usize,
        /// Row width.
        dim: usize,
        /// Singular values above the tolerance (see [`crate::pca::Pca::fit`]).
        rank: usize,
        /// Components asked for.
        n_components: usize,
    },
    /// There was no data where some was needed (an empty dataset, an empty validation split).
    #[error("no data: {what}")]
    Empty {
        /// What was empty.
        what: String,
    },
}

impl ProbeError {
    /// A [`ProbeError::Shape`] from anything printable.
    pub(crate) fn shape(
        what: impl Into<String>,
        expected: impl ToString,
        got: impl ToString,
    ) -> Self {
        Self::Shape {
            what: what.into(),
            expected: expected.to_string(),
            got: got.to_string(),
        }
    }

    /// A [`ProbeError::Config`].
    pub(crate) fn config(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Config {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// A [`ProbeError::Format`].
    pub(crate) fn format(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Self::Format {
            path: path.into(),
            reason: reason.into(),
        }
    }

    /// A [`ProbeError::Io`].
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}

#[cfg(feature = "torch")]
impl From<tch::TchError> for ProbeError {
    /// Plain `?` on a libtorch call; prefer `TorchContext::ctx` where the operation needs naming.
    fn from(source: tch::TchError) -> Self {
        Self::Torch {
            context: "tensor operation".into(),
            source: Box::new(source),
        }
    }
}

/// Attaches a context string to a `tch` result.
#[cfg(feature = "torch")]
pub(crate) trait TorchContext<T> {
    /// Maps a [`tch::TchError`] into [`ProbeError::Torch`] naming `context`.
    fn ctx(self, context: &str) -> Result<T, ProbeError>;
}

#[cfg(feature = "torch")]
impl<T> TorchContext<T> for Result<T, tch::TchError> {
    fn ctx(self, context: &str) -> Result<T, ProbeError> {
        self.map_err(|source| ProbeError::Torch {
            context: context.to_string(),
            source: Box::new(source),
        })
    }
}

/// Returns the first non-finite element of `values` as an error naming `what`.
pub(crate) fn check_finite(what: &str, values: &[f32]) -> Result<(), ProbeError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ProbeError::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}
