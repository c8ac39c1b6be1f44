//! Builds the C++ shim over OpenMesh (Debian's `libopenmesh-dev`) with `cc`.
//!
//! Headers are looked for in `$OPENMESH_INCLUDE_DIR` (default `/usr/include`), the
//! libraries `libOpenMeshCore` and `libOpenMeshTools` in `$OPENMESH_LIB_DIR` (default: the
//! usual system library folders). When either is missing, the reference tests are left out
//! with a build warning that says to install the package, so that `cargo test` works on a
//! machine with only Rust; with `PSS_REQUIRE_OPENMESH=1` (as CI sets) the build fails
//! instead, so that CI can never skip them silently.

use std::path::{Path, PathBuf};

const INSTALL: &str = "OpenMesh was not found: the OpenMesh reference tests need it. \
    Install it with `apt-get install -y libopenmesh-dev` (Debian/Ubuntu), or point \
    OPENMESH_INCLUDE_DIR and OPENMESH_LIB_DIR at an OpenMesh installation.";

/// Leaves the tests out (cfg `openmesh_missing`) with a warning, or fails when required.
fn missing(why: String) {
    if std::env::var_os("PSS_REQUIRE_OPENMESH").is_some_and(|v| v == "1") {
        panic!("{INSTALL} ({why})");
    }
    println!("cargo:warning=OpenMesh reference tests skipped: {INSTALL} ({why})");
    println!("cargo:rustc-cfg=openmesh_missing");
}

fn main() {
    println!("cargo:rustc-check-cfg=cfg(openmesh_missing)");
    println!("cargo:rerun-if-env-changed=PSS_REQUIRE_OPENMESH");
    println!("cargo:rerun-if-changed=shim/shim.cpp");
    println!("cargo:rerun-if-env-changed=OPENMESH_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=OPENMESH_LIB_DIR");
    let include = std::env::var_os("OPENMESH_INCLUDE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/include"));
    let header = include.join("OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh");
    if !header.is_file() {
        return missing(format!("no {}", header.display()));
    }
    let lib_dirs: Vec<PathBuf> = match std::env::var_os("OPENMESH_LIB_DIR") {
        Some(d) => vec![PathBuf::from(d)],
        None => [
            "/usr/lib/x86_64-linux-gnu",
            "/usr/lib/aarch64-linux-gnu",
            "/usr/lib64",
            "/usr/lib",
            "/usr/local/lib",
        ]
        .iter()
        .map(PathBuf::from)
        .collect(),
    };
    let has = |d: &Path, lib: &str| d.join(format!("lib{lib}.so")).is_file();
    let Some(lib_dir) = lib_dirs
        .iter()
        .find(|d| has(d, "OpenMeshCore") && has(d, "OpenMeshTools"))
    else {
        return missing(format!(
            "no libOpenMeshCore.so and libOpenMeshTools.so in {lib_dirs:?}"
        ));
    };
    cc::Build::new()
        .cpp(true)
        .std("c++17")
        .include(&include)
        .file("shim/shim.cpp")
        .flag_if_supported("-w")
        .compile("pss_openmesh_shim");
    println!("cargo:rustc-link-search=native={}", lib_dir.display());
    println!("cargo:rustc-link-lib=dylib=OpenMeshTools");
    println!("cargo:rustc-link-lib=dylib=OpenMeshCore");
}
