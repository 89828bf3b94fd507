//! References for the test lung: what flow to produce and where to keep the plate.
//!
//! - [`FlowReference::Lung`]: the lung model of [`crate::lung`] driven by the
//!   measured airway pressure (the paper's section II-E).
//! - [`FlowReference::Replay`]: a recorded flow (e.g. from phrenic nerve
//!   stimulation, section II-F) read from CSV, resampled to the control step,
//!   scaled, and checked against the usable stroke before the run.
//! - [`HeightSchedule`]: the plate height set-point h*(t), piecewise constant.
//!
//! Flow references are **step means** (m³/s): the value at step k is the
//! mean flow over [t_k, t_k+1], so Σ q·Ts is exactly the volume.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::lung::{Lung, LungOutput};
use crate::patient::{Patient, PatientOutput};
use crate::units::{self, fmt_edge};

/// Errors of the reference generators, each naming the file, line or key.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error("cannot read replay file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("replay file {path}, line {line}: {msg}")]
    Csv { path: String, line: u64, msg: String },
    #[error("replay file {path}: {msg}")]
    Data { path: String, msg: String },
    #[error(
        "the replayed flow needs {} L of stroke but only {} L fit between {} and {} mm (scale {}); \
         the largest reference.replay_scale that fits is {} (or shorten the window, or correct the recording's drift: \
         experiment replay --drift)",
        fmt_volume(*.needed_l, *.available_l).0, fmt_volume(*.needed_l, *.available_l).1, fmt_edge(*.lo_mm),
        fmt_edge(*.hi_mm), fmt_edge(*.scale), fmt_scale_down(*.max_scale)
    )]
    TooMuchVolume { needed_l: f64, available_l: f64, lo_mm: f64, hi_mm: f64, scale: f64, max_scale: f64 },
    /// A replay file above the size limit.
    #[error(
        "replay file {path} is larger than the limit of {limit} bytes (a recording at 1 kHz takes ≈ 20 bytes a sample); \
         set TESTLUNG_REPLAY_MAX_BYTES to raise it"
    )]
    TooLarge { path: String, limit: u64 },
    #[error("reference.h_schedule: {0}")]
    Schedule(String),
    /// The replay window (start, length, scale, step) does not fit the recording.
    #[error("{0}")]
    Window(String),
    /// A set-point outside the plate's working range.
    #[error("reference.h_ref = {} mm is outside the working range {} … {} mm", fmt_edge(*.h_mm), fmt_edge(*.lo_mm), fmt_edge(*.hi_mm))]
    SetpointOutside { h_mm: f64, lo_mm: f64, hi_mm: f64 },
}

/// Two volumes (L) printed with enough digits to differ when they do
/// (`0.360` vs `0.360` said "needs 0.360 L … only 0.360 L fit").
fn fmt_volume(needed: f64, available: f64) -> (String, String) {
    for digits in 3..=9 {
        let (a, b) = (format!("{needed:.digits$}"), format!("{available:.digits$}"));
        if a != b {
            return (a, b);
        }
    }
    (fmt_edge(needed), fmt_edge(available))
}

/// A scale rounded *down* to 3 significant digits (so it still fits).
fn fmt_scale_down(x: f64) -> String {
    if !(x > 0.0 && x.is_finite()) {
        return fmt_edge(x);
    }
    let e = x.log10().floor() as i32 - 2;
    let m = 10f64.powi(e);
    fmt_edge((x / m).floor() * m)
}

/// Default size limit of a replay file, bytes (2 GiB; a week at 1 kHz is ≈ 12 GB,
/// a day ≈ 1.7 GB). `TESTLUNG_REPLAY_MAX_BYTES` overrides it.
pub const DEFAULT_MAX_REPLAY_BYTES: u64 = 2 << 30;

/// The size limit of replay files in force: `TESTLUNG_REPLAY_MAX_BYTES`
/// (a whole number of bytes) or [`DEFAULT_MAX_REPLAY_BYTES`].
pub fn max_replay_bytes() -> u64 {
    std::env::var("TESTLUNG_REPLAY_MAX_BYTES").ok().and_then(|v| v.trim().parse().ok()).unwrap_or(DEFAULT_MAX_REPLAY_BYTES)
}

/// A recorded flow: time stamps (s, strictly increasing) and flow (m³/s).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub t: Vec<f64>,
    pub flow: Vec<f64>,
}

