//! The ventilator's settings ([`VentParams`], SI), its modes and triggers,
//! and their validation (every key with its allowed range in the edge unit,
//! see [`super::keys`]).

use serde::{Deserialize, Serialize};

use super::keys::{self, KEYS};

/// Ventilation mode (docs/ventilator.md § Modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Pressure control (assist/control): PEEP + `p_insp` for `t_insp`,
    /// time-cycled; mandatory breaths at `rate`, patient triggers allowed.
    Pcv,
    /// Pressure support: PEEP + `p_support`, patient-triggered, cycled at
    /// `cycle_off` % of the breath's peak flow or after `t_insp_max`; backup
    /// (apnea) breaths at `rate`.
    Psv,
    /// Volume control (assist/control): a constant flow target `insp_flow`
    /// realised by a pressure controller, volume-cycled at `vt`.
    VcAc,
    /// Continuous positive airway pressure: PEEP only, no breaths.
    Cpap,
}

impl Mode {
    /// The words `mode` accepts, in this order.
    pub const NAMES: [&'static str; 4] = ["pcv", "psv", "vcv", "cpap"];
    pub fn name(self) -> &'static str {
        match self {
            Mode::Pcv => "pcv",
            Mode::Psv => "psv",
            Mode::VcAc => "vcv",
            Mode::Cpap => "cpap",
        }
    }
    /// `pcv`, `psv`, `vcv` (also `vc-ac`), `cpap`.
    pub fn parse(s: &str) -> Result<Self, VentError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "pcv" => Ok(Mode::Pcv),
            "psv" => Ok(Mode::Psv),
            "vcv" | "vc-ac" | "vcac" => Ok(Mode::VcAc),
            "cpap" => Ok(Mode::Cpap),
            _ => Err(VentError::UnknownWord { key: "mode", value: s.to_string(), allowed: "pcv, psv, vcv (vc-ac), cpap" }),
        }
    }
}

/// What starts a patient-triggered breath.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Trigger {
    /// Measured flow above `trigger_flow` (into the lung).
    Flow,
    /// The port pressure PEEP − `r_exp`·q at least `trigger_pressure` below PEEP
    /// (needs `r_exp` > 0: an ideal PEEP source shows no drop).
    Pressure,
    /// No patient trigger (controlled ventilation: only mandatory breaths).
    Off,
}

impl Trigger {
    pub fn name(self) -> &'static str {
        match self {
            Trigger::Flow => "flow",
            Trigger::Pressure => "pressure",
            Trigger::Off => "off",
        }
    }
    pub fn parse(s: &str) -> Result<Self, VentError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "flow" => Ok(Trigger::Flow),
            "pressure" => Ok(Trigger::Pressure),
            "off" | "none" => Ok(Trigger::Off),
            _ => Err(VentError::UnknownWord { key: "trigger", value: s.to_string(), allowed: "flow, pressure, off" }),
        }
    }
}

