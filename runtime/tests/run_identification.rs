//! `testlung run --experiment identification` on the sim backend (issue 9,
//! defect 1): the protocol of section II-C must run its full length — the
//! feed-forward must not cancel the virtual force and spring of (5) that the
//! protocol relies on — and the run must produce a fit.

use testlung_runtime::run;

/// Run the identification experiment on the sim backend for `duration` s
/// (None: the protocol's own length) with a 1 µs wall-clock period (the
/// control grid stays 1 ms); returns the report, the log path and the params.
fn run_protocol(duration: Option<f64>, dir: &std::path::Path) -> (run::RunReport, u64, std::path::PathBuf, testlung::params::Params) {
    let path = dir.join("ident.csv");
    let mut args = run::RunArgs::sim(1.0, path.clone());
    args.duration = duration;
    args.experiment = Some(run::Experiment::Identification);
    let p = run::prepare(&args).unwrap();
    let (cycles, params) = (p.cycles, p.params.clone());
    let r = run::execute_paced(p, &path, &run::supervisor::StopFlag::manual(), false, Some(1_000)).unwrap();
    (r, cycles, path, params)
}

/// The defect as reported: `--duration 10` safe-stopped after 0.83 s with
/// `height_high` (the feed-forward cancelled the virtual force and spring).
#[test]
fn identification_with_duration_10_runs_all_10_s() {
    let dir = tempfile::tempdir().unwrap();
    let (r, cycles, ..) = run_protocol(Some(10.0), dir.path());
    assert_eq!(cycles, 10_000);
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "stopped after {} of {cycles} cycles: {}", r.cycles, r.reason_text);
    assert_eq!(r.cycles, cycles);
}

/// The whole protocol (its default length, 49.75 s) completes and the fit
/// of the run agrees with the core's own identification experiment on the
/// same rig (an independent path: the rig stepped directly, no runtime
/// loop, starting at the PEEP equilibrium instead of h*).
#[test]
fn identification_runs_the_whole_protocol_and_fits_like_the_core_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let (r, cycles, path, params) = run_protocol(None, dir.path());
    assert_eq!(cycles, 49_750);
    assert_eq!(r.reason, run::supervisor::StopReason::Completed, "stopped after {} of {cycles} cycles: {}", r.cycles, r.reason_text);
    let (fit, ..) = run::identification_fit(&path, &params, r.armed_after as usize, testlung::identify::Hold::Zoh).unwrap();
    // the whole protocol gives a fit that passes the checks `testlung identify` applies
    assert!(fit.assessment.ok(), "{:?}", fit.assessment.failures);
    let m = fit.fit.params;

    use testlung::identify::protocol::IdentificationExperiment;
    use testlung::identify::{identify, model::ModelConstants, FitOptions};
    let exp = IdentificationExperiment::default();
    let rec = exp.run().unwrap();
    let c = ModelConstants::identification(&exp.rig);
    let core = identify(&c, &rec.data, Some(&rec.train), None, &FitOptions::default()).unwrap().fit.params;
    for (name, a, b) in [("m", m.mass, core.mass), ("d", m.damping, core.damping), ("k", m.stiffness, core.stiffness)] {
        assert!((a / b - 1.0).abs() < 0.1, "{name}: run {a} vs core experiment {b}");
    }
    assert!(fit.train.stats.rmse < 2e-3, "training RMSE {} m", fit.train.stats.rmse);
}
