//! Outputs that appear whole or not at all.
//!
//! Every file a command writes in one go (a merged results file, a report's tables and plot, a trace, a
//! video, a manifest of trained weights) is written to a temporary name in the destination's folder
//! (`.NAME.tmp-PID-N`) and renamed over the destination only once complete and synced; a failure, an error
//! return or a panic in between removes the temporary file, so a failed command leaves nothing new behind
//! and never a half-written file under the real name. A results file that `eval` appends to is the one
//! exception (it is the resume state; see [`crate::benchmark::jsonl`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::EvalError;

static COUNTER: AtomicUsize = AtomicUsize::new(0);

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> EvalError + '_ {
    move |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The folder `path` is in (`.` for a bare file name).
fn parent(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Removes a temporary file when dropped, unless disarmed.
#[derive(Debug)]
struct TmpGuard(Option<PathBuf>);

impl Drop for TmpGuard {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// A file being written under a temporary name; [`commit`](AtomicFile::commit) renames it into place.
/// Dropped uncommitted, it removes itself.
#[derive(Debug)]
pub struct AtomicFile {
    dest: PathBuf,
    tmp: PathBuf,
    file: BufWriter<File>,
    guard: TmpGuard,
}

impl AtomicFile {
    /// Starts writing `dest` (its folder is created if missing).
    ///
    /// # Errors
    /// [`EvalError::Io`] naming the folder or the temporary file.
    pub fn create(dest: &Path) -> Result<Self, EvalError> {
        let dir = parent(dest);
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let name = dest
            .file_name()
            .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
        let tmp = dir.join(format!(
            ".{name}.tmp-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let file = File::create(&tmp).map_err(io(dest))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            guard: TmpGuard(Some(tmp.clone())),
            tmp,
            file: BufWriter::new(file),
        })
    }

    /// The writer of the temporary file.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        &mut self.file
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Writes `bytes`.
    ///
    /// # Errors
    /// [`EvalError::Io`] naming the destination.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), EvalError> {
        self.file.write_all(bytes).map_err(io(&self.dest))
    }

    /// Flushes, syncs and renames the file into place (replacing what was there).
    ///
    /// # Errors
    /// [`EvalError::Io`] naming the destination; the temporary file is removed.
    pub fn commit(self) -> Result<(), EvalError> {
        let Self {
            dest,
            tmp,
            file,
            mut guard,
        } = self;
        let file = file.into_inner().map_err(|e| EvalError::Io {
            path: dest.clone(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(io(&dest))?;
        drop(file);
        std::fs::rename(&tmp, &dest).map_err(io(&dest))?;
        guard.0 = None;
        Ok(())
    }
}

/// Writes `bytes` to `path` atomically.
///
/// # Errors
/// [`EvalError::Io`] naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

/// Runs `save` on a temporary path beside `dest` (for writers that take a path, such as safetensors'), then
/// renames the result into place; on an error the temporary file is removed and `dest` is untouched.
///
/// # Errors
/// `save`'s error; [`EvalError::Io`] naming `dest` when the rename fails.
pub fn save_atomic(
    dest: &Path,
    save: impl FnOnce(&Path) -> Result<(), EvalError>,
) -> Result<(), EvalError> {
    let f = AtomicFile::create(dest)?;
    let AtomicFile {
        dest,
        tmp,
        file,
        mut guard,
    } = f;
    drop(file);
    save(&tmp)?;
    std::fs::rename(&tmp, &dest).map_err(io(&dest))?;
    guard.0 = None;
    Ok(())
}

/// Checks, before any work, that files can be created in `dir` (creating it if missing): a run must not
/// discover an unwritable output after its first episode.
///
/// # Errors
/// [`EvalError::Io`] naming the folder.
pub fn check_writable_dir(dir: &Path) -> Result<(), EvalError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let probe = dir.join(format!(".probeact-write-check-{}", std::process::id()));
    File::create(&probe).map_err(io(dir))?;
    std::fs::remove_file(&probe).map_err(io(dir))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("probeact-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_committed_file_appears_whole_and_an_abandoned_one_leaves_nothing() {
        let d = tmp_dir("commit");
        let p = d.join("sub/out.txt");
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"hello").unwrap();
        assert!(!p.exists(), "not under the real name before commit");
        f.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"hello");
        let mut g = AtomicFile::create(&p).unwrap();
        g.write_all(b"half").unwrap();
        drop(g);
        assert_eq!(std::fs::read(&p).unwrap(), b"hello", "old content kept");
        assert_eq!(entries(&d.join("sub")), vec!["out.txt".to_string()]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_unwritable_folder_is_found_before_any_work() {
        let d = tmp_dir("unwritable");
        std::fs::create_dir_all(&d).unwrap();
        let file = d.join("a-file");
        std::fs::write(&file, "x").unwrap();
        // A folder below a regular file cannot be created.
        let e = check_writable_dir(&file.join("traces")).unwrap_err();
        assert!(e.to_string().contains("a-file"), "{e}");
        check_writable_dir(&d.join("ok")).unwrap();
        assert!(
            entries(&d.join("ok")).is_empty(),
            "the check leaves nothing"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