/// Read a recording from CSV. The first row is a header, unless both of its
/// first two fields are numbers: then it is the first sample (a file without
/// a header loses nothing). The first column is time in s, the second flow
/// in L/s (or L/min when `lpm`). Extra columns are ignored. Irregular time
/// stamps are fine; they must strictly increase. Files above
/// [`max_replay_bytes`] are refused before they are read whole (`/dev/zero`
/// included, which has no size).
pub fn read_recording(path: &Path, lpm: bool) -> Result<Recording, ReferenceError> {
    read_recording_limited(path, lpm, max_replay_bytes())
}

/// [`read_recording`] with an explicit size limit in bytes.
pub fn read_recording_limited(path: &Path, lpm: bool, limit: u64) -> Result<Recording, ReferenceError> {
    use std::io::Read as _;
    let name = path.display().to_string();
    let io = |source| ReferenceError::Io { path: name.clone(), source };
    let file = std::fs::File::open(path).map_err(io)?;
    if file.metadata().map(|m| m.len() > limit).unwrap_or(false) {
        return Err(ReferenceError::TooLarge { path: name, limit });
    }
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(ReferenceError::TooLarge { path: name, limit });
    }
    let text = String::from_utf8(bytes).map_err(|e| ReferenceError::Data { path: name.clone(), msg: format!("is not UTF-8 text: {e}") })?;
    parse_recording(&text, &name, lpm)
}

