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
    /// pressure, [`TrueFlow`]), m³/s: the tracking error
    /// without the sensor-noise floor of `flow_rmse`. None when not known
    /// (a scenario, or a trace read back from a file). The max leaves out
    /// the start-up, t < [`TRUE_FLOW_SETTLE`].
    pub flow_true_rmse: Option<f64>,
    pub flow_true_max_error: Option<f64>,
    /// The scored breaths, in order (empty when a streamed run sent them to
    /// a sink instead: [`Accumulator::new`]'s `keep`).
    pub breaths: Vec<BreathMetrics>,
    /// How many breaths were scored (kept or not).
    pub breath_count: usize,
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
    /// Samples whose flow error was not finite (a NaN/∞ measured or
    /// reference flow: a sensor fault or a diverged run), and the time of
    /// the first, s. Any such sample makes the RMSE NaN.
    pub nonfinite_samples: u64,
    pub first_nonfinite: Option<f64>,
}

/// Episodes (rising edges) and total time of each "cannot follow" flag of
/// the samples (`on_stop`, `saturated`, `!tracking_ok`), and the reference
/// cycles whose tidal volume the rig did not deliver ([`crate::volume_follow`]:
/// counted when a sample shows a new cycle result, `volume_cycles`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RigEvents {
    pub stop_episodes: u64,
    pub stop_time: f64,
    pub saturation_episodes: u64,
    pub saturation_time: f64,
    pub tracking_lost_episodes: u64,
    pub tracking_lost_time: f64,
    /// Reference cycles scored, and of them those outside the tolerance.
    pub volume_cycles: u64,
    pub volume_missed: u64,
    /// The missed cycles' (ΔV − ΔV*)/ΔV* of largest magnitude, fraction
    /// (0 when none was missed; a passed cycle's error can be larger in
    /// relative terms when its excursion is small and the absolute floor
    /// governs, so it is not a candidate).
    pub volume_worst: f64,
}

/// The flags of the previous sample, for [`RigEvents::add`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigFlags {
    on_stop: bool,
    saturated: bool,
    lost: bool,
    volume_cycles: u64,
}

impl RigEvents {
    /// Count the flags of `trace` (step `ts`).
    pub fn of(trace: &[Sample], ts: f64) -> Self {
        let mut r = RigEvents::default();
        let mut prev = RigFlags::default();
        for s in trace {
            r.add(&mut prev, s, ts);
        }
        r
    }
    /// Count the flags of the next sample `s`; `prev` holds the previous
    /// sample's flags (all false and no cycle before the first).
    #[inline]
    pub fn add(&mut self, prev: &mut RigFlags, s: &Sample, ts: f64) {
        let now = RigFlags { on_stop: s.on_stop, saturated: s.saturated, lost: !s.tracking_ok, volume_cycles: s.volume_cycles };
        self.stop_episodes += (now.on_stop && !prev.on_stop) as u64;
        self.saturation_episodes += (now.saturated && !prev.saturated) as u64;
        self.tracking_lost_episodes += (now.lost && !prev.lost) as u64;
        self.stop_time += now.on_stop as u8 as f64 * ts;
        self.saturation_time += now.saturated as u8 as f64 * ts;
        self.tracking_lost_time += now.lost as u8 as f64 * ts;
        if now.volume_cycles != prev.volume_cycles {
            self.volume_result(s);
        }
        *prev = now;
    }
    /// A sample that shows a new cycle result.
    #[cold]
    fn volume_result(&mut self, s: &Sample) {
        self.volume_cycles += 1;
        self.volume_missed += !s.volume_ok as u64;
        if !s.volume_ok && s.volume_error.abs() > self.volume_worst.abs() {
            self.volume_worst = s.volume_error;
        }
    }
    /// Whether the rig followed the reference throughout.
    pub fn clean(&self) -> bool {
        self.stop_episodes == 0 && self.saturation_episodes == 0 && self.tracking_lost_episodes == 0 && self.volume_missed == 0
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

/// The hysteresis of [`Breaths::ZeroCrossings`], a fraction of the
/// reference flow's peak |q| over the run.
pub const ZERO_CROSSING_HYSTERESIS: f64 = 0.05;

/// max |q| of the reference flow over `trace` (m³/s): what
/// [`Breaths::ZeroCrossings`] scales its hysteresis by.
pub fn reference_peak<'a>(trace: impl IntoIterator<Item = &'a Sample>) -> f64 {
    trace.into_iter().fold(0.0f64, |m, s| m.max(s.flow_ref.abs()))
}

/// Compute the metrics of `trace` (every breath kept in [`Metrics::breaths`]).
pub fn compute(trace: &[Sample], setup: &MetricsSetup) -> Metrics {
    let mut acc = Accumulator::new(setup, reference_peak(trace), true);
    for s in trace {
        acc.push(s);
    }
    acc.finish()
}

/// The running sums of one breath, fed in time order (the sums and the
/// order of [`BreathMetrics`]' definitions, so a breath scored online equals
/// one scored from its slice bit for bit).
#[derive(Debug, Clone, Copy)]
struct BreathSums {
    n: usize,
    t_first: f64,
    t_last: f64,
    se: f64,
    emax: f64,
    vin: f64,
    vin_ref: f64,
    /// Largest measured/reference flow so far and its index in the breath
    /// (the first of equal maxima).
    max_m: f64,
    imax_m: usize,
    max_r: f64,
    imax_r: usize,
    min_m: f64,
    min_r: f64,
}

impl BreathSums {
    const EMPTY: Self = Self {
        n: 0,
        t_first: 0.0,
        t_last: 0.0,
        se: 0.0,
        emax: 0.0,
        vin: 0.0,
        vin_ref: 0.0,
        max_m: 0.0,
        imax_m: 0,
        max_r: 0.0,
        imax_r: 0,
        min_m: f64::INFINITY,
        min_r: f64::INFINITY,
    };

