//! The ventilation analysis against synthetic traces with known answers:
//! a square-wave pressure on an RC lung (closed form), one of each
//! asynchrony, a clean synchronous run, streaming == batch, irregular stamps.

mod ventilation_support;

use testlung::ventilation::{analyze, Analyzer, Asynchrony, Breath, Thresholds, VentSample};
use ventilation_support::*;

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs expected {b} (tol {tol})");
}

#[test]
fn rc_square_wave_every_ventilator_metric() {
    let rc = RcSquare::standard();
    let dt = 1e-3;
    let (v0, v1) = rc.v0_v1();
    let vt = v1 - v0;
    for with_volume in [true, false] {
        // to 30.05 s: the breath of 27 s ends when the next, at 30 s, has
        // inspired `min_insp_volume` (the flow rule's confirmation)
        let tr = rc.regular(-0.5, 30.05, dt, with_volume);
        let a = analyze(&tr, &Thresholds::default()).unwrap();
        assert_eq!(a.breaths.len(), 10, "breaths 0, 3, …, 27 s are complete");
        // Volume from the given column is exact; from the trapezoid it is off by
        // the two flow jumps at the boundaries, each ≤ |jump|·dt/2.
        let q_on = (rc.dp - v0 / rc.c) / rc.r;
        let q_off = -v1 / rc.tau();
        let vt_tol = if with_volume { 1e-12 } else { (q_on.abs() + q_off.abs()) * dt };
        for (n, b) in a.breaths.iter().enumerate() {
            close(b.t_start, 3.0 * n as f64, 1e-9, "t_start");
            close(b.t_i, rc.t_i, 1e-9, "T_i");
            close(b.t_e, rc.t_e, 1e-9, "T_e");
            close(b.rate, 1.0 / 3.0, 1e-9, "rate");
            close(b.ie_ratio, 0.5, 1e-9, "I:E");
            close(b.pip, rc.peep + rc.dp, 1e-9, "PIP");
            close(b.peep, rc.peep, 1e-9, "PEEP");
            close(b.vt_insp, vt, vt_tol, "Vt_insp");
            close(b.vt_exp, vt, vt_tol, "Vt_exp");
            close(b.flow_insp_peak, q_on, 1e-12, "peak insp flow");
            close(b.flow_exp_peak, q_off, 1e-12, "peak exp flow");
            // mean p_aw = PEEP + ΔP·T_i/T; the two jump intervals cancel.
            close(b.p_mean, rc.peep + rc.dp * rc.t_i / rc.period(), rc.dp * dt / rc.period(), "mean p_aw");
            // PTP = ΔP·T_i; the last inspiratory interval holds half the jump.
            close(b.ptp, rc.dp * rc.t_i, rc.dp * dt, "PTP");
            // Work = ΔP·Vt (p − PEEP = ΔP over the inspiration).
            close(b.work_vent, rc.dp * vt, rc.dp * (vt_tol + q_on.abs() * dt), "work");
            close(b.work_vent_per_volume, rc.dp, 0.01 * rc.dp, "work per volume");
            assert_eq!(b.triggered, None);
            assert_eq!(b.trigger_delay_flow, None);
            assert_eq!(b.work_patient, None);
            assert_eq!(b.asynchrony, Asynchrony(0), "{b:?}");
        }
        assert!(!a.summary.has_p_mus);
        assert_eq!(a.summary.breaths, 10);
        assert_eq!(a.summary.asynchrony_index, Some(0.0));
    }
}

#[test]
fn a_shorter_inspiration_changes_the_answers() {
    // The same check must fail for a different lung: guards against a test that cannot fail.
    let mut rc = RcSquare::standard();
    let base = analyze(&rc.regular(-0.5, 12.0, 1e-3, true), &Thresholds::default()).unwrap();
    rc.t_i = 0.8;
    rc.t_e = 2.2;
    let other = analyze(&rc.regular(-0.5, 12.0, 1e-3, true), &Thresholds::default()).unwrap();
    close(other.breaths[0].t_i, 0.8, 1e-9, "T_i");
    assert!((other.breaths[0].vt_insp - base.breaths[0].vt_insp).abs() > 1e-5);
}

fn flags(bs: &[Breath], bit: u8) -> Vec<u64> {
    bs.iter().filter(|b| b.asynchrony.has(bit)).map(|b| b.index).collect()
}

#[test]
fn each_asynchrony_is_detected_once() {
    let sc = asynchrony_scenario();
    let a = analyze(&sc.samples(), &Thresholds::default()).unwrap();
    let b = &a.breaths;
    let starts: Vec<f64> = b.iter().map(|x| x.t_start).collect();
    let want = [1.1, 5.1, 9.1, 13.1, 13.85, 20.0, 24.1, 28.0, 32.1];
    assert_eq!(b.len(), want.len(), "{starts:?}");
    for (x, w) in starts.iter().zip(want) {
        close(*x, w, 1e-9, "breath start");
    }
    assert_eq!(flags(b, Asynchrony::PREMATURE_CYCLE), vec![2], "premature: breath c");
    assert_eq!(flags(b, Asynchrony::DOUBLE_TRIGGER), vec![4], "double: breath d2");
    assert_eq!(flags(b, Asynchrony::AUTO_TRIGGER), vec![5], "auto: breath f");
    assert_eq!(flags(b, Asynchrony::DELAYED_CYCLE), vec![6], "delayed: breath g");
    assert_eq!(flags(b, Asynchrony::REVERSE_TRIGGER), vec![7], "reverse: breath h");
    assert_eq!(b[4].ineffective_efforts, 1, "the ineffective effort falls in d2's expiration");
    let s = &a.summary;
    assert_eq!(s.efforts, 9);
    assert_eq!(s.ineffective_efforts, 1);
    assert_eq!((s.double_triggers, s.auto_triggers, s.premature_cycles, s.delayed_cycles, s.reverse_triggers), (1, 1, 1, 1, 1));
    // Thille et al. (2006): events / (breaths + ineffective efforts) × 100 = 6 / 10.
    close(s.asynchrony_index.unwrap(), 60.0, 1e-12, "asynchrony index");
    // Patient-side numbers of the synchronous breath a (effort onset: first p_mus < 0 at 1.001 s).
    let a0 = &b[0];
    assert_eq!(a0.triggered, Some(true));
    // PEEP is the pressure before the trigger dip, not the dip.
    close(a0.peep, PEEP, 1e-9, "PEEP of a triggered breath");
    close(a0.effort_onset.unwrap(), 1.001, 1e-9, "effort onset");
    close(a0.trigger_delay_flow.unwrap(), 1.1 - 1.001, 1e-9, "trigger delay → flow");
    close(a0.trigger_delay_pressure.unwrap(), 1.1 - 1.001, 1e-9, "trigger delay → pressure");
    close(a0.trigger_pressure_drop.unwrap(), DIP, 1e-9, "trigger pressure drop");
    close(a0.ptp_trigger.unwrap(), DIP * (1.1 - 1.001), DIP * 1e-3, "PTP of triggering");
    close(a0.neural_insp_end.unwrap(), 2.0, 1e-9, "neural end = p_mus nadir");
    close(a0.cycling_delay.unwrap(), 0.1, 1e-9, "cycling delay");
    close(b[2].cycling_delay.unwrap(), -0.5, 1e-9, "premature cycling delay");
    close(b[6].cycling_delay.unwrap(), 0.6, 1e-9, "delayed cycling delay");
    // Patient work −∫_insp p_mus dV: the muscles pull during the whole inspiration (> 0).
    assert!(a0.work_patient.unwrap() > 0.0);
    // Untriggered breaths have no trigger delay.
    assert_eq!(b[5].triggered, Some(false));
    assert_eq!(b[5].trigger_delay_flow, None);
}

