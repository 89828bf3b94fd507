//! The patient library through the FMU's instance API (the same calls the
//! C entry points make): every preset runs, tunable patient keys may be set
//! in any order, a compliance step makes no flow spike, and the "cannot
//! follow" warning appears for a pressure-support ventilator on the paper's
//! rig and not for the paper's own experiment.

use testlung::patient::PRESETS;
use testlung::variables::by_name;
use testlung_fmu::fmi2::instance::Instance;
use testlung_fmu::fmi2::types::Status;
use testlung_fmu::models::test_lung::TestLung;

type I = Instance<TestLung>;

fn vr(name: &str) -> u32 {
    by_name(name).map(|v| v.vr).unwrap_or_else(|| panic!("no variable {name}"))
}

fn start(strings: &[(&str, &str)], reals: &[(&str, f64)]) -> I {
    let mut i = I::new("p", true, None).unwrap();
    for (k, v) in strings {
        assert_eq!(i.set::<String>(&[vr(k)], &[v.to_string()]), Status::Ok, "{k}: {:?}", i.take_messages());
    }
    for (k, v) in reals {
        assert_eq!(i.set::<f64>(&[vr(k)], &[*v]), Status::Ok, "{k}: {:?}", i.take_messages());
    }
    assert_eq!(i.setup_experiment(0.0, None), Status::Ok);
    i.enter_initialization_mode();
    assert_eq!(i.exit_initialization_mode(), Status::Ok, "{:?}", i.take_messages());
    i
}

fn get(i: &mut I, name: &str) -> f64 {
    let mut o = [0.0];
    assert_eq!(i.get::<f64>(&[vr(name)], &mut o), Status::Ok, "{name}");
    o[0]
}

#[test]
fn every_preset_runs_60_s_through_the_fmu() {
    for p in PRESETS {
        let mut i = start(&[("patient", p.name), ("rig.size", p.rig.name())], &[]);
        let mut vol = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..6000 {
            let s = i.do_step(k as f64 * 0.01, 0.01);
            assert!(s == Status::Ok || s == Status::Warning, "{}: step {k}: {:?}", p.name, i.take_messages());
            let v = get(&mut i, "lung_volume");
            vol = (vol.0.min(v), vol.1.max(v));
        }
        let mut n = [0i32];
        i.get::<i32>(&[vr("onset_count")], &mut n);
        // every preset breathes: about rate·60 s onsets, and a tidal excursion
        assert!(n[0] >= 5, "{}: {} onsets in 60 s", p.name, n[0]);
        assert!(vol.1 - vol.0 > 0.5 * p.vt_range_l.0, "{}: excursion {} L", p.name, vol.1 - vol.0);
        // the on-line analysis sees a breath per effort at constant pressure
        // (the preset's own flow thresholds: a preterm's peak flow, ≈ 0.04
        // L/s, is below the default 0.05 L/s), the last ones not yet final
        let mut b = [0i32];
        i.get::<i32>(&[vr("breath_count")], &mut b);
        assert!(b[0] >= n[0] - 3 && b[0] <= n[0], "{}: {} breaths for {} onsets", p.name, b[0], n[0]);
    }
}

/// T_i + T_e ≤ 1/f, checked on the consistent set at the next doStep:
/// going from 15/min (1.3 + 1.5 s) to 30/min with T_i 0.8, T_e 1.0 is
/// inconsistent after the first one or two sets in most orders; every
/// order must end applied, and the instance usable.
#[test]
fn rate_t_insp_and_t_exp_may_be_set_in_any_order() {
    let keys = [("effort.rate", 30.0), ("effort.t_insp", 0.8), ("effort.t_exp", 1.0)];
    let orders = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    for o in orders {
        let mut i = start(&[], &[]);
        for k in 0..100 {
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
        }
        for &j in &o {
            let (k, v) = keys[j];
            assert_eq!(i.set::<f64>(&[vr(k)], &[v]), Status::Ok, "{o:?} {k}: {:?}", i.take_messages());
        }
        assert_eq!(i.do_step(0.1, 1e-3), Status::Ok, "{o:?}: {:?}", i.take_messages());
        let lp = i.model().closed_loop().unwrap();
        assert_eq!(lp.control().reference().period_steps(), Some(2000), "{o:?}: the new rate applies");
        for k in 0..10 {
            assert_eq!(i.do_step(0.101 + k as f64 * 1e-3, 1e-3), Status::Ok);
        }
    }
}

