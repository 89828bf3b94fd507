//! Tests of the ventilator from first principles: closed forms on a passive
//! RC lung with the ideal rig, trigger and lockout on constructed flows,
//! backup breaths in apnea, the VC-AC volume, the errors.

use super::*;
use crate::params::{ControllerKind, Params, RigParams};
use crate::units;

fn psv_direct() -> VentParams {
    VentParams { lockout: 0.0, rate: 0.0, ..VentParams::default() }
}

/// A passive RC lung (R hPa·s/L, C L/hPa) at rest at PEEP with the ideal
/// rig and the ideal controller (the plate moves exactly as the lung model's flow).
fn passive_lung(r_hpa_s_l: f64, c_l_hpa: f64, peep_hpa: f64) -> Params {
    let mut p = Params { rig: RigParams::ideal(), ..Params::default() };
    p.control.kind = ControllerKind::Ideal;
    p.effort.enabled = false;
    p.lung.resistance = units::HPA_S_PER_L.to_si(r_hpa_s_l);
    p.lung.compliance = units::L_PER_HPA.to_si(c_l_hpa);
    p.sim.p_aw = units::HPA.to_si(peep_hpa);
    p
}

fn run(p: &Params, v: VentParams, seconds: f64) -> Vec<CoupledStep> {
    let mut cl = ClosedLoop::from_params(p).unwrap();
    let mut vent = Ventilator::new(v).unwrap();
    let mut out = Vec::new();
    couple(&mut cl, &mut vent, (seconds / p.sim.ts).round() as u64, |s| out.push(*s)).unwrap();
    out
}

/// PCV with a pressure step (rise time 0) on a passive RC lung: the volume
/// delivered over T_i is C·ΔP·(1 − e^(−T_i/RC)) (the lung's step is exact,
/// so the agreement is to rounding), and T_i is exactly n·Ts.
#[test]
fn pcv_on_a_passive_rc_lung_delivers_the_closed_form_volume() {
    let (r, c, dp, ti) = (5.0, 0.02, 10.0, 0.3);
    let p = passive_lung(r, c, 5.0);
    let v = VentParams { mode: Mode::Pcv, trigger: Trigger::Off, p_insp: units::HPA.to_si(dp), rise_time: 0.0, t_insp: ti, rate: 20.0 / 60.0, ..VentParams::default() };
    let tr = run(&p, v, 7.0);
    let starts: Vec<usize> = tr.iter().enumerate().filter(|(_, s)| matches!(s.vent.event, Some(Event::BreathStart { .. }))).map(|(i, _)| i).collect();
    let cycles: Vec<usize> = tr.iter().enumerate().filter(|(_, s)| s.vent.event == Some(Event::CycleOff)).map(|(i, _)| i).collect();
    assert_eq!(starts, vec![3000, 6000], "mandatory breaths at t = 3, 6 s (the timer starts at t = 0)");
    assert_eq!(cycles, vec![3300, 6300], "T_i = 0.3 s = 300 ticks");
    let tau = r * c; // s
    let vt_closed = c * dp * (1.0 - (-ti / tau).exp()); // L
    for &s in &starts[..2] {
        // the lung is at rest at PEEP before each breath (3 s = 30 τ after the last, e^-30 ≈ 1e-13)
        let dv = units::LITRE.from_si(tr[s + 300].sample.volume - tr[s].sample.volume);
        assert!((dv - vt_closed).abs() < 1e-9, "Vt {dv} L vs closed form {vt_closed} L");
        for (k, step) in tr.iter().enumerate().skip(s).take(300) {
            assert_eq!(units::HPA.from_si(step.vent.p_aw), 15.0, "tick {k}");
        }
        assert_eq!(units::HPA.from_si(tr[s + 300].vent.p_aw), 5.0);
    }
    // the ventilator's own volume (rectangle sum of the measured flow) is the
    // same breath within one step's share of the volume
    let mut vent = Ventilator::new(v).unwrap();
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    couple(&mut cl, &mut vent, 3400, |_| {}).unwrap();
    let own = units::LITRE.from_si(vent.stats().vt_delivered);
    assert!((own - vt_closed).abs() < 0.02 * vt_closed, "{own} vs {vt_closed}");
}