#[test]
fn nothing_is_detected_on_a_clean_synchronous_run() {
    let a = analyze(&synchronous_scenario().samples(), &Thresholds::default()).unwrap();
    assert_eq!(a.breaths.len(), 10);
    assert_eq!(a.summary.events(), 0, "{:?}", a.summary);
    assert_eq!(a.summary.asynchrony_index, Some(0.0));
    for b in &a.breaths {
        assert_eq!(b.triggered, Some(true));
        close(b.cycling_delay.unwrap(), 0.1, 1e-9, "cycling delay");
        close(b.trigger_delay_flow.unwrap(), 0.099, 1e-9, "trigger delay");
    }
}

#[test]
fn thresholds_move_the_classification() {
    // A cycling window of 0.05 s makes the +0.1 s synchronous breaths "delayed".
    let th = Thresholds { cycle_late: 0.05, ..Thresholds::default() };
    let a = analyze(&synchronous_scenario().samples(), &th).unwrap();
    assert_eq!(a.summary.delayed_cycles, 10);
}

#[test]
fn thille_double_trigger_without_p_mus() {
    // Strip p_mus from the asynchrony scenario: only the waveform rule applies.
    // d2 follows d1 after T_e = 0.1 s < ½·mean T_i; no other T_e is that short.
    let tr: Vec<VentSample> = asynchrony_scenario().samples().into_iter().map(|s| VentSample { p_mus: None, ..s }).collect();
    let a = analyze(&tr, &Thresholds::default()).unwrap();
    assert_eq!(flags(&a.breaths, Asynchrony::DOUBLE_TRIGGER), vec![4]);
    assert_eq!(a.summary.events(), 1);
    assert!(a.breaths.iter().all(|b| b.triggered.is_none() && b.cycling_delay.is_none()));
}

#[test]
fn streaming_in_chunks_equals_batch() {
    let tr = asynchrony_scenario().samples();
    let batch = analyze(&tr, &Thresholds::default()).unwrap();
    let mut an = Analyzer::new(Thresholds::default()).unwrap();
    let mut got = Vec::new();
    let mut emitted_at = Vec::new();
    for (k, s) in tr.iter().enumerate() {
        an.push(s, &mut |b| {
            emitted_at.push((b.index, k));
            got.push(b)
        })
        .unwrap();
    }
    let summary = an.finish(&mut |b| got.push(b));
    assert_eq!(got, batch.breaths);
    assert_eq!(summary, batch.summary);
    // On-line: each breath is emitted during the stream, soon after its end
    // (at the latest once its effort's nadir is confirmed), not at the end.
    for (i, k) in emitted_at {
        let b = &batch.breaths[i as usize];
        let t_emit = tr[k].t;
        assert!(t_emit >= b.t_end && t_emit <= b.t_end.max(b.neural_insp_end.unwrap_or(0.0)) + 0.2, "{i}: {t_emit} vs {b:?}");
    }
}

#[test]
fn irregular_time_stamps() {
    // Jittered stamps (0.2…1.8 ms) plus every switching instant; flow only.
    let rc = RcSquare::standard();
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut ts = vec![-0.5];
    let mut t: f64 = -0.5;
    // past 30 s: the breath at 30 s confirms the end of the one at 27 s
    while t < 30.05 {
        let next = t + 1e-3 * (0.2 + 1.6 * rng.uniform());
        // insert the switch times exactly
        let period = rc.period();
        let mut sw = (t / period).floor() * period;
        while sw <= next {
            for s in [sw, sw + rc.t_i] {
                if s > t + 1e-7 && s < next - 1e-7 {
                    ts.push(s);
                }
            }
            sw += period;
        }
        t = next;
        ts.push(t);
    }
    ts.sort_by(f64::total_cmp);
    let tr: Vec<VentSample> = ts.iter().map(|&t| rc.sample(t, false)).collect();
    let a = analyze(&tr, &Thresholds::default()).unwrap();
    let (v0, v1) = rc.v0_v1();
    assert_eq!(a.breaths.len(), 10);
    for b in &a.breaths {
        close(b.t_i, rc.t_i, 1e-9, "T_i");
        close(b.pip, rc.peep + rc.dp, 1e-9, "PIP");
        close(b.peep, rc.peep, 1e-9, "PEEP");
        // two jump intervals of ≤ 1.8 ms, half the jump each
        close(b.vt_insp, v1 - v0, 2.0 * 1.8e-3 * 1e-3, "Vt_insp");
    }
}

#[test]
fn bad_samples_and_thresholds_are_errors() {
    let mut an = Analyzer::new(Thresholds::default()).unwrap();
    let s = VentSample { t: 0.0, ..Default::default() };
    an.push(&s, &mut |_| {}).unwrap();
    let e = an.push(&s, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("sample 1") && e.contains("increase"), "{e}");
    let e = an.push(&VentSample { t: 1.0, flow: f64::NAN, ..Default::default() }, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("`flow`"), "{e}");
    let e = an.push(&VentSample { t: 1.0, p_mus: Some(0.0), ..Default::default() }, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("`p_mus`"), "{e}");
    let e = Analyzer::new(Thresholds { relax_fraction: 1.5, ..Thresholds::default() }).unwrap_err().to_string();
    assert!(e.contains("relax_fraction") && e.contains("0 < relax_fraction < 1"), "{e}");
    let e = Analyzer::new(Thresholds { flow_on: -1.0, ..Thresholds::default() }).unwrap_err().to_string();
    assert!(e.contains("flow_on"), "{e}");
}

