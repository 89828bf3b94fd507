//! The run metrics (metrics.rs, the paper's section III-B) against values
//! computed independently on synthetic signals.

use testlung::closed_loop::Sample;
use testlung::metrics::{compute, zero_crossing_starts, Breaths, MetricsSetup};
use testlung::plant::Sensors;

const TS: f64 = 1e-3;

fn sample(k: usize, r: f64, m: f64, h: f64) -> Sample {
    Sample {
        t: k as f64 * TS,
        flow_ref: r,
        meas: Sensors { flow_m3ps: m, h_m: h, ..Sensors::default() },
        ..Sample::default()
    }
}

fn setup(breaths: Breaths, effort: Option<(f64, f64)>) -> MetricsSetup {
    MetricsSetup { ts: TS, breaths, effort, h_lo: 0.002, h_hi: 0.031 }
}

/// Catches: the squared error summed as `e + e` or `e * e` dropped, the mean
/// over the wrong count, per-breath windows misplaced. Breath i (period
/// 1000 steps) carries the error e_i(k) = a_i·(−1)^k: its RMSE and max
/// error are exactly |a_i|, its mean error is zero (so a sum of e instead of
/// e² gives 0); the overall RMSE is sqrt(mean a_i²).
#[test]
fn per_breath_and_overall_rmse_of_a_known_error() {
    let amp = [1e-4, 3e-4, 2e-4];
    let p = 1000;
    let trace: Vec<Sample> = (0..3 * p)
        .map(|k| {
            let r = (k as f64 * 0.01).sin() * 1e-3;
            let a = amp[k / p];
            sample(k, r, r + if k % 2 == 0 { a } else { -a }, 0.01)
        })
        .collect();
    let m = compute(&trace, &setup(Breaths::Period(p as u64), None));
    assert_eq!(m.breaths.len(), 3);
    for (b, a) in m.breaths.iter().zip(amp) {
        assert!((b.rmse - a).abs() <= 1e-12 * a, "rmse {} vs {a}", b.rmse);
        assert!((b.max_error - a).abs() <= 1e-12 * a, "max {} vs {a}", b.max_error);
    }
    let overall = (amp.iter().map(|a| a * a).sum::<f64>() / 3.0).sqrt();
    assert!((m.flow_rmse - overall).abs() <= 1e-12 * overall, "{} vs {overall}", m.flow_rmse);
    assert!((m.flow_max_error - 3e-4).abs() <= 1e-12 * 3e-4);
    assert_eq!(m.samples, 3000);
    assert!((m.duration - 3.0).abs() < 1e-12);
    // breath i covers [i, i + 1) s
    for (i, b) in m.breaths.iter().enumerate() {
        assert!((b.t_start - i as f64).abs() < 1e-12 && (b.t_end - (i + 1) as f64).abs() < 1e-12, "{b:?}");
    }
}

/// Catches: an RMSE over a sine error computed with the wrong normalisation:
/// e(t) = A sin(2πt/T) over whole periods has RMSE A/√2 and max |e| ≈ A.
#[test]
fn rmse_of_a_sine_error_is_amplitude_over_root_two() {
    let p = 2000;
    let a = 5e-5;
    let trace: Vec<Sample> =
        (0..2 * p).map(|k| sample(k, 1e-4, 1e-4 + a * (2.0 * std::f64::consts::PI * k as f64 / 500.0).sin(), 0.01)).collect();
    let m = compute(&trace, &setup(Breaths::Period(p as u64), None));
    let want = a / 2f64.sqrt();
    for b in &m.breaths {
        assert!((b.rmse - want).abs() <= 1e-9 * want, "{} vs {want}", b.rmse);
    }
    assert!((m.flow_rmse - want).abs() <= 1e-9 * want);
    assert!((m.flow_max_error - a).abs() <= 1e-12);
}

