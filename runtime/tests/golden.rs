//! The runtime's loop on the `sim` backend reproduces the core's golden
//! trace of the `default` scenario (constant 5 hPa; see
//! `tests/support/golden.rs` of the core package): the loop is run with a
//! 1 µs wall-clock period (so it does not sleep 10 s) over the same 1 ms
//! control grid, its CSV log is read back, and every value is compared bit
//! for bit (the log prints the shortest representation that parses back to
//! the same f64).

#[path = "../../tests/support/golden.rs"]
mod golden;

use testlung_runtime::run;

#[test]
fn sim_backend_reproduces_the_golden_trace() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("golden.csv");
    // One cycle more than the trace: the last cycle writes the safe command.
    let cycles = golden::STEPS as u64 + 1;
    // the golden trace is the paper's controller's (the default is hinf-2dof since issue 12)
    let cfg = dir.path().join("hinf.toml");
    std::fs::write(&cfg, "[control]\nkind = \"hinf\"\n").unwrap();
    let args = run::RunArgs { config: Some(cfg), ..run::RunArgs::sim(cycles as f64 * 1e-3, path.clone()) };
    let p = run::prepare(&args).unwrap();
    assert_eq!(p.params.control.kind, testlung::params::ControllerKind::Hinf);
    assert_eq!(p.ctrl.ts(), 1e-3);
    assert_eq!(p.cycles, cycles);
    let r = run::execute_paced(p, &path, &run::supervisor::StopFlag::manual(), false, Some(1_000)).unwrap();
    assert_eq!(r.reason, run::supervisor::StopReason::Completed);
    assert_eq!(r.armed_after, 0, "the default plate starts inside the working range");
    assert_eq!(r.log.dropped, 0, "log rows dropped");

    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').map(|c| c.split(" [").next().unwrap()).collect();
    let idx: Vec<usize> = golden::COLUMNS
        .iter()
        .map(|c| header.iter().position(|h| h == c).unwrap_or_else(|| panic!("log has no column {c}: {header:?}")))
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .take(golden::STEPS)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            idx.iter().map(|&i| f[i].parse::<f64>().unwrap_or_else(|e| panic!("{:?}: {e}", f[i]))).collect()
        })
        .collect();
    assert_eq!(rows.len(), golden::STEPS);
    golden::check("default", &rows);
}