    #[inline]
    fn push(&mut self, s: &Sample, ts: f64) {
        let (m, r) = (s.meas.flow_m3ps, s.flow_ref);
        let e = m - r;
        self.se += e * e;
        self.emax = self.emax.max(e.abs());
        self.vin += m.max(0.0) * ts;
        self.vin_ref += r.max(0.0) * ts;
        if self.n == 0 {
            (self.t_first, self.max_m, self.max_r) = (s.t, m, r);
        } else {
            if m > self.max_m {
                (self.max_m, self.imax_m) = (m, self.n);
            }
            if r > self.max_r {
                (self.max_r, self.imax_r) = (r, self.n);
            }
        }
        self.min_m = self.min_m.min(m);
        self.min_r = self.min_r.min(r);
        self.t_last = s.t;
        self.n += 1;
    }

    fn score(&self, ts: f64, p_hat: Option<f64>) -> BreathMetrics {
        let overshoot = self.min_m.abs() - self.min_r.abs();
        BreathMetrics {
            t_start: self.t_first,
            t_end: if self.n > 0 { self.t_last + ts } else { 0.0 },
            rmse: (self.se / self.n.max(1) as f64).sqrt(),
            max_error: self.emax,
            volume_in: self.vin,
            volume_in_ref: self.vin_ref,
            compliance: p_hat.filter(|p| *p > 0.0).map(|p| self.vin / p),
            peak_delay: (self.imax_m as f64 - self.imax_r as f64) * ts,
            overshoot,
            overshoot_rel: if self.min_r < 0.0 { overshoot / self.min_r.abs() } else { 0.0 },
        }
    }
}

/// The breath boundaries of [`Breaths::ZeroCrossings`] found online: the
/// state of [`zero_crossing_starts`] plus, because a breath starts after the
/// *last* sample ≤ 0 before the rise (known only once the rise comes), the
/// open breath as it stood at that sample (`at_nonpos`) and the sums since
/// (`since_nonpos`, the next breath's beginning). O(1) memory.
#[derive(Debug, Clone, Copy)]
struct Crossings {
    thr: f64,
    armed: bool,
    seen_nonpos: bool,
    at_nonpos: Option<BreathSums>,
    since_nonpos: BreathSums,
}

/// The metrics of a run computed online, one sample at a time, in constant
/// memory: [`compute`] feeds a whole trace, a streamed run
/// (`experiment::stream_loop`) its samples as they come. Breaths are
/// returned by [`push`](Self::push) as they complete (and kept in
/// [`Metrics::breaths`] only if asked).
#[derive(Debug, Clone)]
pub struct Accumulator {
    setup: MetricsSetup,
    n: usize,
    se: f64,
    emax: f64,
    hmin: f64,
    hmax: f64,
    outside: usize,
    sat: usize,
    rig: RigEvents,
    prev_flags: RigFlags,
    nonfinite: u64,
    first_nonfinite: Option<f64>,
    /// The open breath (None before the first start).
    open: Option<BreathSums>,
    crossings: Option<Crossings>,
    keep: bool,
    breaths: Vec<BreathMetrics>,
    count: usize,
    /// Running sums (from −0.0, as `Iterator::sum`) and counts of the means.
    compliance_sum: f64,
    compliance_n: usize,
    delay_sum: f64,
    overshoot_sum: f64,
    overshoot_rel_sum: f64,
}

impl Accumulator {
    /// A run scored with `setup`; `reference_peak` is max |flow_ref| over
    /// the whole run ([`reference_peak`]), which [`Breaths::ZeroCrossings`]
    /// needs before the first sample (ignored for [`Breaths::Period`]);
    /// `keep`: collect the breaths in [`Metrics::breaths`].
    pub fn new(setup: &MetricsSetup, reference_peak: f64, keep: bool) -> Self {
        let (open, crossings) = match setup.breaths {
            Breaths::Period(p) if p > 0 => (Some(BreathSums::EMPTY), None),
            Breaths::Period(_) => (None, None),
            // no signal, no breath (as zero_crossing_starts)
            Breaths::ZeroCrossings if reference_peak == 0.0 => (None, None),
            Breaths::ZeroCrossings => (
                None,
                Some(Crossings {
                    thr: ZERO_CROSSING_HYSTERESIS * reference_peak,
                    armed: false,
                    seen_nonpos: false,
                    at_nonpos: None,
                    since_nonpos: BreathSums::EMPTY,
                }),
            ),
        };
        Self {
            setup: *setup,
            n: 0,
            se: 0.0,
            emax: 0.0,
            hmin: f64::INFINITY,
            hmax: f64::NEG_INFINITY,
            outside: 0,
            sat: 0,
            rig: RigEvents::default(),
            prev_flags: RigFlags::default(),
            nonfinite: 0,
            first_nonfinite: None,
            open,
            crossings,
            keep,
            breaths: Vec::new(),
            count: 0,
            compliance_sum: -0.0,
            compliance_n: 0,
            delay_sum: -0.0,
            overshoot_sum: -0.0,
            overshoot_rel_sum: -0.0,
        }
    }

