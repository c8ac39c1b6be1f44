//! Builds the C++ shim over OpenMesh (Debian's `libopenmesh-dev`) with `cc`.
//!
//! Headers are looked for in `$OPENMESH_INCLUDE_DIR` (default `/usr/include`), the
//! libraries `libOpenMeshCore` and `libOpenMeshTools` in `$OPENMESH_LIB_DIR` (default: the
//! usual system library folders). When either is missing the build fails and says to
//! install the package.

use std::path::{Path, PathBuf};

const INSTALL: &str = "OpenMesh was not found: the OpenMesh reference tests need it. \
    Install it with `apt-get install -y libopenmesh-dev` (Debian/Ubuntu), or point \
    OPENMESH_INCLUDE_DIR and OPENMESH_LIB_DIR at an OpenMesh installation.";

fn main() {
    println!("cargo:rerun-if-changed=shim/shim.cpp");
    println!("cargo:rerun-if-env-changed=OPENMESH_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=OPENMESH_LIB_DIR");
    let include = std::env::var_os("OPENMESH_INCLUDE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/include"));
    let header = include.join("OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh");
    if !header.is_file() {
        panic!("{INSTALL} (no {})", header.display());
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
        panic!("{INSTALL} (no libOpenMeshCore.so and libOpenMeshTools.so in {lib_dirs:?})");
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
