//! LIBERO init states: `<task>.pruned_init.npz`, array `states`, 50 rows of `[time, qpos(nq), qvel(nv)]`
//! (robosuite `sim.get_state().flatten()`).

use crate::error::{Result, SimError};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The init states of one task.
#[derive(Debug, Clone, PartialEq)]
pub struct InitStates {
    /// The file they came from.
    pub path: PathBuf,
    /// Row width (1 + nq + nv).
    pub width: usize,
    rows: Vec<f64>,
}

impl InitStates {
    /// Loads the `states` array of an `.npz` file (float64 or float32, 2-D, C order).
    pub fn load(path: &Path) -> Result<Self> {
        let bad = |message: String| SimError::InitStates {
            path: path.to_path_buf(),
            message,
        };
        if !path.is_file() {
            return Err(SimError::MissingAsset {
                path: path.to_path_buf(),
            });
        }
        let mut archive = npyz::npz::NpzArchive::open(path)
            .map_err(|e| bad(format!("not an npz archive: {e}")))?;
        if !archive.array_names().any(|n| n == "states") {
            return Err(bad("no array named `states`".into()));
        }
        // Read the member to its end, which is where the zip reader checks the CRC-32: npyz stops after the
        // bytes the header promises, so a flipped bit in the data would otherwise load as a different state.
        let mut bytes = Vec::new();
        archive
            .zip_archive()
            .by_name(&npyz::npz::file_name_from_array_name("states"))
            .map_err(|e| bad(format!("cannot read array `states`: {e}")))?
            .read_to_end(&mut bytes)
            .map_err(|e| bad(format!("array `states`: {e}")))?;
        let npy = npyz::NpyFile::new(bytes.as_slice())
            .map_err(|e| bad(format!("array `states` is not an npy array: {e}")))?;
        let shape = npy.shape().to_vec();
        if shape.len() != 2 {
            return Err(bad(format!("expected a 2-D array, found shape {shape:?}")));
        }
        if npy.order() != npyz::Order::C {
            return Err(bad("expected C (row-major) order".into()));
        }
        let ty = npy.dtype().descr().replace('\'', "");
        let rows: Vec<f64> = match ty.as_str() {
            "<f8" => npy.into_vec::<f64>().map_err(|e| bad(e.to_string()))?,
            "<f4" => npy
                .into_vec::<f32>()
                .map_err(|e| bad(e.to_string()))?
                .into_iter()
                .map(f64::from)
                .collect(),
            other => return Err(bad(format!("expected float64 data, found dtype {other}"))),
        };
        let width = usize::try_from(shape[1]).map_err(|e| bad(e.to_string()))?;
        Self::from_rows(path.to_path_buf(), width, rows)
    }

    /// Builds from a flat row-major buffer (checks for a whole number of rows and finite values).
    pub fn from_rows(path: PathBuf, width: usize, rows: Vec<f64>) -> Result<Self> {
        let bad = |message: String| SimError::InitStates {
            path: path.clone(),
            message,
        };
        if width == 0 || !rows.len().is_multiple_of(width) {
            return Err(bad(format!(
                "{} values do not make rows of width {width}",
                rows.len()
            )));
        }
        if let Some(i) = rows.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "non-finite value at row {}, column {}",
                i / width,
                i % width
            )));
        }
        Ok(Self { path, width, rows })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len() / self.width
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Row `index`.
    pub fn row(&self, index: usize) -> Result<&[f64]> {
        let count = self.len();
        if index >= count {
            return Err(SimError::InitIndex { index, count });
        }
        // index < count, so neither product overflows.
        Ok(&self.rows[index * self.width..(index + 1) * self.width])
    }

    /// Checks the width against a model's nq and nv.
    pub fn check_width(&self, nq: usize, nv: usize) -> Result<()> {
        let expected = 1 + nq + nv;
        if self.width == expected {
            Ok(())
        } else {
            Err(SimError::InitStateWidth {
                origin: self.path.display().to_string(),
                found: self.width,
                expected,
                nq,
                nv,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::paths::DataPaths;
    use crate::suite::{suite_tasks, Suite};

    #[test]
    fn real_files_have_the_documented_widths() {
        let paths = DataPaths::from_env();
        for (suite, width) in [
            (Suite::Spatial, 92),
            (Suite::Object, 110),
            (Suite::Goal, 79),
        ] {
            let t = &suite_tasks(&paths, suite).unwrap()[0];
            let s = InitStates::load(&t.init_path).unwrap();
            assert_eq!(s.width, width, "{suite}");
            assert_eq!(s.len(), 50);
            assert_eq!(s.row(49).unwrap().len(), width);
            assert!(matches!(
                s.row(50),
                Err(SimError::InitIndex {
                    index: 50,
                    count: 50
                })
            ));
        }
    }

    #[test]
    fn width_mismatch_is_a_clear_error() {
        let s = InitStates::from_rows("x.npz".into(), 4, vec![0.0; 8]).unwrap();
        let e = s.check_width(2, 2).unwrap_err().to_string();
        assert!(e.contains("width 4") && e.contains("= 5"), "{e}");
        assert!(InitStates::from_rows("x".into(), 3, vec![0.0; 8]).is_err());
        assert!(InitStates::from_rows("x".into(), 2, vec![0.0, f64::NAN]).is_err());
    }

    /// Regression: `row(index)` computed `index * width` before checking the index, which overflowed
    /// (a panic in debug builds) for an index near `usize::MAX`.
    #[test]
    fn regression_row_index_overflow_is_an_error() {
        let s = InitStates::from_rows("x.npz".into(), 4, vec![0.0; 8]).unwrap();
        for index in [2, usize::MAX / 4 + 1, usize::MAX] {
            assert!(matches!(
                s.row(index),
                Err(SimError::InitIndex { count: 2, .. })
            ));
        }
        let e = s.check_width(1, 1).unwrap_err().to_string();
        assert!(e.starts_with("x.npz: init state width 4"), "{e}");
    }

    /// Regression: a bit flipped inside the `states` array loaded as a different init state, because the
    /// zip member's CRC-32 was never checked (npyz reads only the bytes its header promises).
    #[test]
    fn regression_flipped_data_bit_is_a_checksum_error() {
        let paths = DataPaths::from_env();
        let t = &suite_tasks(&paths, Suite::Spatial).unwrap()[0];
        let mut bytes = std::fs::read(&t.init_path).unwrap();
        // Byte 3511 holds a mantissa bit of row 0's qpos[2] in this stored (uncompressed) member.
        bytes[3511] ^= 4;
        let dir = std::env::temp_dir().join(format!("simlib_npz_flip_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("flipped.npz");
        std::fs::write(&f, &bytes).unwrap();
        let e = InitStates::load(&f).unwrap_err().to_string();
        assert!(e.contains("flipped.npz") && e.contains("checksum"), "{e}");
    }

    #[test]
    fn missing_and_corrupt_files() {
        let e = InitStates::load(Path::new("/nonexistent/x.npz"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("setup.sh libero"), "{e}");
        let dir = std::env::temp_dir().join(format!("simlib_npz_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("bad.npz");
        std::fs::write(&f, b"not a zip").unwrap();
        assert!(matches!(
            InitStates::load(&f),
            Err(SimError::InitStates { .. })
        ));
    }
}
