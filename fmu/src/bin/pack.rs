//! `pack`: build `target/fmu/TestLung.fmu` from the compiled shared library,
//! or (with `--write-model-description`) refresh the checked-in
//! `modelDescription/modelDescription.xml`.
//!
//! Usage: `pack [--so PATH] [--out PATH] [--write-model-description]`.
//! Defaults: the `libTestLung.so` next to this executable, and
//! `<workspace>/target/fmu/TestLung.fmu`; the files of `<workspace>/data/`
//! (recordings for replay) go into `resources/`.

use std::path::PathBuf;
use std::process::ExitCode;

use TestLung::{model_description, pack};

fn main() -> ExitCode {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut so: Option<PathBuf> = None;
    let mut out = root.join("target/fmu/TestLung.fmu");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--so" => so = args.next().map(PathBuf::from),
            "--out" => match args.next() {
                Some(p) => out = PathBuf::from(p),
                None => return fail("--out needs a path"),
            },
            "--write-model-description" => {
                let p = root.join("modelDescription/modelDescription.xml");
                return match std::fs::write(&p, model_description::model_description()) {
                    Ok(()) => {
                        println!("wrote {}", p.display());
                        ExitCode::SUCCESS
                    }
                    Err(e) => fail(&format!("cannot write {}: {e}", p.display())),
                };
            }
            "-h" | "--help" => {
                println!("usage: pack [--so PATH] [--out PATH] [--write-model-description]");
                return ExitCode::SUCCESS;
            }
            other => return fail(&format!("unknown argument `{other}` (see --help)")),
        }
    }
    let so = match so {
        Some(s) => s,
        None => match std::env::current_exe() {
            Ok(exe) => exe.with_file_name("libTestLung.so"),
            Err(e) => return fail(&format!("cannot locate this executable: {e}; pass --so")),
        },
    };
    let data = root.join("data");
    let resources = if data.is_dir() { Some(data.as_path()) } else { None };
    match pack::write_fmu(&so, &out, resources) {
        Ok(()) => {
            println!("wrote {} (GUID {})", out.display(), model_description::guid());
            ExitCode::SUCCESS
        }
        Err(e) => fail(&e),
    }
}

fn fail(msg: &str) -> ExitCode {
    eprintln!("pack: {msg}");
    ExitCode::FAILURE
}
