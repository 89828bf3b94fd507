//! The ventilator's phase through the FMU (`ventilator_phase`, Integer
//! input): with `monitor.breath_segment = "phase"` the FMU's on-line
//! analysis segments breaths where the coupled ventilator declares them, as
//! the in-process `testlung simulate --ventilator` run does. Two FMU
//! instances (TestLung and Ventilator, through the instance API the C entry
//! points call) in the master order of `examples/vent_lung_fmpy.py`, VC-AC
//! on an adult patient: every breath the FMU reports is the in-process
//! run's, and delivers the set volume, which the pressure rule cuts.

use testlung::closed_loop::ClosedLoop;
use testlung::params::Params;
use testlung::ventilation::BreathOutputs;
use testlung::ventilator::{self, VentParams, Ventilator as CoreVentilator};
use testlung_fmu::fmi2::instance::Instance;
use testlung_fmu::fmi2::types::Status;
use testlung_fmu::models::test_lung::TestLung;
use testlung_fmu::models::ventilator::{self as vent_model, Ventilator};

type Lung = Instance<TestLung>;
type Vent = Instance<Ventilator>;

fn vr(name: &str) -> u32 {
    testlung::variables::by_name(name).map(|v| v.vr).unwrap_or_else(|| panic!("no TestLung variable {name}"))
}
fn vent_vr(name: &str) -> u32 {
    vent_model::variables().iter().find(|v| v.name == name).map(|v| v.vr).unwrap_or_else(|| panic!("no Ventilator variable {name}"))
}

/// The lung's settings, as `simulate --ventilator vcv` makes them (couple.rs):
/// the ventilator's rate for the mandatory breaths, its volume and pressure
/// limit for the volume check; the string keys first (rig size, patient).
const STRINGS: [(&str, &str); 2] = [("rig.size", "adult"), ("patient", "normal_adult")];
const REALS: [(&str, f64); 3] = [("monitor.backup_rate", 12.0), ("reference.vt_set", 0.15), ("reference.p_aw_max", 60.0)];

fn lung(segment: &str) -> Lung {
    let mut i = Lung::new("lung", true, None).unwrap();
    for (k, v) in STRINGS.iter().chain(&[("monitor.breath_segment", segment)]) {
        assert_eq!(i.set::<String>(&[vr(k)], &[v.to_string()]), Status::Ok, "{k}: {:?}", i.take_messages());
    }
    for (k, v) in REALS {
        assert_eq!(i.set::<f64>(&[vr(k)], &[v]), Status::Ok, "{k}: {:?}", i.take_messages());
    }
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    i.enter_initialization_mode();
    assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
    i
}

fn vent() -> Vent {
    let mut v = Vent::new("vent", true, None).unwrap();
    assert_eq!(v.set::<String>(&[vent_vr("mode")], &["vcv".to_string()]), Status::Ok, "{:?}", v.take_messages());
    assert_eq!(v.setup_experiment(0.0, None), Status::Ok);
    v.enter_initialization_mode();
    assert_eq!(v.exit_initialization_mode(), Status::Ok, "{:?}", v.take_messages());
    v
}

/// One breath as the FMU's `breath_*` outputs show it (mL, hPa, s).
#[derive(Debug, Clone, Copy)]
struct Shown {
    count: i32,
    vt_insp: f64,
    vt_exp: f64,
    pip: f64,
    t_i: f64,
}

/// `seconds` of the pair at 1 ms, the phase connected or not; the breaths
/// in the order the lung shows them.
fn two_fmus(segment: &str, connect_phase: bool, seconds: f64) -> Vec<Shown> {
    let (mut l, mut v) = (lung(segment), vent());
    let h = 1e-3;
    let mut out = Vec::new();
    let mut last = 0;
    for k in 0..(seconds / h).round() as u64 {
        let t = k as f64 * h;
        let mut q = [0.0];
        assert_eq!(l.get::<f64>(&[vr("flow")], &mut q), Status::Ok);
        assert_eq!(v.set::<f64>(&[vent_vr("flow")], &q), Status::Ok);
        let (mut p, mut ph) = ([0.0], [0i32]);
        assert_eq!(v.get::<f64>(&[vent_vr("p_aw")], &mut p), Status::Ok);
        assert_eq!(v.get::<i32>(&[vent_vr("phase")], &mut ph), Status::Ok);
        assert_eq!(l.set::<f64>(&[vr("p_aw")], &p), Status::Ok);
        if connect_phase {
            assert_eq!(l.set::<i32>(&[vr("ventilator_phase")], &ph), Status::Ok);
        }
        let mut n = [0i32];
        assert_eq!(l.get::<i32>(&[vr("breath_count")], &mut n), Status::Ok);
        if n[0] != last {
            last = n[0];
            let mut x = [0.0; 4];
            let names = ["breath_vt_insp", "breath_vt_exp", "breath_pip", "breath_t_i"].map(vr);
            assert_eq!(l.get::<f64>(&names, &mut x), Status::Ok);
            out.push(Shown { count: n[0], vt_insp: x[0], vt_exp: x[1], pip: x[2], t_i: x[3] });
        }
        assert_eq!(v.do_step(t, h), Status::Ok, "{:?}", v.take_messages());
        let s = l.do_step(t, h);
        assert!(s == Status::Ok || s == Status::Warning, "t = {t}: {:?}", l.take_messages());
    }
    out
}

