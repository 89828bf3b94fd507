//! Pack the cdylib that cargo built next to this test/bench into a fresh .fmu.

use std::path::PathBuf;

/// `libTestLung.so` of the profile this executable was built with
/// (`target/<profile>/deps/<exe>` → `target/<profile>/libTestLung.so`).
pub fn built_so() -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
    let so = dir.join("libTestLung.so");
    assert!(so.is_file(), "{} not built", so.display());
    so
}

/// A temporary directory holding `TestLung.fmu` packed from [`built_so`].
pub fn packed_fmu() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let fmu = dir.path().join("TestLung.fmu");
    TestLung::pack::write_fmu(&built_so(), &fmu).expect("pack");
    (dir, fmu)
}
