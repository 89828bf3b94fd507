//! The streaming breath segmenter and per-breath metrics (SI).
//!
//! Segmentation (docs/ventilation.md § Breaths), flow rule: inspiration
//! starts at the first sample whose flow exceeds `flow_on` while the analyzer
//! is in expiration (armed by a first sample with flow ≤ 0, and at least
//! `min_exp_time` after the last inspiration ended); it ends at the first
//! sample, at least `min_insp_time` after its start, whose flow is below
//! −`flow_off`. Pressure rule: the same with p_aw above / back to the
//! reference PEEP + `pressure_rise`. A breath runs from one inspiration start
//! to the next; only complete breaths are reported. Integrals use the
//! trapezoid rule over the actual time stamps, and the interval
//! [t_{k−1}, t_k] belongs to the phase of sample k−1.

use serde::{Deserialize, Serialize};

use super::thresholds::{SegmentOn, ThresholdError, Thresholds};

/// One sample of a trace, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VentSample {
    /// Time, s (strictly increasing; any spacing).
    pub t: f64,
    /// Airway pressure, Pa.
    pub p_aw: f64,
    /// Airway flow, m³/s, positive into the lung.
    pub flow: f64,
    /// Volume, m³ (any offset). Absent: the flow is integrated (trapezoid).
    pub volume: Option<f64>,
    /// Muscle pressure, Pa, ≤ 0 during an inspiratory effort. Absent: no patient side.
    pub p_mus: Option<f64>,
    /// Alveolar pressure, Pa (for the intrinsic PEEP).
    pub p_alv: Option<f64>,
}

/// One sample of a producer whose columns never change (a closed loop's own
/// samples, [`Analyzer::push_values`]): the fields of [`VentSample`] with
/// the optional columns as plain numbers, 0 for those absent. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopSample {
    pub t: f64,
    pub p_aw: f64,
    pub flow: f64,
    pub volume: f64,
    pub p_mus: f64,
    pub p_alv: f64,
}

/// Asynchrony flags of one breath (a bit set; docs/ventilation.md § Asynchrony).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Asynchrony(pub u8);

impl Asynchrony {
    pub const DOUBLE_TRIGGER: u8 = 1;
    pub const AUTO_TRIGGER: u8 = 2;
    pub const PREMATURE_CYCLE: u8 = 4;
    pub const DELAYED_CYCLE: u8 = 8;
    pub const REVERSE_TRIGGER: u8 = 16;
    /// Names of the bits in order, as written in files.
    pub const NAMES: [(u8, &'static str); 5] = [
        (Self::DOUBLE_TRIGGER, "double_trigger"),
        (Self::AUTO_TRIGGER, "auto_trigger"),
        (Self::PREMATURE_CYCLE, "premature_cycle"),
        (Self::DELAYED_CYCLE, "delayed_cycle"),
        (Self::REVERSE_TRIGGER, "reverse_trigger"),
    ];
    pub fn has(self, bit: u8) -> bool {
        self.0 & bit != 0
    }
    /// The set flags joined by `+` (empty when synchronous).
    pub fn names(self) -> String {
        Self::NAMES.iter().filter(|(b, _)| self.has(*b)).map(|(_, n)| *n).collect::<Vec<_>>().join("+")
    }
}

/// One complete breath, SI units. Patient-side fields are `None` without p_mus
/// (or when not applicable, e.g. the trigger delay of an untriggered breath).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Breath {
    /// 0-based number of the breath.
    pub index: u64,
    /// Start of inspiration, end of inspiration, end of the breath (= next start), s.
    pub t_start: f64,
    pub t_insp_end: f64,
    pub t_end: f64,
    /// T_i = t_insp_end − t_start, T_e = t_end − t_insp_end, s.
    pub t_i: f64,
    pub t_e: f64,
    /// Rate 1/(T_i + T_e), Hz.
    pub rate: f64,
    /// I:E as the ratio T_i/T_e.
    pub ie_ratio: f64,
    /// V(t_insp_end) − V(t_start) and V(t_insp_end) − V(t_end), m³.
    pub vt_insp: f64,
    pub vt_exp: f64,
    /// Peak airway pressure over the inspiration, Pa.
    pub pip: f64,
    /// End-expiratory pressure (PEEP), Pa: p_aw at the last sample before the
    /// onset of the triggering effort if it began in this expiration, else at
    /// the last non-rising (p_k ≤ p_{k−1}) expiratory sample before t_start.
    pub peep: f64,
    /// Mean airway pressure (1/T_tot)∫p_aw dt over the breath, Pa.
    pub p_mean: f64,
    /// Peak inspiratory flow (max) and peak expiratory flow (min, ≤ 0), m³/s.
    pub flow_insp_peak: f64,
    pub flow_exp_peak: f64,
    /// Pressure–time product ∫_insp (p_aw − PEEP) dt, Pa·s.
    pub ptp: f64,
    /// Ventilator work ∫_insp (p_aw − PEEP) dV, J; and per litre inspired, J/m³.
    pub work_vent: f64,
    pub work_vent_per_volume: f64,
    /// Whether an effort was in progress at t_start (None without p_mus).
    pub triggered: Option<bool>,
    /// An untriggered breath at the ventilator's set or backup interval
    /// after the previous start (`Thresholds::backup_rate`): time-triggered,
    /// not an auto-trigger. None without p_mus, for a triggered breath, and
    /// for a first breath sooner than the interval after the trace's start
    /// (its previous start is not in the trace: not judged).
    #[serde(default)]
    pub mandatory: Option<bool>,
    /// Onset of the effort that triggered this breath, s.
    pub effort_onset: Option<f64>,
    /// Effort onset → ventilator pressure rise, s.
    pub trigger_delay_pressure: Option<f64>,
    /// Effort onset → inspiratory flow above flow_on, s.
    pub trigger_delay_flow: Option<f64>,
    /// p_aw at effort onset − min p_aw until the pressure rise, Pa (≥ 0).
    pub trigger_pressure_drop: Option<f64>,
    /// ∫ max(0, p_aw(onset) − p_aw) dt from onset to the pressure rise, Pa·s.
    pub ptp_trigger: Option<f64>,
    /// End of the triggering effort's neural inspiration (time of p_mus min), s.
    pub neural_insp_end: Option<f64>,
    /// t_insp_end − neural_insp_end, s (negative = premature).
    pub cycling_delay: Option<f64>,
    /// Patient work −∫_insp p_mus dV, J (positive: the muscles inflate).
    pub work_patient: Option<f64>,
    /// Intrinsic PEEP, Pa: the elastic recoil (p_alv − p_mus) minus p_aw at
    /// the end-expiratory sample the breath's PEEP is taken from.
    pub peep_intrinsic: Option<f64>,
    /// Ineffective efforts whose onset fell inside this breath.
    pub ineffective_efforts: u32,
    pub asynchrony: Asynchrony,
}

