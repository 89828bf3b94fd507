//! The on-line breath monitor: the streaming [`Analyzer`] run inside a
//! closed loop, one sample per control step, and the per-breath outputs it
//! holds between breaths (the FMU's `breath_*` outputs and the trace
//! columns of the same names; docs/ventilation.md § On-line outputs).
//!
//! The outputs are those of the last breath the analyzer made final: a
//! breath is final at the start of the next one (its T_e and Vt_exp end
//! there), and a patient-triggered breath additionally waits until its
//! effort's nadir is confirmed (its cycling delay). They are exactly the
//! values of that breath's `breaths.csv` row that `testlung analyze` writes
//! for the same samples. A value that is not computable for the breath (the
//! trigger delay of an untriggered or double-triggered breath, the cycling
//! delay of an untriggered one) is 0; `breath_triggered` and the asynchrony
//! code tell which case applies. SI units.

use serde::{Deserialize, Serialize};

use super::analyzer::{Analyzer, Breath, LoopSample, VentSample};
use super::thresholds::{ThresholdError, Thresholds};

/// The per-breath outputs, SI, as of the last final breath (all 0 before the first).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BreathOutputs {
    /// Breaths made final so far.
    pub count: u64,
    /// Vt_insp and Vt_exp of the last breath, m³.
    pub vt_insp: f64,
    pub vt_exp: f64,
    /// PIP and PEEP, Pa.
    pub pip: f64,
    pub peep: f64,
    /// Inspiratory time T_i, s.
    pub t_i: f64,
    /// Trigger delay (effort onset → pressure rise), s; 0 when not computable.
    pub trigger_delay: f64,
    /// Cycling delay t_insp_end − end of neural inspiration, s (negative =
    /// premature); 0 when not computable.
    pub cycling_delay: f64,
    /// Whether an effort was in progress at the breath's start.
    pub triggered: bool,
    /// Whether it was a mandatory (time-triggered) breath at the
    /// ventilator's rate (`monitor.backup_rate`; [`super::Breath::mandatory`]).
    #[serde(default)]
    pub mandatory: bool,
    /// The asynchrony bit set ([`super::Asynchrony`]: 1 double trigger,
    /// 2 auto-trigger, 4 premature cycle, 8 delayed cycle, 16 reverse trigger).
    pub code: u8,
    /// Running asynchrony index over the final breaths so far, a fraction
    /// (0 before the first; % at the edge): (A + I)/(N + I) with N breaths,
    /// A of them with a flag, I the sum of their `ineffective_efforts`.
    pub asynchrony_index: f64,
}

impl BreathOutputs {
    /// The outputs after `b`, the `count`-th final breath, with the running sums.
    fn after(b: &Breath, count: u64, asynchronous: u64, ineffective: u64) -> Self {
        BreathOutputs {
            count,
            vt_insp: b.vt_insp,
            vt_exp: b.vt_exp,
            pip: b.pip,
            peep: b.peep,
            t_i: b.t_i,
            trigger_delay: b.trigger_delay_pressure.unwrap_or(0.0),
            cycling_delay: b.cycling_delay.unwrap_or(0.0),
            triggered: b.triggered.unwrap_or(false),
            mandatory: b.mandatory.unwrap_or(false),
            code: b.asynchrony.0,
            asynchrony_index: (asynchronous + ineffective) as f64 / (count + ineffective) as f64,
        }
    }
}

/// Final breaths a monitor keeps ([`BreathMonitor::get`]): more than can
/// become final at once (a triggered breath waits for its effort's nadir,
/// and the ventilator's further breaths within that effort become final
/// with it — a handful, not dozens).
pub const RECENT: usize = 64;

/// An empty ring of [`RECENT`] outputs (also for a state written before it existed).
fn ring() -> Vec<BreathOutputs> {
    vec![BreathOutputs::default(); RECENT]
}