#[test]
fn pressure_segmentation_counts_ventilator_cycles_only() {
    use testlung::ventilation::SegmentOn;
    let th = Thresholds { segment_on: SegmentOn::Pressure, ..Thresholds::default() };
    // The RC square wave: the same exact answers as with flow segmentation.
    let rc = RcSquare::standard();
    let a = analyze(&rc.regular(-0.5, 30.0, 1e-3, true), &th).unwrap();
    assert_eq!(a.breaths.len(), 10);
    for b in &a.breaths {
        close(b.t_i, rc.t_i, 1e-9, "T_i");
        close(b.peep, rc.peep, 1e-9, "PEEP");
        close(b.pip, rc.peep + rc.dp, 1e-9, "PIP");
    }
    // After a premature cycle the patient keeps inhaling at PEEP (flow > 0, no
    // pressure rise): flow segmentation sees a second, unassisted breath in the
    // same effort (a double trigger by the p_mus rule); pressure segmentation
    // sees one ventilator cycle.
    let mut tr = synchronous_scenario().samples();
    for s in tr.iter_mut() {
        let ph = (s.t - 1.0 + 1e-9).rem_euclid(4.0);
        if (0.6..0.7).contains(&ph) {
            s.p_aw = PEEP;
            s.flow = -0.2 * LPS; // cycled off at 0.6 s into the effort
        } else if (0.7..1.1).contains(&ph) {
            s.p_aw = PEEP;
            s.flow = 0.1 * LPS; // the patient still inhales, unassisted
        }
    }
    let by_flow = analyze(&tr, &Thresholds::default()).unwrap();
    let by_pressure = analyze(&tr, &th).unwrap();
    // 11 efforts; the last effort's unassisted inspiration closes its first breath.
    assert_eq!(by_flow.breaths.len(), 21);
    assert_eq!(by_flow.summary.double_triggers, 10);
    assert_eq!(by_pressure.breaths.len(), 10);
    assert_eq!(by_pressure.summary.double_triggers, 0);
    for b in &by_pressure.breaths {
        close(b.t_i, 0.5, 1e-9, "T_i of the cycle");
        close(b.cycling_delay.unwrap(), -0.4, 1e-9, "cycling delay");
        assert!(b.asynchrony.has(Asynchrony::PREMATURE_CYCLE));
    }
}

#[test]
fn a_breath_with_two_flags_is_one_asynchronous_cycle() {
    // Narrow cycling windows: d2 (double trigger, cycling delay +0.2 s) is now also delayed.
    let th = Thresholds { cycle_early: 0.05, cycle_late: 0.05, ..Thresholds::default() };
    let a = analyze(&asynchrony_scenario().samples(), &th).unwrap();
    let d2 = &a.breaths[4];
    assert!(d2.asynchrony.has(Asynchrony::DOUBLE_TRIGGER) && d2.asynchrony.has(Asynchrony::DELAYED_CYCLE));
    assert_eq!(d2.asynchrony.names(), "double_trigger+delayed_cycle");
    let s = &a.summary;
    let flagged = a.breaths.iter().filter(|b| b.asynchrony.0 != 0).count() as u64;
    let flags: u64 = a.breaths.iter().map(|b| b.asynchrony.0.count_ones() as u64).sum();
    assert!(flags > flagged);
    assert_eq!(s.asynchronous_breaths, flagged);
    // a, b, i (+0.1 s) are delayed now, d1 (−0.25 s) premature: every breath is flagged.
    assert_eq!(flagged, 9);
    close(s.asynchrony_index.unwrap(), 100.0 * (1.0 + 9.0) / (9.0 + 1.0), 1e-12, "index ≤ 100 %");
}

/// The on-line monitor (the FMU's `breath_*` outputs) on the asynchrony
/// scenario: known answers per breath, taken when the breath count changes.
#[test]
fn online_outputs_have_the_known_answers() {
    use testlung::ventilation::BreathMonitor;
    let mut m = BreathMonitor::new(Thresholds::default()).unwrap();
    let mut seen = Vec::new();
    for s in asynchrony_scenario().samples() {
        let n = m.outputs().count;
        m.push(&s);
        if m.outputs().count != n {
            assert_eq!(m.outputs().count, n + 1, "one breath at a time");
            seen.push((s.t, m.outputs()));
        }
    }
    assert_eq!(seen.len(), 9, "breath i is closed by the start at 36.1 s; the last one is incomplete");
    let ti = [1.0, 1.0, 0.4, 0.65, 0.35, 1.0, 1.1, 1.0, 1.0];
    let code = [0, 0, 4, 0, 1, 2, 8, 16, 0];
    // running index (asynchronous breaths + ineffective efforts)/(breaths + ineffective efforts);
    // the ineffective effort e is counted on d2 (the 5th breath)
    let index = [0.0, 0.0, 1.0 / 3.0, 0.25, 3.0 / 6.0, 4.0 / 7.0, 5.0 / 8.0, 6.0 / 9.0, 6.0 / 10.0];
    for (k, (t, o)) in seen.iter().enumerate() {
        close(o.t_i, ti[k], 1e-9, "T_i");
        close(o.pip, PINSP, 1e-9, "PIP");
        close(o.peep, PEEP, 1e-9, "PEEP");
        // 0.5 L/s over T_i, trapezoid: within one sample's volume
        close(o.vt_insp, 0.5e-3 * ti[k], 0.5e-6, "Vt_insp");
        assert_eq!(o.code, code[k], "breath {k} at {t}");
        close(o.asynchrony_index, index[k], 1e-12, "running index");
    }
    let (a, c, d2, f, g) = (seen[0].1, seen[2].1, seen[4].1, seen[5].1, seen[6].1);
    assert!(a.triggered && !f.triggered && d2.triggered);
    close(a.trigger_delay, 1.1 - 1.001, 1e-9, "trigger delay");
    close(a.cycling_delay, 0.1, 1e-9, "cycling delay");
    close(c.cycling_delay, -0.5, 1e-9, "premature");
    close(g.cycling_delay, 0.6, 1e-9, "delayed");
    assert_eq!((d2.trigger_delay, f.trigger_delay, f.cycling_delay), (0.0, 0.0, 0.0), "not computable: 0");
    // a breath becomes final when the next is confirmed (2nd breath: c
    // starts at 9.1 s and, at 0.5 L/s, has inspired `min_insp_volume` = 0.5
    // mL after one interval of 1 ms, or two when the running sum rounds below)
    assert!(seen[1].0 >= 9.101 - 1e-9 && seen[1].0 <= 9.102 + 1e-9, "b is final when c is confirmed: {}", seen[1].0);
}