/// A set still inconsistent at doStep is discarded as a whole, the warning
/// names every key involved, the step goes on with the last consistent set
/// and the instance stays usable.
#[test]
fn an_inconsistent_set_is_discarded_with_a_warning_naming_the_keys() {
    let mut i = start(&[], &[]);
    assert_eq!(i.do_step(0.0, 1e-3), Status::Ok);
    i.take_messages();
    assert_eq!(i.set::<f64>(&[vr("effort.rate")], &[30.0]), Status::Ok);
    assert_eq!(i.set::<f64>(&[vr("lung.compliance")], &[0.02]), Status::Ok);
    assert_eq!(i.do_step(1e-3, 1e-3), Status::Warning);
    let m = i.take_messages();
    let w = m.iter().find(|m| m.category == "logStatusWarning").unwrap_or_else(|| panic!("{m:?}"));
    for k in ["effort.rate", "lung.compliance", "T_i + T_e"] {
        assert!(w.text.contains(k), "{k} missing in: {}", w.text);
    }
    assert!((get(&mut i, "effort.rate") - 15.0).abs() < 1e-12, "the last consistent set stays");
    assert!((get(&mut i, "lung.compliance") - 0.015).abs() < 1e-15);
    for k in 2..50 {
        assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
    }
}

/// The case: C 0.015 → 0.03 L/hPa mid-run made a 2.38 L/s inflow
/// spike; with the recoil kept continuous the reference flow moves by no
/// more than its ordinary step-to-step change.
#[test]
fn a_compliance_step_makes_no_flow_spike() {
    let mut i = start(&[], &[]);
    let mut prev = 0.0;
    let mut worst_before = 0.0f64;
    for k in 0..1000 {
        assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Status::Ok);
        let f = get(&mut i, "flow_ref");
        if k > 0 {
            worst_before = worst_before.max((f - prev).abs());
        }
        prev = f;
    }
    assert_eq!(i.set::<f64>(&[vr("lung.compliance")], &[0.03]), Status::Ok);
    assert_eq!(i.do_step(1.0, 1e-3), Status::Ok);
    let f = get(&mut i, "flow_ref");
    assert!((f - prev).abs() <= 2.0 * worst_before + 1e-3, "flow_ref jumped {} L/s (ordinary step change ≤ {worst_before})", f - prev);
}

/// A flow-triggered pressure support (PEEP 5, +15 hPa, trigger 2 L/min,
/// cycling at 25 % of peak flow, at most 2 s), written here as the test's
/// own ventilator.
struct Psv {
    on: bool,
    t0: f64,
    peak: f64,
}

impl Psv {
    fn p_aw(&mut self, t: f64, flow_lps: f64) -> f64 {
        if !self.on && flow_lps > 2.0 / 60.0 && t - self.t0 > 0.5 {
            (self.on, self.t0, self.peak) = (true, t, 0.0);
        }
        if self.on {
            self.peak = self.peak.max(flow_lps);
            if (t - self.t0 > 0.1 && flow_lps < 0.25 * self.peak) || t - self.t0 > 2.0 {
                self.on = false;
            }
        }
        if self.on {
            20.0
        } else {
            5.0
        }
    }
}

fn warnings(i: &mut I) -> Vec<String> {
    i.take_messages().into_iter().filter(|m| m.category == "logStatusWarning").map(|m| m.text).collect()
}

#[test]
fn the_rig_says_when_it_cannot_follow_and_not_in_the_paper_experiment() {
    // the paper's experiment: constant 5 hPa, 60 s
    let mut i = start(&[], &[]);
    for k in 0..6000 {
        assert_eq!(i.do_step(k as f64 * 0.01, 0.01), Status::Ok);
    }
    assert!(warnings(&mut i).is_empty());
    // pressure support on the paper's rig and patient
    let mut i = start(&[], &[]);
    let mut vent = Psv { on: false, t0: -1.0, peak: 0.0 };
    let (mut stops, mut warned_steps, mut stop_warnings) = (0, 0, 0);
    for k in 0..40_000 {
        let t = k as f64 * 1e-3;
        let f = get(&mut i, "flow");
        let p = vent.p_aw(t, f);
        assert_eq!(i.set::<f64>(&[vr("p_aw")], &[p]), Status::Ok);
        let s = i.do_step(t, 1e-3);
        assert!(s == Status::Ok || s == Status::Warning);
        let mut b = [false];
        i.get::<bool>(&[vr("rig_on_stop")], &mut b);
        stops += b[0] as u32;
        let w = warnings(&mut i);
        if !w.is_empty() {
            assert_eq!(s, Status::Warning);
            assert!(w[0].contains("could not follow"), "{}", w[0]);
            stop_warnings += w[0].contains("end stop") as u32;
            warned_steps += 1;
        }
    }
    assert!(stops > 100, "the supported breaths drive the plate onto the stop ({stops} steps)");
    assert!(stop_warnings >= 3, "{stop_warnings} end-stop warnings");
    let mut n = [0i32];
    i.get::<i32>(&[vr("onset_count")], &mut n);
    assert!(warned_steps >= 3 && warned_steps <= n[0] + 1, "{warned_steps} warnings for {} breaths (at most one per breath)", n[0]);
}