/// Ventilator settings, SI units (Pa, m³, m³/s, s, Hz, m³/Pa, Pa·s/m³; fractions as 0…1).
/// Edge units and ranges: [`super::keys::KEYS`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VentParams {
    pub mode: Mode,
    pub trigger: Trigger,
    /// PEEP, Pa.
    pub peep: f64,
    /// PCV inspiratory pressure above PEEP, Pa.
    pub p_insp: f64,
    /// PSV pressure support above PEEP, Pa.
    pub p_support: f64,
    /// Flow-trigger sensitivity, m³/s.
    pub trigger_flow: f64,
    /// Pressure-trigger sensitivity (drop below PEEP), Pa.
    pub trigger_pressure: f64,
    /// Expiratory circuit resistance R_exp, Pa·s/m³: p_aw = PEEP − R_exp·q in expiration.
    pub r_exp: f64,
    /// Trigger lockout after cycle-off, s.
    pub lockout: f64,
    /// Rise time of the pressure ramp (PCV, PSV), s.
    pub rise_time: f64,
    /// PSV cycling threshold as a fraction of the breath's peak flow (0…1).
    pub cycle_off: f64,
    /// Inspiratory time (PCV), s.
    pub t_insp: f64,
    /// Inspiratory time limit (PSV, VC-AC), s.
    pub t_insp_max: f64,
    /// Set rate (PCV, VC-AC) or backup rate (PSV), Hz; 0 = no mandatory breaths.
    pub rate: f64,
    /// VC-AC tidal volume, m³.
    pub vt: f64,
    /// VC-AC inspiratory flow target, m³/s.
    pub insp_flow: f64,
    /// VC-AC controller compliance C_v, m³/Pa: p = PEEP + (e + ∫e dt/T_I)/C_v, e = V_ref − V.
    pub vc_compliance: f64,
    /// VC-AC integral time T_I of the volume-error PI law, s.
    pub vc_ti: f64,
    /// Pressure limit, Pa (p_aw never exceeds it).
    pub p_max: f64,
    /// Sample step Ts, s.
    pub ts: f64,
}

impl Default for VentParams {
    /// PSV with the settings of issue 11's double-triggering case: PEEP
    /// 5 hPa, support 15 hPa, flow trigger 2 L/min, cycling at 25 %.
    fn default() -> Self {
        VentParams {
            mode: Mode::Psv,
            trigger: Trigger::Flow,
            peep: 500.0,
            p_insp: 1000.0,
            p_support: 1500.0,
            trigger_flow: 2e-3 / 60.0,
            trigger_pressure: 200.0,
            r_exp: 0.0,
            lockout: 0.2,
            rise_time: 0.05,
            cycle_off: 0.25,
            t_insp: 1.0,
            t_insp_max: 2.0,
            rate: 12.0 / 60.0,
            vt: 0.15e-3,
            insp_flow: 0.5e-3,
            vc_compliance: 2e-7,
            vc_ti: 0.2,
            p_max: 6000.0,
            ts: 1e-3,
        }
    }
}

/// A bad ventilator setting or input. Each message names the key and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VentError {
    #[error("ventilator.{key} = {value} {unit} is out of range: allowed {min} … {max} {unit}")]
    OutOfRange { key: &'static str, value: String, unit: &'static str, min: String, max: String },
    #[error("ventilator.{key} = `{value}` is not one of: {allowed}")]
    UnknownWord { key: &'static str, value: String, allowed: &'static str },
    #[error("unknown ventilator key `{0}`; the keys are: {keys}", keys = keys::names())]
    UnknownKey(String),
    #[error("ventilator.{key}: `{value}` is not a number")]
    NotANumber { key: &'static str, value: String },
    #[error("`{0}` is not KEY=VALUE")]
    NotAnAssignment(String),
    #[error("inconsistent ventilator settings: {0}")]
    Inconsistent(String),
    #[error("ventilator input flow at t = {t} s is not finite ({flow})")]
    NonFiniteFlow { t: f64, flow: f64 },
}

impl VentParams {
    /// The highest airway pressure this ventilator applies in its mode, Pa:
    /// PEEP + p_insp (PCV), PEEP + p_support (PSV), the pressure limit p_max
    /// (VC-AC, where the pressure follows the patient), PEEP (CPAP). The
    /// test lung's volume check before a coupled run declares it as
    /// `reference.p_aw_max` (docs/patients.md §12).
    pub fn peak_pressure(&self) -> f64 {
        match self.mode {
            Mode::Pcv => self.peep + self.p_insp,
            Mode::Psv => self.peep + self.p_support,
            Mode::VcAc => self.p_max,
            Mode::Cpap => self.peep,
        }
    }