/// A double-triggered breath that starts after its effort's nadir and ends
/// after the next effort's onset is emitted when it ends, with its cycling
/// delay (it waited in the queue until the end of the trace before, without one).
#[test]
fn a_breath_after_the_nadir_is_not_held_back() {
    let sc = Scenario {
        breaths: vec![vb(1.1, 1.3), vb(1.8, 2.0), vb(3.1, 4.1), vb(7.1, 8.1), vb(11.1, 11.5)],
        efforts: vec![Effort::new(1.0, 0.5, 1.5), Effort::new(3.0, 1.0, 1.0), Effort::new(7.0, 1.0, 1.0)],
        t_end: 12.0,
        dt: 1e-3,
    };
    let mut a = Analyzer::new(Thresholds::default()).unwrap();
    let mut at = Vec::new();
    for s in sc.samples() {
        a.push(&s, &mut |b| at.push((s.t, b))).unwrap();
    }
    let summary = a.finish(&mut |_| panic!("every breath was final before the end"));
    assert_eq!(at.len(), 4);
    assert_eq!(summary.unresolved_cycling, 0);
    let (t, b) = at[1];
    // when the next breath (3.1 s, 0.5 L/s) has inspired 0.5 mL: 1 or 2 ms later
    assert!(t >= 3.101 - 1e-9 && t <= 3.102 + 1e-9, "emitted when the next start is confirmed: {t}");
    close(b.cycling_delay.unwrap(), 2.0 - 1.5, 1e-9, "cycling delay");
    assert!(b.asynchrony.has(Asynchrony::DOUBLE_TRIGGER) && b.asynchrony.has(Asynchrony::DELAYED_CYCLE));
}

/// The closed loop's hot path (`push_values`: no Options, absent columns as
/// 0) gives bit for bit the outputs of `push` on the same samples, with and
/// without the patient side, and a non-finite value stops both at the same
/// sample (the hot path's one finiteness test on the sum falls back to the
/// per-field check).
#[test]
fn the_loop_path_equals_the_sample_path() {
    use testlung::ventilation::{BreathMonitor, LoopSample};
    for patient in [true, false] {
        let mut samples: Vec<VentSample> = asynchrony_scenario()
            .samples()
            .into_iter()
            .enumerate()
            .map(|(k, s)| VentSample {
                // the loop always has a volume: any offset
                volume: Some(1e-3 + 2e-6 * k as f64),
                p_mus: s.p_mus.filter(|_| patient),
                p_alv: if patient { Some(s.p_aw - 10.0) } else { None },
                ..s
            })
            .collect();
        let bad = samples.len() - 500;
        samples[bad].flow = f64::NAN;
        let mut a = BreathMonitor::new(Thresholds::default()).unwrap();
        let mut b = BreathMonitor::new(Thresholds::default()).unwrap();
        let mut breaths = 0;
        for (k, s) in samples.iter().enumerate() {
            a.push(s);
            let z = |x: Option<f64>| x.unwrap_or(0.0);
            b.push_values(LoopSample { t: s.t, p_aw: s.p_aw, flow: s.flow, volume: z(s.volume), p_mus: z(s.p_mus), p_alv: z(s.p_alv) }, patient);
            assert_eq!(a.outputs(), b.outputs(), "patient {patient}, sample {k}");
            assert_eq!(a.stopped(), b.stopped(), "patient {patient}, sample {k}");
            assert_eq!(b.stopped(), k >= bad, "stopped from the NaN sample on");
            breaths = b.outputs().count;
        }
        assert!(breaths >= 8, "the scenario's breaths were analysed: {breaths}");
    }
}

/// An RC lung with muscles, integrated finely (RK4, 20 sub-steps per
/// sample): q = (p_aw − V/C − p_mus)/R (the lung's recoil V/C above a
/// relaxation pressure of 0; p_alv = V/C + p_mus), sampled at `dt` from 0
/// to `t_end`, starting from V = C·p_aw(0) (at rest).
fn rc_lung(r: f64, c: f64, p_aw: impl Fn(f64) -> f64, p_mus: impl Fn(f64) -> f64, t_end: f64, dt: f64) -> Vec<VentSample> {
    let f = |t: f64, v: f64| (p_aw(t) - v / c - p_mus(t)) / r;
    let n = (t_end / dt).round() as usize;
    let h = dt / 20.0;
    let mut v = c * p_aw(0.0);
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        let q = f(t, v);
        out.push(VentSample { t, p_aw: p_aw(t), flow: q, volume: Some(v), p_mus: Some(p_mus(t)), p_alv: Some(v / c + p_mus(t)) });
        for j in 0..20 {
            let s = t + j as f64 * h;
            let k1 = f(s, v);
            let k2 = f(s + h / 2.0, v + h / 2.0 * k1);
            let k3 = f(s + h / 2.0, v + h / 2.0 * k2);
            let k4 = f(s + h, v + h * k3);
            v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
    }
    out
}