/// [`read_recording`] on text already in memory (`name` is used in messages).
pub fn parse_recording(text: &str, name: &str, lpm: bool) -> Result<Recording, ReferenceError> {
    let unit = if lpm { units::L_PER_MIN } else { units::L_PER_S };
    let mut rdr = csv::ReaderBuilder::new().has_headers(false).trim(csv::Trim::All).flexible(true).from_reader(text.as_bytes());
    let (mut t, mut flow) = (Vec::new(), Vec::new());
    for (row, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| ReferenceError::Csv {
            path: name.into(),
            line: e.position().map(|p| p.line()).unwrap_or(0),
            msg: e.to_string(),
        })?;
        // the first row is a header unless it holds two numbers
        let numbers = rec.len() >= 2 && rec[0].parse::<f64>().is_ok() && rec[1].parse::<f64>().is_ok();
        if row == 0 && !numbers {
            continue;
        }
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let err = |msg: String| ReferenceError::Csv { path: name.into(), line, msg };
        if rec.len() < 2 {
            return Err(err(format!("expected two columns (time in s, flow in {}), found {}", unit.symbol, rec.len())));
        }
        let parse = |i: usize, what: &str| -> Result<f64, ReferenceError> {
            let s = &rec[i];
            let v: f64 = s.parse().map_err(|_| err(format!("{what} `{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(format!("{what} is {v}; it must be finite")));
            }
            Ok(v)
        };
        let ti = parse(0, "time")?;
        let qi = parse(1, "flow")?;
        if let Some(&last) = t.last() {
            if ti <= last {
                return Err(err(format!("time {} s does not increase (previous {} s)", fmt_edge(ti), fmt_edge(last))));
            }
        }
        t.push(ti);
        flow.push(unit.to_si(qi));
    }
    if t.len() < 2 {
        return Err(ReferenceError::Data { path: name.into(), msg: format!("needs at least two samples, found {}", t.len()) });
    }
    Ok(Recording { t, flow })
}

impl Recording {
    /// Volume (m³) of the piecewise-linear flow from the first sample to `t`
    /// (clamped to the recording).
    fn volume_at(&self, cum: &[f64], t: f64) -> f64 {
        let (ts, q) = (&self.t, &self.flow);
        let n = ts.len();
        if t <= ts[0] {
            return 0.0;
        }
        if t >= ts[n - 1] {
            return cum[n - 1];
        }
        let i = ts.partition_point(|&x| x <= t) - 1; // ts[i] ≤ t < ts[i+1]
        let dt = t - ts[i];
        let slope = (q[i + 1] - q[i]) / (ts[i + 1] - ts[i]);
        cum[i] + q[i] * dt + 0.5 * slope * dt * dt
    }

    /// Resample to step means at step `ts` over the window
    /// [`start`, `start + length`] (length 0 = to the end), times `scale`.
    /// The flow between samples is linear; each output value is the exact
    /// mean of that line over its step, so the volume is preserved at any
    /// input rate and no input sample is skipped (no aliasing of spikes).
    ///
    /// The error is a message (not a [`ReferenceError`]) because
    /// The error is `ReferenceError::Window` with the reason.
    /// A window that ends after the recording is an error here; the command
    /// line shortens such a window to [`Recording::fitting_length`] first
    /// and prints [`Recording::window_note`].
    pub fn resample(&self, ts: f64, start: f64, length: f64, scale: f64) -> Result<Vec<f64>, ReferenceError> {
        self.resample_checked(ts, start, length, scale).map_err(ReferenceError::Window)
    }

    /// The note for a window [`start`, `start + length`] that ends after the
    /// recording (None when it fits or `length` is 0 = to the end).
    pub fn window_note(&self, start: f64, length: f64) -> Option<String> {
        let t1 = self.t[self.t.len() - 1];
        let end = start + length;
        (length > 0.0 && end > t1 + 1e-9).then(|| {
            format!(
                "note: the replay window {} … {} s ends after the recording ({} s): the {} s there are replayed",
                fmt_edge(start),
                fmt_edge(end),
                fmt_edge(t1),
                fmt_edge(t1 - start)
            )
        })
    }

    /// The length of the window from `start` that fits the recording:
    /// `length`, or what is left after `start` when that is shorter (0 stays
    /// 0 = to the end).
    pub fn fitting_length(&self, start: f64, length: f64) -> f64 {
        let left = self.t[self.t.len() - 1] - start;
        if length > 0.0 && length > left {
            left.max(0.0)
        } else {
            length
        }
    }

    /// The recording with its volume drift removed by `drift` (see [`Drift`]);
    /// [`Drift::None`] returns it unchanged.
    pub fn without_drift(&self, drift: Drift) -> Recording {
        match drift {
            Drift::None => self.clone(),
            Drift::Balance => self.balanced(),
            Drift::HighPass { cutoff_hz } => self.high_passed(cutoff_hz),
        }
    }

    /// Per-breath volume balancing: breaths start where the flow turns
    /// positive (a crossing from ≤ 0 to > 0, at least [`MIN_BREATH_S`] after
    /// the previous start); in each breath the expiratory (negative) flow is
    /// scaled by V_insp/V_exp, so every breath returns to the volume it
    /// started from. A breath without expiration is left as it is.
    fn balanced(&self) -> Recording {
        let (t, q) = (&self.t, &self.flow);
        let n = t.len();
        let mut starts = vec![0usize];
        for i in 1..n {
            if q[i - 1] <= 0.0 && q[i] > 0.0 && t[i] - t[*starts.last().unwrap_or(&0)] >= MIN_BREATH_S {
                starts.push(i);
            }
        }
        starts.push(n);
        let mut out = q.clone();
        for w in starts.windows(2) {
            let (a, b) = (w[0], w[1]);
            // trapezoidal volumes of the positive and negative parts, sample-weighted
            let (mut v_in, mut v_out) = (0.0, 0.0);
            for i in a..b {
                let dt = if i + 1 < n { t[i + 1] - t[i] } else { t[i] - t[i - 1] };
                if q[i] > 0.0 {
                    v_in += q[i] * dt;
                } else {
                    v_out -= q[i] * dt;
                }
            }
            if v_out > 0.0 && v_in > 0.0 {
                let k = v_in / v_out;
                for x in &mut out[a..b] {
                    if *x < 0.0 {
                        *x *= k;
                    }
                }
            }
        }
        Recording { t: t.clone(), flow: out }
    }

    /// High-pass of the integrated volume: V(t) = ∫q, V_hp the first-order
    /// high-pass of V with cut-off f_c (time constant τ = 1/(2π f_c),
    /// V_hp,i = α_i (V_hp,i−1 + V_i − V_i−1), α_i = τ/(τ + Δt_i)), and the
    /// flow its derivative, q_i = (V_hp,i+1 − V_hp,i)/Δt_i: volume drift slower
    /// than f_c is removed, breaths (≫ f_c) pass nearly unchanged.
    fn high_passed(&self, cutoff_hz: f64) -> Recording {
        let (t, q) = (&self.t, &self.flow);
        let n = t.len();
        let tau = 1.0 / (std::f64::consts::TAU * cutoff_hz);
        let mut v_hp = vec![0.0; n];
        for i in 1..n {
            let dt = t[i] - t[i - 1];
            let dv = 0.5 * (q[i] + q[i - 1]) * dt;
            v_hp[i] = tau / (tau + dt) * (v_hp[i - 1] + dv);
        }
        let mut out = vec![0.0; n];
        for i in 0..n - 1 {
            out[i] = (v_hp[i + 1] - v_hp[i]) / (t[i + 1] - t[i]);
        }
        out[n - 1] = out[n.saturating_sub(2)];
        Recording { t: t.clone(), flow: out }
    }

    fn resample_checked(&self, ts: f64, start: f64, length: f64, scale: f64) -> Result<Vec<f64>, String> {
        let (t0, t1) = (self.t[0], self.t[self.t.len() - 1]);
        let f = fmt_edge;
        if !(start >= t0 && start < t1) {
            return Err(format!("reference.replay_start = {} s is outside the recording ({} … {} s)", f(start), f(t0), f(t1)));
        }
        let end = if length > 0.0 { start + length } else { t1 };
        if end > t1 + 1e-9 {
            return Err(format!(
                "the window {} … {} s ends after the recording ({} s); the longest window from {} s is {} s",
                f(start),
                f(end),
                f(t1),
                f(start),
                f(t1 - start)
            ));
        }
        let steps = ((end - start) / ts).floor() as usize;
        if steps < 1 {
            return Err(format!("the window {} … {} s is shorter than one step of {} s", f(start), f(end), f(ts)));
        }
        let mut cum = vec![0.0; self.t.len()];
        for i in 1..self.t.len() {
            cum[i] = cum[i - 1] + 0.5 * (self.flow[i] + self.flow[i - 1]) * (self.t[i] - self.t[i - 1]);
        }
        let mut out = Vec::with_capacity(steps);
        let mut v_prev = self.volume_at(&cum, start);
        for k in 0..steps {
            let v = self.volume_at(&cum, start + (k + 1) as f64 * ts);
            out.push(scale * (v - v_prev) / ts);
            v_prev = v;
        }
        Ok(out)
    }
}

/// Shortest breath [`Drift::Balance`] splits at, s (a crossing of the zero
/// line by noise does not start a breath).
pub const MIN_BREATH_S: f64 = 0.5;

/// How a real recording's volume drift (leaks, sensor offsets: the expired
/// and inspired volumes of a breath differ) is removed before replay. Off
/// ([`Drift::None`]) unless asked for (`testlung experiment replay --drift`);
/// the paper's experiment replays the recording as it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drift {
    /// Replay the recording as it is.
    None,
    /// Per-breath volume balancing ([`Recording::without_drift`]).
    Balance,
    /// High-pass of the integrated volume with this cut-off, Hz.
    HighPass { cutoff_hz: f64 },
}