    /// Add the next sample; returns the breath it completed, if any.
    #[inline]
    pub fn push(&mut self, s: &Sample) -> Option<BreathMetrics> {
        let ts = self.setup.ts;
        let e = s.meas.flow_m3ps - s.flow_ref;
        self.se += e * e;
        self.emax = self.emax.max(e.abs());
        if !e.is_finite() {
            self.nonfinite += 1;
            self.first_nonfinite.get_or_insert(s.t);
        }
        let h = s.meas.h_m;
        self.hmin = self.hmin.min(h);
        self.hmax = self.hmax.max(h);
        if !(self.setup.h_lo..=self.setup.h_hi).contains(&h) {
            self.outside += 1;
        }
        if s.saturated {
            self.sat += 1;
        }
        self.rig.add(&mut self.prev_flags, s, ts);
        self.n += 1;
        let done = match (&mut self.crossings, self.setup.breaths) {
            (None, Breaths::Period(p)) => match &mut self.open {
                Some(b) => {
                    b.push(s, ts);
                    (b.n as u64 == p).then(|| std::mem::replace(b, BreathSums::EMPTY))
                }
                None => None,
            },
            (Some(z), _) => {
                let x = s.flow_ref;
                if let Some(b) = &mut self.open {
                    b.push(s, ts);
                }
                let mut done = None;
                if x <= 0.0 {
                    z.at_nonpos = self.open;
                    z.since_nonpos = BreathSums::EMPTY;
                    z.seen_nonpos = true;
                } else {
                    z.since_nonpos.push(s, ts);
                }
                if x < -z.thr {
                    z.armed = true;
                }
                if z.armed && x > z.thr {
                    if z.seen_nonpos {
                        done = z.at_nonpos.take();
                        self.open = Some(std::mem::replace(&mut z.since_nonpos, BreathSums::EMPTY));
                    }
                    z.armed = false;
                }
                done
            }
            (None, Breaths::ZeroCrossings) => None,
        };
        done.map(|b| self.score(&b))
    }

