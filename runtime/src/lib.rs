//! The `testlung` command line as a library: each subcommand is a module
//! with its clap arguments and an entry function; `main.rs` only dispatches.
//! Integration tests call these modules directly.

/// `println!` that never panics: a closed stdout (`testlung … | head`) is
/// not an error of the command, so write errors on stdout are ignored (the
/// command's files and exit code still say what it did).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

/// `print!` with the same rule as `out!`.
macro_rules! outp {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($t)*);
    }};
}

pub mod analyze;
pub mod breath_plot;
pub mod breaths;
pub mod couple;
pub mod identify;
pub mod patients;
pub mod plot;
pub mod run;
pub mod run_outputs;
pub mod run_plots;
pub mod simulate;
pub mod sweep;
pub mod synthesize;

/// An error as the one line `testlung` prints: the chain of causes joined
/// by `: `, each cause once. Library errors that already show their source
/// in their own message (`config file a.toml: lung.x = …`) and also expose
/// it as `source()` would otherwise print it twice (`…: X: X`); a cause
/// whose text the line already ends with is skipped. Line breaks inside a
/// message become spaces, so the error is one line.
pub fn error_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string().split_whitespace().collect::<Vec<_>>().join(" ");
        if text.is_empty() || line.ends_with(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::error_line;

    #[derive(Debug, thiserror::Error)]
    #[error("inner {0}")]
    struct Inner(u8);

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {source}")]
    struct Outer {
        source: Inner,
    }

    #[test]
    fn each_cause_once_on_one_line() {
        let e = anyhow::Error::new(Outer { source: Inner(1) }).context("reading x.toml");
        assert_eq!(format!("{e:#}"), "reading x.toml: outer: inner 1: inner 1", "the defect this fixes");
        assert_eq!(error_line(&e), "reading x.toml: outer: inner 1");
        let io = anyhow::Error::new(std::io::Error::other("No space left\non device")).context("writing a.png");
        assert_eq!(error_line(&io), "writing a.png: No space left on device");
    }
}

/// A file-size limit (RLIMIT_FSIZE) must be a write error, not a kill:
/// with SIGXFSZ ignored, a write past the limit fails with EFBIG, which
/// every writer reports (`testlung run` stops safely as `log_write` with
/// only complete rows; `simulate` removes its temporary files) instead of
/// the process dying mid-row with the actuator at its last duty. Called by
/// `main` and again by [`run::run`] (idempotent).
pub fn ignore_file_size_signal() {
    // SAFETY: setting a signal's disposition to SIG_IGN has no memory
    // effects and no handler runs.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}
