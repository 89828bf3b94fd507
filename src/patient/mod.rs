//! The patient library: the lungs and efforts a ventilator is tested
//! against, around the paper's lung (14)–(17) (`crate::lung`, which stays
//! the default of the paper experiments and is reproduced here exactly as
//! the special case one compartment + linear R, C + [`EffortShape::Paper`]).
//!
//! - [`resistance`]: linear or Rohrer airway, inspiratory ≠ expiratory, tubes;
//! - [`compliance`]: linear or Venegas sigmoid;
//! - [`mechanics`]: one or two compartments and their integration;
//! - [`effort`]: p_mus waveforms, breath sequence, events;
//! - [`presets`]: named patients with sources;
//! - [`unused`]: keys of the table without effect given the others.
//!
//! Signs and units: SI inside; positive flow into the lung; p_mus ≤ 0
//! during an inspiratory effort (a cough is positive); the equation of
//! motion is `p_aw − p_mus = ΔP_aw(q) + R_i q_i + P_el,i(V_i)` (one effort,
//! acting on all compartments). [`Patient::step`] takes the airway
//! pressure held over the coming step and returns the **mean flow over that
//! step** (as `lung::Lung::step`), the state at the step start, the effort
//! sample and its events. [`table`] maps it to the flat keys of the
//! variable table; [`crate::reference::FlowReference::Patient`] runs it.

pub mod compliance;
pub mod effort;
pub mod mechanics;
pub mod presets;
pub mod resistance;
pub mod table;
pub mod unused;

pub use compliance::Compliance;
pub use effort::{Apnea, BreathWave, Cough, Effort, EffortConfig, EffortSample, EffortShape, Sigh, StepEffort, Variability};
pub use mechanics::{Compartment, Continuity, Lungs, Mechanics};
pub use presets::{Preset, PRESETS};
pub use resistance::{parse_tube, tube_name, Airway, Ett, Rohrer, TUBE_NAMES};

use serde::{Deserialize, Serialize};

/// Every way a patient can be refused, naming the key(s) and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatientError {
    #[error("{name} = {} {unit} is out of range: {allowed}", crate::units::fmt_edge(*.value))]
    Param { name: String, value: f64, unit: &'static str, allowed: String },
    #[error("inconsistent parameters ({}): {reason}", keys.join(", "))]
    Inconsistent { keys: Vec<&'static str>, reason: String },
    #[error("unknown patient preset {name:?}; known presets: {known}")]
    UnknownPreset { name: String, known: String },
    #[error("{key}: volume {volume_l} L left the sigmoid's open range ({lower_l}, {upper_l}) L (the recoil pressure is unbounded there)")]
    OutsideCompliance { key: String, volume_l: f64, lower_l: f64, upper_l: f64 },
}

impl PatientError {
    pub(crate) fn param(name: impl Into<String>, value: f64, unit: &'static str, allowed: impl Into<String>) -> Self {
        Self::Param { name: name.into(), value, unit, allowed: allowed.into() }
    }
}

/// A patient: mechanics and effort (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientConfig {
    pub mechanics: Mechanics,
    pub effort: EffortConfig,
}

impl PatientConfig {
    /// The paper's lung and effort (R 1 hPa·s/L, C 0.015 L/hPa, (15)–(17)).
    pub fn paper() -> Self {
        Self { mechanics: Mechanics::one(1e5, 1.5e-7), effort: EffortConfig::paper() }
    }
    /// Validate the whole set at step `ts` (s).
    pub fn validate(&self, ts: f64) -> Result<(), PatientError> {
        if !(ts > 0.0 && ts.is_finite() && ts <= 0.1) {
            return Err(PatientError::param("ts", ts, "s", "0 < Ts ≤ 0.1 s"));
        }
        self.mechanics.validate()?;
        self.effort.validate(ts)
    }
}

/// One step's outputs (state at the step start, flows over the step).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PatientOutput {
    /// Airway flow, mean over the coming step, m³/s (positive into the lung).
    pub flow: f64,
    /// Per compartment, m³/s (second 0 with one compartment).
    pub flow_c: [f64; 2],
    /// Lung volume at the step start, m³ (sum), and per compartment. Linear:
    /// above the relaxed volume; sigmoid: in the curve's own volume reference.
    pub volume: f64,
    pub volume_c: [f64; 2],
    /// Alveolar pressure of each compartment at the step start, Pa:
    /// `P_el,i + p_mus`.
    pub p_alv: [f64; 2],
    /// The effort sample (p_mus, phase, events, counters).
    pub effort: EffortSample,
}

/// A simulated patient stepped on a fixed grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Patient {
    lungs: Lungs,
    effort: Effort,
    ts: f64,
}