/// The analyzer and the outputs between breaths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BreathMonitor {
    analyzer: Analyzer,
    out: BreathOutputs,
    asynchronous: u64,
    ineffective: u64,
    /// The analyzer refused a sample (non-finite, time not increasing): the
    /// outputs stay as they were from then on.
    stopped: bool,
    /// The last [`RECENT`] final breaths' outputs, breath n at (n − 1) mod RECENT.
    #[serde(default = "ring")]
    recent: Vec<BreathOutputs>,
    /// The breath the loop's samples show ([`Self::shown`], [`Self::show_next`]).
    #[serde(default)]
    shown: u64,
}

impl BreathMonitor {
    /// A monitor with thresholds `th`.
    pub fn new(th: Thresholds) -> Result<Self, ThresholdError> {
        Ok(Self {
            analyzer: Analyzer::new(th)?,
            out: BreathOutputs::default(),
            asynchronous: 0,
            ineffective: 0,
            stopped: false,
            recent: ring(),
            shown: 0,
        })
    }

    /// Keep `o` (the outputs after a final breath) for [`Self::get`].
    #[inline]
    fn keep(recent: &mut [BreathOutputs], o: BreathOutputs) {
        recent[((o.count - 1) % RECENT as u64) as usize] = o;
    }

    /// The outputs after final breath `n` (1-based), if still kept (one of
    /// the last [`RECENT`]); `n` = 0 gives the outputs before the first.
    pub fn get(&self, n: u64) -> Option<BreathOutputs> {
        let last = self.out.count;
        if n == 0 {
            return Some(BreathOutputs::default());
        }
        if n > last || n + (RECENT as u64) <= last {
            return None;
        }
        self.recent.get(((n - 1) % RECENT as u64) as usize).copied().filter(|o| o.count == n)
    }

    /// Move what the samples show one breath on, if a later one is final:
    /// called once per step, so that breaths final at the same step are
    /// shown one after the other and none is skipped (if the samples fell
    /// [`RECENT`] breaths behind, from the oldest kept).
    #[inline]
    pub fn show_next(&mut self) {
        self.shown = self.next_shown(self.shown);
    }

    /// The breath to show after breath `shown` (one on, if a later one is
    /// final; the oldest kept if `shown` fell out of the last [`RECENT`]):
    /// the cursor of [`Self::show_next`], for a reader that moves on at its
    /// own pace (the FMU: one breath per communication step).
    #[inline]
    pub fn next_shown(&self, shown: u64) -> u64 {
        if shown < self.out.count {
            (shown + 1).max(self.out.count.saturating_sub(RECENT as u64 - 1))
        } else {
            shown
        }
    }

    /// Feed one sample. A sample the analyzer refuses stops the monitor
    /// (no panic; the outputs keep their last values, [`Self::stopped`] says so).
    #[inline]
    pub fn push(&mut self, s: &VentSample) {
        if self.stopped {
            return;
        }
        let Self { analyzer, out, asynchronous, ineffective, recent, .. } = self;
        let r = analyzer.push(s, &mut |b| {
            *asynchronous += (b.asynchrony.0 != 0) as u64;
            *ineffective += b.ineffective_efforts as u64;
            *out = BreathOutputs::after(&b, out.count + 1, *asynchronous, *ineffective);
            Self::keep(recent, *out);
        });
        self.stopped = r.is_err();
    }

    /// The ventilator's phase at the next sample ([`Analyzer::declare_phase`]).
    #[inline]
    pub fn declare_phase(&mut self, inspiration: bool) {
        self.analyzer.declare_phase(inspiration);
    }

    /// [`Self::push`] for a closed loop's own samples, whose columns never
    /// change ([`Analyzer::push_values`]): the volume always, p_mus and the
    /// alveolar pressure when `patient` (else 0 in `s`).
    #[inline]
    pub fn push_values(&mut self, s: LoopSample, patient: bool) {
        if self.stopped {
            return;
        }
        let Self { analyzer, out, asynchronous, ineffective, recent, .. } = self;
        let r = analyzer.push_values(&s, [true, patient, patient], &mut |b| {
            *asynchronous += (b.asynchrony.0 != 0) as u64;
            *ineffective += b.ineffective_efforts as u64;
            *out = BreathOutputs::after(&b, out.count + 1, *asynchronous, *ineffective);
            Self::keep(recent, *out);
        });
        self.stopped = r.is_err();
    }