/// Totals of a run. Means are over the complete breaths (`None` if none).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Summary {
    pub samples: u64,
    pub duration: f64,
    pub breaths: u64,
    /// Which inputs were present (patient side needs p_mus).
    pub has_volume: bool,
    pub has_p_mus: bool,
    pub has_p_alv: bool,
    /// Efforts detected in p_mus (onsets), and those that triggered no breath.
    pub efforts: u64,
    pub ineffective_efforts: u64,
    pub double_triggers: u64,
    pub auto_triggers: u64,
    /// Untriggered breaths at the set or backup interval (not asynchrony).
    #[serde(default)]
    pub mandatory_breaths: u64,
    pub premature_cycles: u64,
    pub delayed_cycles: u64,
    pub reverse_triggers: u64,
    /// Breaths with at least one flag.
    pub asynchronous_breaths: u64,
    /// Asynchrony index: events / (breaths + ineffective efforts) × 100, %
    /// (events: see [`Summary::events`]).
    pub asynchrony_index: Option<f64>,
    pub vt_insp_mean: Option<f64>,
    pub vt_exp_mean: Option<f64>,
    pub pip_mean: Option<f64>,
    pub peep_mean: Option<f64>,
    pub t_i_mean: Option<f64>,
    pub rate_mean: Option<f64>,
    pub trigger_delay_pressure_mean: Option<f64>,
    pub trigger_delay_flow_mean: Option<f64>,
    pub cycling_delay_mean: Option<f64>,
    /// Breaths whose cycling delay could not be resolved (queue overflow or trace end).
    pub unresolved_cycling: u64,
}

impl Summary {
    /// Asynchronous events, the numerator of the index: ineffective efforts
    /// plus breaths with at least one asynchrony flag (a breath counts once).
    pub fn events(&self) -> u64 {
        self.ineffective_efforts + self.asynchronous_breaths
    }
}

/// A sample the analyzer cannot use: which one (0-based), which field, why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    #[error(transparent)]
    Threshold(#[from] ThresholdError),
    #[error("sample {index}: time {t} s is not after the previous {prev} s (time must increase strictly)")]
    NonMonotonicTime { index: u64, t: f64, prev: f64 },
    #[error("sample {index}: `{field}` = {value} is not a finite number")]
    NonFinite { index: u64, field: &'static str, value: f64 },
    #[error("sample {index}: `{field}` was given in the first sample and is missing here (or the reverse); optional columns must be present in every sample")]
    Inconsistent { index: u64, field: &'static str },
}

/// A batch result.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub breaths: Vec<Breath>,
    pub summary: Summary,
}

/// Batch analysis: exactly the stream over `samples`.
pub fn analyze(samples: &[VentSample], th: &Thresholds) -> Result<Analysis, AnalysisError> {
    let mut a = Analyzer::new(*th)?;
    let mut breaths = Vec::new();
    for s in samples {
        a.push(s, &mut |b| breaths.push(b))?;
    }
    let summary = a.finish(&mut |b| breaths.push(b));
    Ok(Analysis { breaths, summary })
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Phase {
    /// Before the first flow ≤ 0: a breath must not start mid-inspiration.
    Unarmed,
    Insp,
    Exp,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum EffortState {
    Rest,
    Active,
    /// Relaxed, waiting for p_mus ≥ −effort_onset before a new onset.
    Relaxed,
}

/// The current effort's scalar state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Effort {
    id: u64,
    onset: f64,
    baseline: f64,
    /// p_alv − p_mus at the baseline sample (the last at rest), Pa.
    #[serde(default)]
    baseline_recoil: f64,
    /// In progress at the trace's first sample (onset before the trace):
    /// no trigger metrics, not counted as an effort or an ineffective one.
    #[serde(default)]
    partial: bool,
    p_min: f64,
    t_min: f64,
    nadir_confirmed: bool,
    t_rise: Option<f64>,
    /// First sample at or after onset with flow > flow_on.
    t_flow: Option<f64>,
    p_aw_min: f64,
    ptp_trigger: f64,
    breaths_started: u32,
    /// Onset during the inspiration of a breath that no effort triggered.
    reverse: bool,
    /// Onset during an expiration (or before the first breath).
    onset_in_exp: bool,
}

/// The open breath's accumulators.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Open {
    b: Breath,
    v_start: f64,
    v_insp_end: f64,
    int_p_dt: f64,
    int_p_dt_insp: f64,
    int_p_dv_insp: f64,
    int_pmus_dv_insp: f64,
    effort_id: Option<u64>,
    /// The triggering effort as it was when its nadir was confirmed.
    snapshot: Option<Effort>,
}

/// A completed breath waiting for its effort's neural end.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Pending {
    b: Breath,
    effort_id: Option<u64>,
}

const QUEUE: usize = 16;

/// Running sums behind the summary means.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Mean {
    sum: f64,
    n: u64,
}
impl Mean {
    fn add(&mut self, x: Option<f64>) {
        if let Some(x) = x {
            self.sum += x;
            self.n += 1;
        }
    }
    fn get(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }
}

/// The level of one expiration's airway pressure, for the reference PEEP
/// of pressure segmentation (docs/ventilation.md § Breaths): the time each
/// p_aw spent in bins of width δ = `pressure_rise`/[`LEVEL_BINS_PER_RISE`]
/// (bin ⌊p/δ⌋; each interval [t_{k−1}, t_k] of the expiration counts at
/// p_aw,k−1), and their time-weighted median: the time-weighted mean of
/// p_aw in the bin where half the expiration's time is reached (exact for a
/// flat PEEP). Robust to the start of the
/// expiration (a ventilator's slow release reaches p_ref + pressure_rise
/// only on its way down) and to a trigger dip at its end; bounded memory:
/// at most [`LEVEL_MAX_BINS`] bins (pressures beyond that span around the
/// first count at its edge).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExpLevel {
    lo: i64,
    /// Time (s) and time × p_aw (Pa·s) per bin.
    time: Vec<f64>,
    p_time: Vec<f64>,
    total: f64,
}

