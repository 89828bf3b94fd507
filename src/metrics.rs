//! Honest metrics of a run, computed from its trace (docs/design.md §7).
//!
//! Flow error is measured flow − reference flow. Per breath and overall:
//! RMSE and max |error|; the compliance estimate ∫ positive measured flow
//! over the breath / p̂_mus and its relative error to the lung model's C (as
//! in the paper's section III-B; lung-model runs only); the inspiratory peak
//! delay (time of the measured flow's maximum − time of the reference's);
//! the expiratory overshoot (|min measured| − |min reference|, in L/s and %
//! of |min reference|). Overall: height range reached, time outside the
//! working range (2…31 mm by default), time in PWM saturation.
//!
//! Breaths come from the reference: the lung model's own period, or, for a
//! replay, the rising zero crossings of the reference flow (with a
//! hysteresis of 5 % of its peak, so noise around zero starts no breath).
//! Only complete breaths are scored. Flows are step means (see
//! [`crate::reference`]), so ∫ q dt is Σ q·Ts.

use serde::Serialize;

use crate::closed_loop::Sample;
use crate::units;

/// Scores of one breath, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BreathMetrics {
    /// Start and end (exclusive) time, s.
    pub t_start: f64,
    pub t_end: f64,
    pub rmse: f64,
    pub max_error: f64,
    /// ∫ positive flow over the breath, m³: measured and reference.
    pub volume_in: f64,
    pub volume_in_ref: f64,
    /// volume_in / p̂_mus, m³/Pa (lung-model runs).
    pub compliance: Option<f64>,
    /// Time of measured peak − time of reference peak, s.
    pub peak_delay: f64,
    /// |min measured flow| − |min reference flow|, m³/s.
    pub overshoot: f64,
    /// overshoot / |min reference flow|, fraction.
    pub overshoot_rel: f64,
}

/// Scores of a run, SI units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub duration: f64,
    pub samples: usize,
    pub flow_rmse: f64,
    pub flow_max_error: f64,
    /// RMSE and max |error| of the *true* plate flow against the
    /// *noise-free* reference (the reference recomputed from the true airway
    /// pressure, [`Metrics::set_true_flow`]), m³/s: the tracking error
    /// without the sensor-noise floor of `flow_rmse`. None when not known
    /// (a scenario, or a trace read back from a file).
    pub flow_true_rmse: Option<f64>,
    pub flow_true_max_error: Option<f64>,
    pub breaths: Vec<BreathMetrics>,
    /// Mean of the per-breath compliance estimates, m³/Pa.
    pub compliance_mean: Option<f64>,
    /// (mean estimate − C)/C, fraction.
    pub compliance_rel_error: Option<f64>,
    /// The lung model's C, m³/Pa.
    pub compliance_ref: Option<f64>,
    pub peak_delay_mean: Option<f64>,
    pub overshoot_mean: Option<f64>,
    pub overshoot_rel_mean: Option<f64>,
    /// Measured height range, m.
    pub h_min: f64,
    pub h_max: f64,
    /// Time with the measured height outside the working range, s.
    pub time_outside: f64,
    /// The working range used, m.
    pub h_lo: f64,
    pub h_hi: f64,
    /// Time with the duty demand beyond the limit, s.
    pub saturation_time: f64,
    /// When the rig could not follow: end stop, saturation, tracking lost.
    pub rig: RigEvents,
}

/// Episodes (rising edges) and total time of each "cannot follow" flag of
/// the samples (`on_stop`, `saturated`, `!tracking_ok`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RigEvents {
    pub stop_episodes: u64,
    pub stop_time: f64,
    pub saturation_episodes: u64,
    pub saturation_time: f64,
    pub tracking_lost_episodes: u64,
    pub tracking_lost_time: f64,
}

impl RigEvents {
    /// Count the flags of `trace` (step `ts`).
    pub fn of(trace: &[Sample], ts: f64) -> Self {
        let mut r = RigEvents::default();
        let mut prev = (false, false, false);
        for s in trace {
            let now = (s.on_stop, s.saturated, !s.tracking_ok);
            r.stop_episodes += (now.0 && !prev.0) as u64;
            r.saturation_episodes += (now.1 && !prev.1) as u64;
            r.tracking_lost_episodes += (now.2 && !prev.2) as u64;
            r.stop_time += now.0 as u8 as f64 * ts;
            r.saturation_time += now.1 as u8 as f64 * ts;
            r.tracking_lost_time += now.2 as u8 as f64 * ts;
            prev = now;
        }
        r
    }
    /// Whether the rig followed the reference throughout.
    pub fn clean(&self) -> bool {
        self.stop_episodes == 0 && self.saturation_episodes == 0 && self.tracking_lost_episodes == 0
    }
}