/// The in-process coupled run of the same settings (`ventilator::couple`, as
/// `simulate --ventilator vcv`): the breaths its samples show, in order.
fn in_process(seconds: f64) -> Vec<BreathOutputs> {
    let mut p = Params::default();
    for (k, v) in STRINGS.iter().chain(&[("monitor.breath_segment", "phase")]) {
        testlung::config::set_override(&mut p, &format!("{k}={v}")).unwrap();
    }
    for (k, v) in REALS {
        testlung::config::set_override(&mut p, &format!("{k}={v}")).unwrap();
    }
    let mut vp = VentParams::default();
    vp.set_key("mode", "vcv").unwrap();
    let mut cl = ClosedLoop::from_params_declared(&p).unwrap();
    let mut vent = CoreVentilator::new(vp).unwrap();
    let mut out: Vec<BreathOutputs> = Vec::new();
    ventilator::couple(&mut cl, &mut vent, (seconds / 1e-3).round() as u64, |s| {
        if s.sample.breath.count != out.last().map_or(0, |b| b.count) {
            out.push(s.sample.breath);
        }
    })
    .unwrap();
    out
}

#[test]
fn volume_control_breaths_through_the_fmu_are_the_ventilators_own() {
    let fmu = two_fmus("phase", true, 30.0);
    // VC-AC at 12/min for 30 s: 6 breath starts, the last not yet final
    assert!(fmu.len() >= 5, "{fmu:?}");
    for b in &fmu {
        assert!((b.vt_insp - 150.0).abs() < 2.0, "breath {}: Vt_insp {} mL, set 150", b.count, b.vt_insp);
    }
    // the in-process run, breath by breath (the FMU boundary carries p_aw in
    // hPa: Pa → hPa → Pa may cost an ulp, so the volumes agree to rounding)
    let inp = in_process(30.0);
    assert_eq!(fmu.len(), inp.len(), "FMU {fmu:?}\nin-process {inp:?}");
    for (a, b) in fmu.iter().zip(&inp) {
        assert_eq!(a.count as u64, b.count);
        assert!((a.vt_insp - b.vt_insp * 1e6).abs() < 1e-6, "breath {}: {} vs {} mL", a.count, a.vt_insp, b.vt_insp * 1e6);
        assert!((a.vt_exp - b.vt_exp * 1e6).abs() < 1e-6, "breath {}: {} vs {} mL", a.count, a.vt_exp, b.vt_exp * 1e6);
        assert!((a.pip - b.pip / 100.0).abs() < 1e-9, "breath {}: PIP {} vs {} hPa", a.count, a.pip, b.pip / 100.0);
        assert!((a.t_i - b.t_i).abs() < 1e-12, "breath {}: T_i {} vs {} s", a.count, a.t_i, b.t_i);
    }
    // the pressure rule on the same run cuts breaths short of the delivered volume
    let by_pressure = two_fmus("pressure", false, 30.0);
    assert!(by_pressure.iter().any(|b| b.vt_insp < 130.0), "{by_pressure:?}");
}

#[test]
fn the_phase_rule_without_the_phase_input_is_refused_at_the_first_step() {
    let mut l = lung("phase");
    assert_eq!(l.do_step(0.0, 1e-3), Status::Error);
    let msg = l.take_messages().iter().map(|m| m.text.as_str()).collect::<Vec<_>>().join("\n");
    assert!(msg.contains("ventilator_phase") && msg.contains("never set") && msg.contains("monitor.breath_segment"), "{msg}");
}

#[test]
fn a_phase_outside_0_1_is_refused_naming_the_range() {
    let mut l = lung("phase");
    assert_eq!(l.set::<i32>(&[vr("ventilator_phase")], &[2]), Status::Error);
    let msg = l.take_messages().iter().map(|m| m.text.as_str()).collect::<Vec<_>>().join("\n");
    assert!(msg.contains("ventilator_phase") && msg.contains('0') && msg.contains('1'), "{msg}");
    // the instance stays usable: a valid phase, then steps
    let mut l = lung("phase");
    assert_eq!(l.set::<i32>(&[vr("ventilator_phase")], &[1]), Status::Ok);
    let mut ph = [9];
    assert_eq!(l.get::<i32>(&[vr("ventilator_phase")], &mut ph), Status::Ok);
    assert_eq!(ph[0], 1);
    let s = l.do_step(0.0, 1e-3);
    assert!(s == Status::Ok || s == Status::Warning, "{:?}", l.take_messages());
}

/// No output depends on the phase at the same instant (it is declared for
/// the next step; `ModelStructure` lists no dependency on it): every Real
/// output reads the same before and after a change of the phase.
#[test]
fn the_phase_changes_no_output_of_the_current_step() {
    let mut l = lung("phase");
    assert_eq!(l.set::<i32>(&[vr("ventilator_phase")], &[0]), Status::Ok);
    for k in 0..50 {
        assert!(matches!(l.do_step(k as f64 * 1e-3, 1e-3), Status::Ok | Status::Warning));
    }
    let outs: Vec<u32> = testlung::variables::VARIABLES
        .iter()
        .filter(|v| v.causality == testlung::variables::Causality::Output && v.var_type() == testlung::variables::VarType::Real)
        .map(|v| v.vr)
        .collect();
    let (mut a, mut b) = (vec![0.0; outs.len()], vec![0.0; outs.len()]);
    assert_eq!(l.get::<f64>(&outs, &mut a), Status::Ok);
    assert_eq!(l.set::<i32>(&[vr("ventilator_phase")], &[1]), Status::Ok);
    assert_eq!(l.get::<f64>(&outs, &mut b), Status::Ok);
    assert_eq!(a, b);
}
