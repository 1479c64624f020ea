//! The results file: one JSON record per line, appended as episodes finish, resumable after a crash.
//!
//! Each record is serialised first and written with one `write_all` on a file opened for appending, then
//! flushed and `sync_data`ed, so a kill leaves at worst one torn *last* line. [`Results::open`] repairs that
//! (truncates the file back to its last newline), reads every complete record, and reports the keys already
//! done, so rerunning the same command runs only what is missing: nothing lost, nothing duplicated.

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Serialize};

use crate::error::EvalError;

/// An open results file.
#[derive(Debug)]
pub struct Results {
    path: PathBuf,
    file: File,
}

impl Results {
    /// Opens (or creates) `path`, repairs a torn last line, and returns the complete records already there.
    ///
    /// # Errors
    /// [`EvalError::Io`] on I/O failure; [`EvalError::Format`] naming the line of a complete line that is not
    /// a valid record (a file that is not ours: nothing is overwritten).
    pub fn open<T: DeserializeOwned>(path: &Path) -> Result<(Self, Vec<T>), EvalError> {
        let io = |source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(io)?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io)?;
        let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if complete < bytes.len() {
            // A torn last line from a killed writer: drop it (its episode is rerun).
            file.set_len(complete as u64).map_err(io)?;
        }
        let text = std::str::from_utf8(&bytes[..complete]).map_err(|e| EvalError::Format {
            path: path.to_path_buf(),
            reason: format!("not UTF-8: {e}"),
        })?;
        let mut records = Vec::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            records.push(serde_json::from_str(line).map_err(|e| EvalError::Format {
                path: path.to_path_buf(),
                reason: format!("line {}: {e}", i + 1),
            })?);
        }
        Ok((
            Self {
                path: path.to_path_buf(),
                file,
            },
            records,
        ))
    }

    /// Appends one record as one line, durably.
    ///
    /// # Errors
    /// [`EvalError::Io`]; [`EvalError::Format`] if the record cannot be serialised (nothing is written).
    pub fn append<T: Serialize>(&mut self, record: &T) -> Result<(), EvalError> {
        let mut line = serde_json::to_string(record).map_err(|e| EvalError::Format {
            path: self.path.clone(),
            reason: format!("cannot serialise a record: {e}"),
        })?;
        line.push('\n');
        let io = |source| EvalError::Io {
            path: self.path.clone(),
            source,
        };
        self.file.write_all(line.as_bytes()).map_err(io)?;
        self.file.flush().map_err(io)?;
        self.file.sync_data().map_err(io)
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Keys that occur more than once in `keys`.
pub fn duplicates<K: Ord + Clone>(keys: impl IntoIterator<Item = K>) -> Vec<K> {
    let mut seen = BTreeSet::new();
    let mut dup = BTreeSet::new();
    for k in keys {
        if !seen.insert(k.clone()) {
            dup.insert(k);
        }
    }
    dup.into_iter().collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_torn_last_line_is_dropped_and_appends_continue_cleanly() {
        let dir = std::env::temp_dir().join(format!("probeact-jsonl-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let p = dir.join("r.jsonl");
        {
            let (mut r, old) = Results::open::<u32>(&p).unwrap();
            assert!(old.is_empty());
            r.append(&1u32).unwrap();
            r.append(&2u32).unwrap();
        }
        // Simulate a kill mid-write.
        let mut f = OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"3").unwrap();
        drop(f);
        let (mut r, old) = Results::open::<u32>(&p).unwrap();
        assert_eq!(old, vec![1, 2]);
        r.append(&4u32).unwrap();
        let (_, all) = Results::open::<u32>(&p).unwrap();
        assert_eq!(all, vec![1, 2, 4]);
        std::fs::write(&p, "1\nnot json\n").unwrap();
        let e = Results::open::<u32>(&p).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn duplicates_are_found() {
        assert_eq!(duplicates([1, 2, 1, 3, 2, 1]), vec![1, 2]);
    }
}