impl Drift {
    /// Parse `none`, `balance` or `highpass=HZ` (0 < HZ ≤ 1; e.g. `highpass=0.02`).
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim() {
            "none" => Ok(Drift::None),
            "balance" => Ok(Drift::Balance),
            x => {
                let hz = x
                    .strip_prefix("highpass=")
                    .and_then(|v| v.trim().parse::<f64>().ok())
                    .ok_or_else(|| format!("`{x}`: allowed none, balance, highpass=HZ (e.g. highpass=0.02)"))?;
                if !(hz > 0.0 && hz <= 1.0) {
                    return Err(format!("highpass={}: the cut-off must lie in 0 < HZ ≤ 1 Hz", fmt_edge(hz)));
                }
                Ok(Drift::HighPass { cutoff_hz: hz })
            }
        }
    }
}

/// Range of the running volume of step-mean flows `q` at step `ts`,
/// repeated `passes` times: (min, max) in m³, starting from 0.
pub fn volume_range(q: &[f64], ts: f64, passes: usize) -> (f64, f64) {
    let (mut v, mut lo, mut hi) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..passes {
        for &x in q {
            v += x * ts;
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// The set-point h* and start height (m) that centre a replayed flow's
/// height excursion in the working range [`lo`, `hi`] (m), for a plate of
/// cross-section `area` (m²). The slow height loop keeps the plate's
/// *time-mean* height at h*, so the plate moves over h* + (V(t) − mean V)/A;
/// h* puts that range in the middle of [lo, hi], and starting at
/// h* − mean V/A (V = 0 at the start) avoids a start-up transient.
pub fn centred_set_point(q: &[f64], ts: f64, area: f64, lo: f64, hi: f64) -> (f64, f64) {
    let (mut v, mut vmin, mut vmax, mut sum) = (0.0f64, 0.0f64, 0.0f64, 0.0);
    for &x in q {
        v += x * ts;
        vmin = vmin.min(v);
        vmax = vmax.max(v);
        sum += v;
    }
    let mean = if q.is_empty() { 0.0 } else { sum / q.len() as f64 };
    let mid = 0.5 * (lo + hi);
    let h = (mid - (0.5 * (vmin + vmax) - mean) / area).clamp(lo, hi);
    (h, (h - mean / area).clamp(lo, hi))
}

/// A recorded flow prepared for the control step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    /// Step-mean flows, m³/s.
    flow: Vec<f64>,
    looping: bool,
    k: u64,
}

impl Replay {
    /// Prepare `flow` (step means at the control step) for replay, refusing
    /// it if its volume excursion (over two passes when looping, so a net
    /// drift shows) exceeds `usable_volume` (m³). `margins` (mm) and `scale`
    /// are only quoted in the error.
    pub fn new(flow: Vec<f64>, ts: f64, looping: bool, usable_volume: f64, margins_mm: (f64, f64), scale: f64) -> Result<Self, ReferenceError> {
        let (lo, hi) = volume_range(&flow, ts, if looping { 2 } else { 1 });
        if hi - lo > usable_volume {
            return Err(ReferenceError::TooMuchVolume {
                needed_l: units::to_litre(hi - lo),
                available_l: units::to_litre(usable_volume),
                lo_mm: margins_mm.0,
                hi_mm: margins_mm.1,
                scale,
                // the excursion is proportional to the scale
                max_scale: scale * usable_volume / (hi - lo),
            });
        }
        Ok(Self { flow, looping, k: 0 })
    }
    /// Length of one pass in steps.
    pub fn len(&self) -> usize {
        self.flow.len()
    }
    pub fn is_empty(&self) -> bool {
        self.flow.is_empty()
    }
    #[inline]
    fn at(&self, k: u64) -> f64 {
        let n = self.flow.len() as u64;
        if n == 0 {
            return 0.0;
        }
        if self.looping {
            self.flow[(k % n) as usize]
        } else {
            self.flow.get(k as usize).copied().unwrap_or(0.0)
        }
    }
}

/// The flow reference of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum FlowReference {
    /// The paper's lung (14)–(17).
    Lung(Lung),
    /// A patient of the library (`crate::patient`): anything beyond the paper's lung.
    Patient(PatientReference),
    Replay(Replay),
}

/// A library patient as a reference. A step the patient cannot take (a
/// sigmoid compartment driven onto its asymptote) keeps the state, reports
/// zero flow and is latched in [`PatientReference::fault`] for the caller to
/// report; the run does not continue silently past it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientReference {
    pub patient: Box<Patient>,
    /// The message of the first refused step.
    pub fault: Option<String>,
}