    fn score(&mut self, b: &BreathSums) -> BreathMetrics {
        let m = b.score(self.setup.ts, self.setup.effort.map(|e| e.0));
        if let Some(c) = m.compliance {
            self.compliance_sum += c;
            self.compliance_n += 1;
        }
        self.delay_sum += m.peak_delay;
        self.overshoot_sum += m.overshoot;
        self.overshoot_rel_sum += m.overshoot_rel;
        self.count += 1;
        if self.keep {
            self.breaths.push(m);
        }
        m
    }

    /// Samples pushed so far.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// The metrics of the samples pushed (the open breath is not scored).
    pub fn finish(self) -> Metrics {
        let ts = self.setup.ts;
        let n = self.n;
        let mean = |sum: f64, k: usize| (k > 0).then(|| sum / k as f64);
        let compliance_mean = mean(self.compliance_sum, self.compliance_n);
        let compliance_ref = self.setup.effort.map(|e| e.1);
        Metrics {
            duration: n as f64 * ts,
            samples: n,
            flow_rmse: if n > 0 { (self.se / n as f64).sqrt() } else { 0.0 },
            flow_max_error: self.emax,
            flow_true_rmse: None,
            flow_true_max_error: None,
            compliance_rel_error: compliance_mean.zip(compliance_ref).map(|(m, c)| (m - c) / c),
            compliance_mean,
            compliance_ref,
            peak_delay_mean: mean(self.delay_sum, self.count),
            overshoot_mean: mean(self.overshoot_sum, self.count),
            overshoot_rel_mean: mean(self.overshoot_rel_sum, self.count),
            breaths: self.breaths,
            breath_count: self.count,
            h_min: self.hmin,
            h_max: self.hmax,
            time_outside: self.outside as f64 * ts,
            h_lo: self.setup.h_lo,
            h_hi: self.setup.h_hi,
            saturation_time: self.sat as f64 * ts,
            rig: self.rig,
            nonfinite_samples: self.nonfinite,
            first_nonfinite: self.first_nonfinite,
        }
    }
}

/// Start-up left out of the true flow's max |error|, s: the simulated plate
/// starts at rest with the coil off and the first command reaches it a step
/// late (the actuator delay), so the first steps measure the start, not the
/// tracking (≈ 0.1 L/s over the first 3 ms with the paper's effort, which
/// starts at t = 0; docs/control-2dof.md §6).
pub const TRUE_FLOW_SETTLE: f64 = 0.05;

/// The RMSE and max |error| of the true plate flow (`Sample::flow`) against
/// the noise-free reference flow, accumulated sample by sample (m³/s; the
/// reference itself comes from [`crate::experiment::NoiseFree`]). The RMSE
/// is over every sample, the max over those at t ≥ [`TRUE_FLOW_SETTLE`].
#[derive(Debug, Clone, Copy, Default)]
pub struct TrueFlow {
    se: f64,
    emax: f64,
    n: usize,
}

impl TrueFlow {
    /// One sample at `t` (s): the true plate flow and the noise-free
    /// reference, m³/s.
    #[inline]
    pub fn push(&mut self, t: f64, flow: f64, clean: f64) {
        let e = flow - clean;
        self.se += e * e;
        if t >= TRUE_FLOW_SETTLE {
            self.emax = self.emax.max(e.abs());
        }
        self.n += 1;
    }