/// Intrinsic PEEP (docs § Metrics of a triggered breath) is the elastic
/// recoil above the airway pressure at the end-expiratory sample PEEP is
/// taken from: V/C − PEEP there. Pressure control with a 100 ms ramp and an
/// expiration too short to empty the lung (τ = 0.6 s, T_e 1.2 s), passive:
/// the breath starts on the ramp (pressure rule: 0.5 hPa up it), and the
/// recoil minus p_aw at the sample before would read the ramp's rise as a
/// negative intrinsic PEEP. Then a spontaneous effort at CPAP: the recoil at
/// the last sample at rest before the onset, not the alveolar pressure
/// with the effort in it. Expected values from the integrated volume.
#[test]
fn intrinsic_peep_is_the_recoil_above_peep_at_end_expiration() {
    let (r, c) = (20.0 * HPA / LPS, 0.03 * LPS / HPA); // τ = 0.6 s
    let (period, t_i, ramp) = (2.4, 1.2, 0.1);
    let pcv = |t: f64| {
        let ph = t - (t / period).floor() * period;
        let up = if ph < ramp { ph / ramp } else if ph < t_i { 1.0 } else { 0.0 };
        PEEP + 15.0 * HPA * up
    };
    // start in expiration: shift by half a period
    let shifted = |t: f64| pcv(t + 1.5);
    let tr = rc_lung(r, c, shifted, |_| 0.0, 12.0, 1e-3);
    for seg in ["pressure", "flow"] {
        let th = Thresholds { segment_on: testlung::ventilation::SegmentOn::parse(seg).unwrap(), ..Thresholds::default() };
        let a = analyze(&tr, &th).unwrap();
        assert!(a.breaths.len() >= 3, "{seg}: {} breaths", a.breaths.len());
        for (n, b) in a.breaths.iter().enumerate() {
            // the PEEP sample: the last sample at PEEP before the ramp
            let k = tr.iter().rposition(|s| s.t < b.t_start && s.p_aw <= PEEP).unwrap();
            let want = tr[k].volume.unwrap() / c - PEEP;
            // (the run starts at rest: the first breath has none)
            assert!(n == 0 || want > 1.0 * HPA, "the lung does not empty: {want} Pa");
            close(b.peep, PEEP, 1e-9, "PEEP");
            close(b.peep_intrinsic.unwrap(), want, 1e-9, &format!("{seg}: intrinsic PEEP of the breath at {}", b.t_start));
        }
    }
    // spontaneous breathing at CPAP 5 hPa, efforts every 2 s (incomplete expiration)
    let eff = |t: f64| {
        let x = t - (t / 2.0).floor() * 2.0 - 0.5;
        if x > 0.0 && x < 0.8 {
            -4.0 * HPA * (std::f64::consts::PI * x / 0.8).sin()
        } else {
            0.0
        }
    };
    let tr = rc_lung(r, c, |_| PEEP, eff, 12.0, 1e-3);
    let a = analyze(&tr, &Thresholds::default()).unwrap();
    assert!(a.breaths.len() >= 4, "{} breaths", a.breaths.len());
    for (n, b) in a.breaths.iter().enumerate() {
        assert_eq!(b.triggered, Some(true));
        let onset = b.effort_onset.unwrap();
        let k = tr.iter().rposition(|s| s.t < onset).unwrap(); // the last sample at rest
        let want = tr[k].volume.unwrap() / c - PEEP;
        assert!(n == 0 || want > 0.1 * HPA, "the lung does not empty between efforts: {want} Pa");
        close(b.peep_intrinsic.unwrap(), want, 1e-9, &format!("intrinsic PEEP of the breath at {}", b.t_start));
    }
}

/// The trigger metrics of a breath that starts after its effort's nadir
/// (a late trigger): the pressure rise after the start still counts
/// (docs: t_rise = the first sample at or after the onset with p_aw >
/// baseline + pressure_rise). The breath starts at 10.0 s (flow rule), the
/// pressure rises at 10.001 s, the effort began at 9.7995 s (first sample
/// 9.8) with its nadir at 9.95 s: delay 0.201 s, drop 1 hPa.
#[test]
fn a_late_trigger_after_the_nadir_keeps_its_trigger_metrics() {
    let sc = Scenario {
        breaths: vec![vb(2.1, 3.1), vb(10.0, 11.0), vb(14.1, 15.1)],
        efforts: vec![Effort::new(2.0, 1.0, 1.0), Effort { onset: 9.7995, t_n: 0.1505, t_r: 0.8, amp: 5.0 * HPA }, Effort::new(14.0, 1.0, 1.0)],
        t_end: 16.0,
        dt: 1e-3,
    };
    let mut tr = sc.samples();
    // the ventilator's pressure rises one sample after the flow starts
    for s in tr.iter_mut().filter(|s| (s.t - 10.0).abs() < 1e-9) {
        s.p_aw = PEEP - DIP;
    }
    let a = analyze(&tr, &Thresholds::default()).unwrap();
    let b = a.breaths.iter().find(|b| (b.t_start - 10.0).abs() < 1e-9).expect("the breath at 10 s");
    assert_eq!(b.triggered, Some(true));
    close(b.trigger_delay_pressure.expect("trigger delay to pressure"), 10.001 - 9.8, 1e-9, "trigger delay (pressure)");
    close(b.trigger_delay_flow.unwrap(), 10.0 - 9.8, 1e-9, "trigger delay (flow)");
    close(b.trigger_pressure_drop.expect("trigger pressure drop"), DIP, 1e-9, "pressure drop");
    assert!(b.ptp_trigger.unwrap() > 0.0);
}

/// A trace that begins inside an effort: its onset is not in the trace
/// (no sample at rest before it), so it gives no trigger metrics, is not
/// counted as an effort, and is not an ineffective effort when it triggers
/// nothing — as a breath in progress at the start is not reported.
#[test]
fn an_effort_in_progress_at_the_first_sample_is_not_an_onset() {
    let sc = synchronous_scenario();
    let full = sc.samples();
    // cut 30 ms into the effort at 5.0 s, before the breath it triggers (5.1 s)
    let cut: Vec<VentSample> = full.iter().copied().filter(|s| s.t >= 5.03 - 1e-9).collect();
    let a = analyze(&full, &Thresholds::default()).unwrap();
    let c = analyze(&cut, &Thresholds::default()).unwrap();
    assert_eq!(c.summary.efforts, a.summary.efforts - 2, "the efforts at 1 s and 5 s are not in the cut trace");
    assert_eq!(c.summary.ineffective_efforts, 0);
    // the breath at 5.1 s is triggered by the effort in progress at the
    // start: triggered (not an auto-trigger), without trigger metrics; every
    // later breath is as in the full trace
    let first = &c.breaths[0];
    close(first.t_start, 5.1, 1e-9, "first breath of the cut trace");
    assert_eq!(first.triggered, Some(true));
    assert!(!first.asynchrony.has(Asynchrony::AUTO_TRIGGER), "{first:?}");
    assert_eq!((first.trigger_delay_flow, first.trigger_delay_pressure, first.effort_onset), (None, None, None));
    assert!(first.cycling_delay.is_some(), "its nadir is in the trace");
    for b in &c.breaths[1..] {
        let f = a.breaths.iter().find(|x| (x.t_start - b.t_start).abs() < 1e-9).unwrap();
        assert_eq!(b.trigger_delay_flow, f.trigger_delay_flow, "breath at {}", b.t_start);
        assert_eq!(b.effort_onset, f.effort_onset);
    }
    // cut inside an effort that triggers nothing: not ineffective
    let mut quiet = synchronous_scenario();
    quiet.breaths.retain(|b| b.start > 6.0);
    let tr: Vec<VentSample> = quiet.samples().into_iter().filter(|s| s.t >= 5.2 - 1e-9).collect();
    let q = analyze(&tr, &Thresholds::default()).unwrap();
    assert_eq!(q.summary.ineffective_efforts, 0, "{:?}", q.summary);
}