impl PatientReference {
    pub fn new(patient: Patient) -> Self {
        Self { patient: Box::new(patient), fault: None }
    }
}

fn patient_output(o: &PatientOutput) -> LungOutput {
    LungOutput {
        flow: o.flow,
        p_mus: o.effort.p_mus,
        volume: o.volume,
        volume_c: o.volume_c,
        flow_c: o.flow_c,
        p_alv: o.p_alv,
        phase: o.effort.phase,
        onset_count: o.effort.onset_count,
        time_since_onset: o.effort.time_since_onset,
    }
}

impl FlowReference {
    /// Reference now for the measured airway pressure `p_aw` (Pa); pure.
    /// A replay has no muscle pressure (reported as 0) and its "volume" is 0.
    #[inline]
    pub fn output(&self, p_aw: f64) -> LungOutput {
        match self {
            FlowReference::Lung(l) => l.output(p_aw),
            FlowReference::Patient(p) => p.patient.output(p_aw).map(|o| patient_output(&o)).unwrap_or_default(),
            FlowReference::Replay(r) => LungOutput { flow: r.at(r.k), ..LungOutput::default() },
        }
    }
    /// [`FlowReference::output`], then advance one step.
    #[inline]
    pub fn step(&mut self, p_aw: f64) -> LungOutput {
        match self {
            FlowReference::Lung(l) => l.step(p_aw),
            FlowReference::Patient(p) => match p.patient.step(p_aw) {
                Ok(o) => patient_output(&o),
                Err(e) => {
                    p.fault.get_or_insert_with(|| e.to_string());
                    LungOutput::default()
                }
            },
            FlowReference::Replay(r) => {
                let out = LungOutput { flow: r.at(r.k), ..LungOutput::default() };
                r.k += 1;
                out
            }
        }
    }
    /// The breath phase of the current step and the period, (i, N) in
    /// steps, for the learning across breaths ([`crate::control::learning`]):
    /// the paper's lung with effort (its exact phase grid), a library patient
    /// whose breaths repeat (no variability, sigh, cough or apnea; the
    /// breath's own step counter). None for a replay, a passive lung and a
    /// patient whose breaths do not repeat. Pure.
    #[inline]
    pub fn learning_phase(&self) -> Option<(u64, u64)> {
        match self {
            FlowReference::Lung(l) => {
                let e = l.effort();
                (e.enabled && e.amplitude > 0.0).then(|| (l.phase(), l.period_steps()))
            }
            FlowReference::Patient(p) => {
                let e = p.patient.effort();
                let c = e.config();
                let repeats = c.enabled && c.variability.is_none() && c.sigh.is_none() && c.cough.is_none() && c.apnea.is_none();
                repeats.then(|| (e.step_in_breath(), e.breath_steps()))
            }
            FlowReference::Replay(_) => None,
        }
    }
    /// The reference flows (m³/s) of steps k+`lead` and k+`lead`+1 as far
    /// as the reference can tell them now, `p_aw` (Pa) held from now on:
    /// exact for the paper's lung ([`Lung::preview`]) and for a replay
    /// (look-ahead on the recording); `None` for a library patient, whose
    /// state the caller extrapolates instead. Pure.
    #[inline]
    pub fn preview(&self, p_aw: f64, lead: u32) -> Option<(f64, f64)> {
        match self {
            FlowReference::Lung(l) => Some(l.preview(p_aw, lead)),
            FlowReference::Patient(p) => p.patient.preview(p_aw, lead),
            FlowReference::Replay(r) => Some((r.at(r.k + lead as u64), r.at(r.k + lead as u64 + 1))),
        }
    }
    /// [`FlowReference::preview`] right after [`FlowReference::step`] has
    /// returned the flow `q_now` of step k (the reference now stands at
    /// k+1): the flows of k+`lead` and k+`lead`+1, one evaluation fewer.
    #[inline]
    pub fn preview_after_step(&self, p_aw: f64, lead: u32, q_now: f64) -> Option<(f64, f64)> {
        if lead == 0 {
            self.preview(p_aw, 0).map(|(q1, _)| (q_now, q1))
        } else {
            self.preview(p_aw, lead - 1)
        }
    }
    /// The direction (+1 into the lung) of an effort onset at step
    /// k+`ahead` (k the current step): the first step of an effort after
    /// rest, which the feed-forward's break-away acts on; 0 when that step
    /// is no onset, or the reference cannot tell (a replay). Pure.
    #[inline]
    pub fn onset_ahead(&self, ahead: u32) -> f64 {
        match self {
            FlowReference::Lung(l) => l.onset_ahead(ahead),
            FlowReference::Patient(p) => p.patient.onset_ahead(ahead),
            FlowReference::Replay(_) => 0.0,
        }
    }
    /// Whether the step `ahead` steps from the current one is the first
    /// after the end of the patient's inspiratory effort, where a
    /// spontaneous breath's flow reverses ([`Lung::reversal_ahead`],
    /// [`crate::patient::Patient::reversal_ahead`]); false for a replay. Pure.
    #[inline]
    pub fn reversal_ahead(&self, ahead: u32) -> bool {
        match self {
            FlowReference::Lung(l) => l.reversal_ahead(ahead),
            FlowReference::Patient(p) => p.patient.reversal_ahead(ahead),
            FlowReference::Replay(_) => false,
        }
    }
    /// Breath period in steps, when the reference has a fixed one (the
    /// paper's lung; a library patient's may vary from breath to breath).
    pub fn period_steps(&self) -> Option<u64> {
        match self {
            FlowReference::Lung(l) => Some(l.period_steps()),
            FlowReference::Patient(p) => {
                let c = p.patient.effort().config();
                (c.variability.is_none() && c.apnea.is_none()).then(|| p.patient.effort().breath_steps())
            }
            FlowReference::Replay(_) => None,
        }
    }
    /// The first step a library patient could not take, if any.
    pub fn fault(&self) -> Option<&str> {
        match self {
            FlowReference::Patient(p) => p.fault.as_deref(),
            _ => None,
        }
    }
}