/// Bins per `pressure_rise` of [`ExpLevel`] (0.05 hPa at the default 0.5).
pub const LEVEL_BINS_PER_RISE: f64 = 10.0;
/// The most bins [`ExpLevel`] keeps (5000 hPa at 0.05 hPa).
pub const LEVEL_MAX_BINS: usize = 100_000;

impl ExpLevel {
    fn width(rise: f64) -> f64 {
        rise / LEVEL_BINS_PER_RISE
    }
    /// Count `dt` s at pressure `p` (Pa); `rise` = the `pressure_rise` threshold, Pa.
    #[inline]
    pub fn add(&mut self, p: f64, dt: f64, rise: f64) {
        let b = (p / Self::width(rise)).floor() as i64;
        if self.time.is_empty() {
            self.lo = b;
            self.time.push(0.0);
            self.p_time.push(0.0);
        }
        let mut i = b.saturating_sub(self.lo);
        if i < 0 {
            let grow = (-i).min((LEVEL_MAX_BINS - self.time.len().min(LEVEL_MAX_BINS)) as i64) as usize;
            self.time.splice(0..0, std::iter::repeat(0.0).take(grow));
            self.p_time.splice(0..0, std::iter::repeat(0.0).take(grow));
            self.lo = self.lo.saturating_sub(grow as i64);
            i = b.saturating_sub(self.lo).max(0);
        } else if i as usize >= self.time.len() {
            let want = (i as usize + 1).min(LEVEL_MAX_BINS).max(self.time.len());
            self.time.resize(want, 0.0);
            self.p_time.resize(want, 0.0);
            i = i.min(self.time.len() as i64 - 1);
        }
        self.time[i as usize] += dt;
        self.p_time[i as usize] += p * dt;
        self.total += dt;
    }
    /// The time-weighted median, Pa (None before any interval).
    pub fn median(&self) -> Option<f64> {
        if !(self.total > 0.0) {
            return None;
        }
        let half = 0.5 * self.total;
        let mut acc = 0.0;
        for (t, pt) in self.time.iter().zip(&self.p_time) {
            acc += t;
            if acc >= half && *t > 0.0 {
                return Some(pt / t);
            }
        }
        None
    }
    /// Start a new expiration.
    pub fn clear(&mut self) {
        self.time.clear();
        self.p_time.clear();
        self.total = 0.0;
    }
}

/// The streaming analyzer. Feed samples with [`Analyzer::push`]; each
/// completed breath is handed to the callback once its metrics are final;
/// [`Analyzer::finish`] flushes and returns the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Analyzer {
    th: Thresholds,
    n: u64,
    // previous sample
    t0: f64,
    t_prev: f64,
    p_prev: f64,
    q_prev: f64,
    v_given_prev: f64,
    pmus_prev: f64,
    /// p_alv of the previous sample (0 without the column), Pa.
    palv_prev: f64,
    has_volume: bool,
    has_p_mus: bool,
    has_p_alv: bool,
    /// Running volume, m³ (given or integrated).
    v: f64,
    phase: Phase,
    t_last_insp_end: f64,
    /// The ventilator's declared phase at the next sample (true:
    /// inspiration), for [`SegmentOn::Phase`] ([`Analyzer::declare_phase`]).
    #[serde(default)]
    declared_insp: bool,
    /// Reference PEEP of pressure segmentation ([`ExpLevel`]), Pa.
    p_ref: f64,
    /// The time-weighted median of p_aw over the current expiration
    /// (pressure segmentation only).
    #[serde(default)]
    exp_level: ExpLevel,
    /// p_aw of the last non-rising sample (p_k ≤ p_{k−1}) of the expiration, Pa.
    exp_p_last: f64,
    /// The elastic recoil p_alv − p_mus of that sample (0 without p_alv), Pa.
    #[serde(default)]
    exp_recoil_last: f64,
    /// p_alv − p_mus of the sample being processed, Pa.
    #[serde(default)]
    recoil_now: f64,
    open: Option<Open>,
    /// The flow rule's candidate: the open breath is a candidate inspiration
    /// (not yet `min_insp_volume` inspired) and `held` the breath before it,
    /// still open until the candidate is confirmed or merged back into it.
    #[serde(default)]
    candidate: bool,
    #[serde(default)]
    held: Option<Open>,
    next_index: u64,
    effort_state: EffortState,
    effort: Option<Effort>,
    efforts: u64,
    /// Of them, the one in progress at the first sample (0 or 1).
    #[serde(default)]
    efforts_partial: u64,
    queue: [Pending; QUEUE],
    q_head: usize,
    q_len: usize,
    /// Running mean of T_i (Thille's double-trigger rule) and the previous T_e.
    ti_sum: f64,
    ti_n: u64,
    summary: Summary,
    m_vti: Mean,
    m_vte: Mean,
    m_pip: Mean,
    m_peep: Mean,
    m_ti: Mean,
    m_rate: Mean,
    m_tdp: Mean,
    m_tdf: Mean,
    m_cyc: Mean,
}

impl Analyzer {
    /// A fresh analyzer; fails if a threshold is out of range.
    pub fn new(th: Thresholds) -> Result<Self, ThresholdError> {
        th.validate()?;
        Ok(Self {
            th,
            n: 0,
            t0: 0.0,
            t_prev: 0.0,
            p_prev: 0.0,
            q_prev: 0.0,
            v_given_prev: 0.0,
            pmus_prev: 0.0,
            palv_prev: 0.0,
            has_volume: false,
            has_p_mus: false,
            has_p_alv: false,
            v: 0.0,
            phase: Phase::Unarmed,
            t_last_insp_end: f64::NEG_INFINITY,
            declared_insp: false,
            p_ref: 0.0,
            exp_level: ExpLevel::default(),
            // (set when the analyzer arms, before any breath can start)
            exp_p_last: 0.0,
            exp_recoil_last: 0.0,
            recoil_now: 0.0,
            open: None,
            candidate: false,
            held: None,
            next_index: 0,
            effort_state: EffortState::Rest,
            effort: None,
            efforts: 0,
            efforts_partial: 0,
            queue: [Pending::default(); QUEUE],
            q_head: 0,
            q_len: 0,
            ti_sum: 0.0,
            ti_n: 0,
            summary: Summary::default(),
            m_vti: Mean::default(),
            m_vte: Mean::default(),
            m_pip: Mean::default(),
            m_peep: Mean::default(),
            m_ti: Mean::default(),
            m_rate: Mean::default(),
            m_tdp: Mean::default(),
            m_tdf: Mean::default(),
            m_cyc: Mean::default(),
        })
    }