    /// Check every numeric key against its range (edge units, [`KEYS`]) and
    /// the cross-conditions: PEEP + p_insp and PEEP + p_support ≤ p_max;
    /// a pressure trigger needs r_exp > 0; in PCV with a rate, t_insp <
    /// 60/rate; in VC-AC, vt/insp_flow ≤ t_insp_max; every time ≥ ts where
    /// it must be at least one tick (t_insp, t_insp_max, 60/rate).
    pub fn validate(&self) -> Result<(), VentError> {
        for k in KEYS {
            k.check((k.get)(self))?;
        }
        let hpa = |x: f64| testlung_fmt(crate::units::HPA, x);
        if self.peep + self.p_insp > self.p_max {
            return Err(VentError::Inconsistent(format!(
                "ventilator.peep + ventilator.p_insp = {} hPa exceeds ventilator.p_max = {} hPa",
                hpa(self.peep + self.p_insp),
                hpa(self.p_max)
            )));
        }
        if self.peep + self.p_support > self.p_max {
            return Err(VentError::Inconsistent(format!(
                "ventilator.peep + ventilator.p_support = {} hPa exceeds ventilator.p_max = {} hPa",
                hpa(self.peep + self.p_support),
                hpa(self.p_max)
            )));
        }
        if self.peep >= self.p_max {
            return Err(VentError::Inconsistent("ventilator.peep must be below ventilator.p_max".into()));
        }
        if self.trigger == Trigger::Pressure && self.r_exp <= 0.0 {
            return Err(VentError::Inconsistent(
                "ventilator.trigger = pressure needs ventilator.r_exp > 0 hPa.s/L (an ideal PEEP source shows no pressure drop)".into(),
            ));
        }
        if self.mode == Mode::Pcv && self.rate > 0.0 && self.t_insp >= 1.0 / self.rate {
            return Err(VentError::Inconsistent(format!(
                "ventilator.t_insp = {} s leaves no expiration at ventilator.rate = {} 1/min (needs t_insp < 60/rate = {} s)",
                self.t_insp,
                self.rate * 60.0,
                1.0 / self.rate
            )));
        }
        if self.mode == Mode::VcAc && self.vt / self.insp_flow > self.t_insp_max {
            return Err(VentError::Inconsistent(format!(
                "ventilator.vt / ventilator.insp_flow = {} s exceeds ventilator.t_insp_max = {} s",
                self.vt / self.insp_flow,
                self.t_insp_max
            )));
        }
        for (key, t) in [("t_insp", self.t_insp), ("t_insp_max", self.t_insp_max)] {
            if t < self.ts {
                return Err(VentError::Inconsistent(format!("ventilator.{key} = {t} s is shorter than one step ventilator.ts = {} s", self.ts)));
            }
        }
        Ok(())
    }

    /// Apply `KEY=VALUE` (value in the key's edge unit; `mode` and
    /// `trigger` take words). Returns the key. The whole set is validated
    /// by [`VentParams::validate`] before a run.
    pub fn set_override(&mut self, assignment: &str) -> Result<&'static str, VentError> {
        let (k, v) = assignment.split_once('=').ok_or_else(|| VentError::NotAnAssignment(assignment.to_string()))?;
        let k = k.trim();
        let k = k.strip_prefix("ventilator.").unwrap_or(k);
        self.set_key(k, v.trim())
    }

    /// Set one key (without the `ventilator.` prefix) from its text value.
    pub fn set_key(&mut self, key: &str, value: &str) -> Result<&'static str, VentError> {
        match key {
            "mode" => {
                self.mode = Mode::parse(value)?;
                Ok("mode")
            }
            "trigger" => {
                self.trigger = Trigger::parse(value)?;
                Ok("trigger")
            }
            _ => {
                let k = keys::by_name(key).ok_or_else(|| VentError::UnknownKey(key.to_string()))?;
                let x: f64 = value.parse().map_err(|_| VentError::NotANumber { key: k.name, value: value.to_string() })?;
                k.set_edge(self, x)?;
                Ok(k.name)
            }
        }
    }
}

fn testlung_fmt(u: crate::units::Unit, si: f64) -> String {
    crate::units::fmt_edge(u.from_si(si))
}
