//! Bad files (issue 9): every reader of a user-supplied file, fed truncated, corrupted or inconsistent
//! input, returns an `Err` whose message names the file and says what is wrong: never a panic, never a
//! silent load of something else.
//!
//! | module | files | readers |
//! |---|---|---|
//! | `bddl` | LIBERO BDDL problems | `Problem::from_file`, `Env::new` (scene building) |
//! | `init_states` | `<task>.pruned_init.npz` | `InitStates::load`, `InitStates::check_width` |
//! | `weights` | probe and BcPolicy safetensors | `TrainedProbe::load`, `BcPolicy::load` |
//! | `config` | intervention TOML, benchmark manifest JSON | `InterventionConfig::load` (what `probeact config --check` and `eval --config` call), `Manifest::read_json`, `Manifest::check_tasks` |
//!
//! The checks of each error's variant and fields live beside the readers (sim-libero `bddl/tests.rs`,
//! `sexpr.rs`, `init_states.rs` and `tests/errors.rs`; probe `tests/probe_file.rs`; eval `policy/bc/tests.rs`
//! and `intervention/config.rs`; sim-libero `perturb/manifest/tests.rs`). This file asserts what a user
//! reads: the path and the problem in the message, for every kind of damage, including truncation at many
//! points and single bit flips. Needs the LIBERO data of `./setup.sh`; about 8 s here once built.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod bddl;
mod config;
mod init_states;
mod weights;

use std::fmt::Display;
use std::path::{Path, PathBuf};

/// A fresh, empty scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("bad_files")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Asserts that `e`'s message names `path` and contains each of `words`; returns the message.
pub fn names(e: &impl Display, path: &Path, words: &[&str]) -> String {
    let text = e.to_string();
    let shown = path.display().to_string();
    assert!(
        text.contains(&shown),
        "the message does not name {shown}: {text}"
    );
    for w in words {
        assert!(text.contains(w), "the message lacks {w:?}: {text}");
    }
    text
}

/// Where to cut a file of `len` bytes: nothing left, inside a length prefix, inside a header, and
/// through the body (a copy interrupted, a disk full).
pub fn cuts(len: usize, header: usize) -> Vec<usize> {
    let mut c = vec![
        0,
        1,
        4,
        7,
        header / 2,
        header,
        header + 1,
        len / 3,
        len / 2,
        len - 1,
    ];
    c.retain(|&n| n < len);
    c.sort_unstable();
    c.dedup();
    c
}

/// Deterministic positions for bit flips (SplitMix64), `n` of them over `range`, with the bit to flip.
pub fn flips(range: std::ops::Range<usize>, n: usize, seed: u64) -> Vec<(usize, u8)> {
    let mut state = seed;
    (0..n)
        .map(|_| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            let span = (range.end - range.start) as u64;
            (range.start + (z % span) as usize, 1u8 << ((z >> 40) % 8))
        })
        .collect()
}

/// `bytes` with bit `bit` of byte `at` flipped.
pub fn flipped(bytes: &[u8], at: usize, bit: u8) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[at] ^= bit;
    b
}
