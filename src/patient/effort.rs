//! Spontaneous effort `p_mus` (Pa; `p_mus ≤ 0` while the inspiratory
//! muscles pull, a cough is a positive pulse): waveform shapes, the breath
//! sequence (breath-to-breath variability, sighs, coughs, apneas) and the
//! effort events on the integer step grid.
//!
//! Each breath `b` lasts `N_b = round(1/(f_b·Ts))` steps; its step `j`
//! (0 ≤ j < N_b) is at `t = j·Ts` since the breath start. Intervals are
//! closed on the right as in the paper (the value at a jump is the left
//! limit), and every shape is 0 at `t = 0`, so the first step of each breath
//! is at rest. Unit shapes `w(t)` (peak −1, times `p̂`):
//! - [`EffortShape::Paper`] (15)–(17): `−(1 − e^{−5t/T_i})` on (0, T_i],
//!   `−e^{−4(t−T_i)/T_e}` on (T_i, T_i+T_e], else 0 (jumps at T_i, T_i+T_e).
//! - [`EffortShape::PaperContinuous`]: (15) on (0, T_i], then
//!   `−(1 − e^{−5})·(e^{−4s/T_e} − e^{−4})/(1 − e^{−4})`, s = t − T_i: the
//!   relaxation starts at (15)'s end value and reaches 0 at T_i + T_e.
//! - [`EffortShape::HalfSine`]: `−sin(π t/T_i)` on (0, T_i] (T_e unused).
//! - [`EffortShape::Trapezoid`]: linear rise over `rise·T`, hold over
//!   `hold·T`, linear release over `release·T` (fractions of the period T).
//! - [`EffortShape::Fresnel`]: RC charge/discharge (Fresnel, Muir, Letellier
//!   2014, as their abstract describes it; the full text was not read): on
//!   (0, T_i] `−P_max(1 − e^{−t/τ_c})`, then a discharge with `τ_r = T_e/5`
//!   shifted to reach 0 at T_i + T_e = T. Parameterised by the rate and
//!   P0.1 only: `T_i = T/3`, `T_e = 2T/3`, `τ_c = T_i/3` (our choices) and
//!   `P_max = P0.1/(1 − e^{−0.1 s/τ_c})`, so that `|p_mus(0.1 s)| = P0.1`.
//!
//! Events: `onset` on the step whose reported p_mus first leaves 0 in a
//! breath (phase 0 → 1), `end_insp` on the first step after neural
//! inspiration (phase 1 → 2 or 0), `end_effort` on the first step back at
//! rest (phase → 0). Phase: 0 rest, 1 inspiratory (t ≤ end of neural
//! inspiration), 2 expiratory (effort relaxing).

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use super::PatientError;
use crate::units;

/// Waveform of one breath's effort.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum EffortShape {
    Paper,
    PaperContinuous,
    HalfSine,
    /// Fractions of the breath period (0–1): rise > 0, hold ≥ 0, release > 0, sum ≤ 1.
    Trapezoid { rise: f64, hold: f64, release: f64 },
    /// Mouth occlusion pressure P0.1 (Pa, > 0); the amplitude follows from it.
    Fresnel { p01: f64 },
}

/// Breath-to-breath variability: normal draws (clipped at ±3σ), seeded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Variability {
    /// Coefficient of variation of the rate, 0–0.3.
    pub cv_rate: f64,
    /// Coefficient of variation of the amplitude, 0–0.3.
    pub cv_amplitude: f64,
    pub seed: u64,
}

/// Every `every`-th breath is a sigh of amplitude `factor·p̂`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sigh {
    pub every: u32,
    pub factor: f64,
}

/// Every `every`-th breath carries a cough: a positive half-sine pulse of
/// `amplitude` (Pa) and `duration` (s) starting at the end of neural inspiration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cough {
    pub every: u32,
    pub amplitude: f64,
    pub duration: f64,
}

/// After every `every` breaths, an apnea of `duration` s (p_mus ≡ 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Apnea {
    pub every: u32,
    pub duration: f64,
}

/// The effort as configured (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EffortConfig {
    pub enabled: bool,
    pub shape: EffortShape,
    /// p̂ (Pa, ≥ 0); ignored by Fresnel.
    pub amplitude: f64,
    /// f (Hz).
    pub rate: f64,
    /// T_i, T_e (s); used by Paper, PaperContinuous (both), HalfSine (T_i).
    pub t_insp: f64,
    pub t_exp: f64,
    pub variability: Option<Variability>,
    pub sigh: Option<Sigh>,
    pub cough: Option<Cough>,
    pub apnea: Option<Apnea>,
}