/// Catches: the compliance estimate not being ∫ positive measured flow / p̂
/// (negative flow counted, the reference's flow used, a wrong sign in the
/// relative error). Measured: +q for 400 steps, −q for 400, rest 0;
/// reference: +0.9q for 400 steps → volume_in = 0.4 s·q, volume_in_ref =
/// 0.36 s·q; C_est = 0.4q/p̂, relative error (C_est − C)/C.
#[test]
fn compliance_estimate_of_a_known_flow() {
    let (p, q, p_hat) = (1000usize, 0.5e-3, 1000.0);
    let c_ref = 2.5e-7;
    let trace: Vec<Sample> = (0..3 * p)
        .map(|k| {
            let j = k % p;
            let m = if j < 400 { q } else if j < 800 { -q } else { 0.0 };
            let r = if j < 400 { 0.9 * q } else { -0.9 * q };
            sample(k, r, m, 0.01)
        })
        .collect();
    let m = compute(&trace, &setup(Breaths::Period(p as u64), Some((p_hat, c_ref))));
    let c_est = 0.4 * q / p_hat; // 2e-7
    for b in &m.breaths {
        assert!((b.volume_in - 0.4 * q).abs() < 1e-15, "{}", b.volume_in);
        assert!((b.volume_in_ref - 0.36 * q).abs() < 1e-15, "{}", b.volume_in_ref);
        assert!((b.compliance.unwrap() - c_est).abs() < 1e-18);
    }
    assert!((m.compliance_mean.unwrap() - c_est).abs() < 1e-18);
    assert_eq!(m.compliance_ref, Some(c_ref));
    let rel = (c_est - c_ref) / c_ref; // −0.2
    assert!((m.compliance_rel_error.unwrap() - rel).abs() < 1e-12, "{:?}", m.compliance_rel_error);
    // without an effort (a replay) there is no compliance estimate
    let m2 = compute(&trace, &setup(Breaths::Period(p as u64), None));
    assert!(m2.compliance_mean.is_none() && m2.compliance_rel_error.is_none() && m2.breaths[0].compliance.is_none());
    // nor with a zero amplitude (p̂ = 0 would divide by zero)
    let m3 = compute(&trace, &setup(Breaths::Period(p as u64), Some((0.0, c_ref))));
    assert!(m3.compliance_mean.is_none());
}

/// Catches: the peak delay with the wrong sign or from the wrong peaks,
/// and the expiratory overshoot not being |min measured| − |min reference|.
/// Per breath the reference peaks at step 300, the measured flow at step
/// 300 + d (d = +12, −7, 0 in the three breaths); minima −2q (reference)
/// and −2.5q (measured): overshoot 0.5q, relative 25 %.
#[test]
fn peak_delay_and_overshoot_of_shifted_peaks() {
    let (p, q) = (1000usize, 1e-4);
    let delays = [12i64, -7, 0];
    let trace: Vec<Sample> = (0..3 * p)
        .map(|k| {
            let j = (k % p) as i64;
            let d = delays[k / p];
            let bump = |c: i64| (-(((j - c) as f64) / 40.0).powi(2)).exp() * q;
            let r = bump(300) - 2.0 * q * (-(((j - 700) as f64) / 50.0).powi(2)).exp();
            let m = bump(300 + d) - 2.5 * q * (-(((j - 700) as f64) / 50.0).powi(2)).exp();
            sample(k, r, m, 0.01)
        })
        .collect();
    let m = compute(&trace, &setup(Breaths::Period(p as u64), None));
    for (b, d) in m.breaths.iter().zip(delays) {
        assert!((b.peak_delay - d as f64 * TS).abs() < 1e-12, "{} vs {d} ms", b.peak_delay);
        assert!((b.overshoot - 0.5 * q).abs() < 1e-12 * q, "{}", b.overshoot);
        assert!((b.overshoot_rel - 0.25).abs() < 1e-9, "{}", b.overshoot_rel);
    }
    assert!((m.peak_delay_mean.unwrap() - 5.0 / 3.0 * TS).abs() < 1e-12);
    assert!((m.overshoot_mean.unwrap() - 0.5 * q).abs() < 1e-12 * q);
    assert!((m.overshoot_rel_mean.unwrap() - 0.25).abs() < 1e-9);
    // a reference that never goes below zero has no relative overshoot (its
    // minimum is exactly 0 here: no division by it)
    let pos: Vec<Sample> = (0..p).map(|k| sample(k, if k % 2 == 0 { 0.0 } else { 1e-4 }, -1e-5, 0.01)).collect();
    let m = compute(&pos, &setup(Breaths::Period(p as u64), None));
    assert_eq!(m.breaths[0].overshoot_rel, 0.0);
}

/// Catches: incomplete breaths scored (or the last complete one dropped):
/// with period N, a trace of 3N samples has 3 breaths, one of 3N − 1 has 2.
/// A zero period gives no breath (and no panic).
#[test]
fn only_complete_breaths_are_scored() {
    let p = 100usize;
    let mk = |n: usize| (0..n).map(|k| sample(k, 0.0, 1e-5, 0.01)).collect::<Vec<_>>();
    assert_eq!(compute(&mk(3 * p), &setup(Breaths::Period(p as u64), None)).breaths.len(), 3);
    assert_eq!(compute(&mk(3 * p - 1), &setup(Breaths::Period(p as u64), None)).breaths.len(), 2);
    assert_eq!(compute(&mk(3 * p + 1), &setup(Breaths::Period(p as u64), None)).breaths.len(), 3);
    let m = compute(&mk(3 * p), &setup(Breaths::Period(0), None));
    assert!(m.breaths.is_empty() && m.peak_delay_mean.is_none() && m.overshoot_mean.is_none());
    // an empty trace has no error and no breath
    let e = compute(&[], &setup(Breaths::Period(p as u64), None));
    assert_eq!((e.samples, e.flow_rmse, e.breaths.len()), (0, 0.0, 0));
}

