//! A run streamed to its outputs (constant memory) writes what the
//! in-memory path computes: trace.csv byte for byte as
//! `experiment::trace_csv` of the kept trace, metrics.json byte for byte as
//! the pretty-printed `Metrics::to_json` of `metrics::compute` over it; a
//! trace that cannot fit on the disk is refused before the run (naming
//! sim.duration and sim.trace_every); a full disk leaves no truncated file.

mod cli_support;

use std::path::Path;

use cli_support::{stderr, testlung};
use testlung::experiment;
use testlung::params::Params;
use testlung_runtime::simulate;

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Streamed and in-memory runs of `p` agree on every byte of trace.csv and
/// metrics.json, and the metrics are those of `metrics::compute`.
fn streamed_equals_in_memory(p: &Params) -> testlung::metrics::Metrics {
    let dir = tempfile::tempdir().unwrap();
    let streamed = simulate::run_streamed(p, None, dir.path()).unwrap();
    let kept = simulate::run_with_progress(p, None).unwrap();
    // the in-memory path as it was: the whole trace formatted at once, metrics from the slice
    let mut again = testlung::metrics::compute(&kept.trace, &experiment::metrics_setup(p));
    // plus the true flow against the noise-free reference (no scenario here)
    let mut clean = experiment::NoiseFree::new(p).unwrap().expect("no scenario: a noise-free reference");
    kept.trace.iter().for_each(|s| clean.push(s));
    clean.apply(&mut again);
    assert!(again.flow_true_rmse.is_some());
    assert_eq!(again, kept.metrics);
    assert_eq!(streamed.summary.metrics.flow_true_rmse, kept.metrics.flow_true_rmse);
    let mut every = kept.clone();
    every.trace = kept.trace.iter().step_by(p.sim.trace_every.max(1) as usize).copied().collect();
    assert!(read(&dir.path().join("trace.csv")) == experiment::trace_csv(&every.trace), "trace.csv differs");
    let json = serde_json::to_string_pretty(&kept.metrics.to_json()).unwrap();
    assert!(read(&dir.path().join("metrics.json")) == json, "metrics.json differs");
    assert_eq!(streamed.summary.metrics.breath_count, kept.metrics.breaths.len());
    assert!(streamed.summary.metrics.breaths.is_empty(), "the breaths went to the file, not to memory");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    kept.metrics
}

#[test]
fn a_streamed_lung_model_run_writes_what_the_in_memory_path_computes() {
    let mut p = experiment::lung_model_params();
    p.sim.duration = 21.0; // 5 breaths of 4 s and a partial one
    let m = streamed_equals_in_memory(&p);
    assert_eq!(m.breaths.len(), 5);
    // every 7th step: the same metrics from every step, a seventh of the rows
    p.sim.trace_every = 7;
    assert_eq!(streamed_equals_in_memory(&p), m);
}

#[test]
fn a_streamed_replay_finds_the_zero_crossing_breaths_of_the_whole_run() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/synthetic_stimulation.csv");
    let mut p = experiment::replay_params(file, true);
    p.sim.duration = 20.0;
    p.reference.replay_length = 20.0;
    let m = streamed_equals_in_memory(&p);
    assert!(m.breaths.len() >= 3, "{} breaths", m.breaths.len());
}

/// The documented maximum, 1e7 s at 1 kHz, is 1e10 rows of trace.csv (about
/// 3 TB): refused before the run with the largest sim.duration and the
/// smallest sim.trace_every that fit — from the command line, a config
/// file, the lung-model experiment and with a controller file; never an
/// abort (the defect: exit 134, "memory allocation of 1.2 TB failed").
#[test]
fn the_documented_maximum_duration_is_refused_with_what_fits_or_runs() {
    let dir = tempfile::tempdir().unwrap();
    let free = {
        let o = std::process::Command::new("df").args(["-B1", "--output=avail"]).arg(dir.path()).output().unwrap();
        String::from_utf8_lossy(&o.stdout).lines().nth(1).and_then(|l| l.trim().parse::<u64>().ok()).unwrap_or(0)
    };
    if free > 2_000_000_000_000 {
        eprintln!("skipped: {free} bytes free, a 1e7 s trace may fit");
        return;
    }
    let cfg = dir.path().join("long.toml");
    std::fs::write(&cfg, "[sim]\nduration = 1e7\n").unwrap();
    let k = dir.path().join("k");
    cli_support::synthesize_into(&k);
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let kf = k.join("controller.toml");
    let runs: [Vec<&str>; 4] = [
        vec!["simulate", "--duration", "1e7", "--out", o],
        vec!["simulate", "--config", cfg.to_str().unwrap(), "--out", o],
        vec!["experiment", "lung-model", "--duration", "1e7", "--out", o],
        vec!["simulate", "--duration", "1e7", "--controller-file", kf.to_str().unwrap(), "--out", o],
    ];
    for args in runs {
        let t = std::time::Instant::now();
        let r = testlung().args(&args).output().unwrap();
        cli_support::assert_refused(&r, &["trace.csv would have 10000000000 rows", "largest sim.duration that fits is", "sim.trace_every ="]);
        assert!(t.elapsed().as_secs() < 30, "{args:?}: refused only after {:?}", t.elapsed());
        assert!(!out.join("trace.csv").exists(), "{args:?}");
    }
}

