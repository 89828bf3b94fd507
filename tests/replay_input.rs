//! Issue 15, replay of real recordings: each test reproduces a defect of the
//! parser/resampler before the fix (a window longer than the recording was
//! refused without saying what fits (the command line now shortens it), a file without a header lost its first sample, no size limit,
//! no largest scale in the refusal, no drift handling).

use testlung::reference::{parse_recording, read_recording_limited, Drift, Recording, ReferenceError, Replay};

fn sine(n: usize, dt: f64, offset: f64) -> Recording {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
    let flow = t.iter().map(|t| 0.5e-3 * (std::f64::consts::TAU * t / 4.0).sin() + offset).collect();
    Recording { t, flow }
}

#[test]
fn a_window_longer_than_the_recording_plays_what_is_there_with_a_note() {
    // 59.995 s at 200 Hz, the default 60 s window
    let rec = sine(12_000, 0.005, 0.0);
    // the core refuses the window and says what fits; the command line shortens it to that
    let e = rec.resample(1e-3, 0.0, 60.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("the longest window from 0 s is 59.995 s"), "{e}");
    assert!((rec.fitting_length(0.0, 60.0) - 59.995).abs() < 1e-12);
    assert_eq!(rec.fitting_length(0.0, 30.0), 30.0);
    assert_eq!(rec.fitting_length(0.0, 0.0), 0.0);
    let q = rec.resample(1e-3, 0.0, rec.fitting_length(0.0, 60.0), 1.0).expect("plays what is there");
    assert_eq!(q.len(), 59_995, "every whole step of the recording, nothing invented");
    let note = rec.window_note(0.0, 60.0).expect("a note");
    assert!(note.contains("0 … 60 s ends after the recording (59.995 s)") && note.contains("59.995 s there"), "{note}");
    assert_eq!(rec.window_note(0.0, 30.0), None);
    assert_eq!(rec.window_note(0.0, 0.0), None);
    // the volume of what is played is the recording's (the exact mean of the linear flow)
    let v: f64 = q.iter().sum::<f64>() * 1e-3;
    let v_exact = 0.5e-3 * 4.0 / std::f64::consts::TAU * (1.0 - (std::f64::consts::TAU * 59.995 / 4.0).cos());
    assert!((v - v_exact).abs() < 1e-9, "{v} vs {v_exact}");
    // a start outside the recording is still refused
    assert!(rec.resample(1e-3, 70.0, 60.0, 1.0).is_err());
}

#[test]
fn a_file_without_a_header_keeps_its_first_sample() {
    let with = parse_recording("t,flow\n0,1\n1,2\n2,3\n", "a.csv", false).unwrap();
    let without = parse_recording("0,1\n1,2\n2,3\n", "b.csv", false).unwrap();
    assert_eq!(with, without);
    assert_eq!(without.t, vec![0.0, 1.0, 2.0]);
    // a header that is not two numbers is skipped, a bad second row is still an error with its line
    let e = parse_recording("t,flow\n0,1\nx,2\n", "c.csv", false).unwrap_err().to_string();
    assert!(e.contains("line 3") && e.contains("`x`"), "{e}");
}

#[test]
fn a_replay_file_above_the_size_limit_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("r.csv");
    std::fs::write(&f, "t,flow\n0,1\n1,2\n").unwrap();
    assert!(read_recording_limited(&f, false, 1000).is_ok());
    let e = read_recording_limited(&f, false, 10).unwrap_err();
    assert!(matches!(e, ReferenceError::TooLarge { limit: 10, .. }), "{e}");
    assert!(e.to_string().contains("TESTLUNG_REPLAY_MAX_BYTES"), "{e}");
    // a file without a size: /dev/zero would be read until memory runs out
    let e = read_recording_limited(std::path::Path::new("/dev/zero"), false, 1 << 20).unwrap_err();
    assert!(matches!(e, ReferenceError::TooLarge { .. }), "{e}");
    const { assert!(testlung::reference::DEFAULT_MAX_REPLAY_BYTES >= 1 << 30) };
}

#[test]
fn a_window_that_does_not_fit_names_the_largest_scale_that_does() {
    let rec = sine(60_000, 1e-3, 0.0);
    let q = rec.resample(1e-3, 0.0, 0.0, 1.0).unwrap();
    // peak-to-peak volume of the sine: 2·0.5e-3·4/(2π) m³ = 0.637 L
    let usable = 0.36e-3;
    let Err(e) = Replay::new(q.clone(), 1e-3, false, usable, (2.0, 31.0), 1.0) else { panic!("fits") };
    let ReferenceError::TooMuchVolume { max_scale, .. } = e else { panic!("{e}") };
    let expect = usable / (2.0 * 0.5e-3 * 4.0 / std::f64::consts::TAU);
    assert!((max_scale - expect).abs() < 1e-3 * expect, "{max_scale} vs {expect}");
    assert!(e.to_string().contains("the largest reference.replay_scale that fits is 0.565"), "{e}");
    // and that scale does fit
    let scaled: Vec<f64> = q.iter().map(|x| x * 0.565).collect();
    assert!(Replay::new(scaled, 1e-3, false, usable, (2.0, 31.0), 0.565).is_ok());
    // volumes that print alike are printed with the digits that tell them apart
    let Err(e) = Replay::new(q.iter().map(|x| x * 0.5656).collect(), 1e-3, false, usable, (2.0, 31.0), 0.5656) else {
        panic!("fits")
    };
    let msg = e.to_string();
    assert!(!msg.contains("needs 0.360 L of stroke but only 0.360 L"), "{msg}");
}