impl EffortConfig {
    /// The paper's effort (15)–(17) with its printed values.
    pub fn paper() -> Self {
        Self {
            enabled: true,
            shape: EffortShape::Paper,
            amplitude: 1000.0,
            rate: 0.25,
            t_insp: 1.3,
            t_exp: 1.5,
            variability: None,
            sigh: None,
            cough: None,
            apnea: None,
        }
    }
    /// A passive patient.
    pub fn off() -> Self {
        Self { enabled: false, ..Self::paper() }
    }

    /// Validate every field and the consistent set at step `ts`, naming the keys.
    pub fn validate(&self, ts: f64) -> Result<(), PatientError> {
        let k = "effort";
        if !(self.amplitude >= 0.0 && self.amplitude.is_finite()) {
            return Err(PatientError::param(format!("{k}.amplitude"), units::to_hpa(self.amplitude), "hPa", "p̂ ≥ 0"));
        }
        if !(self.rate > 0.0 && self.rate.is_finite()) {
            return Err(PatientError::param(format!("{k}.rate"), self.rate * 60.0, "1/min", "f > 0"));
        }
        let period = 1.0 / self.rate;
        if period < 4.0 * ts {
            return Err(PatientError::param(format!("{k}.rate"), self.rate * 60.0, "1/min", format!("a breath must last ≥ 4 steps of {ts} s")));
        }
        let tol = period * 1e-12;
        match self.shape {
            EffortShape::Paper | EffortShape::PaperContinuous => {
                self.check_ti_te(true)?;
                if self.t_insp + self.t_exp > period + tol {
                    return Err(PatientError::Inconsistent {
                        keys: vec!["effort.t_insp", "effort.t_exp", "effort.rate"],
                        reason: format!("T_i + T_e = {} s must be ≤ 1/f = {period} s", self.t_insp + self.t_exp),
                    });
                }
            }
            EffortShape::HalfSine => {
                self.check_ti_te(false)?;
                if self.t_insp > period + tol {
                    return Err(PatientError::Inconsistent {
                        keys: vec!["effort.t_insp", "effort.rate"],
                        reason: format!("T_i = {} s must be ≤ 1/f = {period} s", self.t_insp),
                    });
                }
            }
            EffortShape::Trapezoid { rise, hold, release } => {
                for (n, v, lo_open) in [("rise", rise, true), ("hold", hold, false), ("release", release, true)] {
                    let ok = v.is_finite() && v <= 1.0 && if lo_open { v > 0.0 } else { v >= 0.0 };
                    if !ok {
                        return Err(PatientError::param(format!("{k}.{n}"), v * 100.0, "%", if lo_open { "0 < x ≤ 100 % of the breath" } else { "0 ≤ x ≤ 100 % of the breath" }));
                    }
                }
                if rise + hold + release > 1.0 + 1e-12 {
                    return Err(PatientError::Inconsistent {
                        keys: vec!["effort.rise", "effort.hold", "effort.release"],
                        reason: format!("rise + hold + release = {} % must be ≤ 100 %", (rise + hold + release) * 100.0),
                    });
                }
            }
            EffortShape::Fresnel { p01 } => {
                if !(p01 > 0.0 && p01.is_finite() && p01 <= units::hpa(30.0)) {
                    return Err(PatientError::param(format!("{k}.p01"), units::to_hpa(p01), "hPa", "0 < P0.1 ≤ 30 hPa"));
                }
                if period / 3.0 < 0.1 {
                    return Err(PatientError::param(format!("{k}.rate"), self.rate * 60.0, "1/min", "T_i = T/3 ≥ 0.1 s (P0.1 is read at 0.1 s): f ≤ 200 /min"));
                }
            }
        }
        if let Some(v) = self.variability {
            for (n, x) in [("cv_rate", v.cv_rate), ("cv_amplitude", v.cv_amplitude)] {
                if !(x >= 0.0 && x <= 0.3) {
                    return Err(PatientError::param(format!("{k}.{n}"), x * 100.0, "%", "0 ≤ CV ≤ 30 %"));
                }
            }
            // the shortest breath (+3σ rate) must keep 4 steps
            if period / (1.0 + 3.0 * v.cv_rate) < 4.0 * ts {
                return Err(PatientError::Inconsistent {
                    keys: vec!["effort.rate", "effort.cv_rate"],
                    reason: format!("the fastest breath (rate + 3 CV) must last ≥ 4 steps of {ts} s"),
                });
            }
        }
        if let Some(s) = self.sigh {
            if s.every < 1 {
                return Err(PatientError::param(format!("{k}.sigh_every"), s.every as f64, "breaths", "≥ 1"));
            }
            if !(s.factor >= 1.0 && s.factor <= 5.0) {
                return Err(PatientError::param(format!("{k}.sigh_factor"), s.factor, "1", "1 ≤ factor ≤ 5"));
            }
        }
        if let Some(c) = self.cough {
            if c.every < 1 {
                return Err(PatientError::param(format!("{k}.cough_every"), c.every as f64, "breaths", "≥ 1"));
            }
            if !(c.amplitude > 0.0 && c.amplitude <= units::hpa(150.0)) {
                return Err(PatientError::param(format!("{k}.cough_amplitude"), units::to_hpa(c.amplitude), "hPa", "0 < p ≤ 150 hPa"));
            }
            if !(c.duration >= 2.0 * ts && c.duration <= 2.0) {
                return Err(PatientError::param(format!("{k}.cough_duration"), c.duration, "s", format!("2·Ts = {} s ≤ duration ≤ 2 s", 2.0 * ts)));
            }
            let w = self.unit_wave(self.t_insp, self.t_exp, period, 1.0);
            if w.t_end_insp + c.duration > period * (1.0 - 3.0 * self.variability.map_or(0.0, |v| v.cv_rate) / (1.0 + 3.0 * self.variability.map_or(0.0, |v| v.cv_rate))) + tol {
                return Err(PatientError::Inconsistent {
                    keys: vec!["effort.cough_duration", "effort.rate"],
                    reason: format!("the cough ({} s from the end of inspiration at {} s) must end within the (shortest) breath", c.duration, w.t_end_insp),
                });
            }
        }
        if let Some(a) = self.apnea {
            if a.every < 1 {
                return Err(PatientError::param(format!("{k}.apnea_every"), a.every as f64, "breaths", "≥ 1"));
            }
            if !(a.duration >= 4.0 * ts && a.duration <= 120.0) {
                return Err(PatientError::param(format!("{k}.apnea_duration"), a.duration, "s", "4·Ts ≤ duration ≤ 120 s"));
            }
        }
        Ok(())
    }

