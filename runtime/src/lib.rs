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
pub mod couple;
pub mod identify;
pub mod plot;
pub mod run;
pub mod simulate;
pub mod synthesize;