/// The rise time: a linear ramp from PEEP to PEEP + ΔP over T_rise.
#[test]
fn pressure_ramp_rises_linearly_over_the_rise_time() {
    let v = VentParams { mode: Mode::Pcv, trigger: Trigger::Off, rise_time: 0.1, t_insp: 0.5, rate: 0.2, ..VentParams::default() };
    let mut vent = Ventilator::new(v).unwrap();
    for _ in 0..5000 {
        assert_eq!(vent.step(0.0).unwrap().p_aw, 500.0, "PEEP until the first mandatory breath at 60/rate = 5 s");
    }
    for j in 0..200u32 {
        let p = units::HPA.from_si(vent.step(0.0).unwrap().p_aw);
        let expect = 5.0 + 10.0 * (f64::from(j + 1) * 1e-3 / 0.1).min(1.0);
        assert!((p - expect).abs() < 1e-12, "j = {j}: {p} vs {expect}");
    }
}

/// Flow trigger on a constructed ramp q_k = a·k: it fires at the first
/// sample with q_k > sensitivity, k* = floor(q_trig/a) + 1, and not before.
#[test]
fn flow_trigger_fires_at_the_first_sample_above_the_sensitivity() {
    let v = psv_direct(); // 2 L/min
    let a: f64 = 0.03e-3 / 60.0; // m³/s per tick (0.03 L/min per tick)
    let q_trig: f64 = 2e-3 / 60.0;
    let k_star = (q_trig / a).floor() as u64 + 1; // 2/0.03 = 66.7: k* = 67
    let mut vent = Ventilator::new(v).unwrap();
    for k in 0..k_star + 5 {
        let q = a * k as f64;
        let out = vent.step(q).unwrap();
        if k < k_star {
            assert_eq!(out.event, None, "no trigger at k = {k}, q = {} L/min", units::L_PER_MIN.from_si(q));
        } else if k == k_star {
            assert!(q > q_trig && a * (k - 1) as f64 <= q_trig);
            assert_eq!(out.event, Some(Event::BreathStart { triggered: true }), "k = {k}");
            assert_eq!(out.phase, Phase::Inspiration);
            break;
        }
    }
    assert_eq!(vent.stats().triggered, 1);
}

/// Lockout: after a flow-cycled breath the flow stays above the trigger;
/// the next trigger is exactly `lockout` after the cycle-off.
#[test]
fn trigger_lockout_is_respected() {
    let v = VentParams { lockout: 0.15, rate: 0.0, ..VentParams::default() };
    let mut vent = Ventilator::new(v).unwrap();
    let flow = |k: u64| -> f64 {
        match k {
            0..=9 => 0.0,
            10..=29 => 1e-3,  // 1 L/s: triggers at 10, peak 1 L/s
            _ => 0.1e-3,       // 0.1 L/s < 25 % of the peak: cycles at 30; still > 2 L/min
        }
    };
    let mut events = Vec::new();
    for k in 0..400 {
        if let Some(e) = vent.step(flow(k)).unwrap().event {
            events.push((k, e));
        }
    }
    assert_eq!(events[0], (10, Event::BreathStart { triggered: true }));
    assert_eq!(events[1], (30, Event::CycleOff));
    assert_eq!(events[2], (30 + 150, Event::BreathStart { triggered: true }), "{events:?}");
    // the second breath: peak 0.1 L/s, flow never below 25 % of it: cycles at the time limit
    assert_eq!(events.len(), 3);
}

/// Pressure trigger: with R_exp the port pressure is PEEP − R_exp·q; it
/// fires at the first sample where the drop reaches the sensitivity.
#[test]
fn pressure_trigger_fires_at_the_drop() {
    let v = VentParams { trigger: Trigger::Pressure, r_exp: units::HPA_S_PER_L.to_si(5.0), trigger_pressure: 100.0, ..psv_direct() };
    let mut vent = Ventilator::new(v).unwrap();
    // q_k = 0.01 L/s per tick: the drop 5·q reaches 1 hPa at q = 0.2 L/s, k = 20
    for k in 0..=20u64 {
        let out = vent.step(1e-5 * k as f64).unwrap();
        if k < 20 {
            assert_eq!(out.event, None, "k = {k}");
            let drop = 5.0 - units::HPA.from_si(out.p_aw);
            assert!((drop - 5.0 * 0.01 * k as f64).abs() < 1e-9);
        } else {
            assert_eq!(out.event, Some(Event::BreathStart { triggered: true }));
        }
    }
}

