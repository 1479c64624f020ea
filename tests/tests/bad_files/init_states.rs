//! LIBERO init states (`<task>.pruned_init.npz`, array `states`): truncated and bit-flipped archives,
//! arrays of the wrong dtype, rank or name, non-finite values, rows that do not fit the model.

use super::{cuts, flipped, flips, names, scratch};
use npyz::WriterBuilder;
use probeact_sim_libero::{find_task, DataPaths, InitStates, SimError, Suite};
use std::path::{Path, PathBuf};

fn original() -> (PathBuf, Vec<u8>) {
    let t = find_task(&DataPaths::from_env(), Suite::Spatial, "0").unwrap();
    let bytes = std::fs::read(&t.init_path).unwrap();
    (t.init_path, bytes)
}

fn load_bytes(dir: &Path, name: &str, bytes: &[u8]) -> (Result<InitStates, SimError>, PathBuf) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    (InitStates::load(&path), path)
}

#[test]
fn truncated_archives_name_the_file() {
    let dir = scratch("npz_truncated");
    let (_, bytes) = original();
    // A zip's central directory sits at the end, so every cut loses it.
    for cut in cuts(bytes.len(), 30) {
        let (r, path) = load_bytes(&dir, &format!("cut_{cut}.npz"), &bytes[..cut]);
        let e = r.expect_err("a truncated archive loaded");
        assert!(matches!(e, SimError::InitStates { .. }), "cut {cut}: {e:?}");
        names(&e, &path, &["not an npz archive"]);
    }
}

/// A flipped bit is an error naming the file (the zip's CRC-32 covers the array), or, where it lands in
/// bytes nothing reads (a timestamp, a comment), the same rows as the original: never different rows.
#[test]
fn bit_flips_are_errors_or_harmless() {
    let dir = scratch("npz_flips");
    let (orig_path, bytes) = original();
    let good = InitStates::load(&orig_path).unwrap();
    let (mut errors, mut harmless) = (0, 0);
    for (k, (at, bit)) in flips(0..bytes.len(), 200, 7).into_iter().enumerate() {
        let (r, path) = load_bytes(&dir, &format!("flip_{k}.npz"), &flipped(&bytes, at, bit));
        match r {
            Err(e) => {
                names(&e, &path, &[]);
                errors += 1;
            }
            Ok(s) => {
                assert_eq!(s.width, good.width, "byte {at} bit {bit}");
                for i in 0..good.len() {
                    assert_eq!(
                        s.row(i).unwrap(),
                        good.row(i).unwrap(),
                        "byte {at} bit {bit}"
                    );
                }
                harmless += 1;
            }
        }
    }
    eprintln!("npz flips: {errors} errors, {harmless} harmless");
    assert!(errors > 150, "{errors} errors, {harmless} harmless");
}

/// An archive holding `arrays` (name, shape, values) of element type `T`.
fn npz<T: npyz::AutoSerialize + Copy>(path: &Path, arrays: &[(&str, &[u64], &[T])]) {
    let mut w = npyz::npz::NpzWriter::create(path).unwrap();
    for (name, shape, values) in arrays {
        let mut a = w
            .array::<T>(name, Default::default())
            .unwrap()
            .default_dtype()
            .shape(shape)
            .begin_nd()
            .unwrap();
        a.extend(values.iter().copied()).unwrap();
        a.finish().unwrap();
    }
}

#[test]
fn wrong_arrays_name_the_file_and_what_is_wrong() {
    let dir = scratch("npz_arrays");
    let p = dir.join("int.npz");
    npz::<i64>(&p, &[("states", &[2, 3], &[0, 1, 2, 3, 4, 5])]);
    names(
        &InitStates::load(&p).unwrap_err(),
        &p,
        &["expected float64", "<i8"],
    );
    let p = dir.join("flat.npz");
    npz::<f64>(&p, &[("states", &[6], &[0.0; 6])]);
    names(&InitStates::load(&p).unwrap_err(), &p, &["2-D", "[6]"]);
    let p = dir.join("renamed.npz");
    npz::<f64>(&p, &[("init_states", &[2, 3], &[0.0; 6])]);
    names(
        &InitStates::load(&p).unwrap_err(),
        &p,
        &["no array named `states`"],
    );
    let p = dir.join("nan.npz");
    npz::<f64>(
        &p,
        &[("states", &[2, 3], &[0.0, 1.0, 2.0, 3.0, f64::NAN, 5.0])],
    );
    names(
        &InitStates::load(&p).unwrap_err(),
        &p,
        &["non-finite", "row 1, column 1"],
    );
    let p = dir.join("empty.npz");
    npz::<f64>(&p, &[("states", &[0, 3], &[])]);
    let s = InitStates::load(&p).unwrap();
    let e = s.row(0).unwrap_err().to_string();
    assert_eq!(e, "init state 0 out of range (0 rows)");
}

/// Regression: a row width that does not fit the model said `init state width 92 does not match the model`
/// without the file.
#[test]
fn regression_init_width_mismatch_names_the_file() {
    let (path, _) = original();
    let s = InitStates::load(&path).unwrap();
    // The goal suite's model (nq 41, nv 37) cannot take a spatial row.
    let e = s.check_width(41, 37).unwrap_err();
    names(&e, &path, &["width 92", "= 79"]);
}