/// Running volume of a recording (trapezoid), m³.
fn volume(r: &Recording) -> Vec<f64> {
    let mut v = vec![0.0];
    for i in 1..r.t.len() {
        v.push(v[i - 1] + 0.5 * (r.flow[i] + r.flow[i - 1]) * (r.t[i] - r.t[i - 1]));
    }
    v
}

#[test]
fn drift_correction_removes_a_flow_offset_and_keeps_the_breaths() {
    // 0.04 L/s offset on 0.5 L/s breaths of 4 s: 8 mL per second of drift
    let rec = sine(200 * 50, 0.02, 0.04e-3);
    let drift_before = volume(&rec).last().copied().unwrap();
    assert!(drift_before > 7.5e-3, "{drift_before}");
    assert_eq!(rec.without_drift(Drift::None), rec);
    for d in [Drift::Balance, Drift::HighPass { cutoff_hz: 0.02 }] {
        let fixed = rec.without_drift(d);
        let v = volume(&fixed);
        let half = &v[v.len() / 2..];
        let (lo, hi) = half.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        // the breath's own excursion is 2·0.5e-3·4/(2π) = 0.64 L (plus the offset's share of a breath)
        assert!(hi - lo < 0.8e-3 && hi - lo > 0.55e-3, "{d:?}: excursion {} L", (hi - lo) * 1e3);
        // the drift over the second half (4 L uncorrected) is gone to within 5 %
        let net = half[half.len() - 1] - half[0];
        assert!(net.abs() < 0.05 * 0.5 * drift_before, "{d:?}: net {} L", net * 1e3);
        let peak = fixed.flow.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let expect = match d {
            // balancing keeps the inspiratory flow (0.5 + 0.04 L/s at its peak)
            Drift::Balance => 0.54e-3,
            // the high-pass removes the offset and passes the 0.25 Hz breath with gain 1/√(1 + (f_c/f)²)
            _ => 0.5e-3 / (1.0f64 + (0.02f64 / 0.25).powi(2)).sqrt(),
        };
        assert!((peak - expect).abs() < 0.005e-3, "{d:?}: peak {peak} vs {expect}");
    }
    assert!(Drift::parse("highpass=0").is_err());
    assert!(Drift::parse("highpass=2").is_err());
    assert!(Drift::parse("sometimes").unwrap_err().contains("allowed none, balance"));
    assert_eq!(Drift::parse("highpass=0.02"), Ok(Drift::HighPass { cutoff_hz: 0.02 }));
}

/// Balancing splits breaths only at crossings at least `MIN_BREATH_S` after
/// the breath's start: a flow that dips below zero for one sample 0.1 s into
/// an inspiration (a valve flutter, noise) does not start a breath, so the
/// whole breath — dip included — is scaled by its own V_insp/V_exp. Breaths
/// 3 s apart (beyond the debounce) are balanced each on its own: their
/// expiratory flows differ, so one factor for the whole record is wrong.
#[test]
fn balancing_does_not_split_a_breath_at_a_flutter() {
    use testlung::reference::MIN_BREATH_S;
    assert!(MIN_BREATH_S > 0.1 && MIN_BREATH_S < 1.0);
    let dt = 0.01;
    // breath b: 1 s in at 1 L/s with one sample of −0.05 L/s at 0.1 s, then
    // 2 s out at −0.4·(1 + 0.1 b) L/s
    let q_out = |b: usize| -0.4e-3 * (1.0 + 0.1 * b as f64);
    let breath = |b: usize, k: usize| -> f64 {
        match k {
            10 => -0.05e-3,
            0..=99 => 1e-3,
            _ => q_out(b),
        }
    };
    let n = 3 * 300;
    let t: Vec<f64> = (0..n).map(|k| 10.0 + k as f64 * dt).collect();
    let flow: Vec<f64> = (0..n).map(|k| breath(k / 300, k % 300)).collect();
    let fixed = Recording { t, flow: flow.clone() }.without_drift(Drift::Balance);
    for (i, (&a, &b)) in flow.iter().zip(&fixed.flow).enumerate() {
        // the balancing's volumes of breath i/300, by hand: rectangle rule over its samples
        let v_in = 99.0 * 1e-3 * dt;
        let v_out = (0.05e-3 - 200.0 * q_out(i / 300)) * dt;
        let want = if a < 0.0 { a * v_in / v_out } else { a };
        assert!((b - want).abs() < 1e-12, "sample {i}: {b} vs {want}");
    }
}