    fn check_ti_te(&self, te: bool) -> Result<(), PatientError> {
        if !(self.t_insp > 0.0 && self.t_insp.is_finite()) {
            return Err(PatientError::param("effort.t_insp", self.t_insp, "s", "T_i > 0"));
        }
        if te && !(self.t_exp > 0.0 && self.t_exp.is_finite()) {
            return Err(PatientError::param("effort.t_exp", self.t_exp, "s", "T_e > 0"));
        }
        Ok(())
    }

    /// The wave of a regular breath at the set rate and timing (no
    /// variability, sigh or cough): its amplitude (0 when the effort is off),
    /// the end of neural inspiration `t_end_insp` and of the effort, as the
    /// shape makes them (a trapezoid's from rise + hold, a fresnel's T/3).
    pub fn nominal_wave(&self) -> BreathWave {
        self.unit_wave(self.t_insp, self.t_exp, 1.0 / self.rate, 1.0)
    }

    /// The wave of a breath of period `period` (s), timings `ti`, `te` and
    /// amplitude factor `gain` (1 nominal; sighs and variability scale it).
    fn unit_wave(&self, ti: f64, te: f64, period: f64, gain: f64) -> BreathWave {
        let (ti, te, t_end_insp, t_end, amp) = match self.shape {
            EffortShape::Paper | EffortShape::PaperContinuous => (ti, te, ti, ti + te, self.amplitude),
            EffortShape::HalfSine => (ti, 0.0, ti, ti, self.amplitude),
            EffortShape::Trapezoid { rise, hold, release } => {
                (rise * period, release * period, (rise + hold) * period, (rise + hold + release) * period, self.amplitude)
            }
            EffortShape::Fresnel { p01 } => {
                let ti = period / 3.0;
                let tau_c = ti / 3.0;
                (ti, period - ti, ti, period, p01 / -(-0.1 / tau_c).exp_m1())
            }
        };
        BreathWave {
            shape: self.shape,
            amp: if self.enabled { amp * gain } else { 0.0 },
            ti,
            te,
            period,
            t_end_insp,
            t_end,
            cough: None,
        }
    }
}