    /// The thresholds in use.
    pub fn thresholds(&self) -> &Thresholds {
        &self.th
    }

    /// The ventilator's own phase at the sample pushed next (true:
    /// inspiration), which [`SegmentOn::Phase`] segments on; the producer
    /// declares it before every sample (the coupled run's ventilator,
    /// `ventilator::try_couple`). Ignored by the other rules.
    #[inline]
    pub fn declare_phase(&mut self, inspiration: bool) {
        self.declared_insp = inspiration;
    }

    /// Process one sample. `out` receives every breath that became final.
    ///
    /// Hot path: a sample with the columns of sample 0, a time after the
    /// previous one and a finite sum of its values (a sum of finite numbers
    /// is finite unless it overflows; NaN and ±∞ propagate) needs no
    /// per-field check; anything else goes through [`Self::check`], which
    /// names the field.
    #[inline]
    pub fn push(&mut self, s: &VentSample, out: &mut impl FnMut(Breath)) -> Result<(), AnalysisError> {
        let index = self.n;
        let v_in = s.volume.unwrap_or(0.0);
        let pmus = s.p_mus.unwrap_or(0.0);
        let palv = s.p_alv.unwrap_or(0.0);
        let same_columns = (s.volume.is_some() == self.has_volume) & (s.p_mus.is_some() == self.has_p_mus) & (s.p_alv.is_some() == self.has_p_alv);
        let fast = (index > 0) & same_columns & (s.t > self.t_prev) & (s.t + s.p_aw + s.flow + v_in + pmus + palv).is_finite();
        if !fast {
            self.check(s, index)?;
            if index == 0 {
                self.first(s, out);
                return Ok(());
            }
        }
        self.step(s.t, s.p_aw, s.flow, v_in, pmus, palv, out);
        Ok(())
    }

    /// Sample 0 (checked): fixes which columns are present and the start of the volume; no
    /// interval before it.
    #[cold]
    fn first(&mut self, s: &VentSample, out: &mut impl FnMut(Breath)) {
        let (v_in, pmus, palv) = (s.volume.unwrap_or(0.0), s.p_mus.unwrap_or(0.0), s.p_alv.unwrap_or(0.0));
        self.t0 = s.t;
        self.has_volume = s.volume.is_some();
        self.has_p_mus = s.p_mus.is_some();
        self.has_p_alv = s.p_alv.is_some();
        self.v = v_in;
        self.recoil_now = palv - pmus;
        if self.has_p_mus {
            // the baseline of the trigger metrics is this sample (no sample
            // at rest before it)
            self.effort_step(s.t, s.p_aw, s.flow, s.p_aw, pmus, 0.0, out);
        }
        self.breath_step(s.t, s.p_aw, s.flow, out);
        self.remember(s.t, s.p_aw, s.flow, v_in, pmus, palv);
    }

    /// The sample just processed becomes the previous one.
    #[inline(always)]
    fn remember(&mut self, t: f64, p: f64, q: f64, v_in: f64, pmus: f64, palv: f64) {
        self.t_prev = t;
        self.p_prev = p;
        self.q_prev = q;
        self.v_given_prev = v_in;
        self.pmus_prev = pmus;
        self.palv_prev = palv;
        self.n += 1;
    }

    /// [`Self::push`] for a producer whose samples all have the columns of
    /// its first one (a closed loop, [`LoopSample`]). Takes the hot path
    /// without building a [`VentSample`]; the first sample and anything the
    /// hot path does not accept go through [`Self::push`] with the shape of
    /// sample 0 (`shape_of_first` for the first: whether volume, p_mus and
    /// p_alv are present).
    #[inline(always)]
    pub fn push_values(&mut self, s: &LoopSample, shape_of_first: [bool; 3], out: &mut impl FnMut(Breath)) -> Result<(), AnalysisError> {
        if (self.n > 0) & (s.t > self.t_prev) & (s.t + s.p_aw + s.flow + s.volume + s.p_mus + s.p_alv).is_finite() {
            self.step(s.t, s.p_aw, s.flow, s.volume, s.p_mus, s.p_alv, out);
            return Ok(());
        }
        self.push_values_checked(s, shape_of_first, out)
    }

    /// [`Self::push_values`] off the hot path: through [`Self::push`].
    #[cold]
    #[inline(never)]
    fn push_values_checked(&mut self, s: &LoopSample, shape_of_first: [bool; 3], out: &mut impl FnMut(Breath)) -> Result<(), AnalysisError> {
        let has = if self.n == 0 { shape_of_first } else { [self.has_volume, self.has_p_mus, self.has_p_alv] };
        let opt = |x: f64, h: bool| h.then_some(x);
        let v = VentSample { t: s.t, p_aw: s.p_aw, flow: s.flow, volume: opt(s.volume, has[0]), p_mus: opt(s.p_mus, has[1]), p_alv: opt(s.p_alv, has[2]) };
        self.push(&v, out)
    }