impl Patient {
    /// A named preset's configuration ([`presets`]); the error lists the names.
    pub fn preset(name: &str) -> Result<PatientConfig, PatientError> {
        presets::config(name)
    }
    /// A patient at rest under `p_aw0` (Pa) at step `ts` (s): no flow at the
    /// first step (each compartment at P_el,i = p_aw0 − p_mus(0) = p_aw0).
    pub fn new(cfg: PatientConfig, ts: f64, p_aw0: f64) -> Result<Self, PatientError> {
        cfg.validate(ts)?;
        let effort = Effort::new(cfg.effort, ts)?;
        let (w, t) = effort.wave();
        let lungs = Lungs::new(cfg.mechanics, ts, p_aw0 - w.p(t))?;
        Ok(Self { lungs, effort, ts })
    }
    pub fn ts(&self) -> f64 {
        self.ts
    }
    pub fn lungs(&self) -> &Lungs {
        &self.lungs
    }
    /// Integrate every nonlinear step by RK4 substeps ([`Lungs::force_rk4`]):
    /// the reference scheme of the accuracy tests and benchmarks.
    pub fn force_rk4(&mut self, on: bool) {
        self.lungs.force_rk4(on);
    }
    pub fn effort(&self) -> &Effort {
        &self.effort
    }
    /// Change the mechanics now, keeping `keep` continuous ([`Continuity`]).
    pub fn set_mechanics(&mut self, m: Mechanics, keep: Continuity) -> Result<(), PatientError> {
        self.lungs.set_mechanics(m, keep)
    }
    /// Change the effort from the next breath start (validated now).
    pub fn set_effort(&mut self, e: EffortConfig) -> Result<(), PatientError> {
        self.effort.set_config(e)
    }

    /// Advance one step with the airway pressure `p_aw` (Pa) held over it.
    /// On error (a sigmoid compartment pushed past its asymptote) the state
    /// is left as it was before the call.
    #[inline(always)]
    pub fn step(&mut self, p_aw: f64) -> Result<PatientOutput, PatientError> {
        let (out, dv, ms) = self.evaluate(p_aw)?;
        self.lungs.apply(dv, ms);
        self.effort.advance(&out.effort);
        Ok(out)
    }

    /// The flows (m³/s, step means) of the steps `lead` and `lead` + 1 from
    /// the current one with `p_aw` (Pa) held from now on, for the
    /// feed-forward's preview: the exact step iterated from the state
    /// without advancing it, when the mechanics are linear (the exact
    /// scheme) and the effort of those steps is known now
    /// ([`Effort::ahead`]); `None` otherwise (the caller extrapolates). Pure.
    /// Not inlined: it keeps the paper lung's path through
    /// [`crate::reference::FlowReference::preview`] short.
    #[inline(never)]
    pub fn preview(&self, p_aw: f64, lead: u32) -> Option<(f64, f64)> {
        let mut v = self.lungs.volumes();
        let mut q = 0.0;
        for i in 0..=lead as u64 + 1 {
            let (w, t0, fast) = self.effort.ahead(i)?;
            let dv = self.lungs.exact_increment_from(v, p_aw, w, t0, fast.as_ref())?;
            if i == lead as u64 + 1 {
                return Some((q, (dv[0] + dv[1]) / self.ts));
            }
            q = (dv[0] + dv[1]) / self.ts;
            v = [v[0] + dv[0], v[1] + dv[1]];
        }
        None
    }

    /// The direction of an effort onset at the step `ahead` steps from the
    /// current one ([`Effort::onset_ahead`]; 0: none). Pure; not inlined
    /// (as [`Patient::preview`]).
    #[inline(never)]
    pub fn onset_ahead(&self, ahead: u32) -> f64 {
        self.effort.onset_ahead(ahead as u64)
    }

    /// Whether the step `ahead` steps from the current one is the first
    /// after the end of the inspiratory effort ([`Effort::reversal_ahead`]). Pure.
    #[inline(never)]
    pub fn reversal_ahead(&self, ahead: u32) -> bool {
        self.effort.reversal_ahead(ahead as u64)
    }

    /// The outputs of [`Patient::step`] for `p_aw` (Pa), without advancing.
    pub fn output(&self, p_aw: f64) -> Result<PatientOutput, PatientError> {
        self.evaluate(p_aw).map(|x| x.0)
    }

    #[inline(always)]
    fn evaluate(&self, p_aw: f64) -> Result<(PatientOutput, [f64; 2], usize), PatientError> {
        let s = self.effort.sample();
        let v = self.lungs.volumes();
        let pel = self.lungs.recoil()?;
        let fast = self.effort.step_effort();
        let (w, t0) = self.effort.wave();
        let (dv, ms) = self.lungs.increment_at(p_aw, w, t0, fast.as_ref(), pel)?;
        let n2 = self.lungs.mechanics().n() == 2;
        Ok((PatientOutput {
            flow: (dv[0] + dv[1]) / self.ts,
            flow_c: [dv[0] / self.ts, dv[1] / self.ts],
            volume: v[0] + v[1],
            volume_c: v,
            p_alv: [pel[0] + s.p_mus, if n2 { pel[1] + s.p_mus } else { 0.0 }],
            effort: s,
        }, dv, ms))
    }
}