/// Height set-point schedule h*(t): piecewise constant, on the step grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeightSchedule {
    /// (first step, h* in m), steps strictly increasing, first at step 0.
    points: Vec<(u64, f64)>,
}

impl HeightSchedule {
    /// From (time s, h* m) pairs. Times must start at 0 and increase; every
    /// h* must lie within [`lo`, `hi`] (m), the working range.
    pub fn new(points: &[(f64, f64)], ts: f64, lo: f64, hi: f64) -> Result<Self, ReferenceError> {
        let bad = |m: String| Err(ReferenceError::Schedule(m));
        if points.is_empty() {
            return bad("needs at least one (time, h*) point".into());
        }
        if points[0].0 != 0.0 {
            return bad(format!("the first point must be at t = 0 s, found {} s", fmt_edge(points[0].0)));
        }
        let mut out: Vec<(u64, f64)> = Vec::with_capacity(points.len());
        for &(t, h) in points {
            if !(t.is_finite() && h.is_finite()) {
                return bad(format!("point ({} s, {} mm) is not finite", fmt_edge(t), fmt_edge(units::to_mm(h))));
            }
            if h < lo || h > hi {
                return bad(format!(
                    "h* = {} mm at {} s is outside the working range {} … {} mm",
                    fmt_edge(units::to_mm(h)),
                    fmt_edge(t),
                    fmt_edge(units::to_mm(lo)),
                    fmt_edge(units::to_mm(hi))
                ));
            }
            let k = (t / ts).round() as u64;
            if let Some(&(kp, _)) = out.last() {
                if k <= kp {
                    return bad(format!("times must increase by at least one step; {} s does not", fmt_edge(t)));
                }
            }
            out.push((k, h));
        }
        Ok(Self { points: out })
    }
    /// From step `k` on, hold `h` (m): later points are dropped. The caller
    /// checks the range (see [`crate::closed_loop::ControlStep::set_h_ref`]).
    pub fn hold_from(&mut self, k: u64, h: f64) {
        self.points.retain(|&(kp, _)| kp < k || kp == 0);
        match self.points.last_mut() {
            Some(last) if last.0 == k => last.1 = h,
            _ => self.points.push((k, h)),
        }
    }
    /// h* (m) at step `k`.
    #[inline]
    pub fn at(&self, k: u64) -> f64 {
        // The schedule is short; a linear scan from the end is cheap and has no state.
        let mut i = self.points.len() - 1;
        while i > 0 && self.points[i].0 > k {
            i -= 1;
        }
        self.points[i].1
    }
    /// The (time-step, h*) points.
    pub fn points(&self) -> &[(u64, f64)] {
        &self.points
    }
}

