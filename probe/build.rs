//! Embeds an rpath to libtorch's `lib/` folder so this crate's tests, examples and benches (and binaries of
//! crates that depend on it) find `libtorch_cpu.so` at run time without a hand-set `LD_LIBRARY_PATH`.
//!
//! `LIBTORCH` comes from `.cargo/config.toml` (`[env]`, relative to the checkout); without it we fall back to
//! `<crate>/../.deps/libtorch`, where `setup.sh` puts it.
//!
//! Only with the `torch` feature (`CARGO_FEATURE_TORCH`): without it nothing links libtorch, and the crate
//! builds where there is none.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_TORCH").is_none() {
        return;
    }
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let root = match std::env::var_os("LIBTORCH") {
        Some(dir) => PathBuf::from(dir),
        None => {
            let manifest = std::env::var_os("CARGO_MANIFEST_DIR")
                .map(PathBuf::from)
                .unwrap_or_default();
            manifest.join("..").join(".deps").join("libtorch")
        }
    };
    // An rpath must be absolute to work from any working directory.
    let root = root.canonicalize().unwrap_or(root);
    let lib = root.join("lib");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    // Also puts the folder on the loader path cargo sets for `cargo test` / `cargo run` of this crate.
    println!("cargo:rustc-link-search=native={}", lib.display());
}