/// How breaths are delimited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Breaths {
    /// Every `n` steps from step 0 (the lung model).
    Period(u64),
    /// Rising zero crossings of the reference flow (a replay).
    ZeroCrossings,
}

/// What the metrics need to know beyond the trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSetup {
    pub ts: f64,
    pub breaths: Breaths,
    /// p̂_mus (Pa) and C (m³/Pa) of a lung-model run, for the compliance estimate.
    pub effort: Option<(f64, f64)>,
    /// Working range of the plate, m.
    pub h_lo: f64,
    pub h_hi: f64,
}

/// Start indices of breaths from rising zero crossings of `q`, with a
/// hysteresis of `frac`·max|q|: a crossing counts once the signal has gone
/// below −thr since the last one and then rises above +thr; the start is the
/// last sample ≤ 0 before that rise.
pub fn zero_crossing_starts(q: &[f64], frac: f64) -> Vec<usize> {
    let peak = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let thr = frac * peak;
    let mut starts = Vec::new();
    if peak == 0.0 {
        return starts;
    }
    let (mut armed, mut last_nonpos) = (false, None::<usize>);
    for (i, &x) in q.iter().enumerate() {
        if x <= 0.0 {
            last_nonpos = Some(i);
        }
        if x < -thr {
            armed = true;
        }
        if armed && x > thr {
            if let Some(j) = last_nonpos {
                starts.push(j + 1);
            }
            armed = false;
        }
    }
    starts
}

/// Compute the metrics of `trace`.
pub fn compute(trace: &[Sample], setup: &MetricsSetup) -> Metrics {
    let ts = setup.ts;
    let n = trace.len();
    let (mut se, mut emax) = (0.0, 0.0f64);
    let (mut hmin, mut hmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut outside, mut sat) = (0usize, 0usize);
    for s in trace {
        let e = s.meas.flow_m3ps - s.flow_ref;
        se += e * e;
        emax = emax.max(e.abs());
        let h = s.meas.h_m;
        hmin = hmin.min(h);
        hmax = hmax.max(h);
        if !(setup.h_lo..=setup.h_hi).contains(&h) {
            outside += 1;
        }
        if s.saturated {
            sat += 1;
        }
    }
    let starts: Vec<usize> = match setup.breaths {
        Breaths::Period(p) if p > 0 => (0..).map(|i| i * p as usize).take_while(|&i| i <= n).collect(),
        Breaths::Period(_) => Vec::new(),
        Breaths::ZeroCrossings => {
            let q: Vec<f64> = trace.iter().map(|s| s.flow_ref).collect();
            zero_crossing_starts(&q, 0.05)
        }
    };
    let breaths: Vec<BreathMetrics> =
        starts.windows(2).map(|w| breath(&trace[w[0]..w[1]], ts, setup.effort.map(|e| e.0))).collect();
    let mean = |f: &dyn Fn(&BreathMetrics) -> Option<f64>| {
        let v: Vec<f64> = breaths.iter().filter_map(f).collect();
        if v.is_empty() {
            None
        } else {
            Some(v.iter().sum::<f64>() / v.len() as f64)
        }
    };
    let compliance_mean = mean(&|b| b.compliance);
    let compliance_ref = setup.effort.map(|e| e.1);
    Metrics {
        duration: n as f64 * ts,
        samples: n,
        flow_rmse: if n > 0 { (se / n as f64).sqrt() } else { 0.0 },
        flow_max_error: emax,
        flow_true_rmse: None,
        flow_true_max_error: None,
        compliance_rel_error: compliance_mean.zip(compliance_ref).map(|(m, c)| (m - c) / c),
        compliance_mean,
        compliance_ref,
        peak_delay_mean: mean(&|b| Some(b.peak_delay)),
        overshoot_mean: mean(&|b| Some(b.overshoot)),
        overshoot_rel_mean: mean(&|b| Some(b.overshoot_rel)),
        breaths,
        h_min: hmin,
        h_max: hmax,
        time_outside: outside as f64 * ts,
        h_lo: setup.h_lo,
        h_hi: setup.h_hi,
        saturation_time: sat as f64 * ts,
        rig: RigEvents::of(trace, ts),
    }
}

