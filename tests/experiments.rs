//! The paper's experiments end to end on the virtual rig (library level).

use testlung::experiment::{self, run};
use testlung::params::{ControllerKind, RigParams};
use testlung::units;

#[test]
fn hinf_on_the_ideal_rig_tracks_within_0_02_lps_and_stays_in_range() {
    let mut p = experiment::lung_model_params();
    p.rig = RigParams::ideal();
    let r = run(&p, &mut |_, _| {}).expect("run");
    let m = &r.metrics;
    assert_eq!(m.duration, 300.0);
    assert!(units::to_lps(m.flow_rmse) <= 0.02, "flow RMSE {} L/s", units::to_lps(m.flow_rmse));
    assert!(m.h_min >= units::mm(2.0) && m.h_max <= units::mm(31.0), "h {} … {} mm", m.h_min * 1e3, m.h_max * 1e3);
    assert_eq!(m.time_outside, 0.0);
    assert_eq!(m.saturation_time, 0.0);
    // the compliance estimate of a near-perfect tracker is close to the ideal lung's (−0.67 %)
    let e = m.compliance_rel_error.expect("lung-model run has a compliance estimate");
    assert!(e.abs() < 0.03, "compliance error {e}");
}

#[test]
fn default_rig_reports_paper_like_numbers() {
    let p = experiment::lung_model_params();
    let r = run(&p, &mut |_, _| {}).expect("run");
    let m = &r.metrics;
    // same order as the paper's 0.062 L/s and 5.88 %, not a copy of it
    assert!(units::to_lps(m.flow_rmse) < 0.1, "flow RMSE {}", units::to_lps(m.flow_rmse));
    assert!(m.compliance_rel_error.unwrap().abs() < 0.15);
    assert_eq!(m.time_outside, 0.0);
    let report = experiment::report_markdown(experiment::Experiment::LungModel, &r, "H∞");
    assert!(report.contains("| flow RMSE (L/s) |") && report.contains("0.062"));
}

#[test]
fn pi_baseline_lets_the_height_drift_where_hinf_holds_it() {
    // The paper's section IV: a PI flow controller lets h drift until the plate
    // leaves its range; the H∞ controller's height channel holds it.
    let mut p = experiment::lung_model_params();
    p.sim.duration = 120.0;
    p.reference.h_schedule = vec![(0.0, units::mm(16.6))];
    let hinf = run(&p, &mut |_, _| {}).expect("run");
    p.control.kind = ControllerKind::Pi;
    let pi = run(&p, &mut |_, _| {}).expect("run");
    let breath_mean = |r: &experiment::RunResult, t0: f64| {
        let s: Vec<f64> = r.trace.iter().filter(|s| s.t >= t0 && s.t < t0 + 4.0).map(|s| s.h).collect();
        s.iter().sum::<f64>() / s.len() as f64
    };
    let drift = |r: &experiment::RunResult| (breath_mean(r, 112.0) - breath_mean(r, 20.0)).abs();
    eprintln!("drift H∞ {} mm, PI {} mm, PI outside {} s", drift(&hinf) * 1e3, drift(&pi) * 1e3, pi.metrics.time_outside);
    assert!(drift(&hinf) < units::mm(2.0), "H∞ drift {} mm", drift(&hinf) * 1e3);
    assert!(
        drift(&pi) > 3.0 * drift(&hinf) || pi.metrics.time_outside > 0.0,
        "PI drift {} mm vs H∞ {} mm",
        drift(&pi) * 1e3,
        drift(&hinf) * 1e3
    );
}

#[test]
fn replay_of_the_synthetic_recording() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/data/synthetic_stimulation.csv");
    let mut p = experiment::replay_params(file, true);
    let (h, h0) = experiment::replay_set_point(&p).expect("set point");
    p.reference.h_schedule = vec![(0.0, h)];
    p.sim.h_start = h0;
    let r = run(&p, &mut |_, _| {}).expect("run");
    let m = &r.metrics;
    assert!(m.breaths.len() >= 10, "{} breaths", m.breaths.len());
    assert!(m.compliance_mean.is_none());
    assert!(units::to_lps(m.flow_rmse) < 0.06);
    assert_eq!(m.time_outside, 0.0, "h {} … {} mm", m.h_min * 1e3, m.h_max * 1e3);
    // without the 1/3 scaling the recording does not fit the stroke
    p.reference.replay_scale = 1.0;
    let e = testlung::closed_loop::ClosedLoop::from_params(&p).expect_err("must not fit");
    assert!(e.to_string().contains("needs"), "{e}");
}