/// The effort of one breath as a function of time since its start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BreathWave {
    pub shape: EffortShape,
    /// Amplitude of this breath, Pa (0: apnea or effort off).
    pub amp: f64,
    /// Shape timings, s (Trapezoid: rise and release durations).
    pub ti: f64,
    pub te: f64,
    /// Breath period, s.
    pub period: f64,
    /// End of neural inspiration and end of effort, s since breath start.
    pub t_end_insp: f64,
    pub t_end: f64,
    /// Cough pulse (start s, duration s, amplitude Pa), if any.
    pub cough: Option<(f64, f64, f64)>,
}

impl BreathWave {
    /// Unit shape (peak −1) at `t` s since the breath start.
    #[inline]
    fn unit(&self, t: f64) -> f64 {
        let (ti, te) = (self.ti, self.te);
        match self.shape {
            EffortShape::Paper => {
                if t > 0.0 && t <= ti {
                    -(1.0 - (-5.0 * t / ti).exp())
                } else if t > ti && t <= ti + te {
                    -(-4.0 * (t - ti) / te).exp()
                } else {
                    0.0
                }
            }
            EffortShape::PaperContinuous => {
                if t > 0.0 && t <= ti {
                    -(1.0 - (-5.0 * t / ti).exp())
                } else if t > ti && t <= ti + te {
                    let e4 = (-4.0f64).exp();
                    -(1.0 - (-5.0f64).exp()) * ((-4.0 * (t - ti) / te).exp() - e4) / (1.0 - e4)
                } else {
                    0.0
                }
            }
            EffortShape::HalfSine => {
                if t > 0.0 && t <= ti {
                    -(std::f64::consts::PI * t / ti).sin()
                } else {
                    0.0
                }
            }
            EffortShape::Trapezoid { .. } => {
                let (r, h_end, end) = (self.ti, self.t_end_insp, self.t_end);
                if t > 0.0 && t <= r {
                    -t / r
                } else if t > r && t <= h_end {
                    -1.0
                } else if t > h_end && t <= end {
                    -(1.0 - (t - h_end) / te)
                } else {
                    0.0
                }
            }
            EffortShape::Fresnel { .. } => {
                let tau_c = ti / 3.0;
                if t > 0.0 && t <= ti {
                    (-t / tau_c).exp_m1()
                } else if t > ti && t <= ti + te {
                    let tau_r = te / 5.0;
                    let e = (-te / tau_r).exp();
                    (-ti / tau_c).exp_m1() * ((-(t - ti) / tau_r).exp() - e) / (1.0 - e)
                } else {
                    0.0
                }
            }
        }
    }
    /// p_mus (Pa) at `t` s since the breath start, cough included.
    #[inline]
    pub fn p(&self, t: f64) -> f64 {
        let mut p = if self.amp == 0.0 { 0.0 } else { self.amp * self.unit(t) };
        if let Some((t0, d, a)) = self.cough {
            if t > t0 && t <= t0 + d {
                p += a * (std::f64::consts::PI * (t - t0) / d).sin();
            }
        }
        p
    }
    /// Phase at `t`: 0 rest, 1 inspiratory, 2 expiratory.
    #[inline]
    pub fn phase(&self, t: f64) -> u8 {
        if self.amp == 0.0 || t <= 0.0 {
            0
        } else if t <= self.t_end_insp {
            1
        } else if t <= self.t_end {
            2
        } else {
            0
        }
    }
    /// Times (s since breath start) where p_mus jumps or kinks, for
    /// splitting quadrature; unused slots are NaN-free `f64::INFINITY`.
    pub fn breakpoints(&self) -> [f64; 6] {
        let mut b = [f64::INFINITY; 6];
        b[0] = self.ti;
        b[1] = self.t_end_insp;
        b[2] = self.t_end;
        if let EffortShape::Paper | EffortShape::PaperContinuous = self.shape {
            b[1] = self.ti + self.te;
        }
        if let Some((t0, d, _)) = self.cough {
            b[3] = t0;
            b[4] = t0 + d;
        }
        b
    }
}