fn breath(b: &[Sample], ts: f64, p_hat: Option<f64>) -> BreathMetrics {
    let (mut se, mut emax, mut vin, mut vin_ref) = (0.0, 0.0f64, 0.0, 0.0);
    let (mut imax_m, mut imax_r, mut min_m, mut min_r) = (0usize, 0usize, f64::INFINITY, f64::INFINITY);
    for (i, s) in b.iter().enumerate() {
        let (m, r) = (s.meas.flow_m3ps, s.flow_ref);
        let e = m - r;
        se += e * e;
        emax = emax.max(e.abs());
        vin += m.max(0.0) * ts;
        vin_ref += r.max(0.0) * ts;
        if m > b[imax_m].meas.flow_m3ps {
            imax_m = i;
        }
        if r > b[imax_r].flow_ref {
            imax_r = i;
        }
        min_m = min_m.min(m);
        min_r = min_r.min(r);
    }
    let overshoot = min_m.abs() - min_r.abs();
    BreathMetrics {
        t_start: b.first().map(|s| s.t).unwrap_or(0.0),
        t_end: b.last().map(|s| s.t + ts).unwrap_or(0.0),
        rmse: (se / b.len().max(1) as f64).sqrt(),
        max_error: emax,
        volume_in: vin,
        volume_in_ref: vin_ref,
        compliance: p_hat.filter(|p| *p > 0.0).map(|p| vin / p),
        peak_delay: (imax_m as f64 - imax_r as f64) * ts,
        overshoot,
        overshoot_rel: if min_r < 0.0 { overshoot / min_r.abs() } else { 0.0 },
    }
}

impl Metrics {
    /// Score the true plate flow of `trace` (`Sample::flow`) against the
    /// noise-free reference flows `clean` (m³/s, one per sample; the
    /// shorter length counts): sets `flow_true_rmse` and `flow_true_max_error`.
    pub fn set_true_flow(&mut self, trace: &[Sample], clean: &[f64]) {
        let n = trace.len().min(clean.len());
        let (mut se, mut emax) = (0.0, 0.0f64);
        for (s, q) in trace.iter().zip(clean) {
            let e = s.flow - q;
            se += e * e;
            emax = emax.max(e.abs());
        }
        self.flow_true_rmse = (n > 0).then(|| (se / n as f64).sqrt());
        self.flow_true_max_error = (n > 0).then_some(emax);
    }

