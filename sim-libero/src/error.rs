//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in `sim-libero`: each variant says what and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file could not be written (or its folder created).
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An installed LIBERO or robosuite asset is missing.
    #[error("missing asset {path}: install the LIBERO data with `./setup.sh libero`")]
    MissingAsset {
        /// The path that was looked for.
        path: PathBuf,
    },
    /// A BDDL file is not well-formed (syntax).
    #[error("{file}:{line}:{col}: expected {expected}, found {found}")]
    BddlSyntax {
        /// The file (or `<string>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What the parser expected.
        expected: String,
        /// What it found.
        found: String,
    },
    /// A BDDL file is well-formed but says something this crate cannot use.
    #[error("{file}: {message}")]
    Bddl {
        /// The file (or `<string>`).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The suite task map could not be read.
    #[error("task map {path}: {message}")]
    TaskMap {
        /// The task map file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A suite name is not one of LIBERO's.
    #[error("unknown suite {name:?} (expected libero_spatial, libero_object, libero_goal, libero_10 or libero_90)")]
    UnknownSuite {
        /// The name given.
        name: String,
    },
    /// A task index or name does not exist in a suite.
    #[error("suite {suite} has no task {task:?} ({count} tasks)")]
    UnknownTask {
        /// The suite.
        suite: String,
        /// The index or name given.
        task: String,
        /// How many tasks the suite has.
        count: usize,
    },
    /// An init-state file is malformed.
    #[error("init states {path}: {message}")]
    InitStates {
        /// The `.npz` file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An init-state row does not fit the compiled model.
    #[error(
        "{origin}: init state width {found} does not match the model: 1 + nq {nq} + nv {nv} = {expected}"
    )]
    InitStateWidth {
        /// Where the row came from: the `.npz` file, or `set_state` for a state given directly.
        origin: String,
        /// Width of the row.
        found: usize,
        /// 1 + nq + nv.
        expected: usize,
        /// Model nq.
        nq: usize,
        /// Model nv.
        nv: usize,
    },
    /// An init-state index is out of range.
    #[error("init state {index} out of range ({count} rows)")]
    InitIndex {
        /// The index given.
        index: usize,
        /// Number of rows.
        count: usize,
    },
    /// An MJCF asset file is malformed or lacks something LIBERO relies on.
    #[error("MJCF {path}: {message}")]
    Xml {
        /// The XML file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A BDDL object category has no LIBERO object class.
    #[error("unknown object category {category:?} (instance {instance:?})")]
    UnknownCategory {
        /// The category.
        category: String,
        /// The instance that uses it.
        instance: String,
    },
    /// Scene composition failed (an inconsistency between the BDDL and the assets).
    #[error("scene composition: {message}")]
    Compose {
        /// What is wrong.
        message: String,
    },
    /// MuJoCo refused the composed model or a call failed.
    #[error("MuJoCo: {message}")]
    Mujoco {
        /// MuJoCo's message.
        message: String,
    },
    /// An action is malformed (wrong length or not finite).
    #[error("action {index}: {message}")]
    Action {
        /// Index of the offending component (or of the action in a list).
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// A name (object, fixture, site, body) does not exist in the scene.
    #[error("unknown {kind} {name:?}")]
    UnknownName {
        /// What kind of thing.
        kind: &'static str,
        /// The name given.
        name: String,
    },
    /// Rendering failed.
    #[error("rendering: {message}")]
    Render {
        /// What is wrong.
        message: String,
    },
    /// Building the scene a BDDL file describes failed on something the file names (an object category
    /// without a LIBERO class, a goal predicate this crate cannot evaluate, a name the scene lacks).
    #[error("{path}: {source}")]
    InBddl {
        /// The task's BDDL file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<SimError>,
    },
    /// A JSON input or output failed.
    #[error("JSON {path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's message.
        message: String,
    },
    /// An episode of a manifest file is out of range or inconsistent.
    #[error("manifest {path}: episode {id} (entry {entry}, {task}), field {field}: {message}")]
    ManifestEpisode {
        /// The manifest file.
        path: PathBuf,
        /// The episode's id.
        id: usize,
        /// Its position in the file's `episodes`, from 0.
        entry: usize,
        /// `suite/task`, for people.
        task: String,
        /// The episode's field that is wrong (`level`, `seed`, `perturbation.light.color`, ...).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A configuration value is invalid.
    #[error("config {field}: {message}")]
    Config {
        /// The field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

impl SimError {
    /// Names `bddl` in an error from building its scene, unless the error already names a file.
    pub(crate) fn in_bddl(self, bddl: &std::path::Path) -> Self {
        match self {
            Self::UnknownCategory { .. }
            | Self::Compose { .. }
            | Self::UnknownName { .. }
            | Self::Mujoco { .. } => Self::InBddl {
                path: bddl.to_path_buf(),
                source: Box::new(self),
            },
            // Parts of the arena name the problem, not the file.
            Self::Bddl { ref file, .. } if file.as_str() != bddl.display().to_string() => {
                Self::InBddl {
                    path: bddl.to_path_buf(),
                    source: Box::new(self),
                }
            }
            other => other,
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, SimError>;

/// An I/O error on an asset file: [`SimError::MissingAsset`] for a missing one, else [`SimError::Io`].
pub(crate) fn asset_error(path: &std::path::Path, source: std::io::Error) -> SimError {
    if source.kind() == std::io::ErrorKind::NotFound {
        SimError::MissingAsset {
            path: path.to_path_buf(),
        }
    } else {
        SimError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Reads a file to a string, mapping a missing file to [`SimError::MissingAsset`].
pub(crate) fn read_asset(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| asset_error(path, source))
}