fn pressure_rule() -> Thresholds {
    Thresholds { segment_on: testlung::ventilation::SegmentOn::parse("pressure").unwrap(), ..Thresholds::default() }
}

/// The pressure rule's reference PEEP on a ventilator whose pressure rises
/// and falls exponentially (τ = 40 ms, as real ventilators release it):
/// the expiration begins at p_ref + pressure_rise on the way down, so a
/// reference taken as the expiration's maximum climbed by up to 0.5 hPa per
/// breath and lost breaths (39 of 74 in 300 s); the expiration's
/// time-weighted median stays at PEEP. PCV 15/min, T_i 1.3 s, 5 → 20 hPa, RC
/// lung R 10 hPa·s/L, C 50 mL/hPa; every breath found, 4 s apart, with the
/// same T_i and Vt, and PEEP 5 hPa.
#[test]
fn an_exponential_pressure_release_keeps_the_reference_at_peep() {
    let (r, c, tau, t_i, period, dp) = (10.0 * HPA / LPS, 0.05 * LPS / HPA, 0.04, 1.3, 4.0, 15.0 * HPA);
    let p_aw = move |t: f64| {
        let ph = t + 2.0 - ((t + 2.0) / period).floor() * period; // the trace starts mid-expiration
        if ph < t_i {
            PEEP + dp * (1.0 - (-ph / tau).exp())
        } else {
            PEEP + dp * (1.0 - (-t_i / tau).exp()) * (-(ph - t_i) / tau).exp()
        }
    };
    let tr = rc_lung(r, c, p_aw, |_| 0.0, 300.0, 1e-3);
    let a = analyze(&tr, &pressure_rule()).unwrap();
    assert_eq!(a.breaths.len(), 74, "breaths at 2, 6, …, 294 s are complete");
    // (the run starts at rest: from breath 1 on the lung is periodic)
    let b0 = &a.breaths[1];
    for (n, b) in a.breaths.iter().enumerate() {
        close(b.t_start, 2.0 + 4.0 * n as f64, 0.005, "t_start");
        close(b.t_i, b0.t_i, 2e-3, "T_i");
        if n > 0 {
            close(b.vt_insp, b0.vt_insp, 1e-3 * b0.vt_insp, "Vt_insp");
        }
        close(b.peep, PEEP, 1e-3 * HPA, "PEEP");
    }
    // the inspiration ends where the release crosses PEEP + 0.5 hPa (+ half a bin)
    let want_ti = t_i + tau * (dp / (0.5 * HPA)).ln();
    close(b0.t_i, want_ti, 0.01, "T_i to the documented end");
}

/// After a double trigger with a short expiration below PEEP (a dip of
/// 0.81 hPa between the two cycles), the pressure's recovery to PEEP later
/// in the expiration is not a breath: the reference follows a short
/// expiration down by at most one pressure_rise per breath.
#[test]
fn a_dip_between_two_cycles_does_not_make_a_breath_of_the_recovery() {
    let dip = 4.19 * HPA;
    let p_of = |t: f64| {
        let inside = |a: f64, b: f64| t >= a - 1e-9 && t < b - 1e-9;
        if inside(1.1, 1.4) || inside(1.5, 2.0) || inside(5.1, 6.1) || inside(9.1, 10.1) {
            PINSP
        } else if inside(1.4, 1.5) || inside(2.0, 2.3) {
            dip
        } else {
            PEEP
        }
    };
    let tr: Vec<VentSample> = (0..=11_000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let p = p_of(t);
            let q = if p == PINSP { 0.5 * LPS } else if p == dip { -0.2 * LPS } else { 0.0 };
            VentSample { t, p_aw: p, flow: q, volume: None, p_mus: None, p_alv: None }
        })
        .collect();
    let a = analyze(&tr, &pressure_rule()).unwrap();
    let starts: Vec<f64> = a.breaths.iter().map(|b| b.t_start).collect();
    assert_eq!(starts.len(), 3, "{starts:?}");
    for (s, want) in starts.iter().zip([1.1, 1.5, 5.1]) {
        close(*s, want, 1e-9, "breath start");
    }
    assert!(a.breaths[1].asynchrony.has(Asynchrony::DOUBLE_TRIGGER), "{:?}", a.breaths[1]);
}

/// A trace armed on an inspiratory plateau (the flow has decayed to 0 at a
/// flow resolution of 0.01 L/s before the cycle-off): the reference follows
/// the expiration's level until the first breath, so the breaths are found
/// (a reference fixed at the arming sample's 15 hPa found none).
#[test]
fn a_trace_armed_on_an_inspiratory_plateau_finds_its_breaths() {
    let rc = RcSquare { r: 4.0 * HPA / LPS, c: 0.05 * LPS / HPA, peep: PEEP, dp: 10.0 * HPA, t_i: 1.5, t_e: 2.0 };
    let tr: Vec<VentSample> = rc
        .regular(1.45, 21.5, 1e-3, false)
        .into_iter()
        .map(|s| VentSample { flow: (s.flow / (0.01 * LPS)).round() * 0.01 * LPS, ..s })
        .collect();
    assert!(tr[0].flow == 0.0 && tr[0].p_aw == PEEP + 10.0 * HPA, "starts on the plateau with zero flow");
    let a = analyze(&tr, &pressure_rule()).unwrap();
    assert_eq!(a.breaths.len(), 5, "breaths at 3.5, 7, …, 17.5 s are complete");
    for (n, b) in a.breaths.iter().enumerate() {
        close(b.t_start, 3.5 * (n + 1) as f64, 1e-9, "t_start");
        close(b.t_i, 1.5, 1e-9, "T_i");
    }
}