    /// Set `flow_true_rmse` = √(Σe²/n) and `flow_true_max_error` = max |e|
    /// after the start-up of `m` (None without samples).
    pub fn apply(&self, m: &mut Metrics) {
        m.flow_true_rmse = (self.n > 0).then(|| (self.se / self.n as f64).sqrt());
        m.flow_true_max_error = (self.n > 0).then_some(self.emax);
    }
}

impl BreathMetrics {
    /// One entry of metrics.json's `per_breath`, clinical units.
    pub fn to_json(&self) -> serde_json::Value {
        let b = self;
        let lps = units::to_lps;
        let c = |x: f64| units::L_PER_HPA.from_si(x);
        serde_json::json!({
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
        })
    }
}

impl Metrics {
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
            "nonfinite_flow_samples": self.nonfinite_samples,
            "flow_true_rmse_lps": opt(self.flow_true_rmse, lps),
            "flow_true_max_error_lps": opt(self.flow_true_max_error, lps),
            "breaths_scored": self.breath_count,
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
            "rig_volume_cycles": self.rig.volume_cycles,
            "rig_volume_missed": self.rig.volume_missed,
            "rig_volume_worst_pct": 100.0 * self.rig.volume_worst,
            "per_breath": self.breaths.iter().map(BreathMetrics::to_json).collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    /// A run is clean exactly when none of the four kinds of event
    /// happened: a run with none is, a run with any one of them is not.
    #[test]
    fn a_run_is_clean_only_without_any_episode() {
        use super::{RigEvents, Sample};
        let ts = 1e-3;
        let quiet = vec![Sample { tracking_ok: true, volume_ok: true, ..Sample::default() }; 5];
        assert!(RigEvents::of(&quiet, ts).clean());
        for kind in 0..4 {
            let mut t = quiet.clone();
            match kind {
                0 => t[2].on_stop = true,
                1 => t[2].saturated = true,
                2 => t[2].tracking_ok = false,
                _ => {
                    // a missed cycle shown from sample 2 on
                    for s in &mut t[2..] {
                        (s.volume_ok, s.volume_error, s.volume_cycles) = (false, -0.2, 1);
                    }
                }
            }
            let e = RigEvents::of(&t, ts);
            assert!(!e.clean(), "kind {kind}: {e:?}");
        }
    }

    /// A cycle result counts once, at the sample that first shows it; the
    /// worst error is a missed cycle's and keeps its sign; a passed cycle
    /// counts as scored only (its larger error, 0.3 under the floor, is
    /// not the worst).
    #[test]
    fn each_volume_result_counts_once_and_the_worst_keeps_its_sign() {
        use super::{RigEvents, Sample};
        let mut t = vec![Sample { tracking_ok: true, volume_ok: true, ..Sample::default() }; 9];
        let results = [(3, true, 0.3), (5, false, -0.15), (7, false, 0.12)];
        for (n, (from, ok, err)) in results.iter().enumerate() {
            for s in &mut t[*from..] {
                (s.volume_ok, s.volume_error, s.volume_cycles) = (*ok, *err, n as u64 + 1);
            }
        }
        let e = RigEvents::of(&t, 1e-3);
        assert_eq!((e.volume_cycles, e.volume_missed), (3, 2));
        assert_eq!(e.volume_worst, -0.15);
        assert!(!e.clean());
    }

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

    /// Non-finite measured flows are counted, each one, and the first one's
    /// time kept: three NaN/∞ readings among 2000 samples give 3 and the
    /// first's t; a clean run 0 and none.
    #[test]
    fn non_finite_flow_samples_are_counted_and_the_first_is_kept() {
        let ts = 1e-3;
        let setup = MetricsSetup { ts, breaths: Breaths::ZeroCrossings, effort: None, h_lo: 0.002, h_hi: 0.031 };
        let mut tr: Vec<Sample> = (0..2000).map(|i| sample(i as f64 * ts, 1e-4, 1e-4, 0.01)).collect();
        let clean = compute(&tr, &setup);
        assert_eq!((clean.nonfinite_samples, clean.first_nonfinite), (0, None));
        for (i, bad) in [(700, f64::NAN), (701, f64::INFINITY), (1500, f64::NAN)] {
            tr[i].meas.flow_m3ps = bad;
        }
        let m = compute(&tr, &setup);
        assert_eq!((m.nonfinite_samples, m.first_nonfinite), (3, Some(700.0 * ts)));
    }