#[cfg(test)]
mod tests {

    /// The largest scale that fits is printed rounded *down* to 3
    /// significant digits (so the printed value still fits), and a scale
    /// that is not a positive finite number is printed as it is.
    #[test]
    fn scale_printed_rounded_down() {
        assert_eq!(fmt_scale_down(0.5656), "0.565");
        assert_eq!(fmt_scale_down(123.99), "123");
        assert_eq!(fmt_scale_down(2.0), "2");
        assert_eq!(fmt_scale_down(f64::INFINITY), "inf");
        assert_eq!(fmt_scale_down(0.0), "0");
        assert_eq!(fmt_scale_down(-0.5656), "-0.5656");
    }

    use super::*;

    fn csv_of(t: &[f64], q: &[f64]) -> String {
        let mut s = String::from("t_s,flow\n");
        for (a, b) in t.iter().zip(q) {
            s += &format!("{a},{b}\n");
        }
        s
    }

    #[test]
    fn lpm_converts_to_lps() {
        let r = parse_recording("t,q\n0,60\n1,120\n", "x", true).unwrap();
        assert!((r.flow[0] - 1e-3).abs() < 1e-15);
        assert!((r.flow[1] - 2e-3).abs() < 1e-15);
        let r = parse_recording("t,q\n0,0.5\n1,1\n", "x", false).unwrap();
        assert!((r.flow[0] - 0.5e-3).abs() < 1e-15);
    }

    #[test]
    fn fifty_hz_sine_resampled_to_1khz() {
        // q = sin(2π·0.25 t) L/s at 50 Hz; step means at 1 kHz equal the exact
        // mean of the linear interpolant, which is within O(dt²) of the sine.
        let t: Vec<f64> = (0..=500).map(|i| i as f64 / 50.0).collect();
        let q: Vec<f64> = t.iter().map(|&x| (2.0 * std::f64::consts::PI * 0.25 * x).sin()).collect();
        let rec = parse_recording(&csv_of(&t, &q), "x", false).unwrap();
        let out = rec.resample(1e-3, 0.0, 0.0, 1.0).unwrap();
        assert_eq!(out.len(), 10000);
        for (k, &v) in out.iter().enumerate().step_by(37) {
            let tm = (k as f64 + 0.5) * 1e-3;
            let exact = 1e-3 * (2.0 * std::f64::consts::PI * 0.25 * tm).sin();
            assert!((v - exact).abs() < 2e-3 * 1e-3, "k={k}: {v} vs {exact}");
        }
        // volume preserved: ∫ over 10 s (2.5 periods) of the interpolant
        let vol: f64 = out.iter().sum::<f64>() * 1e-3;
        let mut trap = 0.0;
        for i in 1..t.len() {
            trap += 0.5 * (q[i] + q[i - 1]) * 1e-3 * (t[i] - t[i - 1]);
        }
        assert!((vol - trap).abs() < 1e-15, "{vol} vs {trap}");
    }

