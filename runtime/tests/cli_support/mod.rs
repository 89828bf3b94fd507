//! Shared by the tests that run the `testlung` binary as a user would
//! (`bad_input.rs`, `defects.rs`): the binary, its stderr, a clean refusal,
//! a synthesized controller file.

#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

pub fn testlung() -> Command {
    Command::new(env!("CARGO_BIN_EXE_testlung"))
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into()
}

/// A clean refusal: exit code 2, no panic, every needle in stderr.
pub fn assert_refused(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks `{n}`: {err}");
    }
}

/// `testlung synthesize` into `dir`; the controller file's text.
pub fn synthesize_into(dir: &Path) -> String {
    let o = testlung().args(["synthesize", "--no-plot", "--out"]).arg(dir).output().expect("spawn");
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read_to_string(dir.join("controller.toml")).expect("controller.toml")
}
