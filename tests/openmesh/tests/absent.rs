//! Where OpenMesh is absent, `build.rs` leaves the reference tests out (cfg
//! `openmesh_missing`), which on its own would let `cargo test` pass with nothing said but
//! a build warning that a cached build does not repeat. This test is the skip's voice: it
//! says SKIPPED on the terminal at every run, like the shared-data skips, and fails under
//! `PSS_REQUIRE_OPENMESH=1` (`.ci/run` sets it; the build fails first there, and this
//! catches a build made without the variable and tested with it).
#![cfg(openmesh_missing)]

#[path = "../../support/skip.rs"]
mod skip;

#[test]
fn the_openmesh_reference_tests_are_skipped_loudly() {
    skip::skip_loudly(
        "OpenMesh",
        "PSS_REQUIRE_OPENMESH",
        "the OpenMesh reference tests (tests/openmesh) did not run: install libopenmesh-dev, \
         or set OPENMESH_INCLUDE_DIR and OPENMESH_LIB_DIR",
    );
}