/// A full disk (RLIMIT_FSIZE on the child: writes beyond the limit fail
/// with EFBIG, as on a full filesystem) while a plot is written: one
/// readable line naming the file, exit 2, and no truncated file under the
/// final name; a plot of an earlier run under that name is kept whole.
#[test]
fn a_full_disk_leaves_no_truncated_plot_or_trace() {
    use std::os::unix::process::CommandExt;
    let run = |dir: &Path, args: &[&str], limit: u64| {
        let mut c = testlung();
        c.args(args).arg("--out").arg(dir);
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            c.pre_exec(move || {
                let lim = libc::rlimit { rlim_cur: limit, rlim_max: limit };
                libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
                // SIGXFSZ at its default (terminate): the binary must ignore it itself
                libc::signal(libc::SIGXFSZ, libc::SIG_DFL);
                Ok(())
            });
        }
        c.output().unwrap()
    };
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("flow_height.svg"), "an earlier run's plot").unwrap();
    // no trace: metrics.json fits in 100 kB, the first plot does not
    let o = run(d.path(), &["simulate", "--duration", "20", "--set", "sim.trace_every=0"], 100_000);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("writing") && err.contains("flow_height.svg") && err.contains("File too large"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("Error {"), "{err}");
    assert_eq!(read(&d.path().join("flow_height.svg")), "an earlier run's plot");
    let names: Vec<String> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(!names.iter().any(|n| n.starts_with('.')), "temporary files left: {names:?}");
    assert!(!names.iter().any(|n| n.ends_with(".png")), "{names:?}");
    // the trace itself: it fails mid-run, no trace.csv and no temporary file remain
    let d2 = tempfile::tempdir().unwrap();
    let o = run(d2.path(), &["simulate", "--duration", "20"], 1_000_000);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("writing the outputs in") && err.contains("File too large"), "{err}");
    let names: Vec<String> = std::fs::read_dir(d2.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.is_empty(), "{names:?}");
}

/// sim.trace_every = N keeps every N-th step (from the first) in trace.csv;
/// it is declared in the variable table with its range.
#[test]
fn trace_every_is_a_key_with_a_range() {
    let d = tempfile::tempdir().unwrap();
    let o = testlung().args(["simulate", "--duration", "2", "--set", "sim.trace_every=100", "--out"]).arg(d.path()).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = read(&d.path().join("trace.csv"));
    assert_eq!(text.lines().count(), 1 + 20);
    assert!(text.lines().nth(2).unwrap().starts_with("0.1,"), "{}", text.lines().nth(2).unwrap());
    let o = testlung().args(["simulate", "--duration", "2", "--set", "sim.trace_every=-1", "--out"]).arg(d.path()).output().unwrap();
    cli_support::assert_refused(&o, &["sim.trace_every"]);
    let o = testlung().arg("config").output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("trace_every"));
}

/// Ctrl-C (SIGINT) during a long streamed run: exit 130 with a message, and
/// no temporary file (a partial trace can be GBs) or output left behind.
#[test]
fn an_interrupted_run_removes_its_temporary_files() {
    let d = tempfile::tempdir().unwrap();
    let child = testlung()
        .args(["simulate", "--duration", "10000", "--out"])
        .arg(d.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let tmp = d.path().join(format!(".trace.csv.tmp{}", child.id()));
    while std::fs::metadata(&tmp).map(|m| m.len()).unwrap_or(0) < 1 << 20 {
        assert!(t0.elapsed().as_secs() < 60, "the run did not start writing");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    // SAFETY: a plain kill(2) of our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted after") && err.contains("temporary files removed"), "{err}");
    let names: Vec<String> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(names.is_empty(), "{names:?}");
}
