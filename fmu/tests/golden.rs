//! The packed TestLung.fmu, loaded by the `fmi` crate and stepped at 1 ms,
//! reproduces the core's golden traces bit for bit (the files and the
//! scenarios are in `tests/support/golden.rs` of the core package).

mod support;
#[path = "../../tests/support/golden.rs"]
mod golden;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use testlung::variables::by_name;

fn vr(name: &str) -> u32 {
    by_name(name).map(|v| v.vr).unwrap_or_else(|| panic!("{name} not in the table"))
}

fn run(fmu: &std::path::Path, name: &str) -> Vec<Vec<f64>> {
    let import: Fmi2Import = fmi::import::from_path(fmu).expect("import TestLung.fmu");
    let mut cs = import.instantiate_cs("golden", false, true).expect("instantiate");
    cs.setup_experiment(None, 0.0, None).expect("setup");
    cs.enter_initialization_mode().expect("enter init");
    // the golden traces are the paper's controller's (the default is hinf-2dof since issue 12)
    cs.set_string(&[vr("control.kind")], &[std::ffi::CString::new("hinf").unwrap()]).expect("set control.kind");
    cs.exit_initialization_mode().expect("exit init");
    let reals: Vec<&str> = golden::COLUMNS.iter().copied().filter(|c| *c != "t" && *c != "saturated").collect();
    let vrs: Vec<u32> = reals.iter().map(|n| vr(n)).collect();
    let (p_aw, sat) = (vr("p_aw"), vr("saturated"));
    let mut out = vec![0.0; vrs.len()];
    let mut b = [0i32];
    let dt = 1e-3;
    let mut rows = Vec::with_capacity(golden::STEPS);
    for k in 0..golden::STEPS {
        let t = k as f64 * dt;
        cs.set_real(&[p_aw], &[golden::p_aw_hpa(name, k)]).expect("set p_aw");
        cs.get_real(&vrs, &mut out).expect("get");
        cs.get_boolean(&[sat], &mut b).expect("get saturated");
        let row = golden::COLUMNS
            .iter()
            .map(|&c| match c {
                "t" => t,
                "saturated" => (b[0] != 0) as u8 as f64,
                n => out[reals.iter().position(|r| *r == n).unwrap()],
            })
            .collect();
        rows.push(row);
        cs.do_step(t, dt, true).expect("do_step");
    }
    cs.terminate().expect("terminate");
    rows
}

#[test]
fn fmu_reproduces_the_golden_traces() {
    let (_dir, fmu) = support::packed_fmu();
    for name in ["default", "pcv"] {
        golden::check(name, &run(&fmu, name));
    }
}