/// Backup rate: a passive lung (apnea) on PSV gets mandatory breaths every
/// 60/rate s from t = 60/rate on, none of them triggered.
#[test]
fn backup_rate_gives_mandatory_breaths_in_apnea() {
    let p = passive_lung(1.0, 0.015, 5.0);
    let tr = run(&p, VentParams { rate: 12.0 / 60.0, ..VentParams::default() }, 21.0);
    let starts: Vec<(usize, Event)> =
        tr.iter().enumerate().filter_map(|(i, s)| s.vent.event.filter(|e| matches!(e, Event::BreathStart { .. })).map(|e| (i, e))).collect();
    assert_eq!(starts, (1..=4).map(|n| (5000 * n, Event::BreathStart { triggered: false })).collect::<Vec<_>>());
    // each backup breath is flow-cycled: it ends when the flow falls below 25 % of its peak
    let n_cycles = tr.iter().filter(|s| s.vent.event == Some(Event::CycleOff)).count();
    assert_eq!(n_cycles, 4);
}

/// The on-line outputs (`breath_mandatory`, `breath_asynchrony`) of the
/// same apnea on PSV with the ventilator's rate given to the analysis
/// (`monitor.backup_rate`, docs/ventilation.md § Asynchrony): the backup
/// breaths at 5, 10, 15 s are mandatory and no auto-trigger (the first is
/// 5 s after the trace's start: at the interval, so judged); without the
/// rate every one is an auto-trigger (code 2) and none mandatory.
#[test]
fn backup_breaths_are_shown_mandatory_when_the_rate_is_known() {
    for known in [true, false] {
        let mut p = passive_lung(1.0, 0.015, 5.0);
        p.monitor.backup_rate = if known { 12.0 / 60.0 } else { 0.0 };
        let tr = run(&p, VentParams { rate: 12.0 / 60.0, ..VentParams::default() }, 21.0);
        let mut shown = Vec::new();
        let mut count = 0;
        for s in &tr {
            let b = s.sample.breath;
            if b.count != count {
                count = b.count;
                shown.push((b.mandatory, b.code));
            }
        }
        // breaths from 5 and 10 s are final at the starts at 10 and 15 s
        // (the one from 15 s at 20 s)
        assert_eq!(shown.len(), 3, "known {known}: {shown:?}");
        let want = if known { (true, 0) } else { (false, crate::ventilation::Asynchrony::AUTO_TRIGGER) };
        assert!(shown.iter().all(|x| *x == want), "known {known}: {shown:?}");
    }
}

/// VC-AC on a passive RC lung: the flow settles at the set flow and the
/// breath is volume-cycled at V_t (to one sample's volume q·Ts).
#[test]
fn vc_ac_delivers_the_set_volume_at_the_set_flow() {
    let p = passive_lung(5.0, 0.03, 5.0);
    let v = VentParams {
        mode: Mode::VcAc,
        trigger: Trigger::Off,
        vt: 0.3e-3,
        insp_flow: 0.5e-3,
        vc_compliance: units::L_PER_HPA.to_si(0.005),
        rate: 0.2,
        ..VentParams::default()
    };
    let tr = run(&p, v, 7.0);
    let s = tr.iter().position(|s| matches!(s.vent.event, Some(Event::BreathStart { .. }))).unwrap();
    let e = tr.iter().position(|s| s.vent.event == Some(Event::CycleOff)).unwrap();
    // In ideal mode the flow measured at t_k is the lung's mean flow over
    // [t_k, t_{k+1}), so the ventilator's rectangle sum at the cycle tick e
    // is the lung's volume from t_{s+1} to t_{e+1}; volume cycling stops at
    // the first sum ≥ V_t, at most one sample's volume q·Ts (0.5 mL) later.
    let dv = tr[e + 1].sample.volume - tr[s + 1].sample.volume;
    let one = 0.5e-3 * 1e-3;
    assert!(dv >= 0.3e-3 && dv <= 0.3e-3 + 1.05 * one, "Vt {} L", dv * 1e3);
    // the integral term removes the ramp error: the flow ends at the set flow
    let q_late = tr[e - 1].sample.meas.flow_m3ps;
    assert!((q_late - 0.5e-3).abs() < 0.01 * 0.5e-3, "{q_late}");
    // T_i = V_t/q_set plus the controller's lag (≈ R·C_v = 25 ms)
    let ti = (e - s) as f64 * 1e-3;
    assert!(ti > 0.6 && ti < 0.65, "T_i {ti}");
}

