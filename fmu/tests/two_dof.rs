//! The FMU parameter `control.kind = "hinf-2dof"` (issue 12): the packed
//! TestLung.fmu then runs the two-degree-of-freedom controller, step for step
//! the core's `ClosedLoop` with the same parameters, and it tracks better
//! than the paper's controller over the same 10 s.

mod support;

use std::ffi::CString;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use testlung::closed_loop::ClosedLoop;
use testlung::params::{ControllerKind, Params};
use testlung::variables::by_name;

fn vr(name: &str) -> u32 {
    by_name(name).map(|v| v.vr).unwrap_or_else(|| panic!("{name} not in the table"))
}

const STEPS: usize = 10_000;

/// (measured flow, reference flow) of every step in L/s, FMU at 1 ms with p_aw = 5 hPa.
fn run_fmu(fmu: &std::path::Path, kind: &str) -> Vec<(f64, f64)> {
    let import: Fmi2Import = fmi::import::from_path(fmu).expect("import TestLung.fmu");
    let mut cs = import.instantiate_cs("two_dof", false, true).expect("instantiate");
    cs.setup_experiment(None, 0.0, None).expect("setup");
    cs.enter_initialization_mode().expect("enter init");
    cs.set_string(&[vr("control.kind")], &[CString::new(kind).unwrap()]).expect("set control.kind");
    cs.exit_initialization_mode().expect("exit init");
    let (p_aw, flow, flow_ref) = (vr("p_aw"), vr("flow"), vr("flow_ref"));
    let mut out = [0.0; 2];
    let mut rows = Vec::with_capacity(STEPS);
    for k in 0..STEPS {
        let t = k as f64 * 1e-3;
        cs.set_real(&[p_aw], &[5.0]).expect("set p_aw");
        cs.get_real(&[flow, flow_ref], &mut out).expect("get");
        rows.push((out[0], out[1]));
        cs.do_step(t, 1e-3, true).expect("do_step");
    }
    cs.terminate().expect("terminate");
    rows
}

fn rmse(rows: &[(f64, f64)]) -> f64 {
    (rows.iter().map(|(m, r)| (m - r) * (m - r)).sum::<f64>() / rows.len() as f64).sqrt()
}

#[test]
fn fmu_runs_hinf_2dof_as_the_core_does() {
    let (_dir, fmu) = support::packed_fmu();
    let two = run_fmu(&fmu, "hinf-2dof");
    let mut p = Params::default();
    p.control.kind = ControllerKind::Hinf2dof;
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    for (k, (m, r)) in two.iter().enumerate() {
        let s = cl.step(500.0);
        let (cm, cr) = (testlung::units::to_lps(s.meas.flow_m3ps), testlung::units::to_lps(s.flow_ref));
        assert!((m - cm).abs() <= 1e-12 && (r - cr).abs() <= 1e-12, "step {k}: FMU ({m}, {r}) vs core ({cm}, {cr})");
    }
    let paper = run_fmu(&fmu, "hinf");
    assert!(rmse(&two) < 0.7 * rmse(&paper), "2-DOF {} vs paper {} L/s", rmse(&two), rmse(&paper));
}

/// `control.kind = "hinf-2dof-learn"` through the FMU parameter: step for
/// step the core's loop over 10 s (two breaths learned from, the learned
/// table played in the third), and different from hinf-2dof once learned.
#[test]
fn fmu_runs_hinf_2dof_learn_as_the_core_does() {
    let (_dir, fmu) = support::packed_fmu();
    let learn = run_fmu(&fmu, "hinf-2dof-learn");
    let mut p = Params::default();
    p.control.kind = ControllerKind::Hinf2dofLearn;
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    for (k, (m, r)) in learn.iter().enumerate() {
        let s = cl.step(500.0);
        let (cm, cr) = (testlung::units::to_lps(s.meas.flow_m3ps), testlung::units::to_lps(s.flow_ref));
        assert!((m - cm).abs() <= 1e-12 && (r - cr).abs() <= 1e-12, "step {k}: FMU ({m}, {r}) vs core ({cm}, {cr})");
    }
    assert_eq!(cl.control().learning().map(|l| l.learned), Some(2));
    let two = run_fmu(&fmu, "hinf-2dof");
    assert_eq!(learn[..4000], two[..4000], "the first breath is hinf-2dof's");
    assert!(learn[8000..].iter().zip(&two[8000..]).any(|(a, b)| a != b), "the learned table plays in the third breath");
}
