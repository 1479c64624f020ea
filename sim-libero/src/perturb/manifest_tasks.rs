//! [`Manifest::check_tasks`]: every episode's task exists in the installed LIBERO data.
//!
//! [`Manifest::read_json`] checks a manifest against itself (ids, seeds, ranges); whether its tasks exist
//! depends on the data a machine has installed, so it is a separate check, run before any episode starts.
//! Without it a typo in a task name surfaces only as each of its episodes failing to build a scene.

use super::Manifest;
use crate::error::{Result, SimError};
use crate::paths::DataPaths;
use crate::suite::{find_task, Suite};
use std::collections::HashSet;
use std::path::Path;

impl Manifest {
    /// Checks that every episode names a task of its suite (by index or name, as [`find_task`] reads it) in
    /// the data under `paths`. `path` names the manifest in the error, which is a [`SimError::Json`] giving
    /// the first bad episode's index and what the suite has; an unreadable task map is its own error.
    pub fn check_tasks(&self, paths: &DataPaths, path: &Path) -> Result<()> {
        let mut seen: HashSet<(Suite, &str)> = HashSet::new();
        for (i, e) in self.episodes.iter().enumerate() {
            if !seen.insert((e.suite, e.task.as_str())) {
                continue;
            }
            match find_task(paths, e.suite, &e.task) {
                Ok(_) => {}
                Err(err @ SimError::UnknownTask { .. }) => {
                    return Err(SimError::Json {
                        path: path.to_path_buf(),
                        message: format!("episode {i}: {err}"),
                    })
                }
                Err(other) => return Err(other),
            }
        }
        Ok(())
    }
}