/// CPAP: PEEP (minus R_exp·q), no breaths.
#[test]
fn cpap_holds_peep() {
    let v = VentParams { mode: Mode::Cpap, ..VentParams::default() };
    let mut vent = Ventilator::new(v).unwrap();
    for k in 0..20000 {
        let out = vent.step(if k % 100 < 50 { 1e-3 } else { -1e-3 }).unwrap();
        assert_eq!(out.p_aw, 500.0);
        assert_eq!(out.event, None);
    }
}

#[test]
fn errors_name_the_key_and_the_range() {
    let e = VentParams { peep: 5000.0, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert_eq!(e, "ventilator.peep = 50 hPa is out of range: allowed 0 … 30 hPa");
    let e = VentParams { cycle_off: 0.95, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert_eq!(e, "ventilator.cycle_off = 95 % is out of range: allowed 1 … 90 %");
    let e = VentParams { trigger_flow: f64::NAN, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert!(e.starts_with("ventilator.trigger_flow = NaN L/min is out of range: allowed 0.1 … 30 L/min"), "{e}");
    let mut p = VentParams::default();
    assert_eq!(p.set_override("ventilator.trigger_flow=3").unwrap(), "trigger_flow");
    assert!((p.trigger_flow - 0.05e-3).abs() < 1e-15);
    assert!(p.set_override("rate=61").unwrap_err().to_string().contains("allowed 0 … 60 1/min"));
    assert!(p.set_override("flux=1").unwrap_err().to_string().contains("unknown ventilator key `flux`; the keys are: mode, trigger, peep"));
    assert!(p.set_override("mode=bipap").unwrap_err().to_string().contains("not one of: pcv, psv, vcv"));
    assert!(p.set_override("peep=five").unwrap_err().to_string().contains("`five` is not a number"));
    assert!(p.set_override("peep").unwrap_err().to_string().contains("not KEY=VALUE"));
    let e = VentParams { trigger: Trigger::Pressure, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert!(e.contains("needs ventilator.r_exp > 0"), "{e}");
    let e = VentParams { mode: Mode::Pcv, t_insp: 5.0, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert!(e.contains("leaves no expiration"), "{e}");
    let e = VentParams { peep: 3000.0, p_support: 4000.0, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert!(e.contains("exceeds ventilator.p_max = 60 hPa"), "{e}");
    let e = VentParams { mode: Mode::VcAc, vt: 2e-3, insp_flow: 0.1e-3, ..VentParams::default() }.validate().unwrap_err().to_string();
    assert!(e.contains("exceeds ventilator.t_insp_max"), "{e}");
    let mut v = Ventilator::new(VentParams::default()).unwrap();
    assert!(v.step(f64::NAN).unwrap_err().to_string().contains("not finite"));
    let mut cl = ClosedLoop::from_params(&passive_lung(1.0, 0.015, 5.0)).unwrap();
    let mut v2 = Ventilator::new(VentParams { ts: 2e-3, ..VentParams::default() }).unwrap();
    assert!(couple(&mut cl, &mut v2, 1, |_| {}).unwrap_err().to_string().contains("differs from the lung's sim.ts"));
}

/// The defaults are valid and every key's default lies in its range.
#[test]
fn defaults_are_valid() {
    VentParams::default().validate().unwrap();
    for m in Mode::NAMES {
        let mut p = VentParams::default();
        p.set_key("mode", m).unwrap();
        p.validate().unwrap();
        assert_eq!(p.mode.name(), m);
    }
}

/// docs/ventilator.md's parameter table is the generated one.
#[test]
fn docs_parameter_table_is_current() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/ventilator.md")).unwrap();
    let table = keys::markdown_table();
    assert!(doc.contains(&table), "docs/ventilator.md: replace the parameter table with:\n{table}");
}

/// PSV on the default patient, analysed by the ventilation module (pressure
/// segmentation: the ventilator's cycles). Returns (efforts, breaths,
/// double triggers, ventilator-triggered breaths).
fn psv_double_triggers(p: &Params, v: VentParams, seconds: f64) -> (u64, u64, u64, u64) {
    let tr = run(p, v, seconds);
    let samples: Vec<_> = tr.iter().map(|s| analysis_sample(&s.sample)).collect();
    let th = crate::ventilation::Thresholds { segment_on: crate::ventilation::SegmentOn::Pressure, ..Default::default() };
    let a = crate::ventilation::analyze(&samples, &th).unwrap();
    let trig = tr.iter().filter(|s| s.vent.event == Some(Event::BreathStart { triggered: true })).count() as u64;
    (a.summary.efforts, a.summary.breaths, a.summary.double_triggers, trig)
}

/// Issue 11's case: PSV (PEEP 5, support 15 hPa, flow trigger 2 L/min,
/// cycling 25 %, the defaults) on the default patient (R·C = 15 ms, effort
/// T_i = 1.3 s) double-triggers: the breath cycles off ≈ 0.1 s into a 1.3 s
/// effort and the effort triggers again after the lockout. Measured (60 s):
/// 15 efforts, 45 ventilator cycles, 30 double triggers. Cycling at 60 %
/// alone does not remove it (29); R·C = 225 ms (R = 15 hPa·s/L) does (0).
#[test]
fn psv_on_the_default_patient_double_triggers_and_a_slow_lung_does_not() {
    let v = VentParams::default();
    let p = Params::default();
    let (efforts, breaths, dt, trig) = psv_double_triggers(&p, v, 60.0);
    assert_eq!(efforts, 15);
    assert!(dt >= efforts && breaths >= 2 * efforts, "efforts {efforts}, breaths {breaths}, double triggers {dt}");
    assert!(trig >= breaths, "every cycle is patient-triggered");
    let (e60, _, dt60, _) = psv_double_triggers(&p, VentParams { cycle_off: 0.6, ..v }, 60.0);
    assert!(dt60 >= e60, "cycling at 60 %: {dt60} double triggers in {e60} efforts");
    let mut slow = p.clone();
    slow.lung.resistance = units::HPA_S_PER_L.to_si(15.0);
    let (es, bs, dts, _) = psv_double_triggers(&slow, v, 60.0);
    assert_eq!(dts, 0, "R·C = 225 ms: {bs} breaths, {es} efforts");
    assert!(bs + 1 >= es && bs <= es, "one cycle per effort: {bs} breaths, {es} efforts");
}

/// Breaths that become final at the same step — a triggered breath waits
/// for its effort's p_mus nadir, and the double-triggered breaths of that
/// effort become final with it — are shown one after the other: the
/// samples' breath count rises by at most one per step through every value,
/// and each breath's outputs are the ones the monitor made final for it.
/// The default PSV on the paper's patient double-triggers in every effort
/// (`simulate --ventilator psv`: 19 of 24 breaths in 20 s).
#[test]
fn breaths_final_at_the_same_step_are_each_shown() {
    let p = Params { reference: crate::params::ReferenceParams { volume_check: false, ..Params::default().reference }, ..Params::default() };
    let v = VentParams::default();
    let mut cl = ClosedLoop::from_params(&p).unwrap();
    let mut vent = Ventilator::new(v).unwrap();
    let (mut shown, mut lagged, mut seen, mut samples) = (0u64, 0u32, Vec::new(), Vec::new());
    let n = (20.0 / p.sim.ts).round() as u64;
    for _ in 0..n {
        let mut one = None;
        couple(&mut cl, &mut vent, 1, |s| one = Some(*s)).unwrap();
        let s = one.unwrap().sample;
        samples.push(cl.analysed(&s));
        assert!(s.breath.count == shown || s.breath.count == shown + 1, "count {} after {shown}", s.breath.count);
        if s.breath.count == shown + 1 {
            seen.push(s.breath);
        }
        shown = s.breath.count;
        lagged += (cl.breath_monitor().outputs().count > shown + 1) as u32;
    }
    assert!(lagged > 0, "no step with several breaths final at once: the case is not exercised");
    // every breath shown is that breath of the batch analysis of the same samples
    let th = crate::ventilation::Thresholds { segment_on: p.monitor.breath_segment, ..Default::default() };
    let batch = crate::ventilation::analyze(&samples, &th).unwrap();
    assert!(seen.len() >= 20 && seen.len() <= batch.breaths.len(), "{} shown, {} in the batch", seen.len(), batch.breaths.len());
    for (i, (o, b)) in seen.iter().zip(&batch.breaths).enumerate() {
        assert_eq!(o.count, i as u64 + 1);
        assert_eq!((o.vt_insp, o.vt_exp, o.pip, o.peep, o.t_i, o.code), (b.vt_insp, b.vt_exp, b.pip, b.peep, b.t_i, b.asynchrony.0), "breath {}", i + 1);
    }
}