    #[test]
    fn irregular_time_stamps_resample_exactly_for_linear_flow() {
        // q = 0.2 + 0.1 t L/s on irregular stamps: the interpolant is exact,
        // so step means equal the analytic mean 0.2 + 0.1 (t_k + Ts/2).
        let t = [0.0, 0.013, 0.05, 0.051, 0.3, 0.77, 1.0];
        let q: Vec<f64> = t.iter().map(|x| 0.2 + 0.1 * x).collect();
        let rec = parse_recording(&csv_of(&t, &q), "x", false).unwrap();
        let out = rec.resample(1e-3, 0.0, 0.0, 0.5).unwrap();
        assert_eq!(out.len(), 1000);
        for (k, &v) in out.iter().enumerate() {
            let exact = 0.5 * 1e-3 * (0.2 + 0.1 * (k as f64 + 0.5) * 1e-3);
            assert!((v - exact).abs() < 1e-15, "k={k}");
        }
    }

    #[test]
    fn bad_files_name_the_line() {
        let e = parse_recording("t,q\n0,1\n0.5,abc\n", "f.csv", false).unwrap_err().to_string();
        assert!(e.contains("f.csv") && e.contains("line 3") && e.contains("abc"), "{e}");
        let e = parse_recording("t,q\n0,1\n0,2\n", "f.csv", false).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("does not increase"), "{e}");
        let e = parse_recording("t,q\n0,1\n1,NaN\n", "f.csv", false).unwrap_err().to_string();
        assert!(e.contains("finite"), "{e}");
        let e = parse_recording("t,q\n0\n", "f.csv", false).unwrap_err().to_string();
        assert!(e.contains("two columns"), "{e}");
    }

    #[test]
    fn too_much_volume_is_refused() {
        // 1 L/s for 1 s = 1 L ≫ 0.36 L
        let flow = vec![1e-3; 1000];
        let e = Replay::new(flow.clone(), 1e-3, false, 0.36e-3, (2.0, 31.0), 1.0).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("1.000 L") && msg.contains("0.360 L"), "{msg}");
        // scaled by 1/3 it fits
        let scaled: Vec<f64> = flow.iter().map(|x| x / 3.0).collect();
        assert!(Replay::new(scaled.clone(), 1e-3, false, 0.36e-3, (2.0, 31.0), 1.0).is_ok());
        // but looping doubles the drift and it no longer fits
        assert!(Replay::new(scaled, 1e-3, true, 0.36e-3, (2.0, 31.0), 1.0).is_err());
    }

    #[test]
    fn centred_set_point_centres_the_mean_excursion() {
        // 1 s at +0.1 L/s then 3 s of rest: V rises to 0.1 L and stays;
        // mean V = (0.05·1 + 0.1·3)/4 = 0.0875 L; range relative to mean:
        // −0.0875 … +0.0125 L → h* = mid − (0.05 − 0.0875)/A
        let mut q = vec![0.1e-3; 1000];
        q.extend(vec![0.0; 3000]);
        let a = 0.0124;
        let (h, h0) = centred_set_point(&q, 1e-3, a, 0.002, 0.031);
        let expect = 0.0165 - (0.05e-3 - 0.0875e-3) / a;
        // (the running volume is sampled at step ends: the ramp's mean is
        // 0.05005 L, not 0.05 L, a 1 µm shift of h*)
        assert!((h - expect).abs() < 2e-6, "{h} vs {expect}");
        assert!((h0 - (expect - 0.0875e-3 / a)).abs() < 2e-6);
    }

    #[test]
    fn schedule_is_piecewise_constant_and_validated() {
        let s = HeightSchedule::new(&[(0.0, 0.0166), (1.0, 0.01), (2.5, 0.02)], 1e-3, 0.002, 0.031).unwrap();
        assert_eq!(s.at(0), 0.0166);
        assert_eq!(s.at(999), 0.0166);
        assert_eq!(s.at(1000), 0.01);
        assert_eq!(s.at(2499), 0.01);
        assert_eq!(s.at(10_000_000), 0.02);
        assert!(HeightSchedule::new(&[(0.0, 0.04)], 1e-3, 0.002, 0.031).is_err());
        let mut s2 = s.clone();
        s2.hold_from(1500, 0.012);
        assert_eq!((s2.at(1499), s2.at(1500), s2.at(9_000_000)), (0.01, 0.012, 0.012));
        s2.hold_from(0, 0.02);
        assert_eq!((s2.at(0), s2.at(5000)), (0.02, 0.02));
        assert!(HeightSchedule::new(&[(1.0, 0.01)], 1e-3, 0.002, 0.031).is_err());
        assert!(HeightSchedule::new(&[(0.0, 0.01), (0.0, 0.02)], 1e-3, 0.002, 0.031).is_err());
    }
}