/// 5-point Gauss–Legendre nodes and weights on [−1, 1] (the one copy; the
/// mechanics integrate the muscle convolution with it).
pub(crate) const GL5: [(f64, f64); 5] = [
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.0, 0.568_888_888_888_888_9),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Time of GL node `x` in the step `[t0, t0 + h]` (one expression for the
/// table and the direct evaluation, so both give the same numbers).
#[inline]
pub(crate) fn gl_time(t0: f64, h: f64, x: f64) -> f64 {
    t0 + 0.5 * h + 0.5 * h * x
}
/// The right limit at a step start as the integrators sample it.
#[inline]
pub(crate) fn start_time(t0: f64, h: f64) -> f64 {
    t0 + h * 1e-9
}

/// p_mus over one step (Pa) as the integrators need it: the right limit at
/// the start, the midpoint, the left limit at the end, the GL5 nodes, and
/// the Taylor coefficients in the step's scaled time τ = (t − t0)/h of the
/// degree-4 polynomial through the GL5 nodes (`p ≈ Σ_k taylor_k·τ^k`,
/// [`gl5_taylor`]); valid only for a step with no breakpoint of the wave
/// strictly inside. A view of the breath's table row (unit wave) and the
/// breath's amplitude: nothing is copied until a value is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepEffort<'a> {
    amp: f64,
    row: &'a [f64; 13],
}

impl StepEffort<'_> {
    #[inline]
    pub fn start(&self) -> f64 {
        self.amp * self.row[0]
    }
    #[inline]
    pub fn mid(&self) -> f64 {
        self.amp * self.row[1]
    }
    #[inline]
    pub fn end(&self) -> f64 {
        self.amp * self.row[2]
    }
    /// p_mus at GL5 node `i`.
    #[inline]
    pub fn gl(&self, i: usize) -> f64 {
        self.amp * self.row[3 + i]
    }
    /// Taylor coefficient `k` (0…4) in τ.
    #[inline]
    pub fn taylor(&self, k: usize) -> f64 {
        self.amp * self.row[8 + k]
    }
}

/// The matrix that maps the values at the GL5 nodes of a step to the
/// coefficients in τ ∈ [0, 1] of the interpolating polynomial of degree 4
/// (row k: coefficient of τ^k), from the Lagrange basis.
fn gl5_taylor_matrix() -> &'static [[f64; 5]; 5] {
    static M: std::sync::OnceLock<[[f64; 5]; 5]> = std::sync::OnceLock::new();
    M.get_or_init(|| {
        let tau: [f64; 5] = std::array::from_fn(|i| 0.5 + 0.5 * GL5[i].0);
        let mut m = [[0.0; 5]; 5];
        for i in 0..5 {
            // ℓ_i(τ) = Π_{j≠i} (τ − τ_j)/(τ_i − τ_j), coefficients ascending
            let mut c = [0.0; 5];
            c[0] = 1.0;
            let mut deg = 0;
            for j in (0..5).filter(|&j| j != i) {
                let inv = 1.0 / (tau[i] - tau[j]);
                let mut next = [0.0; 5];
                for k in 0..=deg {
                    next[k + 1] += c[k] * inv;
                    next[k] -= c[k] * tau[j] * inv;
                }
                c = next;
                deg += 1;
            }
            for k in 0..5 {
                m[k][i] = c[k];
            }
        }
        m
    })
}

/// Taylor coefficients in τ at the step start of the degree-4 polynomial
/// through the values `gl` at the GL5 nodes of the step.
pub fn gl5_taylor(gl: &[f64; 5]) -> [f64; 5] {
    let m = gl5_taylor_matrix();
    std::array::from_fn(|k| m[k][0] * gl[0] + m[k][1] * gl[1] + m[k][2] * gl[2] + m[k][3] * gl[3] + m[k][4] * gl[4])
}

/// One breath's unit wave tabulated per step (rows: start, mid, end,
/// gl0…gl4, taylor0…taylor4; `None` where a breakpoint falls strictly inside
/// the step; the reported value separately).
#[derive(Debug, Clone, PartialEq)]
struct Table {
    key: BreathWave,
    rows: Vec<Option<[f64; 13]>>,
    report: Vec<f64>,
}

