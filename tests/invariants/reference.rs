//! References: the replay's stroke check, resampling, the height schedule's
//! bounds (reference.rs).

use testlung::lung::Lung;
use testlung::params::{EffortParams, LungParams};
use testlung::reference::{centred_set_point, parse_recording, volume_range, FlowReference, HeightSchedule, Replay};

/// Catches: the stroke check with `>=` instead of `>` (a replay that needs
/// exactly the usable volume refused), the range taken from max only (a
/// flow that goes out first is not checked), the looping drift not doubled.
/// Ts = 0.5 s and flows of ±1 m³/s keep every volume exact in binary.
#[test]
fn replay_stroke_check_bounds() {
    let ts = 0.5;
    let m = (2.0, 31.0);
    // up 1 m³ then back: range 1 m³, no drift
    let there_and_back = vec![1.0, 1.0, -1.0, -1.0];
    assert!(Replay::new(there_and_back.clone(), ts, false, 1.0, m, 1.0).is_ok());
    assert!(Replay::new(there_and_back.clone(), ts, true, 1.0, m, 1.0).is_ok());
    let e = Replay::new(there_and_back, ts, false, 1.0 - 1e-12, m, 1.0).unwrap_err().to_string();
    assert!(e.contains("stroke") && e.contains("replay_scale"), "{e}");
    // out first (negative volume): the range counts downwards too
    let out = vec![-1.0, -1.0, 1.0];
    assert_eq!(volume_range(&out, ts, 1), (-1.0, 0.0));
    assert!(Replay::new(out.clone(), ts, false, 1.0, m, 1.0).is_ok());
    assert!(Replay::new(out, ts, false, 0.75, m, 1.0).is_err());
    // net drift of −0.5 m³ per pass: range 1 m³ once, 1.5 m³ over two passes
    let drift = vec![-1.0, -1.0, 1.0, 1.0, -1.0];
    assert_eq!(volume_range(&drift, ts, 1), (-1.0, 0.0));
    assert_eq!(volume_range(&drift, ts, 2), (-1.5, 0.0));
    assert!(Replay::new(drift.clone(), ts, false, 1.0, m, 1.0).is_ok());
    assert!(Replay::new(drift.clone(), ts, true, 1.5, m, 1.0).is_ok());
    assert!(Replay::new(drift, ts, true, 1.25, m, 1.0).is_err());
}

/// Catches: a replay that does not advance, wraps when it should stop or
/// stops when it should wrap, and a wrong length.
#[test]
fn replay_plays_each_step_once_and_loops_or_stops() {
    let flow = vec![1e-4, 2e-4, -3e-4];
    let mut looping = FlowReference::Replay(Replay::new(flow.clone(), 1e-3, true, 1.0, (2.0, 31.0), 1.0).unwrap());
    let mut once = FlowReference::Replay(Replay::new(flow.clone(), 1e-3, false, 1.0, (2.0, 31.0), 1.0).unwrap());
    if let FlowReference::Replay(r) = &once {
        assert_eq!(r.len(), 3);
        assert!(!r.is_empty());
    }
    assert_eq!(looping.period_steps(), None);
    for k in 0..7 {
        // output is pure and equals the next step
        assert_eq!(looping.output(123.0), looping.output(123.0));
        let a = looping.step(123.0);
        assert_eq!(a.flow, flow[k % 3], "looping step {k}");
        assert_eq!((a.p_mus, a.volume), (0.0, 0.0));
        let b = once.step(0.0);
        assert_eq!(b.flow, if k < 3 { flow[k] } else { 0.0 }, "single pass step {k}");
    }
    // an empty replay plays zero flow (looping or not) and does not panic
    for looping in [true, false] {
        let r = Replay::new(vec![], 1e-3, looping, 1.0, (2.0, 31.0), 1.0).unwrap();
        assert!(r.is_empty() && r.len() == 0);
        let mut empty = FlowReference::Replay(r);
        assert_eq!(empty.step(0.0).flow, 0.0);
        assert_eq!(empty.output(0.0).flow, 0.0);
    }
    let lung = FlowReference::Lung(Lung::new(LungParams::default(), EffortParams::default(), 1e-3, 0.0).unwrap());
    assert_eq!(lung.period_steps(), Some(4000));
}