    /// The online breaths ([`Accumulator`]) against the batch definitions:
    /// the windows between [`zero_crossing_starts`], each scored from its
    /// slice as the module doc defines (written out here independently).
    /// The reference lingers below the hysteresis before it rises (so a
    /// breath starts before the sample that reveals it), chatters near
    /// zero, and has runs of exact zeros.
    #[test]
    fn online_zero_crossing_breaths_equal_the_batch_definition() {
        let ts = 1e-3;
        let mut q = Vec::new();
        let mut k = 0u64;
        let mut rnd = || {
            k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (k >> 11) as f64 / (1u64 << 53) as f64
        };
        for b in 0..12 {
            let n = 300 + (rnd() * 400.0) as usize;
            q.extend((0..20).map(|i| if i % 3 == 0 { 0.0 } else { 0.01 * rnd() })); // below the hysteresis
            q.extend((0..n).map(|i| (2.0 * std::f64::consts::PI * i as f64 / n as f64).sin() * (0.5 + rnd())));
            if b == 5 {
                q.extend([0.0; 30]); // exact zeros
            }
        }
        let tr: Vec<Sample> =
            q.iter().enumerate().map(|(i, &r)| sample(i as f64 * ts, r, r * 1.05 + 1e-3 * (rnd() - 0.5), 0.01)).collect();
        let setup = MetricsSetup { ts, breaths: Breaths::ZeroCrossings, effort: Some((1000.0, 1.5e-7)), h_lo: 0.002, h_hi: 0.031 };
        let m = compute(&tr, &setup);
        let starts = zero_crossing_starts(&q, ZERO_CROSSING_HYSTERESIS);
        assert!(starts.len() >= 10, "{starts:?}");
        assert_eq!(m.breaths.len(), starts.len() - 1);
        assert_eq!(m.breath_count, m.breaths.len());
        for (w, got) in starts.windows(2).zip(&m.breaths) {
            let b = &tr[w[0]..w[1]];
            let e: Vec<f64> = b.iter().map(|s| s.meas.flow_m3ps - s.flow_ref).collect();
            let mut se = 0.0;
            for x in &e {
                se += x * x;
            }
            let argmax = |f: &dyn Fn(&Sample) -> f64| {
                let mut j = 0;
                for (i, s) in b.iter().enumerate() {
                    if f(s) > f(&b[j]) {
                        j = i;
                    }
                }
                j
            };
            let min = |f: &dyn Fn(&Sample) -> f64| b.iter().map(f).fold(f64::INFINITY, f64::min);
            let (min_m, min_r) = (min(&|s| s.meas.flow_m3ps), min(&|s| s.flow_ref));
            let mut vin = 0.0;
            for s in b {
                vin += s.meas.flow_m3ps.max(0.0) * ts;
            }
            assert_eq!(got.t_start, b[0].t);
            assert_eq!(got.t_end, b[b.len() - 1].t + ts);
            assert_eq!(got.rmse, (se / b.len() as f64).sqrt());
            assert_eq!(got.max_error, e.iter().fold(0.0f64, |a, x| a.max(x.abs())));
            assert_eq!(got.volume_in, vin);
            assert_eq!(got.compliance, Some(vin / 1000.0));
            assert_eq!(got.peak_delay, (argmax(&|s| s.meas.flow_m3ps) as f64 - argmax(&|s| s.flow_ref) as f64) * ts);
            assert_eq!(got.overshoot, min_m.abs() - min_r.abs());
        }
        let mean = |f: &dyn Fn(&BreathMetrics) -> f64| m.breaths.iter().map(f).sum::<f64>() / m.breaths.len() as f64;
        assert_eq!(m.peak_delay_mean, Some(mean(&|b| b.peak_delay)));
        assert_eq!(m.overshoot_mean, Some(mean(&|b| b.overshoot)));
        assert_eq!(m.compliance_mean, Some(mean(&|b| b.compliance.unwrap())));
        assert_eq!((m.nonfinite_samples, m.first_nonfinite), (0, None));
        // fed one at a time without keeping them, the same metrics
        let mut acc = Accumulator::new(&setup, reference_peak(&tr), false);
        let streamed: Vec<BreathMetrics> = tr.iter().filter_map(|s| acc.push(s)).collect();
        assert_eq!(streamed, m.breaths);
        let done = acc.finish();
        assert!(done.breaths.is_empty());
        assert_eq!(Metrics { breaths: m.breaths.clone(), ..done }, m);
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
