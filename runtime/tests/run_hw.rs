//! Integration tests of `testlung run` (the hardware runtime). The runtime
//! module is compiled into this test binary directly, so the tests run the
//! loop in-process and can re-execute this binary as a child process
//! (`bridge-sim`, a run to be signalled) without depending on the CLI wiring.

#[allow(dead_code)]
#[path = "../src/run/mod.rs"]
mod run;

use std::path::Path;

fn read_log(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

fn num(row: &[String], i: usize) -> f64 {
    row[i].parse().unwrap_or_else(|_| panic!("not a number: {:?}", row[i]))
}

/// 10 s at 1 kHz on the sim backend reproduce the core's closed loop (what
/// `simulate` and the FMU run) sample by sample, so every metric agrees.
#[test]
fn sim_backend_matches_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("sim.csv");
    let args = run::RunArgs::sim(10.0, log.clone());
    let p = run::prepare(&args).unwrap();
    let params = p.params.clone();
    let stop = run::supervisor::StopFlag::manual();
    let r = run::execute(p, &log, &stop, false).unwrap();
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "{}", r.reason_text);
    assert_eq!(r.log.dropped, 0);
    assert_eq!(r.cycles, 10_000);
    let (h, rows) = read_log(&log);
    assert_eq!(rows.len(), 10_000);
    let (ci_h, ci_f, ci_fr, ci_u) = (col(&h, "h [mm]"), col(&h, "flow [L/s]"), col(&h, "flow_ref [L/s]"), col(&h, "u [%]"));

    let mut cl = testlung::closed_loop::ClosedLoop::from_params(&params).unwrap();
    let (mut se_run, mut se_cl) = (0.0, 0.0);
    for (k, row) in rows.iter().enumerate() {
        let s = cl.step(params.sim.p_aw);
        let h_cl = testlung::units::to_mm(s.meas.h_m);
        let f_cl = testlung::units::to_lps(s.meas.flow_m3ps);
        assert!((num(row, ci_h) - h_cl).abs() <= 1e-9 * h_cl.abs().max(1.0), "h at k = {k}: {} vs {h_cl}", num(row, ci_h));
        assert!((num(row, ci_f) - f_cl).abs() <= 1e-9, "flow at k = {k}");
        if k + 1 < rows.len() {
            assert!((num(row, ci_u) - testlung::units::to_percent(s.u)).abs() <= 1e-9, "u at k = {k}");
        } else {
            assert_eq!(num(row, ci_u), 0.0, "the last command is PWM 0");
        }
        se_run += (num(row, ci_fr) - num(row, ci_f)).powi(2);
        se_cl += (testlung::units::to_lps(s.flow_ref) - f_cl).powi(2);
    }
    let n = rows.len() as f64;
    let (rmse_run, rmse_cl) = ((se_run / n).sqrt(), (se_cl / n).sqrt());
    assert!((rmse_run - rmse_cl).abs() <= 1e-9, "flow RMSE {rmse_run} vs {rmse_cl}");
    assert!(rmse_cl < 0.1, "flow RMSE {rmse_cl} L/s is implausible for the default controller");
}