/// A preterm breathing on its own at constant pressure on the paper's rig
/// (the rig its preset names): the plate sticks at each flow reversal and a
/// fifth of every 5 mL breath is lost, with the flow error always under the
/// 0.1 L/s of `tracking_ok`. The tidal-volume criterion says so: the
/// outputs show the missed cycles with their error, and the warning names
/// the volume (docs/patients.md §12). The expected error is recomputed here
/// from the FMU's own flows: the excursion of ∫flow_true over each cycle
/// between two valleys of ∫flow_ref.
#[test]
fn a_small_patient_whose_volume_the_rig_misses_is_warned() {
    let preterm = PRESETS.iter().find(|p| p.name == "preterm").expect("the preterm preset");
    let mut i = start(&[("patient", "preterm"), ("rig.size", preterm.rig.name()), ("reference.placement", "auto")], &[]);
    let (mut volume_warnings, mut missed, mut cycles_seen) = (0, 0, 0);
    let mut last_cycles = 0;
    let (mut v_ref, mut v_true) = (0.0f64, 0.0f64);
    let mut vr_hist = Vec::new();
    let mut vt_hist = Vec::new();
    let mut errors = Vec::new();
    for k in 0..30_000 {
        let (q_ref, q_true) = (get(&mut i, "flow_ref"), get(&mut i, "flow_true"));
        v_ref += q_ref * 1e-3;
        v_true += q_true * 1e-3;
        vr_hist.push(v_ref);
        vt_hist.push(v_true);
        let s = i.do_step(k as f64 * 1e-3, 1e-3);
        assert!(s == Status::Ok || s == Status::Warning);
        let w = warnings(&mut i);
        volume_warnings += w.iter().filter(|m| m.contains("tidal volume was missed")).count();
        let mut c = [0i32];
        i.get::<i32>(&[vr("rig_volume_cycles")], &mut c);
        if c[0] != last_cycles {
            last_cycles = c[0];
            cycles_seen += 1;
            let mut ok = [true];
            i.get::<bool>(&[vr("rig_volume_ok")], &mut ok);
            missed += !ok[0] as u32;
            errors.push(get(&mut i, "rig_volume_error"));
        }
    }
    assert!(cycles_seen >= 25, "{cycles_seen} cycles scored in 30 s at 60/min");
    assert!(missed as f64 >= 0.8 * cycles_seen as f64, "{missed} of {cycles_seen} missed");
    assert!(volume_warnings >= 5, "{volume_warnings} volume warnings");
    // independent: one breath per second (60/min), so one valley of V* in
    // each second; the excursion ratio over the breaths between the
    // valleys of 10 … 29 s, from the FMU's flows
    let exc = |v: &[f64], a: usize, b: usize| {
        let w = &v[a..b];
        w.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - w.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    let valley = |s: usize| (s * 1000..(s + 1) * 1000).min_by(|a, b| vr_hist[*a].total_cmp(&vr_hist[*b])).unwrap_or(s * 1000);
    let valleys: Vec<usize> = (10..30).map(valley).collect();
    let (mut want, mut got) = (0.0, 0.0);
    for w in valleys.windows(2) {
        want += exc(&vr_hist, w[0], w[1]);
        got += exc(&vt_hist, w[0], w[1]);
    }
    let ratio_pct = 100.0 * (got / want - 1.0);
    let mean_reported = errors[errors.len() / 3..].iter().sum::<f64>() / (errors.len() - errors.len() / 3) as f64;
    assert!(ratio_pct < -10.0, "the rig loses more than 10 % of the preterm's breath: {ratio_pct:.1} %");
    assert!((mean_reported - ratio_pct).abs() < 3.0, "reported mean {mean_reported:.1} % vs the FMU's own flows {ratio_pct:.1} %");
}