/// Catches: the working range treated as open (a plate exactly at 2 mm or
/// 31 mm counted outside), the time outside or in saturation miscounted,
/// the height range wrong.
#[test]
fn time_outside_and_saturation_count_samples_times_ts() {
    let hs = [0.002, 0.031, 0.0019999, 0.0310001, 0.01, 0.0];
    let mut trace: Vec<Sample> = Vec::new();
    for (i, &h) in hs.iter().enumerate() {
        for j in 0..10 {
            let mut s = sample(i * 10 + j, 0.0, 0.0, h);
            s.saturated = i == 4 && j < 7;
            trace.push(s);
        }
    }
    let m = compute(&trace, &setup(Breaths::Period(1000), None));
    assert!((m.time_outside - 30.0 * TS).abs() < 1e-12, "{}", m.time_outside); // 1.9999 mm, 31.0001 mm, 0
    assert!((m.saturation_time - 7.0 * TS).abs() < 1e-12, "{}", m.saturation_time);
    assert_eq!((m.h_min, m.h_max), (0.0, 0.0310001));
    assert_eq!((m.h_lo, m.h_hi), (0.002, 0.031));
}

/// Catches: zero-crossing breaths that start one sample off, or arm without
/// a preceding expiration. q is −1 on [0, 50), then +1 on [50, 150), −1 on
/// [150, 250), +1 on [250, 300): breaths start at the first positive sample
/// after an expiration, 50 and 250 (the last sample ≤ 0 before the rise + 1).
#[test]
fn zero_crossings_start_at_the_first_positive_sample() {
    let q: Vec<f64> = (0..300).map(|i| if i < 50 || (150..250).contains(&i) { -1.0 } else { 1.0 }).collect();
    assert_eq!(zero_crossing_starts(&q, 0.05), vec![50, 250]);
    // a signal with a slow rise through the band: start after the last ≤ 0 sample
    let mut q2 = vec![-1.0; 10];
    q2.extend([0.0, 0.01, 0.02, 0.5, 1.0, 1.0]);
    q2.extend([-1.0; 5]);
    q2.extend([0.3, 1.0]);
    assert_eq!(zero_crossing_starts(&q2, 0.05), vec![11, 21]);
    // within the hysteresis band nothing starts; an all-zero flow has no breath
    let chatter: Vec<f64> = (0..100).map(|i| if i % 2 == 0 { 0.04 } else { -0.04 }).chain([1.0]).collect();
    assert!(zero_crossing_starts(&chatter, 0.05).is_empty());
    assert!(zero_crossing_starts(&[0.0; 10], 0.05).is_empty());
    // the thresholds are strict: exactly −thr does not arm, exactly +thr does not start
    assert!(zero_crossing_starts(&[1.0, -0.05, 1.0], 0.05).is_empty());
    assert_eq!(zero_crossing_starts(&[-1.0, 0.05, 0.0, 1.0], 0.05), vec![3]);
    // and compute() scores the breaths between those starts
    let trace: Vec<Sample> = q.iter().enumerate().map(|(k, &x)| sample(k, x * 1e-3, x * 1e-3, 0.01)).collect();
    let m = compute(&trace, &MetricsSetup { breaths: Breaths::ZeroCrossings, ..setup(Breaths::Period(1), None) });
    assert_eq!(m.breaths.len(), 1);
    assert!((m.breaths[0].t_start - 0.05).abs() < 1e-12 && (m.breaths[0].t_end - 0.25).abs() < 1e-12);
}