    /// The outputs as of the last final breath.
    #[inline]
    pub fn outputs(&self) -> BreathOutputs {
        self.out
    }

    /// What the loop's samples show: the breath [`Self::show_next`] has
    /// reached (the last final one unless several became final at once).
    #[inline]
    pub fn shown(&self) -> BreathOutputs {
        if self.shown == self.out.count {
            self.out
        } else {
            self.get(self.shown).unwrap_or(self.out)
        }
    }

    /// Whether a refused sample stopped the monitor.
    pub fn stopped(&self) -> bool {
        self.stopped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ventilation::analyze;

    /// A square wave on an RC lung, flow from the exact exponential: every
    /// breath's outputs equal the batch analysis' record of it, and the
    /// known answers (T_i, PIP, PEEP, Vt) hold.
    #[test]
    fn outputs_follow_the_breaths_of_the_batch_analysis() {
        let (r, c, peep, pip, ti, tot, dt) = (1e5, 2e-7, 500.0, 2000.0, 1.0, 3.0, 1e-3);
        let mut samples = Vec::new();
        let mut v = 0.0f64; // volume above PEEP·C (exact at the sample times)
        for k in 0..12_000u32 {
            let t = k as f64 * dt - 0.5;
            let ph = t.rem_euclid(tot);
            let p = if ph < ti { pip } else { peep };
            let q = ((p - peep) - v / c) / r;
            samples.push(VentSample { t, p_aw: p, flow: q, volume: Some(v), ..VentSample::default() });
            let tau = r * c;
            let target = (p - peep) * c;
            v = target + (v - target) * (-dt / tau).exp();
        }
        let th = Thresholds::default();
        let batch = analyze(&samples, &th).unwrap();
        assert!(batch.breaths.len() >= 3, "{}", batch.breaths.len());
        let mut m = BreathMonitor::new(th).unwrap();
        let mut seen = Vec::new();
        for s in &samples {
            let before = m.outputs().count;
            m.push(s);
            if m.outputs().count != before {
                seen.push(m.outputs());
            }
        }
        // the last breath is emitted by finish() in the batch; the monitor has every earlier one
        assert_eq!(seen.len(), batch.breaths.len());
        let vt = (pip - peep) * c * (1.0 - (-ti / (r * c)).exp());
        for (o, b) in seen.iter().zip(&batch.breaths) {
            assert_eq!((o.vt_insp, o.vt_exp, o.pip, o.peep, o.t_i), (b.vt_insp, b.vt_exp, b.pip, b.peep, b.t_i));
            assert!((o.t_i - ti).abs() < 1.5 * dt, "T_i {}", o.t_i);
            assert_eq!((o.pip, o.peep), (pip, peep));
            assert!((o.vt_insp - vt).abs() < 1e-9 * vt, "Vt {} vs {vt}", o.vt_insp);
            assert_eq!(o.code, 0);
            assert_eq!(o.asynchrony_index, 0.0);
            assert!(!o.triggered && o.trigger_delay == 0.0 && o.cycling_delay == 0.0);
        }
        assert_eq!(seen.last().unwrap().count, seen.len() as u64);
    }

    #[test]
    fn a_refused_sample_stops_the_monitor_without_panicking() {
        let mut m = BreathMonitor::new(Thresholds::default()).unwrap();
        m.push(&VentSample { t: 0.0, ..VentSample::default() });
        m.push(&VentSample { t: 0.0, ..VentSample::default() });
        assert!(m.stopped());
        m.push(&VentSample { t: 1.0, p_aw: f64::NAN, ..VentSample::default() });
        assert_eq!(m.outputs(), BreathOutputs::default());
    }
}
