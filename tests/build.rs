//! Embeds rpaths to `libmujoco.so` and libtorch's libraries into this package's *test* binaries only
//! (`tests/bad_files/` loads scenes and weight files through sim-libero, probe and eval; cargo applies a
//! dependency's `rustc-link-arg` only to that dependency's own targets). The library, the other tests and the
//! benches link neither.
//!
//! `MUJOCO_DYNAMIC_LINK_DIR` and `LIBTORCH` come from `.cargo/config.toml`; without them we fall back to
//! `<checkout>/.deps/{mujoco/lib,libtorch}`, where `setup.sh` puts them.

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
    let torch = dir_from("LIBTORCH", &[".deps", "libtorch"]).join("lib");
    for dir in [mujoco, torch] {
        println!("cargo:rustc-link-arg-tests=-Wl,-rpath,{}", dir.display());
    }
}