    /// One checked sample after sample 0, its absent columns 0 (the shape
    /// of sample 0 says which are present). The interval [t_prev, t]
    /// belongs to the phase of the previous sample.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn step(&mut self, t: f64, p: f64, q: f64, v_in: f64, pmus: f64, palv: f64, out: &mut impl FnMut(Breath)) {
        let dt = t - self.t_prev;
        let dv = if self.has_volume { v_in - self.v_given_prev } else { 0.5 * (q + self.q_prev) * dt };
        self.v += dv;
        let p_avg = 0.5 * (p + self.p_prev);
        if self.phase == Phase::Exp && self.th.segment_on == SegmentOn::Pressure {
            self.exp_level.add(self.p_prev, dt, self.th.pressure_rise);
            if self.next_index == 0 {
                // before the first breath the reference follows the expiration so far
                self.p_ref = self.exp_level.median().unwrap_or(self.p_ref);
            }
        }
        if let Some(o) = &mut self.open {
            o.int_p_dt += p_avg * dt;
            if self.phase == Phase::Insp {
                o.int_p_dt_insp += p_avg * dt;
                o.int_p_dv_insp += p_avg * dv;
                o.int_pmus_dv_insp += 0.5 * (pmus + self.pmus_prev) * dv;
            }
        }
        self.recoil_now = palv - pmus;
        if self.has_p_mus {
            // The baseline of the trigger metrics is the last sample at rest.
            self.effort_step(t, p, q, self.p_prev, pmus, dt, out);
        }
        self.breath_step(t, p, q, out);
        self.remember(t, p, q, v_in, pmus, palv);
    }

    fn check(&self, s: &VentSample, index: u64) -> Result<(), AnalysisError> {
        // Fast path: everything finite, the optional columns as in sample 0, time increasing.
        let opt_ok = |x: Option<f64>, had: bool| match x {
            Some(v) => v.is_finite() & (had | (index == 0)),
            None => !had | (index == 0),
        };
        if s.t.is_finite()
            & s.p_aw.is_finite()
            & s.flow.is_finite()
            & opt_ok(s.volume, self.has_volume)
            & opt_ok(s.p_mus, self.has_p_mus)
            & opt_ok(s.p_alv, self.has_p_alv)
            & ((index == 0) | (s.t > self.t_prev))
        {
            return Ok(());
        }
        let fin = |field, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(AnalysisError::NonFinite { index, field, value })
            }
        };
        fin("t", s.t)?;
        fin("p_aw", s.p_aw)?;
        fin("flow", s.flow)?;
        for (field, x, had) in [
            ("volume", s.volume, self.has_volume),
            ("p_mus", s.p_mus, self.has_p_mus),
            ("p_alv", s.p_alv, self.has_p_alv),
        ] {
            if let Some(x) = x {
                fin(field, x)?;
            }
            if index > 0 && x.is_some() != had {
                return Err(AnalysisError::Inconsistent { index, field });
            }
        }
        Err(AnalysisError::NonMonotonicTime { index, t: s.t, prev: self.t_prev })
    }

    /// The effort state machine on p_mus (docs § Efforts).
    #[inline(always)]
    /// `p_prev`: p_aw of the previous sample (the baseline of an onset at
    /// this sample), `dt`: the interval since it (0 for sample 0).
    fn effort_step(&mut self, t: f64, p: f64, q: f64, p_prev: f64, pmus: f64, dt: f64, out: &mut impl FnMut(Breath)) {
        match self.effort_state {
            EffortState::Rest => {
                if pmus < -self.th.effort_onset {
                    self.onset(t, p, q, p_prev, pmus);
                }
            }
            EffortState::Active => {
                let th = &self.th;
                let Some(e) = &mut self.effort else { return };
                // PTP of triggering over [t_prev, t], until the pressure rise
                if e.t_rise.is_none() {
                    let d0 = (e.baseline - p_prev).max(0.0);
                    let d1 = (e.baseline - p).max(0.0);
                    e.ptp_trigger += 0.5 * (d0 + d1) * dt;
                    if p > e.baseline + th.pressure_rise {
                        e.t_rise = Some(t);
                    } else {
                        e.p_aw_min = e.p_aw_min.min(p);
                    }
                }
                if e.t_flow.is_none() && q > th.flow_on {
                    e.t_flow = Some(t);
                }
                let mut confirmed = false;
                if !e.nadir_confirmed {
                    if pmus < e.p_min {
                        e.p_min = pmus;
                        e.t_min = t;
                    } else if pmus > e.p_min + (th.nadir_fraction * e.p_min.abs()).max(th.nadir_rise) {
                        e.nadir_confirmed = true;
                        confirmed = true;
                    }
                }
                let relaxed = e.nadir_confirmed && pmus >= -th.relax_fraction * e.p_min.abs();
                if confirmed | relaxed {
                    self.effort_events(confirmed, relaxed, pmus, out);
                }
            }
            EffortState::Relaxed => {
                if pmus >= -self.th.effort_onset {
                    self.effort_state = EffortState::Rest;
                }
            }
        }
    }

    /// The active effort's nadir was confirmed at this sample (`confirmed`:
    /// resolve the breaths it triggered) and/or it relaxed (`relaxed`: back
    /// to rest, counted as ineffective if it triggered nothing).
    #[cold]
    fn effort_events(&mut self, confirmed: bool, relaxed: bool, pmus: f64, out: &mut impl FnMut(Breath)) {
        let Some(e) = self.effort else { return };
        if confirmed {
            self.resolve_effort(&e, out);
        }
        if relaxed {
            self.effort_state = if pmus >= -self.th.effort_onset { EffortState::Rest } else { EffortState::Relaxed };
            if e.breaths_started == 0 && !e.reverse && e.onset_in_exp && !e.partial {
                self.summary.ineffective_efforts += 1;
                if let Some(o) = &mut self.open {
                    o.b.ineffective_efforts += 1;
                }
            }
        }
    }

    /// An effort starts at sample t (p_mus below −effort_onset); `baseline`
    /// is p_aw of the last sample at rest.
    #[cold]
    fn onset(&mut self, t: f64, p: f64, q: f64, baseline: f64, pmus: f64) {
        let open_untriggered = self.open.map(|o| o.effort_id.is_none()).unwrap_or(false);
        let reverse = self.phase == Phase::Insp && open_untriggered;
        if reverse {
            if let Some(o) = &mut self.open {
                o.b.asynchrony.0 |= Asynchrony::REVERSE_TRIGGER;
            }
        }
        if let Some(old) = self.effort {
            for o in [&mut self.open, &mut self.held].into_iter().flatten() {
                if o.effort_id == Some(old.id) {
                    // the open (or held) breath keeps its effort's final state
                    o.snapshot = Some(old);
                }
            }
        }
        // an effort already in progress at the trace's first sample: its
        // onset is not in the trace (no sample at rest before it)
        let partial = self.n == 0;
        self.efforts_partial += partial as u64;
        self.effort = Some(Effort {
            id: self.efforts,
            onset: t,
            baseline,
            baseline_recoil: if partial { self.recoil_now } else { self.palv_prev - self.pmus_prev },
            partial,
            p_min: pmus,
            t_min: t,
            nadir_confirmed: false,
            t_rise: (p > baseline + self.th.pressure_rise).then_some(t),
            t_flow: (q > self.th.flow_on).then_some(t),
            p_aw_min: p,
            ptp_trigger: 0.0,
            breaths_started: 0,
            reverse,
            onset_in_exp: self.phase != Phase::Insp,
        });
        self.efforts += 1;
        self.effort_state = EffortState::Active;
    }

    /// The breath state machine on flow (docs § Breaths).
    #[inline(always)]
    fn breath_step(&mut self, t: f64, p: f64, q: f64, out: &mut impl FnMut(Breath)) {
        if self.candidate && self.candidate_step(p, q, out) {
            return;
        }
        let th = &self.th;
        let rule = th.segment_on;
        // One branch per phase; each transition leaves the state exactly as
        // "transition, then this sample's peak and reference updates in the
        // new phase" would (those updates are no-ops on the transition sample
        // except the non-rising rule after the end of an inspiration).
        match self.phase {
            Phase::Exp => {
                let rise = match rule {
                    SegmentOn::Flow => q > th.flow_on,
                    SegmentOn::Pressure => p > self.p_ref + th.pressure_rise,
                    SegmentOn::Phase => self.declared_insp,
                };
                if rise && t - self.t_last_insp_end >= th.min_exp_time {
                    self.start_breath(t, p, q, out);
                } else {
                    if let Some(o) = &mut self.open {
                        o.b.flow_exp_peak = o.b.flow_exp_peak.min(q);
                    }
                    self.non_rising(p);
                }
            }
            Phase::Insp => {
                if let Some(o) = &mut self.open {
                    let fall = match rule {
                        SegmentOn::Flow => q < -th.flow_off,
                        SegmentOn::Pressure => p <= self.p_ref + th.pressure_rise,
                        SegmentOn::Phase => !self.declared_insp,
                    };
                    if t - o.b.t_start >= th.min_insp_time && fall {
                        self.phase = Phase::Exp;
                        o.b.t_insp_end = t;
                        // Thille's mean T_i counts every inspiration that
                        // ended (a breath held behind a candidate is closed
                        // only once the candidate is confirmed)
                        self.ti_sum += t - o.b.t_start;
                        self.ti_n += 1;
                        o.v_insp_end = self.v;
                        o.b.flow_exp_peak = q;
                        self.t_last_insp_end = t;
                        self.exp_level.clear();
                        self.exp_p_last = p;
                        self.exp_recoil_last = self.recoil_now;
                        self.non_rising(p);
                    } else {
                        o.b.pip = o.b.pip.max(p);
                        o.b.flow_insp_peak = o.b.flow_insp_peak.max(q);
                    }
                }
            }
            Phase::Unarmed => {
                // armed in an expiration: the ventilator's own under the phase rule
                if if rule == SegmentOn::Phase { !self.declared_insp } else { q <= 0.0 } {
                    self.phase = Phase::Exp;
                    self.p_ref = p;
                    self.exp_level.clear();
                    self.exp_p_last = p;
                    self.exp_recoil_last = self.recoil_now;
                }
            }
        }
    }

    /// Non-rising expiratory samples: a ventilator's pressure ramp and the
    /// recovery from a trigger dip rise, so neither sets the reference.
    #[inline]
    fn non_rising(&mut self, p: f64) {
        if p <= self.p_prev {
            self.exp_p_last = p;
            self.exp_recoil_last = self.recoil_now;
        }
    }

    #[cold]
    fn start_breath(&mut self, t: f64, p: f64, q: f64, out: &mut impl FnMut(Breath)) {
        // Thille's waveform rule needs the expiratory time before this start,
        // the mandatory rule the time since the previous start.
        let te_before = self.open.map(|o| t - o.b.t_insp_end);
        let since_start = t - self.open.map_or(self.t0, |o| o.b.t_start);
        let previous = self.open.is_some();
        // The flow rule holds the previous breath open until this one is
        // confirmed (`candidate_step`); the other rules close it here.
        let candidate = self.th.segment_on == SegmentOn::Flow;
        if let Some(o) = self.open.take() {
            if candidate {
                self.held = Some(o);
            } else {
                let v = self.v;
                self.close_breath(o, t, v, out);
            }
        }
        let mut b = Breath {
            index: self.next_index,
            t_start: t,
            pip: p,
            flow_insp_peak: q,
            flow_exp_peak: 0.0,
            peep: self.exp_p_last,
            ..Breath::default()
        };
        self.next_index += 1;
        if let Some(m) = self.exp_level.median() {
            // the expiration's level; a short one (a dip between two cycles
            // of a double trigger) lowers the reference by at most half a
            // pressure_rise per breath, so the pressure's recovery to PEEP
            // stays below the start threshold
            self.p_ref = m.max(self.p_ref - 0.5 * self.th.pressure_rise);
        }
        // intrinsic PEEP: the elastic recoil above p_aw at the sample PEEP is
        // taken from (replaced below by the trigger's baseline sample)
        let mut ipeep = self.exp_recoil_last - self.exp_p_last;
        let mut effort_id = None;
        // A breath that starts after its effort's nadir was confirmed keeps
        // the effort as it is now: a later onset replaces `self.effort`
        // before this breath closes.
        let mut snapshot = None;
        if self.has_p_mus {
            let active = self.effort_state == EffortState::Active;
            match (&mut self.effort, active) {
                (Some(e), true) => {
                    let (id, snap, ip) = trigger_by(e, &mut b, self.t_last_insp_end);
                    (effort_id, snapshot) = (id, snap);
                    ipeep = ip.unwrap_or(ipeep);
                }
                _ => {
                    b.triggered = Some(false);
                    let th = &self.th;
                    // at least the set interval after the previous start:
                    // time-triggered; the first breath's previous start is
                    // before the trace, so a shorter time cannot be judged
                    let timed = since_start * th.backup_rate >= 1.0 - th.mandatory_tolerance;
                    b.mandatory = if th.backup_rate == 0.0 {
                        Some(false)
                    } else if timed || previous {
                        Some(timed)
                    } else {
                        None
                    };
                }
            }
        } else if let Some(te) = te_before {
            // Without p_mus: Thille et al. (2006), T_e < fraction × mean T_i.
            if self.ti_n > 0 && te < self.th.double_trigger_te_fraction * self.ti_sum / self.ti_n as f64 {
                b.asynchrony.0 |= Asynchrony::DOUBLE_TRIGGER;
            }
        }
        if self.has_p_alv {
            b.peep_intrinsic = Some(ipeep);
        }
        self.phase = Phase::Insp;
        self.open = Some(Open { b, v_start: self.v, effort_id, snapshot, ..Open::default() });
        if candidate {
            self.candidate = true;
            // the start sample belongs to the expiration if the candidate is
            // merged back (its PEEP was taken above, without it)
            self.non_rising(p);
            self.candidate_step(p, q, out);
        }
    }

    /// One sample of a candidate inspiration of the flow rule (docs §
    /// Breaths): confirmed once the volume inspired since its start reaches
    /// `min_insp_volume` (the held breath then closes at the candidate's
    /// start), merged back into the held breath's expiration when the flow
    /// falls to ≤ 0 before (returns true: the sample is then an expiratory
    /// one, done).
    #[cold]
    #[inline(never)]
    fn candidate_step(&mut self, p: f64, q: f64, out: &mut impl FnMut(Breath)) -> bool {
        let Some(c) = self.open else {
            self.candidate = false;
            return false;
        };
        if self.v - c.v_start >= self.th.min_insp_volume {
            self.candidate = false;
            if c.effort_id.is_none() && self.effort_state == EffortState::Active {
                self.trigger_confirmed(c);
            }
            if let Some(h) = self.held.take() {
                self.close_breath(h, c.b.t_start, c.v_start, out);
            }
            false
        } else if q <= 0.0 {
            self.merge_candidate(c, p, q);
            true
        } else {
            // the expiration's PEEP candidate, should the candidate be merged back
            self.non_rising(p);
            false
        }
    }

    /// An effort whose onset came inside the untriggered candidate `c`, and
    /// is still in progress when `c` is confirmed, triggers it (docs §
    /// Efforts): the candidate started on the flow a sample or a few before
    /// the onset — noise, or a rig that leads by a step — and is a breath
    /// because of the effort. Undoes the reverse trigger its onset was read
    /// as.
    #[cold]
    fn trigger_confirmed(&mut self, mut c: Open) {
        let Some(e) = &mut self.effort else { return };
        if e.onset < c.b.t_start {
            return;
        }
        e.reverse = false;
        e.onset_in_exp = true;
        c.b.asynchrony.0 &= !Asynchrony::REVERSE_TRIGGER;
        c.b.mandatory = None;
        let (id, snap, ip) = trigger_by(e, &mut c.b, self.t_last_insp_end);
        (c.effort_id, c.snapshot) = (id, snap);
        if let (Some(ip), true) = (ip, self.has_p_alv) {
            c.b.peep_intrinsic = Some(ip);
        }
        self.open = Some(c);
    }

    /// The candidate `c` was noise: its samples become the held breath's
    /// expiration (or, before the first breath, the expiration before it),
    /// and what its start did is undone — its index, the effort's breath
    /// count, and an onset inside it read as a reverse trigger.
    #[cold]
    fn merge_candidate(&mut self, c: Open, p: f64, q: f64) {
        self.candidate = false;
        self.next_index -= 1;
        self.phase = Phase::Exp;
        self.open = self.held.take().map(|mut h| {
            h.int_p_dt += c.int_p_dt;
            h.b.flow_exp_peak = h.b.flow_exp_peak.min(q);
            h.b.ineffective_efforts += c.b.ineffective_efforts;
            h
        });
        let relaxed = self.effort_state != EffortState::Active;
        if let Some(e) = &mut self.effort {
            let ineffective = |e: &Effort| e.breaths_started == 0 && !e.reverse && e.onset_in_exp && !e.partial;
            let before = ineffective(e);
            if c.effort_id == Some(e.id) {
                e.breaths_started -= 1;
            }
            if e.onset >= c.b.t_start {
                // its onset was in an expiration after all
                e.reverse = false;
                e.onset_in_exp = true;
            }
            // an effort that relaxed while the candidate stood is ineffective now
            if relaxed && !before && ineffective(e) {
                self.summary.ineffective_efforts += 1;
                if let Some(o) = &mut self.open {
                    o.b.ineffective_efforts += 1;
                }
            }
        }
        self.non_rising(p);
    }

    /// Close breath `o` at `t_end`, the running volume then `v_end`, m³.
    fn close_breath(&mut self, o: Open, t_end: f64, v_end: f64, out: &mut impl FnMut(Breath)) {
        let mut b = o.b;
        b.t_end = t_end;
        b.t_i = b.t_insp_end - b.t_start;
        b.t_e = t_end - b.t_insp_end;
        let t_tot = t_end - b.t_start;
        b.rate = 1.0 / t_tot;
        b.ie_ratio = b.t_i / b.t_e;
        b.vt_insp = o.v_insp_end - o.v_start;
        b.vt_exp = o.v_insp_end - v_end;
        b.p_mean = o.int_p_dt / t_tot;
        b.ptp = o.int_p_dt_insp - b.peep * b.t_i;
        b.work_vent = o.int_p_dv_insp - b.peep * b.vt_insp;
        b.work_vent_per_volume = b.work_vent / b.vt_insp;
        if self.has_p_mus {
            b.work_patient = Some(-o.int_pmus_dv_insp);
            if b.triggered == Some(false) && b.mandatory == Some(false) && !b.asynchrony.has(Asynchrony::REVERSE_TRIGGER) {
                b.asynchrony.0 |= Asynchrony::AUTO_TRIGGER;
            }
        }
        // Effort-derived fields known now: the effort as it stands if it is
        // still the current one (its pressure rise may come after the
        // breath started and after its nadir), else its last state (the
        // snapshot, refreshed when a new onset replaced it).
        let eff = self.effort.filter(|e| Some(e.id) == o.effort_id).or(o.snapshot);
        if let (Some(_), Some(e)) = (o.effort_id, eff) {
            fill_from_effort(&mut b, &e, &self.th);
        }
        let resolved = o.effort_id.is_none() || b.neural_insp_end.is_some();
        let pend = Pending { b, effort_id: if resolved { None } else { o.effort_id } };
        if self.q_len == QUEUE {
            let oldest = self.pop_front();
            self.emit(oldest.b, oldest.effort_id.is_some(), out);
        }
        let i = (self.q_head + self.q_len) % QUEUE;
        self.queue[i] = pend;
        self.q_len += 1;
        self.release(out);
    }

    fn pop_front(&mut self) -> Pending {
        let x = self.queue[self.q_head];
        self.q_head = (self.q_head + 1) % QUEUE;
        self.q_len -= 1;
        x
    }

    /// Emit every breath at the front of the queue whose effort is resolved.
    fn release(&mut self, out: &mut impl FnMut(Breath)) {
        while self.q_len > 0 && self.queue[self.q_head].effort_id.is_none() {
            let x = self.pop_front();
            self.emit(x.b, false, out);
        }
    }

    /// The effort's nadir is confirmed: resolve the queued breaths it triggered.
    fn resolve_effort(&mut self, e: &Effort, out: &mut impl FnMut(Breath)) {
        let th = self.th;
        for k in 0..self.q_len {
            let x = &mut self.queue[(self.q_head + k) % QUEUE];
            if x.effort_id == Some(e.id) {
                fill_from_effort(&mut x.b, e, &th);
                x.effort_id = None;
            }
        }
        for o in [&mut self.open, &mut self.held].into_iter().flatten() {
            if o.effort_id == Some(e.id) {
                o.snapshot = Some(*e);
            }
        }
        self.release(out);
    }

    fn emit(&mut self, b: Breath, unresolved: bool, out: &mut impl FnMut(Breath)) {
        let s = &mut self.summary;
        s.breaths += 1;
        if unresolved {
            s.unresolved_cycling += 1;
        }
        let a = b.asynchrony;
        s.double_triggers += a.has(Asynchrony::DOUBLE_TRIGGER) as u64;
        s.auto_triggers += a.has(Asynchrony::AUTO_TRIGGER) as u64;
        s.mandatory_breaths += (b.mandatory == Some(true)) as u64;
        s.premature_cycles += a.has(Asynchrony::PREMATURE_CYCLE) as u64;
        s.delayed_cycles += a.has(Asynchrony::DELAYED_CYCLE) as u64;
        s.reverse_triggers += a.has(Asynchrony::REVERSE_TRIGGER) as u64;
        s.asynchronous_breaths += (a.0 != 0) as u64;
        self.m_vti.add(Some(b.vt_insp));
        self.m_vte.add(Some(b.vt_exp));
        self.m_pip.add(Some(b.pip));
        self.m_peep.add(Some(b.peep));
        self.m_ti.add(Some(b.t_i));
        self.m_rate.add(Some(b.rate));
        self.m_tdp.add(b.trigger_delay_pressure);
        self.m_tdf.add(b.trigger_delay_flow);
        self.m_cyc.add(b.cycling_delay);
        out(b);
    }

    /// End of the trace: emit the queued breaths (an open breath is incomplete
    /// and dropped, and so is a breath held behind a candidate that was
    /// neither confirmed nor merged back: its end is not known) and return
    /// the summary.
    pub fn finish(mut self, out: &mut impl FnMut(Breath)) -> Summary {
        while self.q_len > 0 {
            let x = self.pop_front();
            self.emit(x.b, x.effort_id.is_some(), out);
        }
        let mut s = self.summary;
        s.samples = self.n;
        s.duration = if self.n > 0 { self.t_prev - self.t0 } else { 0.0 };
        s.has_volume = self.has_volume;
        s.has_p_mus = self.has_p_mus;
        s.has_p_alv = self.has_p_alv;
        s.efforts = self.efforts - self.efforts_partial;
        let denom = s.breaths + s.ineffective_efforts;
        s.asynchrony_index = (denom > 0).then(|| 100.0 * s.events() as f64 / denom as f64);
        s.vt_insp_mean = self.m_vti.get();
        s.vt_exp_mean = self.m_vte.get();
        s.pip_mean = self.m_pip.get();
        s.peep_mean = self.m_peep.get();
        s.t_i_mean = self.m_ti.get();
        s.rate_mean = self.m_rate.get();
        s.trigger_delay_pressure_mean = self.m_tdp.get();
        s.trigger_delay_flow_mean = self.m_tdf.get();
        s.cycling_delay_mean = self.m_cyc.get();
        s
    }
}