/// Catches: resampling that does not preserve volume, a window taken from
/// the wrong start, or a scale applied twice / not at all. A linear flow
/// q = 1 + 2t L/s sampled every 0.1 s: the step mean over [t, t + Ts] is
/// 1 + 2(t + Ts/2) exactly; the window [0.25, 0.75] s has 500 steps.
#[test]
fn resampled_window_is_the_exact_step_mean() {
    let mut text = String::from("t,q\n");
    for i in 0..=10 {
        let t = i as f64 * 0.1;
        text += &format!("{t},{}\n", 1.0 + 2.0 * t);
    }
    let rec = parse_recording(&text, "lin.csv", false).unwrap();
    // a recording needs two samples
    assert!(parse_recording("t,q\n", "x.csv", false).is_err());
    assert!(parse_recording("t,q\n0,1\n", "x.csv", false).is_err());
    assert!(parse_recording("t,q\n0,1\n1,1\n", "x.csv", false).is_ok());
    let out = rec.resample(1e-3, 0.25, 0.5, 0.5).unwrap();
    assert_eq!(out.len(), 500);
    for (k, &v) in out.iter().enumerate() {
        let tm = 0.25 + (k as f64 + 0.5) * 1e-3;
        let want = 0.5 * 1e-3 * (1.0 + 2.0 * tm);
        assert!((v - want).abs() < 1e-12 * want, "k {k}: {v} vs {want}");
    }
    // to the end of the recording when the length is 0
    assert_eq!(rec.resample(1e-3, 0.5, 0.0, 1.0).unwrap().len(), 500);
    // the window must lie inside the recording
    assert!(rec.resample(1e-3, -0.1, 0.0, 1.0).is_err());
    assert!(rec.resample(1e-3, 1.0, 0.0, 1.0).is_err());
    assert!(rec.resample(1e-3, 0.9, 0.2, 1.0).is_err());
    assert!(rec.resample(1e-3, 0.9, 0.1, 1.0).is_ok());
    assert!(rec.resample(1e-3, 0.9995, 0.0, 1.0).is_err()); // shorter than one step
    // a window of exactly one step is enough (Ts = 1/8 s keeps it exact)
    assert_eq!(rec.resample(0.125, 0.5, 0.125, 1.0).unwrap().len(), 1);
    // the start at the first sample is allowed
    assert_eq!(rec.resample(1e-3, 0.0, 0.0, 1.0).unwrap().len(), 1000);
}

/// Catches: `<`/`<=` swaps at the bounds of the height schedule: h* at the
/// working range's edges is accepted, just outside refused; times must start
/// at 0 and grow by at least one step (after rounding to the step grid).
#[test]
fn height_schedule_bounds() {
    let (ts, lo, hi) = (1e-3, 0.002, 0.031);
    assert!(HeightSchedule::new(&[(0.0, lo)], ts, lo, hi).is_ok());
    assert!(HeightSchedule::new(&[(0.0, hi)], ts, lo, hi).is_ok());
    for h in [lo - 1e-9, hi + 1e-9, f64::NAN, f64::INFINITY] {
        let e = HeightSchedule::new(&[(0.0, h)], ts, lo, hi).unwrap_err().to_string();
        assert!(e.contains("h_schedule"), "{h}: {e}");
    }
    assert!(HeightSchedule::new(&[(0.0, 0.01), (1.0, hi + 1e-9)], ts, lo, hi).is_err());
    assert!(HeightSchedule::new(&[], ts, lo, hi).is_err());
    assert!(HeightSchedule::new(&[(1e-9, 0.01)], ts, lo, hi).is_err());
    assert!(HeightSchedule::new(&[(0.0, 0.01), (f64::NAN, 0.01)], ts, lo, hi).is_err());
    // one step apart is enough; less than half a step rounds onto the same step
    let s = HeightSchedule::new(&[(0.0, 0.01), (ts, 0.02)], ts, lo, hi).unwrap();
    assert_eq!((s.at(0), s.at(1), s.at(2)), (0.01, 0.02, 0.02));
    assert_eq!(s.points(), &[(0, 0.01), (1, 0.02)]);
    assert!(HeightSchedule::new(&[(0.0, 0.01), (0.4 * ts, 0.02)], ts, lo, hi).is_err());
    assert!(HeightSchedule::new(&[(0.0, 0.01), (0.5, 0.02), (0.5, 0.03)], ts, lo, hi).is_err());
    assert!(HeightSchedule::new(&[(0.0, 0.01), (0.5, 0.02), (0.4, 0.03)], ts, lo, hi).is_err());
    // h* switches exactly at the step of its time
    let s = HeightSchedule::new(&[(0.0, 0.01), (0.25, 0.02), (0.5, 0.015)], ts, lo, hi).unwrap();
    assert_eq!((s.at(249), s.at(250), s.at(499), s.at(500), s.at(u64::MAX)), (0.01, 0.02, 0.02, 0.015, 0.015));
    // hold_from drops the later points (one at the same step too) and holds h
    let mut s2 = s.clone();
    s2.hold_from(250, 0.03);
    assert_eq!((s2.at(249), s2.at(250), s2.at(600)), (0.01, 0.03, 0.03));
    assert_eq!(s2.points(), &[(0, 0.01), (250, 0.03)]);
    s2.hold_from(0, 0.025);
    assert_eq!(s2.points(), &[(0, 0.025)]);
}