/// Catches: metrics.json keys with the wrong unit conversion (the file is
/// in clinical units: L/s, L/hPa, mm, %).
#[test]
fn json_is_in_clinical_units() {
    let (p, q) = (1000usize, 0.5e-3);
    let trace: Vec<Sample> = (0..2 * p)
        .map(|k| {
            let j = k % p;
            let r = if j < 400 { q } else { -q };
            let mut s = sample(k, r, r + if k % 2 == 0 { 2e-5 } else { -2e-5 }, 0.012);
            s.saturated = k < 3;
            s
        })
        .collect();
    let m = compute(&trace, &setup(Breaths::Period(p as u64), Some((1000.0, 1.5e-7))));
    let j = m.to_json();
    let f = |k: &str| j[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {j}"));
    assert!((f("flow_rmse_lps") - 0.02).abs() < 1e-12);
    assert!((f("flow_max_error_lps") - 0.02).abs() < 1e-12);
    assert!((f("duration_s") - 2.0).abs() < 1e-12);
    assert_eq!(j["samples"], 2000);
    assert_eq!(j["breaths_scored"], 2);
    // C_est = 0.4 s·(0.5 L/s ± noise in the positive part)/10 hPa ≈ 0.02 L/hPa; C = 0.015 L/hPa
    assert!((f("compliance_ref_l_per_hpa") - 0.015).abs() < 1e-12);
    let c = m.compliance_mean.unwrap() * 1e5;
    assert!((f("compliance_mean_l_per_hpa") - c).abs() < 1e-12 && (c - 0.02).abs() < 1e-4, "{c}");
    assert!((f("compliance_rel_error_pct") - 100.0 * (c - 0.015) / 0.015).abs() < 1e-9);
    assert!((f("h_min_mm") - 12.0).abs() < 1e-9 && (f("h_max_mm") - 12.0).abs() < 1e-9);
    assert_eq!(j["working_range_mm"][0].as_f64().map(|x| (x - 2.0).abs() < 1e-9), Some(true));
    assert_eq!(j["working_range_mm"][1].as_f64().map(|x| (x - 31.0).abs() < 1e-9), Some(true));
    assert!((f("pwm_saturation_time_s") - 0.003).abs() < 1e-12);
    assert_eq!(f("time_outside_working_range_s"), 0.0);
    let b = &j["per_breath"][1];
    let g = |k: &str| b[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {b}"));
    assert!((g("t_start_s") - 1.0).abs() < 1e-12 && (g("t_end_s") - 2.0).abs() < 1e-12);
    assert!((g("flow_rmse_lps") - 0.02).abs() < 1e-12 && (g("flow_max_error_lps") - 0.02).abs() < 1e-12);
    assert!((g("volume_in_ref_l") - 0.2).abs() < 1e-12, "{}", g("volume_in_ref_l"));
    assert!((g("volume_in_l") - m.breaths[1].volume_in * 1e3).abs() < 1e-15);
    assert!((g("compliance_l_per_hpa") - m.breaths[1].compliance.unwrap() * 1e5).abs() < 1e-15);
    // measured min −0.52 L/s vs reference −0.5 L/s: overshoot 0.02 L/s = 4 %
    assert!((g("exp_overshoot_lps") - 0.02).abs() < 1e-12 && (g("exp_overshoot_pct") - 4.0).abs() < 1e-9);
    assert!((f("exp_overshoot_mean_lps") - 0.02).abs() < 1e-12 && (f("exp_overshoot_mean_pct") - 4.0).abs() < 1e-9);
    assert_eq!(g("peak_delay_s"), 0.0);
}

/// The "cannot follow" counts of the rig (RigEvents): each flag's episodes
/// are its rising edges and its time is Ts × the samples it is set, for the
/// end stop, the duty saturation and lost tracking alike, counted by hand
/// on a flag pattern with two episodes of each.
#[test]
fn rig_events_count_episodes_and_time_of_each_flag() {
    use testlung::metrics::RigEvents;
    let ts = 2e-3;
    // (on_stop, saturated, tracking_ok) per sample
    let pattern = [(0, 0, 1), (1, 0, 1), (1, 1, 0), (0, 1, 0), (0, 0, 0), (1, 0, 1), (0, 1, 1), (0, 0, 0), (0, 0, 1)];
    let mut ev = RigEvents::default();
    let mut prev = testlung::metrics::RigFlags::default();
    for (k, (stop, sat, ok)) in pattern.iter().enumerate() {
        let s = Sample { t: k as f64 * ts, on_stop: *stop == 1, saturated: *sat == 1, tracking_ok: *ok == 1, ..Sample::default() };
        ev.add(&mut prev, &s, ts);
    }
    assert_eq!((ev.stop_episodes, ev.saturation_episodes, ev.tracking_lost_episodes), (2, 2, 2));
    let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
    assert!(close(ev.stop_time, 3.0 * ts), "{}", ev.stop_time);
    assert!(close(ev.saturation_time, 3.0 * ts), "{}", ev.saturation_time);
    assert!(close(ev.tracking_lost_time, 4.0 * ts), "{}", ev.tracking_lost_time);
    assert!(!ev.clean());
}
