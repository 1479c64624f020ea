//! A manifest as a file: [`Manifest::read_json`] (unknown fields refused, every episode checked),
//! [`Manifest::write_json`] (atomic) and [`Manifest::sha256_of_file`] (the identity results headers record).

use super::Manifest;
use crate::error::{Result, SimError};
use crate::perturb::{LayoutPerturb, Perturbation};
use crate::suite::NUM_INIT_STATES;
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::io::Write;
use std::ops::RangeInclusive;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Tells apart the temporary files of concurrent writes from one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

impl Manifest {
    /// Writes pretty JSON with a trailing newline to `path` (read it back with [`Manifest::read_json`]),
    /// creating missing parent folders. Atomic: the text goes to `.<name>.tmp-<pid>-<n>` beside `path` and is
    /// renamed over it, so a reader (or a crash) never sees half a manifest; on failure the temporary file is
    /// removed and the error is a [`SimError::Write`] naming `path`.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        let mut json = serde_json::to_string_pretty(self).map_err(|e| SimError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        json.push('\n');
        write_atomic(path, json.as_bytes())
    }

    /// Reads and checks a manifest. Refused, each with the file named: a field the format does not have
    /// (serde names it, with line and column), malformed JSON, a config whose `init_states` is not a range
    /// within 0…49, and an episode ([`SimError::ManifestEpisode`], naming its id, its entry and the field)
    /// whose id another episode has, whose category disagrees with its perturbation, whose perturbation is out of
    /// range, whose level is outside what its category draws (1…5 for camera, robot init, light and region
    /// shift; 1…10 severity for sensor noise; 1 for nominal, language, background and distractor) or
    /// disagrees with the perturbation's own level or severity, whose init state is outside the config's
    /// `init_states`, or whose seed is excluded or repeated. A LIBERO-plus episode (`liberoplus` set) must have
    /// perturbation `none`, and its variant's name must parse to the episode's task, category and level. A missing file is a [`SimError::Json`] saying so
    /// and how to make one.
    pub fn read_json(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                SimError::Json {
                    path: path.to_path_buf(),
                    message: "no such manifest file (write one with Manifest::write_json, e.g. \
                              `cargo run -p probeact-sim-libero --example manifest -- default OUT.json`)"
                        .into(),
                }
            } else {
                SimError::Io {
                    path: path.to_path_buf(),
                    source,
                }
            }
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| SimError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        m.check(path)?;
        Ok(m)
    }

    /// The lowercase hex sha256 of the file's bytes: the manifest's identity in a results header (two files
    /// with the same episodes but other bytes are other manifests; that is what makes a resume safe).
    pub fn sha256_of_file(path: &Path) -> Result<String> {
        let io = |source| SimError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut f = std::fs::File::open(path).map_err(io)?;
        let mut h = Sha256::new();
        std::io::copy(&mut f, &mut h).map_err(io)?;
        Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
    }

    /// The checks of [`Manifest::read_json`], errors naming `path`.
    pub(super) fn check(&self, path: &Path) -> Result<()> {
        let [lo, hi] = self.config.init_states;
        if lo >= hi || hi > NUM_INIT_STATES {
            return Err(SimError::Json {
                path: path.to_path_buf(),
                message: format!(
                    "config.init_states: [{lo}, {hi}) is not a non-empty range within [0, {NUM_INIT_STATES})"
                ),
            });
        }
        let mut seeds: HashMap<u64, usize> = HashMap::new(); // seed → id
        let mut ids: HashMap<usize, usize> = HashMap::new(); // id → entry
        for (i, e) in self.episodes.iter().enumerate() {
            let bad = |field: &str, message: String| SimError::ManifestEpisode {
                path: path.to_path_buf(),
                id: e.id,
                entry: i,
                task: format!("{}/{}", e.suite, e.task),
                field: field.to_string(),
                message,
            };
            // Records, shards, traces and `video --episode` find an episode by id; a subset of a manifest
            // keeps its ids, so they need not be positions, only unique.
            if let Some(j) = ids.insert(e.id, i) {
                return Err(bad(
                    "id",
                    format!("{} repeated (entry {j} has it too)", e.id),
                ));
            }
            if let Some(lp) = &e.liberoplus {
                // A LIBERO-plus variant: its name fixes task, category and level; nothing is drawn, except
                // the rule-drawn substitute of a variant whose assets are not installed.
                if e.perturbation != Perturbation::None
                    && (lp.exact || e.perturbation.category() != e.category)
                {
                    return Err(bad(
                        "perturbation",
                        "a LIBERO-plus variant's perturbation must be none, or a substitute of its own \
                         category when it is not exact"
                            .into(),
                    ));
                }
                lp.check(&e.task, e.category, e.level)
                    .map_err(|(field, message)| bad(field, message))?;
            } else if e.perturbation.category() != e.category {
                return Err(bad(
                    "category",
                    format!(
                        "{:?} but a {:?} perturbation",
                        e.category,
                        e.perturbation.category()
                    ),
                ));
            }
            match e.perturbation.validate() {
                Ok(()) => {}
                Err(SimError::Config { field, message }) => {
                    return Err(bad(&format!("perturbation.{field}"), message))
                }
                Err(other) => return Err(bad("perturbation", other.to_string())),
            }
            // A LIBERO-plus episode's level was checked against its variant above.
            if e.liberoplus.is_none() {
                let (range, own) = levels(&e.perturbation);
                if !range.contains(&e.level) {
                    return Err(bad(
                        "level",
                        format!(
                            "{} is not in {}..={} (what {:?} draws)",
                            e.level,
                            range.start(),
                            range.end(),
                            e.category
                        ),
                    ));
                }
                if let Some((what, own)) = own.filter(|(_, l)| *l != e.level) {
                    return Err(bad(
                        "level",
                        format!("{} but the perturbation's {what} is {own}", e.level),
                    ));
                }
            }
            if e.init_state < lo || e.init_state >= hi {
                return Err(bad(
                    "init_state",
                    format!(
                        "init state {} outside the manifest's init_states [{lo}, {hi})",
                        e.init_state
                    ),
                ));
            }
            if self.config.exclude_seeds.contains(&e.seed) {
                return Err(bad(
                    "seed",
                    format!(
                        "seed {} is in config.exclude_seeds (another split's)",
                        e.seed
                    ),
                ));
            }
            if let Some(other) = seeds.insert(e.seed, e.id) {
                return Err(bad(
                    "seed",
                    format!("seed {} repeated (episode {other} has it too)", e.seed),
                ));
            }
        }
        Ok(())
    }
}

/// The levels an episode of this perturbation can have, as the manifest's `draw` assigns them, and the
/// perturbation's own level or severity where it carries one (the episode's must equal it).
fn levels(p: &Perturbation) -> (RangeInclusive<u8>, Option<(&'static str, u8)>) {
    match p {
        Perturbation::None
        | Perturbation::Language { .. }
        | Perturbation::Background(_)
        | Perturbation::Layout(LayoutPerturb::Distractor { .. }) => (1..=1, None),
        Perturbation::Camera(_) | Perturbation::Light(_) => (1..=5, None),
        Perturbation::RobotInit(r) => (1..=5, Some(("level", r.level))),
        Perturbation::Layout(LayoutPerturb::RegionShift { level, .. }) => {
            (1..=5, Some(("level", *level)))
        }
        Perturbation::SensorNoise(n) => (1..=10, Some(("severity", n.severity))),
    }
}

/// `bytes` to `path` through a temporary file in the same folder and a rename (see
/// [`Manifest::write_json`]).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let err = |source| SimError::Write {
        path: path.to_path_buf(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path names no file",
        ))
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(err)?;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{n}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|e| {
        // Best effort: the temporary file may not exist (create failed); the write error is what matters.
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}
