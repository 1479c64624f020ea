//! The results file: a [`ResultsHeader`] line, then one JSON record per line, appended as episodes finish,
//! resumable after a crash.
//!
//! - **Only ours is touched.** [`Results::open_run`] reads an existing file completely before changing
//!   anything: its first line must be a results header whose fingerprint equals the run's
//!   ([`Fingerprint::diff`](super::header::Fingerprint::diff) names what differs otherwise), and every
//!   complete line must be a record. A file that fails any of this is left byte for byte as it was.
//! - **Nothing before the first record.** A new file is created when the first record is appended (header
//!   and record together), so a command that fails before any episode finished leaves no file.
//! - **Durable appends.** Each record is serialised first and written with one `write_all` on a file opened
//!   for appending, then flushed and `sync_data`ed, so a kill leaves at worst one torn *last* line, which the
//!   next open drops (saying so on stderr; its episode reruns).
//! - **Retries.** Records the caller marks as not final (errored episodes) are removed on open, by an atomic
//!   rewrite, so their episodes run again.

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{de::DeserializeOwned, Serialize};

use super::header::{ResultsHeader, RESULTS_FORMAT};
use crate::error::EvalError;

/// A results file read whole: its header (absent in files written before headers existed) and records.
#[derive(Debug, Clone)]
pub struct ResultsFile<T> {
    /// The header line.
    pub header: Option<ResultsHeader>,
    /// The records, in file order.
    pub records: Vec<T>,
    /// Bytes after the last newline (a torn last line), not parsed.
    pub torn_bytes: usize,
}

fn format_err(path: &Path, reason: String) -> EvalError {
    EvalError::Format {
        path: path.to_path_buf(),
        reason,
    }
}

/// Whether `line` is meant as a results header (a JSON object with the `probeact_results` key).
fn is_header_line(line: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(line)
        .ok()
        .and_then(|v| v.get("probeact_results").cloned())
        .is_some()
}

/// Parses `bytes` (the contents of `path`).
///
/// # Errors
/// [`EvalError::Format`] naming the file and line: not UTF-8, a header of another format version, a complete
/// line that is not a record.
pub fn parse<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<ResultsFile<T>, EvalError> {
    let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let text = std::str::from_utf8(&bytes[..complete])
        .map_err(|e| format_err(path, format!("not UTF-8: {e}")))?;
    let mut header = None;
    let mut records = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        if i == 0 && is_header_line(line) {
            let h: ResultsHeader = serde_json::from_str(line)
                .map_err(|e| format_err(path, format!("line 1 (the results header): {e}")))?;
            if h.probeact_results != RESULTS_FORMAT {
                return Err(format_err(
                    path,
                    format!(
                        "results format {} (this probeact reads {RESULTS_FORMAT})",
                        h.probeact_results
                    ),
                ));
            }
            header = Some(h);
            continue;
        }
        records.push(
            serde_json::from_str(line)
                .map_err(|e| format_err(path, format!("line {}: {e}", i + 1)))?,
        );
    }
    Ok(ResultsFile {
        header,
        records,
        torn_bytes: bytes.len() - complete,
    })
}

/// Reads a results file without changing it (a report reads its inputs; it never repairs them).
///
/// # Errors
/// [`EvalError::Io`] naming the file; as [`parse`]; a torn last line is an [`EvalError::Format`] saying how to
/// repair it.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<ResultsFile<T>, EvalError> {
    let bytes = std::fs::read(path).map_err(|source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let f = parse(path, &bytes)?;
    if f.torn_bytes > 0 {
        return Err(format_err(
            path,
            format!(
                "a torn last line ({} bytes after the last newline): rerun the same `probeact eval` to repair and finish it",
                f.torn_bytes
            ),
        ));
    }
    Ok(f)
}

/// An open results file.
#[derive(Debug)]
pub struct Results {
    path: PathBuf,
    /// `None` until the first append of a new file.
    file: Option<File>,
    /// The header line a new file starts with.
    header_line: String,
}

/// What [`Results::open_run`] found.
#[derive(Debug)]
pub struct Opened<T> {
    /// The file, ready for appends.
    pub results: Results,
    /// The final records already there (kept).
    pub records: Vec<T>,
    /// Records removed so their episodes run again (errored ones).
    pub retried: Vec<T>,
    /// Bytes of a torn last line that were dropped.
    pub repaired_bytes: usize,
    /// The existing header's code version, when it differs from this build's (a warning, not a refusal).
    pub other_code: Option<String>,
}

