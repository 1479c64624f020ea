//! Embeds rpaths to the folders holding `libmujoco.so` and libtorch's libraries, so this crate's binary
//! (`probeact`), tests and examples run without a hand-set `LD_LIBRARY_PATH`. Cargo applies
//! `rustc-link-arg` only to the package that prints it, so the lines of `sim-libero/build.rs` and
//! `probe/build.rs` are repeated here.
//!
//! `MUJOCO_DYNAMIC_LINK_DIR` and `LIBTORCH` come from `.cargo/config.toml` (`[env]`, relative to the checkout);
//! without them we fall back to `<crate>/../.deps/{mujoco/lib,libtorch}`, where `setup.sh` puts them.

use std::path::PathBuf;

fn dir_from(var: &str, fallback: &[&str]) -> PathBuf {
    println!("cargo:rerun-if-env-changed={var}");
    let dir = match std::env::var_os(var) {
        Some(dir) => PathBuf::from(dir),
        None => {
            let manifest = std::env::var_os("CARGO_MANIFEST_DIR")
                .map(PathBuf::from)
                .unwrap_or_default();
            fallback
                .iter()
                .fold(manifest.join(".."), |p, part| p.join(part))
        }
    };
    // An rpath must be absolute to work from any working directory.
    dir.canonicalize().unwrap_or(dir)
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let mujoco = dir_from("MUJOCO_DYNAMIC_LINK_DIR", &[".deps", "mujoco", "lib"]);
    let libtorch = dir_from("LIBTORCH", &[".deps", "libtorch"]);
    // The version results headers record (`benchmark::header::libtorch_version`).
    let version = libtorch.join("build-version");
    println!("cargo:rerun-if-changed={}", version.display());
    if let Ok(v) = std::fs::read_to_string(&version) {
        println!("cargo:rustc-env=PROBEACT_LIBTORCH_VERSION={}", v.trim());
    }
    let torch = libtorch.join("lib");
    for dir in [mujoco, torch] {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
        // Also puts the folder on the loader path cargo sets for `cargo test` / `cargo run`.
        println!("cargo:rustc-link-search=native={}", dir.display());
    }
}
