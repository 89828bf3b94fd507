//! The loop's early wake-up (`runtime.wake_early`): it changes when the loop
//! computes, never what — the run's samples are those of a run without it —
//! and a value that leaves no time to sleep is refused before the run.

use testlung_runtime::run;

/// The log without the per-cycle timing columns (wake latency, compute time).
fn samples_of(log: &std::path::Path) -> Vec<String> {
    let text = std::fs::read_to_string(log).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !header[i].starts_with("wake_latency") && !header[i].starts_with("compute")).collect();
    assert!(keep.len() + 2 == header.len(), "both timing columns are in the log: {header:?}");
    lines.map(|l| {
        let cells: Vec<&str> = l.split(',').collect();
        keep.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(",")
    })
    .collect()
}

fn run_with(wake_early_us: f64, log: &std::path::Path) -> run::RunReport {
    let mut p = run::prepare(&run::RunArgs::sim(0.3, log.into())).unwrap();
    p.runtime.wake_early = wake_early_us;
    run::execute(p, log, &run::supervisor::StopFlag::manual(), false).unwrap()
}

#[test]
fn the_early_wake_up_leaves_the_samples_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("plain.csv"), dir.path().join("early.csv"));
    let ra = run_with(0.0, &a);
    let rb = run_with(300.0, &b);
    assert_eq!(ra.log.rows, 300);
    assert_eq!(rb.log.rows, 300);
    let (sa, sb) = (samples_of(&a), samples_of(&b));
    assert_eq!(sa.len(), 300);
    for (k, (x, y)) in sa.iter().zip(&sb).enumerate() {
        assert_eq!(x, y, "row {k}");
    }
}

#[test]
fn an_early_wake_up_of_half_the_period_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(&cfg, "[runtime]\nrate = 1000\nwake_early = 500\n").unwrap();
    let args = run::RunArgs { config: Some(cfg.clone()), ..run::RunArgs::sim(0.1, dir.path().join("x.csv")) };
    let e = format!("{:#}", run::prepare(&args).err().expect("refused"));
    assert!(e.contains("runtime.wake_early = 500 µs") && e.contains("below half the period (500 µs at runtime.rate = 1000 Hz)"), "{e}");
    // just below half the period runs
    std::fs::write(&cfg, "[runtime]\nrate = 1000\nwake_early = 499\n").unwrap();
    assert!(run::prepare(&args).is_ok());
}