impl Table {
    fn new(key: BreathWave, n: u64, h: f64) -> Self {
        let w = BreathWave { amp: 1.0, cough: None, ..key };
        let bps = w.breakpoints();
        let mut rows = Vec::with_capacity(n as usize);
        let mut report = Vec::with_capacity(n as usize);
        for j in 0..n {
            let t0 = j as f64 * h;
            report.push(w.p(t0));
            let inside = bps.iter().any(|&b| b > t0 && b < t0 + h);
            rows.push((!inside).then(|| {
                let mut r = [w.p(start_time(t0, h)), w.p(t0 + 0.5 * h), w.p(t0 + h), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
                for (i, (x, _)) in GL5.iter().enumerate() {
                    r[3 + i] = w.p(gl_time(t0, h, *x));
                }
                let tc = gl5_taylor(&[r[3], r[4], r[5], r[6], r[7]]);
                r[8..13].copy_from_slice(&tc);
                r
            }));
        }
        Self { key, rows, report }
    }
}

/// What the effort reports at a step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EffortSample {
    /// p_mus at t_k, Pa (≤ 0 inspiratory; > 0 only during a cough).
    pub p_mus: f64,
    /// 0 rest, 1 inspiratory, 2 expiratory.
    pub phase: u8,
    /// This step is an onset / the first after neural inspiration / the first at rest.
    pub onset: bool,
    pub end_insp: bool,
    pub end_effort: bool,
    /// Onsets so far (this one included).
    pub onset_count: u64,
    /// Time since the last onset, s (0 before the first onset).
    pub time_since_onset: f64,
    /// Index of the current breath (apneas count as breaths), and its kind.
    pub breath: u64,
    pub sigh: bool,
    pub cough: bool,
    pub apnea: bool,
}

/// The effort generator: breath sequence and events on the step grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Effort {
    cfg: EffortConfig,
    ts: f64,
    rng: Xoshiro256PlusPlus,
    wave: BreathWave,
    /// Steps of the current breath, and the step within it.
    n: u64,
    j: u64,
    breath: u64,
    /// Regular breaths so far (apneas excluded), for sigh/cough/apnea counting.
    regular: u64,
    kind: (bool, bool, bool),
    prev_phase: u8,
    onset_count: u64,
    last_onset_k: Option<u64>,
    k: u64,
    /// What [`Effort::onset_ahead`] said of the current breath's step 0 from
    /// the last step of the previous breath (so that looking 0 steps ahead
    /// from step 0 agrees with looking 1 ahead from the step before).
    #[serde(default)]
    onset_now: f64,
    /// The current breath's unit wave per step (rebuilt when the timing
    /// changes; not serialized: a restored generator evaluates directly
    /// until the next breath start).
    #[serde(skip)]
    table: Option<Box<Table>>,
    /// The table is the current breath's (false during an apnea).
    #[serde(skip)]
    table_current: bool,
    /// The generator as it was at the current breath's start, before that
    /// breath's draws, and what the start was told of the breath before it:
    /// a configuration set before the breath's first step draws the breath
    /// again from there ([`Effort::set_config`]).
    #[serde(default)]
    rng_at_start: Option<Xoshiro256PlusPlus>,
    #[serde(default)]
    after_regular: bool,
}

impl Effort {
    pub fn new(cfg: EffortConfig, ts: f64) -> Result<Self, PatientError> {
        cfg.validate(ts)?;
        let seed = cfg.variability.map_or(0, |v| v.seed);
        let mut e = Self {
            cfg,
            ts,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            wave: cfg.unit_wave(cfg.t_insp, cfg.t_exp, 1.0 / cfg.rate, 1.0),
            n: 1,
            j: 0,
            breath: 0,
            regular: 0,
            kind: (false, false, false),
            prev_phase: 0,
            onset_count: 0,
            last_onset_k: None,
            k: 0,
            onset_now: 0.0,
            table: None,
            table_current: false,
            rng_at_start: None,
            after_regular: false,
        };
        e.start_breath(false);
        Ok(e)
    }
    pub fn config(&self) -> &EffortConfig {
        &self.cfg
    }
    /// Replace the configuration (validated first). It applies from the
    /// next breath start — the current breath finishes with its wave — or,
    /// when the current breath is at its first or second step, from the
    /// current breath, drawn again as if the configuration had been in
    /// force at its start (the same random draws of the variability) and
    /// played from the current step on. The second step is where the onset
    /// counter reports the breath's onset (its first step with p_mus ≠ 0),
    /// so a change at an onset — a scenario's `at = "next_breath"` or
    /// `breath = N` — shapes the breath that starts there, as a change of
    /// the paper's lung ([`crate::lung::Lung::retune`]) does from that step.
    pub fn set_config(&mut self, cfg: EffortConfig) -> Result<(), PatientError> {
        cfg.validate(self.ts)?;
        self.cfg = cfg;
        if self.j <= 1 {
            let old = self.wave;
            if let Some(r) = &self.rng_at_start {
                self.rng = r.clone();
            }
            self.start_breath(self.after_regular);
            if self.wave != old {
                // announced one step before under the old wave; now unknown
                self.onset_now = 0.0;
            }
        }
        Ok(())
    }
    /// The current breath's wave and the time of the current step in it.
    #[inline]
    pub fn wave(&self) -> (&BreathWave, f64) {
        (&self.wave, self.j as f64 * self.ts)
    }
    /// Steps in the current breath.
    pub fn breath_steps(&self) -> u64 {
        self.n
    }
    /// Step of the coming sample within the current breath, 0 … N−1.
    pub fn step_in_breath(&self) -> u64 {
        self.j
    }

