//! Weight and probe files checked against the sha256 recorded beside them.
//!
//! `train-policy` and `train-probe` write `FILE.manifest.json` next to every file they save, with the file's
//! `sha256` and how it was made; the shipped files in `eval/weights/` have theirs. Every command that loads
//! such a file checks it first ([`verify`]): a file whose bytes differ from its manifest's sha256 (one flipped
//! bit in the weights, a probe whose recorded layer was edited) is an [`EvalError::Checksum`] naming both
//! files. A file without a manifest loads with a warning ([`Checked::Unrecorded`]); its sha256 still goes into
//! a results header, so a resumed run notices if it changes.

use std::io::Read;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::EvalError;

/// The manifest that records `path`'s checksum: `PATH.manifest.json`.
pub fn manifest_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".manifest.json");
    PathBuf::from(s)
}

/// Lowercase hex sha256 of the file's bytes.
///
/// # Errors
/// [`EvalError::Io`] naming the file.
pub fn sha256_file(path: &Path) -> Result<String, EvalError> {
    let io = |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

/// Lowercase hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// What [`verify`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Checked {
    /// The file's sha256 equals its manifest's.
    Verified,
    /// No manifest beside the file: nothing to check against.
    Unrecorded,
}

/// Checks `path` against its manifest and returns its sha256.
///
/// # Errors
/// [`EvalError::Io`] for an unreadable file; [`EvalError::Format`] naming the manifest when it is not JSON
/// or has no `sha256` string; [`EvalError::Checksum`] on a mismatch.
pub fn verify(path: &Path) -> Result<(String, Checked), EvalError> {
    let found = sha256_file(path)?;
    let manifest = manifest_path(path);
    let text = match std::fs::read_to_string(&manifest) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok((found, Checked::Unrecorded))
        }
        Err(source) => {
            return Err(EvalError::Io {
                path: manifest,
                source,
            })
        }
    };
    let format = |reason: String| EvalError::Format {
        path: manifest.clone(),
        reason,
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format(format!("not JSON: {e}")))?;
    let expected = v
        .get("sha256")
        .and_then(serde_json::Value::as_str)
        .ok_or_else(|| format("no \"sha256\" string".into()))?
        .to_ascii_lowercase();
    if expected != found {
        return Err(EvalError::Checksum {
            path: path.to_path_buf(),
            manifest,
            expected,
            found,
        });
    }
    Ok((found, Checked::Verified))
}

/// [`verify`], printing a warning on stderr (once per file and process) for a file without a manifest;
/// returns the sha256.
///
/// # Errors
/// As [`verify`].
pub fn verify_or_warn(path: &Path, what: &str) -> Result<String, EvalError> {
    static WARNED: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    let (sha, checked) = verify(path)?;
    let first = WARNED.lock().is_ok_and(|mut w| {
        let new = !w.iter().any(|p| p == path);
        if new {
            w.push(path.to_path_buf());
        }
        new
    });
    if checked == Checked::Unrecorded && first {
        eprintln!(
            "warning: {what} {} has no {} beside it: its integrity is not checked (sha256 {sha})",
            path.display(),
            manifest_path(path)
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        );
    }
    Ok(sha)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Regression (issue 16): one flipped bit in a weight file loaded and ran silently; the sha256 in its
    /// manifest was never checked.
    #[test]
    fn regression_a_flipped_bit_in_a_weight_file_is_a_checksum_error_naming_it() {
        let d = std::env::temp_dir().join(format!("probeact-checksum-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let w = d.join("w.safetensors");
        std::fs::write(&w, b"weights and more weights").unwrap();
        assert_eq!(verify(&w).unwrap().1, Checked::Unrecorded);
        let sha = sha256_file(&w).unwrap();
        std::fs::write(
            manifest_path(&w),
            serde_json::json!({ "sha256": sha }).to_string(),
        )
        .unwrap();
        assert_eq!(verify(&w).unwrap(), (sha.clone(), Checked::Verified));
        let mut bytes = std::fs::read(&w).unwrap();
        bytes[3] ^= 0x10;
        std::fs::write(&w, &bytes).unwrap();
        let e = verify(&w).unwrap_err().to_string();
        assert!(
            e.contains("w.safetensors")
                && e.contains("w.safetensors.manifest.json")
                && e.contains(&sha),
            "{e}"
        );
        std::fs::write(manifest_path(&w), "{}").unwrap();
        assert!(verify(&w).unwrap_err().to_string().contains("sha256"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn sha256_of_a_known_string() {
        let d = std::env::temp_dir().join(format!("probeact-checksum-abc-{}", std::process::id()));
        std::fs::write(&d, b"abc").unwrap();
        assert_eq!(
            sha256_file(&d).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        let _ = std::fs::remove_file(&d);
    }
}
