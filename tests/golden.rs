//! Golden traces of the core's closed loop (see `tests/support/golden.rs`):
//! the same scenarios are run by the FMU's and the runtime's golden tests
//! and compared with the same files, so the three paths are proven to
//! compute the same trajectory bit for bit.

#[path = "support/golden.rs"]
mod golden;

use testlung::closed_loop::ClosedLoop;
use testlung::params::{ControllerKind, Params};

/// The golden traces are the paper's controller's: `control.kind = "hinf"`
/// is pinned (the default is `hinf-2dof` since issue 12), so they stay
/// bit for bit what they were.
fn run(name: &str) -> Vec<Vec<f64>> {
    let mut p = Params::default();
    p.control.kind = ControllerKind::Hinf;
    let mut lp = ClosedLoop::from_params(&p).expect("default loop");
    (0..golden::STEPS).map(|k| golden::fields(&lp.step(golden::p_aw_hpa(name, k) * 100.0))).collect()
}

#[test]
fn default_scenario_matches_golden_trace() {
    golden::check("default", &run("default"));
}

#[test]
fn pcv_scenario_matches_golden_trace() {
    let rows = run("pcv");
    // The scenario must exercise what it claims: saturation and the end stop.
    let col = |n: &str| golden::COLUMNS.iter().position(|c| *c == n).unwrap();
    assert!(rows.iter().any(|r| r[col("saturated")] == 1.0), "pcv never saturates");
    assert!(rows.iter().any(|r| r[col("h_true")] >= 33.0 - 1e-9), "pcv never reaches the upper stop (33 mm)");
    golden::check("pcv", &rows);
}