/// Catches: a set-point that does not centre the plate's excursion (a sign
/// or a factor in h* = mid − ((V_min + V_max)/2 − mean V)/A). A symmetric
/// triangle of volume ±V around its mean centres at mid, starting at mid.
#[test]
fn centred_set_point_of_a_symmetric_excursion_is_mid_range() {
    let a = 0.0124;
    let ts = 1e-3;
    // +q for 500 steps, −q for 1000, +q for 500: V goes 0 → +qT → −qT → 0, mean 0
    let q = 1e-4;
    let mut flow = vec![q; 500];
    flow.extend(vec![-q; 1000]);
    flow.extend(vec![q; 500]);
    let (h, h0) = centred_set_point(&flow, ts, a, 0.002, 0.031);
    let mid = 0.5 * (0.002 + 0.031);
    assert!((h - mid).abs() < 1e-12, "{h}");
    assert!((h0 - h).abs() < 1e-12, "{h0}");
    // an excursion that is all above the start puts the start below h*
    let up = vec![q; 2000];
    let (h, h0) = centred_set_point(&up, ts, a, 0.002, 0.031);
    // V rises linearly to 0.2 L: range centre 0.1 L ≈ mean → h* ≈ mid, start
    // ≈ mid − 0.1 L/A (the volume is sampled at step ends: its mean is 1000.5
    // steps' worth, which shifts h* up by 4 µm)
    assert!((h - mid).abs() < 5e-6, "{h}");
    assert!((h0 - (mid - 0.1e-3 / a)).abs() < 1e-5, "{h0}");
    assert!(h > mid, "{h}");
    // clamped into the working range
    let (h, h0) = centred_set_point(&vec![1e-2; 2000], ts, a, 0.002, 0.031);
    assert!(h0 >= 0.002 && h <= 0.031);
    assert_eq!(centred_set_point(&[], ts, a, 0.002, 0.031), (mid, mid));
}

/// Catches: a library patient's refused step not latched where the caller
/// reads it (`FlowReference::fault`), or reported with a flow other than 0
/// (module doc of `PatientReference`: the state is kept, the flow is zero,
/// the first message is latched). A sigmoid lung (Venegas: volume bounded
/// by a + b) driven by 1 MPa cannot take the step; the paper's lung has no
/// faults.
#[test]
fn a_refused_patient_step_is_latched_as_a_fault_with_zero_flow() {
    use testlung::closed_loop::build_reference;
    use testlung::params::{ComplianceModel, Params};
    let mut p = Params::default();
    p.patient.compliance_model = ComplianceModel::Sigmoid;
    let mut r = build_reference(&p).unwrap();
    assert!(matches!(r, FlowReference::Patient(_)));
    assert_eq!(r.fault(), None);
    let mut first = None;
    for k in 0..200 {
        let out = r.step(1e6);
        if let Some(f) = r.fault() {
            assert_eq!(out.flow, 0.0, "step {k}");
            first = Some(f.to_string());
            break;
        }
    }
    let first = first.expect("the sigmoid lung refuses 1 MPa");
    r.step(2e6);
    assert_eq!(r.fault(), Some(first.as_str()), "the first message stays");
    let mut lung = FlowReference::Lung(Lung::new(LungParams::default(), EffortParams::default(), 1e-3, 0.0).unwrap());
    lung.step(1e6);
    assert_eq!(lung.fault(), None);
}

/// A replay window may end up to 1e-9 s after the recording (rounding of
/// start + length), not more: exactly at the tolerance it is resampled, a
/// little beyond it is refused with the longest window that fits.
#[test]
fn replay_window_end_tolerance_is_inclusive() {
    use testlung::reference::Recording;
    let rec = Recording { t: vec![0.0, 0.5, 1.0], flow: vec![0.0, 1e-3, 0.0] };
    let q = rec.resample(0.25, 0.0, 1.0 + 1e-9, 1.0).unwrap();
    assert_eq!(q.len(), 4);
    let e = rec.resample(0.25, 0.0, 1.0 + 3e-9, 1.0).unwrap_err().to_string();
    assert!(e.contains("ends after the recording") && e.contains("the longest window from 0 s is 1 s"), "{e}");
    // the note for a looping replay follows the same edge
    assert_eq!(rec.window_note(0.0, 1.0 + 1e-9), None);
    assert!(rec.window_note(0.0, 1.0 + 3e-9).is_some());
}