impl Results {
    /// Opens `path` for the run described by `header`: a new file (created at the first append), or an
    /// existing results file of this same run, resumed. `keep` says which records are final; the others are
    /// removed (their episodes rerun).
    ///
    /// # Errors
    /// [`EvalError::OtherRun`] naming the differing fingerprint fields; [`EvalError::Format`] for a file
    /// that is not a results file (no header: written by something else, or before headers existed; a
    /// malformed line); [`EvalError::Io`]. In every error case the file is left as it was.
    pub fn open_run<T: DeserializeOwned + Serialize>(
        path: &Path,
        header: &ResultsHeader,
        keep: impl Fn(&T) -> bool,
    ) -> Result<Opened<T>, EvalError> {
        let io = |source| EvalError::Io {
            path: path.to_path_buf(),
            source,
        };
        let header_line = serde_json::to_string(header)
            .map_err(|e| format_err(path, format!("cannot serialise the header: {e}")))?;
        let mut results = Results {
            path: path.to_path_buf(),
            file: None,
            header_line,
        };
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(io(e)),
        };
        if bytes.is_empty() {
            // No file, or an empty one: a new run. (An empty file holds nothing to lose.)
            return Ok(Opened {
                results,
                records: Vec::new(),
                retried: Vec::new(),
                repaired_bytes: 0,
                other_code: None,
            });
        }
        if !starts_with_header(&bytes) {
            return Err(format_err(
                path,
                "exists and is not a probeact results file (its first line is not a results header); \
                 nothing was changed: choose another --out"
                    .into(),
            ));
        }
        let file = parse::<T>(path, &bytes)?;
        let Some(theirs) = &file.header else {
            // Only a torn header line, no complete line: a run killed while writing its first record.
            // Nothing in it can be checked or lost; the first append starts the file afresh.
            return Ok(Opened {
                results,
                records: Vec::new(),
                retried: Vec::new(),
                repaired_bytes: file.torn_bytes,
                other_code: None,
            });
        };
        let fields = theirs.fingerprint.diff(&header.fingerprint, &[]);
        if !fields.is_empty() {
            return Err(EvalError::OtherRun {
                path: path.to_path_buf(),
                fields,
            });
        }
        let other_code = (theirs.code != header.code).then(|| theirs.code.clone());
        let (records, retried): (Vec<T>, Vec<T>) = file.records.into_iter().partition(|r| keep(r));
        if !retried.is_empty() {
            // Rewrite without them: the existing header (the run's identity) and the final records.
            let mut f = crate::output::AtomicFile::create(path)?;
            let mut text = serde_json::to_string(theirs)
                .map_err(|e| format_err(path, format!("cannot serialise the header: {e}")))?;
            text.push('\n');
            for r in &records {
                text += &serde_json::to_string(r)
                    .map_err(|e| format_err(path, format!("cannot serialise a record: {e}")))?;
                text.push('\n');
            }
            f.write_all(text.as_bytes())?;
            f.commit()?;
        } else if file.torn_bytes > 0 {
            let f = OpenOptions::new().write(true).open(path).map_err(io)?;
            f.set_len((bytes.len() - file.torn_bytes) as u64)
                .map_err(io)?;
        }
        results.file = Some(OpenOptions::new().append(true).open(path).map_err(io)?);
        Ok(Opened {
            results,
            records,
            retried,
            repaired_bytes: file.torn_bytes,
            other_code,
        })
    }

    /// Appends one record as one line, durably (a new file's header first).
    ///
    /// # Errors
    /// [`EvalError::Io`]; [`EvalError::Format`] if the record cannot be serialised (nothing is written).
    pub fn append<T: Serialize>(&mut self, record: &T) -> Result<(), EvalError> {
        let mut line = serde_json::to_string(record)
            .map_err(|e| format_err(&self.path, format!("cannot serialise a record: {e}")))?;
        line.push('\n');
        let io = |source| EvalError::Io {
            path: self.path.clone(),
            source,
        };
        let file = match &mut self.file {
            Some(f) => f,
            None => {
                if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(io)?;
                }
                // `truncate` only ever meets the empty file `open_run` accepted as new.
                let f = OpenOptions::new()
                    .write(true)
                    .create(true)
                    .truncate(true)
                    .open(&self.path)
                    .map_err(io)?;
                line = format!("{}\n{line}", self.header_line);
                self.file.insert(f)
            }
        };
        file.write_all(line.as_bytes()).map_err(io)?;
        file.flush().map_err(io)?;
        file.sync_data().map_err(io)
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the file exists yet (a new run creates it at its first record).
    pub fn created(&self) -> bool {
        self.file.is_some()
    }
}

/// Whether the bytes' first line is a results header: a complete line that parses as one, or a torn first
/// line (no newline) that begins as [`Results::append`] writes one.
fn starts_with_header(bytes: &[u8]) -> bool {
    match bytes.iter().position(|&b| b == b'\n') {
        Some(end) => std::str::from_utf8(&bytes[..end]).is_ok_and(is_header_line),
        None => bytes.starts_with(b"{\"probeact_results\":"),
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
mod tests;