    fn start_breath(&mut self, after_regular: bool) {
        let c = self.cfg;
        self.rng_at_start = Some(self.rng.clone());
        self.after_regular = after_regular;
        // an apnea follows every `every`-th regular breath
        if let (Some(a), true) = (c.apnea, after_regular) {
            if self.regular % a.every as u64 == 0 && !self.kind.2 {
                self.n = ((a.duration / self.ts).round() as u64).max(1);
                self.wave = BreathWave { amp: 0.0, cough: None, ..c.unit_wave(c.t_insp, c.t_exp, a.duration, 0.0) };
                self.kind = (false, false, true);
                self.table_current = false;
                return;
            }
        }
        let (mut rate, mut gain) = (c.rate, 1.0);
        if let Some(v) = c.variability {
            let z1: f64 = self.rng.sample::<f64, _>(StandardNormal).clamp(-3.0, 3.0);
            let z2: f64 = self.rng.sample::<f64, _>(StandardNormal).clamp(-3.0, 3.0);
            rate *= 1.0 + v.cv_rate * z1;
            gain *= 1.0 + v.cv_amplitude * z2;
        }
        let idx = self.regular + 1; // 1-based index of this regular breath
        let sigh = c.sigh.is_some_and(|s| idx % s.every as u64 == 0);
        if let Some(s) = c.sigh.filter(|_| sigh) {
            gain *= s.factor;
        }
        let n = ((1.0 / (rate * self.ts)).round() as u64).max(4);
        let period = n as f64 * self.ts;
        // timings scale with the drawn rate (exactly 1 without variability, so
        // T_i, T_e are the set values as in lung.rs; the breath is N·Ts long,
        // within Ts/2 of 1/f)
        let scale = c.rate / rate;
        let mut wave = c.unit_wave(c.t_insp * scale, c.t_exp * scale, period, gain);
        let cough = c.cough.is_some_and(|s| idx % s.every as u64 == 0);
        if let Some(cg) = c.cough.filter(|_| cough) {
            let t0 = wave.t_end_insp;
            wave.cough = Some((t0, cg.duration.min(period - t0), cg.amplitude));
        }
        self.n = n;
        self.wave = wave;
        self.kind = (sigh, cough, false);
        self.retabulate();
    }

    /// Keep the table of the current breath's timing (amplitude-free).
    fn retabulate(&mut self) {
        let key = BreathWave { amp: 1.0, cough: None, ..self.wave };
        self.table_current = true;
        if self.table.as_ref().is_some_and(|t| t.key == key && t.rows.len() as u64 == self.n) {
            return;
        }
        self.table = Some(Box::new(Table::new(key, self.n, self.ts)));
    }