    /// The metrics in clinical units with unit-suffixed keys (metrics.json).
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        let lps = units::to_lps;
        let opt = |x: Option<f64>, f: fn(f64) -> f64| x.map(f);
        let c = |x: f64| units::L_PER_HPA.from_si(x);
        json!({
            "duration_s": self.duration,
            "samples": self.samples,
            "flow_rmse_lps": lps(self.flow_rmse),
            "flow_max_error_lps": lps(self.flow_max_error),
            "flow_true_rmse_lps": opt(self.flow_true_rmse, lps),
            "flow_true_max_error_lps": opt(self.flow_true_max_error, lps),
            "breaths_scored": self.breaths.len(),
            "compliance_mean_l_per_hpa": opt(self.compliance_mean, c),
            "compliance_ref_l_per_hpa": opt(self.compliance_ref, c),
            "compliance_rel_error_pct": self.compliance_rel_error.map(|x| 100.0 * x),
            "peak_delay_mean_s": self.peak_delay_mean,
            "exp_overshoot_mean_lps": opt(self.overshoot_mean, lps),
            "exp_overshoot_mean_pct": self.overshoot_rel_mean.map(|x| 100.0 * x),
            "h_min_mm": units::to_mm(self.h_min),
            "h_max_mm": units::to_mm(self.h_max),
            "working_range_mm": [units::to_mm(self.h_lo), units::to_mm(self.h_hi)],
            "time_outside_working_range_s": self.time_outside,
            "pwm_saturation_time_s": self.saturation_time,
            "rig_end_stop_episodes": self.rig.stop_episodes,
            "rig_end_stop_time_s": self.rig.stop_time,
            "rig_saturation_episodes": self.rig.saturation_episodes,
            "rig_saturation_time_s": self.rig.saturation_time,
            "rig_tracking_lost_episodes": self.rig.tracking_lost_episodes,
            "rig_tracking_lost_time_s": self.rig.tracking_lost_time,
            "per_breath": self.breaths.iter().map(|b| json!({
                "t_start_s": b.t_start,
                "t_end_s": b.t_end,
                "flow_rmse_lps": lps(b.rmse),
                "flow_max_error_lps": lps(b.max_error),
                "volume_in_l": units::to_litre(b.volume_in),
                "volume_in_ref_l": units::to_litre(b.volume_in_ref),
                "compliance_l_per_hpa": b.compliance.map(c),
                "peak_delay_s": b.peak_delay,
                "exp_overshoot_lps": lps(b.overshoot),
                "exp_overshoot_pct": 100.0 * b.overshoot_rel,
            })).collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::Sensors;

    fn sample(t: f64, r: f64, m: f64, h: f64) -> Sample {
        Sample { t, flow_ref: r, meas: Sensors { flow_m3ps: m, h_m: h, ..Sensors::default() }, ..Sample::default() }
    }

    /// A synthetic breath: reference r(t) = sin(2πt/T); measured = r delayed
    /// by `d` steps, scaled by 1.1 in expiration, plus a constant offset.
    fn synthetic(n_breaths: usize, period: usize, d: usize, offset: f64) -> Vec<Sample> {
        let ts = 1e-3;
        let r = |i: usize| (2.0 * std::f64::consts::PI * (i % period) as f64 / period as f64).sin() * 1e-3;
        (0..n_breaths * period)
            .map(|i| {
                let rd = if i >= d { r(i - d) } else { 0.0 };
                let m = if rd < 0.0 { 1.1 * rd } else { rd } + offset;
                sample(i as f64 * ts, r(i), m, 0.01)
            })
            .collect()
    }

    #[test]
    fn rmse_delay_and_overshoot_of_a_synthetic_signal() {
        let period = 4000;
        let tr = synthetic(3, period, 0, 1e-5);
        let setup = MetricsSetup { ts: 1e-3, breaths: Breaths::Period(period as u64), effort: None, h_lo: 0.002, h_hi: 0.031 };
        let m = compute(&tr, &setup);
        // error = 1e-5 everywhere in inspiration, 0.1·r + 1e-5 in expiration:
        // mean square = ½(1e-10) + ½·mean over the negative half of (0.1 r + 1e-5)²
        let mut se = 0.0;
        for s in &tr {
            let e = s.meas.flow_m3ps - s.flow_ref;
            se += e * e;
        }
        assert!((m.flow_rmse - (se / tr.len() as f64).sqrt()).abs() < 1e-15);
        // analytic: ∫ over the negative half-sine of (0.1 sin)² = 0.01·½ → mean 0.005·½ over the period
        let analytic = (0.5 * 1e-10 + 0.5 * (0.01e-6 * 0.5 + 2.0 * 0.1e-3 * 1e-5 * (-2.0 / std::f64::consts::PI)) + 0.5 * 1e-10).sqrt();
        assert!((m.flow_rmse - analytic).abs() / analytic < 1e-3, "{} vs {analytic}", m.flow_rmse);
        assert_eq!(m.breaths.len(), 3);
        assert!((m.overshoot_mean.unwrap() - (0.1e-3 - 1e-5)).abs() < 1e-9);
        assert!((m.overshoot_rel_mean.unwrap() - (0.1 - 0.01)).abs() < 1e-6);
        assert_eq!(m.peak_delay_mean.unwrap(), 0.0);
        let delayed = compute(&synthetic(3, period, 25, 0.0), &setup);
        assert!((delayed.peak_delay_mean.unwrap() - 0.025).abs() < 1e-12);
    }

    #[test]
    fn compliance_height_and_saturation() {
        let ts = 1e-3;
        // one breath of 1 s: +0.5 L/s for 0.3 s, then −0.5 L/s for 0.3 s, then 0
        let tr: Vec<Sample> = (0..2000)
            .map(|i| {
                let k = i % 1000;
                let q = if k < 300 { 0.5e-3 } else if k < 600 { -0.5e-3 } else { 0.0 };
                let h = if i < 100 { 0.001 } else { 0.02 };
                let mut s = sample(i as f64 * ts, q, q, h);
                s.saturated = i < 50;
                s
            })
            .collect();
        let setup = MetricsSetup { ts, breaths: Breaths::Period(1000), effort: Some((1000.0, 1.5e-7)), h_lo: 0.002, h_hi: 0.031 };
        let m = compute(&tr, &setup);
        assert_eq!(m.breaths.len(), 2);
        // 0.5 L/s · 0.3 s = 0.15 L over 10 hPa = 0.015 L/hPa = 1.5e-7 m³/Pa
        assert!((m.compliance_mean.unwrap() - 1.5e-7).abs() < 1e-15);
        assert!(m.compliance_rel_error.unwrap().abs() < 1e-9);
        assert!((m.time_outside - 0.1).abs() < 1e-12);
        assert!((m.saturation_time - 0.05).abs() < 1e-12);
        assert_eq!(m.h_min, 0.001);
    }

    #[test]
    fn zero_crossings_ignore_noise_near_zero() {
        let mut q = Vec::new();
        for _ in 0..3 {
            q.extend((0..100).map(|i| (i as f64 / 100.0 * std::f64::consts::PI * 2.0).sin()));
            q.extend((0..50).map(|i| if i % 2 == 0 { 0.01 } else { -0.01 })); // chatter at zero
        }
        let starts = zero_crossing_starts(&q, 0.05);
        assert_eq!(starts.len(), 2, "{starts:?}"); // the first breath has no preceding expiration
        assert!(starts.iter().all(|&s| s % 150 >= 100 || s % 150 <= 2), "{starts:?}");
    }
}