/// Breath `b` is triggered by effort `e` (docs § Efforts): its PEEP is the
/// pressure before the trigger dip when the onset came after the previous
/// inspiration, a second breath of the effort is a double trigger, the
/// effort counts it. Returns the effort's id, its state when its nadir is
/// already confirmed (the breath keeps it), and the intrinsic PEEP at the
/// baseline sample when the PEEP is taken there.
fn trigger_by(e: &mut Effort, b: &mut Breath, t_last_insp_end: f64) -> (Option<u64>, Option<Effort>, Option<f64>) {
    let mut ipeep = None;
    if e.onset > t_last_insp_end {
        // PEEP before the trigger dip: the last sample at rest.
        b.peep = e.baseline;
        ipeep = Some(e.baseline_recoil - e.baseline);
    }
    if e.breaths_started > 0 {
        b.asynchrony.0 |= Asynchrony::DOUBLE_TRIGGER;
    }
    e.breaths_started += 1;
    b.triggered = Some(true);
    b.effort_onset = (!e.partial).then_some(e.onset);
    (Some(e.id), e.nadir_confirmed.then_some(*e), ipeep)
}

/// Copy the effort's trigger and neural-timing results into a breath it
/// triggered (the first breath of the effort gets the trigger metrics).
fn fill_from_effort(b: &mut Breath, e: &Effort, th: &Thresholds) {
    if !b.asynchrony.has(Asynchrony::DOUBLE_TRIGGER) && !e.partial {
        if let Some(tf) = e.t_flow {
            b.trigger_delay_flow = Some(tf - e.onset);
        }
        if let Some(tr) = e.t_rise {
            b.trigger_delay_pressure = Some(tr - e.onset);
            b.trigger_pressure_drop = Some(e.baseline - e.p_aw_min);
            b.ptp_trigger = Some(e.ptp_trigger);
        }
    }
    // Called only for breaths whose inspiration has ended.
    if e.nadir_confirmed {
        b.neural_insp_end = Some(e.t_min);
        let d = b.t_insp_end - e.t_min;
        b.cycling_delay = Some(d);
        if d < -th.cycle_early {
            b.asynchrony.0 |= Asynchrony::PREMATURE_CYCLE;
        } else if d > th.cycle_late {
            b.asynchrony.0 |= Asynchrony::DELAYED_CYCLE;
        }
    }
}