/// Time-triggered breaths of a controlled mode are not auto-triggers when
/// the ventilator's rate is known (docs § Asynchrony, `backup_rate`): PCV
/// at 15/min (a breath every 4 s: 10 hPa above PEEP 5 for 1 s) on a passive
/// RC lung, plus one extra untriggered breath 1.5 s after the breath at
/// 18 s (an auto-trigger: no effort, earlier than the set interval). The
/// ventilator's timer restarts at each breath start, so the breath after
/// the extra one comes 4 s after it. The first breath (2 s into the trace:
/// the breath before it is not in the trace) cannot be timed. Unknown
/// rate: every untriggered breath is an auto-trigger, as before.
#[test]
fn mandatory_breaths_at_the_set_rate_are_not_auto_triggers() {
    let starts = [2.0, 6.0, 10.0, 14.0, 18.0, 19.5, 23.5, 27.5, 31.5, 35.5];
    let p_aw = move |t: f64| {
        let on = starts.iter().any(|s| t >= *s && t < s + 1.0);
        if on {
            1500.0
        } else {
            500.0
        }
    };
    let tr = rc_lung(1000.0e3, 0.5e-6, p_aw, |_| 0.0, 37.0, 1e-3);
    let known = Thresholds { backup_rate: 15.0 / 60.0, ..Thresholds::default() };
    let a = analyze(&tr, &known).unwrap();
    let b = &a.breaths;
    // ten starts: breaths 0 … 8 are complete (the last start closes breath 8)
    assert_eq!(b.len(), 9, "{:?}", b.iter().map(|b| b.t_start).collect::<Vec<_>>());
    for (i, br) in b.iter().enumerate() {
        assert!((br.t_start - starts[i]).abs() < 0.01, "breath {i} at {} s", br.t_start);
        assert_eq!(br.triggered, Some(false), "breath {i}: no effort");
        let expect = match i {
            0 => None,
            5 => Some(false),
            _ => Some(true),
        };
        assert_eq!(br.mandatory, expect, "breath {i} at {} s", br.t_start);
        assert_eq!(br.asynchrony.has(Asynchrony::AUTO_TRIGGER), i == 5, "breath {i} at {} s", br.t_start);
    }
    assert_eq!((a.summary.auto_triggers, a.summary.mandatory_breaths), (1, 7));
    assert!((a.summary.asynchrony_index.unwrap() - 100.0 / 9.0).abs() < 1e-9);
    // the rate not known: every one of them is an auto-trigger
    let a = analyze(&tr, &Thresholds::default()).unwrap();
    assert_eq!((a.summary.auto_triggers, a.summary.mandatory_breaths), (9, 0));
    assert!(a.breaths.iter().all(|b| b.mandatory == Some(false)));
    // a rate set too high (20/min, 3 s) makes the 4 s breaths mandatory
    // and the 1.5 s one still not; too low (12/min, 5 s): none is
    let fast = Thresholds { backup_rate: 20.0 / 60.0, ..Thresholds::default() };
    assert_eq!(analyze(&tr, &fast).unwrap().summary.auto_triggers, 1);
    let slow = Thresholds { backup_rate: 12.0 / 60.0, ..Thresholds::default() };
    assert_eq!(analyze(&tr, &slow).unwrap().summary.auto_triggers, 8);
    // the thresholds are checked
    let bad = Thresholds { mandatory_tolerance: 1.0, ..known };
    assert!(analyze(&tr, &bad).unwrap_err().to_string().contains("mandatory_tolerance"));
    let bad = Thresholds { backup_rate: -1.0, ..known };
    assert!(analyze(&tr, &bad).unwrap_err().to_string().contains("backup_rate"));
}

/// The phase rule (docs/ventilation.md § Breaths): breaths are the declared
/// inspirations exactly. A volume-controlled breath the patient pulls
/// harder than the set flow: declared inspiration over [1.000, 1.300) s of
/// every 3 s at 0.5 L/s, then the patient's own 0.3 L/s at PEEP until 1.5 s;
/// the pressure is PEEP 5 hPa except 5.8 hPa over [1.1, 1.2) s (barely above
/// PEEP + 0.5 hPa). Phase rule: t_start 1.000, t_insp_end 1.300, and Vt_insp
/// the trapezoid over it, 0.5·0.299 + (0.5 + 0.3)/2·0.001 L = 149.9 mL. The
/// pressure rule on the same samples sees 1.1 … 1.2 s only (≈ 50 mL).
#[test]
fn the_phase_rule_takes_the_ventilators_own_inspiration() {
    use testlung::ventilation::SegmentOn;
    let dt = 1e-3;
    let sample = |k: usize| {
        let t = k as f64 * dt;
        let c = t % 3.0;
        let insp = (1.0..1.3).contains(&(c + 1e-9)) && c < 1.3 - 1e-9;
        let q = if insp { 0.5e-3 } else if (1.3..1.5).contains(&(c + 1e-9)) { 0.3e-3 } else if c > 1.5 && c < 2.5 { -0.2e-3 } else { 0.0 };
        let p = if (1.1..1.2).contains(&(c + 1e-9)) && c < 1.2 - 1e-9 { 580.0 } else { 500.0 };
        (VentSample { t, p_aw: p, flow: q, volume: None, p_mus: None, p_alv: None }, insp)
    };
    let run = |rule: SegmentOn| {
        let mut an = Analyzer::new(Thresholds { segment_on: rule, ..Thresholds::default() }).unwrap();
        let mut got = Vec::new();
        for k in 0..9000 {
            let (s, insp) = sample(k);
            an.declare_phase(insp);
            an.push(&s, &mut |b| got.push(b)).unwrap();
        }
        an.finish(&mut |b| got.push(b));
        got
    };
    let phase = run(SegmentOn::Phase);
    assert_eq!(phase.len(), 2, "two complete breaths in 9 s: {phase:?}");
    for (i, b) in phase.iter().enumerate() {
        let t0 = 1.0 + 3.0 * i as f64;
        close(b.t_start, t0, 1e-9, "t_start");
        close(b.t_insp_end, t0 + 0.3, 1e-9, "t_insp_end");
        close(b.vt_insp * 1e6, 0.5 * 299.0 + 0.4, 1e-6, "Vt_insp mL");
    }
    let pressure = run(SegmentOn::Pressure);
    assert!(pressure.iter().all(|b| b.vt_insp * 1e6 < 60.0), "the pressure rule sees the part above PEEP only: {pressure:?}");
}

