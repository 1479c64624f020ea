//! No native library of its own. In a workspace build, cargo's feature unification can turn `probeact-probe`'s
//! `torch` feature on under this crate (another member asks for it), and then this crate's test and example
//! binaries link libtorch; the rpath below lets them run without `LD_LIBRARY_PATH` in that case. Built alone
//! (`cargo build -p probeact-loop`), nothing links libtorch and the line is inert.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    if let Some(dir) = std::env::var_os("LIBTORCH") {
        let lib = PathBuf::from(dir).join("lib");
        if let Ok(lib) = lib.canonicalize() {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
        }
    }
}