    /// p_mus over the current step from the table, if it applies (a regular
    /// breath without cough, no breakpoint inside the step).
    #[inline]
    pub fn step_effort(&self) -> Option<StepEffort<'_>> {
        self.step_effort_at(self.j)
    }

    /// [`Effort::step_effort`] for step `j` of the current breath's wave.
    #[inline]
    fn step_effort_at(&self, j: u64) -> Option<StepEffort<'_>> {
        let t = self.table.as_ref()?;
        if !self.table_current || self.wave.cough.is_some() || self.wave.amp == 0.0 {
            return None;
        }
        let row = t.rows.get(j as usize)?.as_ref()?;
        Some(StepEffort { amp: self.wave.amp, row })
    }

    /// Whether the next breath is known now to be the current one again: a
    /// regular breath of an effort without variability, sighs, coughs or
    /// apneas whose configuration gives the current wave (a pending
    /// [`Effort::set_config`] does not).
    fn next_repeats(&self) -> bool {
        let c = &self.cfg;
        c.variability.is_none()
            && c.sigh.is_none()
            && c.cough.is_none()
            && c.apnea.is_none()
            && self.kind == (false, false, false)
            && ((1.0 / (c.rate * self.ts)).round() as u64).max(4) == self.n
            && c.unit_wave(c.t_insp, c.t_exp, self.n as f64 * self.ts, 1.0) == self.wave
    }

    /// The wave, the time in it and the tabulated step (as [`Effort::wave`]
    /// and [`Effort::step_effort`]) of the step `ahead` steps from the
    /// current one, if that is known now: within the current breath, or in
    /// the next when it repeats this one ([`Effort::next_repeats`]). Pure;
    /// for the feed-forward's preview ([`super::Patient::preview`]).
    #[inline]
    pub fn ahead(&self, ahead: u64) -> Option<(&BreathWave, f64, Option<StepEffort<'_>>)> {
        let mut j = self.j + ahead;
        if j >= self.n {
            j -= self.n;
            if j >= self.n || !self.next_repeats() {
                return None;
            }
        }
        Some((&self.wave, j as f64 * self.ts, self.step_effort_at(j)))
    }

    /// The direction (+1: inspiratory) of an effort onset from rest at the
    /// step `ahead` steps from the current one, 0 if that step is none or
    /// unknown now. The flow of a breath's first step already carries its
    /// effort (every shape leaves 0 right after t = 0), so the onset is the
    /// next breath's step 0 when the current breath ends at rest and the
    /// next is known to carry an effort ([`Effort::next_repeats`]).
    /// Looked at 0 steps ahead from step 0, it is what it was 1 step ahead
    /// from the previous breath's last step.
    #[inline]
    pub fn onset_ahead(&self, ahead: u64) -> f64 {
        if self.j + ahead == 0 {
            self.onset_now
        } else if self.j + ahead == self.n && self.wave.amp > 0.0 && self.wave.t_end < self.wave.period - self.ts && self.next_repeats() {
            1.0
        } else {
            0.0
        }
    }

    /// Whether the step `ahead` steps from the current one, within the
    /// current breath, is the first after the end of its inspiratory effort
    /// (`t_{j−1} ≤ t_end_insp < t_j`, where [`BreathWave::phase`] leaves 1):
    /// the reversal of a spontaneous breath, for the feed-forward's
    /// break-away (docs/control-2dof.md §3). False in an apnea and in a
    /// breath with a cough (its burst starts there). Pure.
    #[inline]
    pub fn reversal_ahead(&self, ahead: u64) -> bool {
        let j = self.j + ahead;
        let w = &self.wave;
        w.amp > 0.0 && w.cough.is_none() && j >= 2 && j < self.n && (j - 1) as f64 * self.ts <= w.t_end_insp && j as f64 * self.ts > w.t_end_insp
    }

    /// The sample of the current step (pure).
    #[inline]
    pub fn sample(&self) -> EffortSample {
        let t = self.j as f64 * self.ts;
        let phase = self.wave.phase(t);
        let onset = phase == 1 && self.prev_phase == 0;
        let onset_count = self.onset_count + onset as u64;
        let last = if onset { Some(self.k) } else { self.last_onset_k };
        let p_mus = match (&self.table, self.wave.cough) {
            (Some(tb), None) if self.table_current => tb.report.get(self.j as usize).map_or_else(|| self.wave.p(t), |u| self.wave.amp * u),
            _ => self.wave.p(t),
        };
        EffortSample {
            p_mus,
            phase,
            onset,
            end_insp: self.prev_phase == 1 && phase != 1,
            end_effort: self.prev_phase != 0 && phase == 0,
            onset_count,
            time_since_onset: last.map_or(0.0, |k0| (self.k - k0) as f64 * self.ts),
            breath: self.breath,
            sigh: self.kind.0,
            cough: self.kind.1,
            apnea: self.kind.2,
        }
    }

    /// Record the sample of this step and move to the next step.
    #[inline]
    pub fn advance(&mut self, s: &EffortSample) {
        self.prev_phase = s.phase;
        if s.onset {
            self.onset_count = s.onset_count;
            self.last_onset_k = Some(self.k);
        }
        self.k += 1;
        self.j += 1;
        if self.j >= self.n {
            self.onset_now = self.onset_ahead(0);
            let was_regular = !self.kind.2;
            if was_regular {
                self.regular += 1;
            }
            self.j = 0;
            self.breath += 1;
            self.start_breath(was_regular);
        }
    }
}
