//! No native library of its own. In a workspace build (`cargo test --workspace`), cargo's feature unification
//! turns `probeact-probe`'s `torch` feature on under this crate (eval asks for it), and then this crate's test
//! binaries link libtorch: the rpath below lets them run without `LD_LIBRARY_PATH` (regression: CI's
//! `cargo test --workspace` failed with "libtorch_cpu.so: cannot open shared object file" on this crate's
//! unit tests, 2026-12-20). Under maturin (`--features python`, the wheel) nothing links libtorch and no
//! build-machine path goes into the extension module.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    if std::env::var_os("CARGO_FEATURE_PYTHON").is_some() {
        return;
    }
    if let Some(dir) = std::env::var_os("LIBTORCH") {
        let lib = PathBuf::from(dir).join("lib");
        if let Ok(lib) = lib.canonicalize() {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
        }
    }
}
