//! Pack the cdylib that cargo built next to this test/bench into a fresh .fmu.

use std::path::PathBuf;

/// `libTestLung.so` of the profile this executable was built with
/// (`target/<profile>/deps/<exe>` → `target/<profile>/libTestLung.so`).
/// `cargo test`/`cargo bench` build the rlib but not the cdylib, so this
/// first asks cargo to bring the cdylib of the same profile up to date.
pub fn built_so() -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
    let profile = dir.file_name().and_then(|n| n.to_str()).unwrap_or("debug");
    let profile = if profile == "debug" { "dev" } else { profile };
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target_dir = dir.parent().expect("target dir");
    let st = std::process::Command::new(cargo)
        .args(["build", "-q", "-p", "testlung-fmu", "--lib", "--profile", profile])
        .env("CARGO_TARGET_DIR", target_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("run cargo build for the cdylib");
    assert!(st.success(), "cargo build of the cdylib failed");
    let so = dir.join("libTestLung.so");
    assert!(so.is_file(), "{} not built", so.display());
    so
}

/// A temporary directory holding `TestLung.fmu` packed from [`built_so`].
pub fn packed_fmu() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let fmu = dir.path().join("TestLung.fmu");
    TestLung::pack::write_fmu(&built_so(), &fmu, None).expect("pack");
    (dir, fmu)
}