/// Flow noise (σ 0.02 L/s at 1 kHz, a clinical flow sensor's order) on the
/// RC square wave: the late expiration's flow (−0.016 L/s at 4τ) crosses
/// `flow_on` on noise alone. A candidate inspiration that falls back to ≤ 0
/// before inspiring `min_insp_volume` stays part of the expiration (docs §
/// Breaths): the analysis finds the ten breaths, at the ventilator's starts,
/// with the noise-free T_i and Vt; without the confirmation
/// (`min_insp_volume = 0`) the noise adds breaths of no volume.
#[test]
fn flow_noise_makes_no_breaths() {
    let rc = RcSquare::standard();
    let (v0, v1) = rc.v0_v1();
    let (mut phantoms, mut empty) = (0, 0);
    for seed in 1u64..=8 {
        let mut rng = Rng(0x2545f4914f6cdd1d ^ seed.wrapping_mul(0x9e3779b97f4a7c15));
        let mut tr = rc.regular(-0.5, 30.05, 1e-3, false);
        for s in tr.iter_mut() {
            // Box–Muller from two uniforms in (0, 1]
            let (u1, u2) = (1.0 - rng.uniform(), rng.uniform());
            s.flow += 0.02 * LPS * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        }
        let raw = analyze(&tr, &Thresholds { min_insp_volume: 0.0, ..Thresholds::default() }).unwrap();
        phantoms += raw.breaths.len() as i64 - 10;
        empty += raw.breaths.iter().filter(|b| b.vt_insp < 0.5e-6).count();
        let a = analyze(&tr, &Thresholds::default()).unwrap();
        assert_eq!(a.breaths.len(), 10, "seed {seed}: starts {:?}", a.breaths.iter().map(|b| b.t_start).collect::<Vec<_>>());
        for (n, b) in a.breaths.iter().enumerate() {
            close(b.t_start, 3.0 * n as f64, 1.5e-3, "t_start");
            close(b.t_i, rc.t_i, 2.5e-3, "T_i");
            // the noise integrated over the inspiration: σ 0.02 L/s · 1 ms · √1000 ≈ 0.6 mL
            close(b.vt_insp, v1 - v0, 3e-6, "Vt_insp");
            close(b.t_start + b.t_i + b.t_e, 3.0 * (n + 1) as f64, 1.5e-3, "the next start");
        }
        assert_eq!(a.summary.breaths, 10);
    }
    // seeds 1…8 without the confirmation: 3, 2, 0, 0, 2, 1, 0, 0 phantoms
    assert!(phantoms >= 6 && empty as i64 >= phantoms, "without the confirmation: {phantoms} phantom breaths, {empty} with Vt_insp < 0.5 mL");
}

/// A flow blip during an ineffective effort (0.06 L/s for a few ms: 0.2–0.4
/// mL, below `min_insp_volume`) is no breath and leaves the effort
/// ineffective — also when the effort relaxes while the blip stands, and the
/// breath around it keeps its expiration; without the confirmation the blip
/// is a breath the effort triggered (whose inspiration, its flow never below
/// −`flow_off`, runs into the next ventilator breath).
#[test]
fn a_flow_blip_in_an_ineffective_effort_is_no_breath() {
    let sc = asynchrony_scenario();
    // effort e: onset 17 s, nadir 17.5 s, relaxed (p_mus ≥ −0.1·|p_min|) at 17.95 s
    for (t0, t1) in [(17.2, 17.203), (17.947, 17.953)] {
        let mut tr = sc.samples();
        let mut n = 0;
        for s in tr.iter_mut() {
            if s.t >= t0 - 1e-9 && s.t < t1 - 1e-9 {
                s.flow = 0.06 * LPS;
                n += 1;
            }
        }
        // the blip's volume by the trapezoid, its neighbours at zero flow
        let v_blip = 0.06 * LPS * n as f64 * 1e-3;
        let clean = analyze(&sc.samples(), &Thresholds::default()).unwrap();
        let a = analyze(&tr, &Thresholds::default()).unwrap();
        assert_eq!(a.breaths.len(), 9, "blip at {t0}");
        assert_eq!(a.summary.ineffective_efforts, 1, "blip at {t0}");
        close(a.summary.asynchrony_index.unwrap(), 60.0, 1e-12, "asynchrony index");
        // d2 (13.85 s) holds the ineffective effort and ends at f's start, as without the blip
        let (d2, d2c) = (&a.breaths[4], &clean.breaths[4]);
        assert_eq!(d2.ineffective_efforts, 1);
        close(d2.t_e, d2c.t_e, 1e-12, "d2's expiration");
        close(d2.vt_exp, d2c.vt_exp - v_blip, 1e-12, "d2's expiratory volume, net of the blip");
        // the blip's pressure (PEEP) enters d2's mean pressure over the same time
        close(d2.p_mean, d2c.p_mean, 1e-9, "d2's mean pressure");
        let raw = analyze(&tr, &Thresholds { min_insp_volume: 0.0, ..Thresholds::default() }).unwrap();
        // (its inspiration then lasts until f's expiratory flow, 21 s)
        assert!(raw.breaths.iter().any(|b| (b.t_start - t0).abs() < 1e-9), "blip at {t0}, without the confirmation: a breath");
        assert_eq!(raw.summary.ineffective_efforts, 0, "blip at {t0}, without the confirmation: the effort triggered it");
    }
}

/// A breath whose flow starts one sample before its effort's onset (the
/// candidate starts at 5.1 s, the first p_mus < 0 is at 5.101 s) is
/// triggered by that effort once confirmed, not a reverse trigger: the
/// effort is in progress at the confirming sample (docs § Efforts). Without
/// the confirmation (the candidate a breath at once) it reads as reverse.
#[test]
fn an_onset_inside_the_candidate_triggers_the_breath() {
    let sc = Scenario {
        breaths: vec![vb(1.1, 2.1), vb(5.1, 6.1), vb(9.1, 10.1)],
        efforts: vec![Effort::new(1.0, 1.0, 1.0), Effort::new(5.1, 1.0, 1.0), Effort::new(9.0, 1.0, 1.0)],
        t_end: 12.0,
        dt: 1e-3,
    };
    let a = analyze(&sc.samples(), &Thresholds::default()).unwrap();
    assert_eq!(a.breaths.len(), 2);
    let b = &a.breaths[1];
    close(b.t_start, 5.1, 1e-9, "start");
    assert_eq!(b.triggered, Some(true));
    assert!(!b.asynchrony.has(Asynchrony::REVERSE_TRIGGER), "{:?}", b.asynchrony.names());
    close(b.effort_onset.unwrap(), 5.101, 1e-9, "effort onset");
    close(b.trigger_delay_flow.unwrap(), 0.0, 1e-9, "trigger delay to flow");
    // the nadir at onset + t_n = 6.1 s, where the ventilator cycles
    close(b.cycling_delay.unwrap(), 0.0, 1e-9, "cycling delay");
    assert_eq!((a.summary.reverse_triggers, a.summary.ineffective_efforts, a.summary.auto_triggers), (0, 0, 0));
    let raw = analyze(&sc.samples(), &Thresholds { min_insp_volume: 0.0, ..Thresholds::default() }).unwrap();
    assert!(raw.breaths[1].asynchrony.has(Asynchrony::REVERSE_TRIGGER) && raw.breaths[1].triggered == Some(false));
}
